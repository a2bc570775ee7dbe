//! Line plots in a grid of panels (the paper's Fig. 3 and Fig. 4).

use std::path::Path;

use plotters::coord::Shift;
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters_backend::{BackendCoord, DrawingErrorKind};

use crate::{de, render_both, tick_label, Figure, PlotError, FONT};

/// A polyline.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Legend label.
    pub label: String,
    /// The vertices `(x, y)`, in order.
    pub points: Vec<(f64, f64)>,
    /// RGB.
    pub color: (u8, u8, u8),
}

/// Marker shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerShape {
    /// A filled circle.
    Circle,
    /// A filled square.
    Square,
    /// A filled triangle.
    Triangle,
    /// A cross.
    Cross,
}

/// A labelled point.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// x in data units.
    pub x: f64,
    /// y in data units.
    pub y: f64,
    /// Legend label.
    pub label: String,
    /// Its shape.
    pub shape: MarkerShape,
    /// RGB.
    pub color: (u8, u8, u8),
}

/// One panel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// The polylines.
    pub lines: Vec<Line>,
    /// Vertical marker lines (e.g. gait switches), with a legend label.
    pub vlines: Vec<(f64, String)>,
    /// The labelled points.
    pub markers: Vec<Marker>,
    /// Same scale on both axes (for paths in the plane).
    pub equal_aspect: bool,
}

/// A figure of panels laid out in `cols` columns.
#[derive(Debug, Clone, PartialEq)]
pub struct PanelFigure {
    /// Figure title.
    pub title: String,
    /// The panels, row-major.
    pub panels: Vec<Panel>,
    /// Number of columns.
    pub cols: usize,
    /// Size in pixels `(width, height)`.
    pub size: (u32, u32),
}

fn rgb(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// A marker of `shape` at `at`, `size` pixels from centre to edge, filled
/// with `fill` and edged in black so that it stands out on a line of its
/// own colour. The same element draws the plot's marker and its legend
/// entry, so the two always look alike.
struct Glyph<C> {
    at: C,
    shape: MarkerShape,
    fill: RGBColor,
    size: i32,
}

impl<'b, C> PointCollection<'b, C> for &'b Glyph<C> {
    type Point = &'b C;
    type IntoIter = std::iter::Once<&'b C>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::once(&self.at)
    }
}

impl<C, DB: DrawingBackend> Drawable<DB> for Glyph<C> {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        mut pos: I,
        backend: &mut DB,
        _: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let Some((x, y)) = pos.next() else {
            return Ok(());
        };
        let face = ShapeStyle::from(&self.fill).filled();
        let edge = ShapeStyle::from(&BLACK).stroke_width(1);
        let r = self.size;
        match self.shape {
            MarkerShape::Circle => {
                backend.draw_circle((x, y), r as u32, &face, true)?;
                backend.draw_circle((x, y), r as u32, &edge, false)
            }
            MarkerShape::Square => {
                backend.draw_rect((x - r, y - r), (x + r, y + r), &face, true)?;
                backend.draw_rect((x - r, y - r), (x + r, y + r), &edge, false)
            }
            MarkerShape::Triangle => {
                // Pointing up, its centroid on the point.
                let h = r + r / 2;
                let tri = [(x, y - h), (x - h, y + h / 2 + 1), (x + h, y + h / 2 + 1)];
                backend.fill_polygon(tri, &face)?;
                backend.draw_path([tri[0], tri[1], tri[2], tri[0]], &edge)
            }
            MarkerShape::Cross => {
                let line = ShapeStyle::from(&self.fill).stroke_width(3);
                backend.draw_line((x - r, y - r), (x + r, y + r), &line)?;
                backend.draw_line((x - r, y + r), (x + r, y - r), &line)
            }
        }
    }
}

/// The corner whose quarter of the plot holds the fewest data points, for
/// the legend, so that it does not hide the curves.
fn emptiest_corner(
    panel: &Panel,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    let count = |left: bool, top: bool| {
        let xs = if left {
            x0..x0 + 0.5 * (x1 - x0)
        } else {
            x0 + 0.5 * (x1 - x0)..x1
        };
        let ys = if top {
            y1 - 0.35 * (y1 - y0)..y1
        } else {
            y0..y0 + 0.35 * (y1 - y0)
        };
        panel
            .lines
            .iter()
            .flat_map(|l| l.points.iter())
            .copied()
            .chain(panel.markers.iter().map(|m| (m.x, m.y)))
            .filter(|(x, y)| xs.contains(x) && ys.contains(y))
            .count()
    };
    // Ties go to the first, in reading order.
    [
        (true, true, SeriesLabelPosition::UpperLeft),
        (false, true, SeriesLabelPosition::UpperRight),
        (true, false, SeriesLabelPosition::LowerLeft),
        (false, false, SeriesLabelPosition::LowerRight),
    ]
    .into_iter()
    .min_by_key(|&(l, t, _)| count(l, t))
    .map_or(SeriesLabelPosition::UpperLeft, |c| c.2)
}

fn bounds(panel: &Panel) -> Option<((f64, f64), (f64, f64))> {
    let pts = panel
        .lines
        .iter()
        .flat_map(|l| l.points.iter().copied())
        .chain(panel.markers.iter().map(|m| (m.x, m.y)))
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    let mut any = false;
    for (x, y) in pts {
        any = true;
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !any {
        return None;
    }
    let pad = |a: f64, b: f64| {
        let d = (b - a).abs().max(1e-9 * a.abs().max(1.0));
        (a - 0.05 * d, b + 0.05 * d)
    };
    Some((pad(x0, x1), pad(y0, y1)))
}

impl PanelFigure {
    /// Draws the figure to `png` and `svg`, each written atomically.
    pub fn render(&self, png: &Path, svg: &Path) -> Result<(), PlotError> {
        if self.panels.iter().all(|p| bounds(p).is_none()) {
            return Err(PlotError::Empty("every panel is empty".into()));
        }
        render_both(self)?.write(png, svg)
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), String> {
    let Some(((mut x0, mut x1), (mut y0, mut y1))) = bounds(panel) else {
        return Ok(());
    };
    if panel.equal_aspect {
        let (w, h) = area.dim_in_pixel();
        let (w, h) = ((w as f64 - 90.0).max(1.0), (h as f64 - 90.0).max(1.0));
        let per_px = ((x1 - x0) / w).max((y1 - y0) / h);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        (x0, x1) = (cx - 0.5 * per_px * w, cx + 0.5 * per_px * w);
        (y0, y1) = (cy - 0.5 * per_px * h, cy + 0.5 * per_px * h);
    }
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(de)?;
    for (x, label) in &panel.vlines {
        let style = ShapeStyle::from(&RGBColor(120, 120, 120)).stroke_width(1);
        chart
            .draw_series(DashedLineSeries::new(vec![(*x, y0), (*x, y1)], 6, 4, style))
            .map_err(de)?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
    }
    for line in &panel.lines {
        let color = rgb(line.color);
        let series = chart
            .draw_series(LineSeries::new(
                line.points.iter().copied(),
                color.stroke_width(2),
            ))
            .map_err(de)?;
        if !line.label.is_empty() {
            series.label(line.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
            });
        }
    }
    for m in &panel.markers {
        let (shape, c) = (m.shape, rgb(m.color));
        chart
            .draw_series(std::iter::once(Glyph {
                at: (m.x, m.y),
                shape,
                fill: c,
                size: 7,
            }))
            .map_err(de)?
            .label(m.label.clone())
            .legend(move |(x, y)| Glyph {
                at: (x + 8, y),
                shape,
                fill: c,
                size: 5,
            });
    }
    chart
        .configure_series_labels()
        .position(emptiest_corner(panel, (x0, x1), (y0, y1)))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font((FONT, 13))
        .draw()
        .map_err(de)?;
    Ok(())
}

impl Figure for PanelFigure {
    fn size(&self) -> (u32, u32) {
        self.size
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(de)?;
        let (head, body) = root.split_vertically(50);
        head.draw(&Text::new(
            self.title.clone(),
            (20, 12),
            (FONT, 24).into_font().color(&BLACK),
        ))
        .map_err(de)?;
        let cols = self.cols.max(1);
        let rows = self.panels.len().div_ceil(cols).max(1);
        let areas = body.split_evenly((rows, cols));
        for (area, panel) in areas.iter().zip(&self.panels) {
            draw_panel(area, panel)?;
        }
        root.present().map_err(de)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_panels() {
        let dir = tempfile::tempdir().unwrap();
        let panel = Panel {
            title: "p".into(),
            x_label: "t [s]".into(),
            y_label: "x_dot [m/s]".into(),
            lines: vec![Line {
                label: "sin".into(),
                points: (0..100)
                    .map(|i| (i as f64 * 0.1, (i as f64 * 0.1).sin()))
                    .collect(),
                color: (30, 90, 200),
            }],
            vlines: vec![(5.0, "switch".into())],
            markers: vec![Marker {
                x: 0.0,
                y: 0.0,
                label: "start".into(),
                shape: MarkerShape::Circle,
                color: (0, 150, 0),
            }],
            equal_aspect: true,
        };
        let fig = PanelFigure {
            title: "f".into(),
            panels: vec![panel.clone(), panel],
            cols: 2,
            size: (900, 400),
        };
        let (png, svg) = (dir.path().join("f.png"), dir.path().join("f.svg"));
        fig.render(&png, &svg).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 1000);
        assert!(std::fs::read_to_string(&svg).unwrap().contains("switch"));
    }

    /// Each legend entry shows its marker's shape: a circle, a triangle and
    /// a square marker give two circles, two triangles and two squares
    /// (plot and legend), each filled and edged. Tick labels never read "-0".
    #[test]
    fn legend_markers_match_the_plot_and_ticks_have_no_minus_zero() {
        let dir = tempfile::tempdir().unwrap();
        let marker = |x: f64, shape| Marker {
            x,
            y: 0.0,
            label: format!("{shape:?}"),
            shape,
            color: (200, 100, 0),
        };
        let panel = Panel {
            title: "p".into(),
            lines: vec![Line {
                label: "path".into(),
                points: (0..50)
                    .map(|i| (i as f64 * 0.1, -0.3 + i as f64 * 0.012))
                    .collect(),
                color: (200, 100, 0),
            }],
            markers: vec![
                marker(0.0, MarkerShape::Circle),
                marker(1.0, MarkerShape::Triangle),
                marker(2.0, MarkerShape::Square),
            ],
            ..Panel::default()
        };
        let fig = PanelFigure {
            title: "f".into(),
            panels: vec![panel],
            cols: 1,
            size: (700, 500),
        };
        let (png, svg) = (dir.path().join("f.png"), dir.path().join("f.svg"));
        fig.render(&png, &svg).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert_eq!(
            text.matches("<circle").count(),
            4,
            "circle: fill + edge, twice"
        );
        assert_eq!(
            text.matches("<polygon").count(),
            2,
            "one filled triangle, twice"
        );
        let filled_squares = text
            .split("<rect")
            .skip(1)
            .filter(|r| r[..r.find('>').unwrap()].contains("fill=\"#C86400\""))
            .count();
        assert_eq!(filled_squares, 2, "one filled square, twice");
        let texts = crate::svg_texts(&text);
        assert!(texts.iter().any(|t| t == "0"), "{texts:?}");
        assert!(!texts.iter().any(|t| t == "-0" || t == "-0.0"), "{texts:?}");
    }

    /// The legend goes where the curves are not.
    #[test]
    fn legend_avoids_the_data() {
        let panel = |f: fn(f64) -> f64| Panel {
            lines: vec![Line {
                label: "l".into(),
                points: (0..=100)
                    .map(|i| (i as f64 / 100.0, f(i as f64 / 100.0)))
                    .collect(),
                color: (0, 0, 0),
            }],
            ..Panel::default()
        };
        let corner = |p: &Panel| {
            let ((x0, x1), (y0, y1)) = bounds(p).unwrap();
            emptiest_corner(p, (x0, x1), (y0, y1))
        };
        // Falling from the upper left: the upper right is empty.
        assert!(matches!(
            corner(&panel(|x| 1.0 - x)),
            SeriesLabelPosition::UpperRight
        ));
        // Rising from the lower left: the upper left is empty.
        assert!(matches!(
            corner(&panel(|x| x)),
            SeriesLabelPosition::UpperLeft
        ));
        // Along the top, then down at the right end: the lower left.
        assert!(matches!(
            corner(&panel(|x| if x < 0.99 { 1.0 } else { 0.0 })),
            SeriesLabelPosition::LowerLeft
        ));
    }
}
