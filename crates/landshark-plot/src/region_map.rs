//! Fig. 2: the parameter-space partition, measured.

use std::path::Path;

use landshark_dynamics::Region;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::{de, render_both, Figure, PlotError, FONT};

/// One grid point of the map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapPoint {
    pub mass_ratio: f64,
    pub length_ratio: f64,
    /// Empirical region; `None` when undetermined (no cell succeeded).
    pub region: Option<Region>,
    /// Whether it matches the analytic label for the family's range.
    pub agree: bool,
    pub mean_net_dx: Option<f64>,
}

/// A labelled marker on the map (e.g. the Table 1 robots).
#[derive(Debug, Clone, PartialEq)]
pub struct MapAnnotation {
    pub mass_ratio: f64,
    pub length_ratio: f64,
    pub label: String,
}

/// A whole map.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionMap {
    pub title: String,
    pub subtitle: String,
    pub points: Vec<MapPoint>,
    pub annotations: Vec<MapAnnotation>,
}

const REGIONS: [(Option<Region>, &str, RGBColor); 6] = [
    (
        Some(Region::Increasing),
        "increasing (+,+)  Lemma 1",
        RGBColor(102, 187, 106),
    ),
    (
        Some(Region::Decreasing),
        "decreasing (-,-)  Lemma 2",
        RGBColor(239, 83, 80),
    ),
    (
        Some(Region::GaitDependentPlus),
        "gait dependent (+,-)  Lemma 3",
        RGBColor(66, 135, 245),
    ),
    (
        Some(Region::GaitDependentMinus),
        "gait dependent (-,+)  Lemma 3",
        RGBColor(255, 167, 38),
    ),
    (
        Some(Region::Neutral),
        "neutral (rho_dot = 0)",
        RGBColor(189, 189, 189),
    ),
    (None, "undetermined (failed)", RGBColor(255, 255, 255)),
];

fn region_color(region: Option<Region>) -> RGBColor {
    REGIONS
        .iter()
        .find(|r| r.0 == region)
        .map_or(RGBColor(0, 0, 0), |r| r.2)
}

/// Sorted distinct values and the geometric cell edges around them.
fn axis_edges(mut v: Vec<f64>) -> (Vec<f64>, Vec<f64>) {
    v.sort_by(f64::total_cmp);
    v.dedup();
    let n = v.len();
    let mut edges = Vec::with_capacity(n + 1);
    if n == 1 {
        edges.push(v[0] / 1.2);
        edges.push(v[0] * 1.2);
        return (v, edges);
    }
    edges.push(v[0] / (v[1] / v[0]).sqrt());
    for w in v.windows(2) {
        edges.push((w[0] * w[1]).sqrt());
    }
    edges.push(v[n - 1] * (v[n - 1] / v[n - 2]).sqrt());
    (v, edges)
}

fn index_of(values: &[f64], x: f64) -> usize {
    values
        .binary_search_by(|v| v.total_cmp(&x))
        .unwrap_or_else(|i| i.min(values.len() - 1))
}

/// Diverging colour for a signed value, compressed with asinh so that
/// displacements over orders of magnitude stay visible.
fn diverging(v: f64, scale: f64, max: f64) -> RGBColor {
    let t = if max > 0.0 {
        ((v / scale).asinh() / (max / scale).asinh()).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let mix = |a: f64, b: f64, t: f64| (a + (b - a) * t).round() as u8;
    if t >= 0.0 {
        RGBColor(
            mix(247.0, 178.0, t),
            mix(247.0, 24.0, t),
            mix(247.0, 43.0, t),
        )
    } else {
        let t = -t;
        RGBColor(
            mix(247.0, 33.0, t),
            mix(247.0, 102.0, t),
            mix(247.0, 172.0, t),
        )
    }
}

struct Axes {
    mass: Vec<f64>,
    mass_edges: Vec<f64>,
    length: Vec<f64>,
    length_edges: Vec<f64>,
}

impl Axes {
    /// `(x0, x1, y0, y1)` of the plotted area.
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let last = |v: &[f64]| *v.last().expect("axes have edges");
        (
            self.mass_edges[0],
            last(&self.mass_edges),
            self.length_edges[0],
            last(&self.length_edges),
        )
    }

    /// The analytic boundary `M2 L2 = M1 L1` (`L2/L1 = 1 / (M2/M1)`) across
    /// the plotted area.
    fn diagonal(&self) -> Vec<(f64, f64)> {
        let (x0, x1, y0, y1) = self.bounds();
        (0..=200)
            .map(|k| x0 * (x1 / x0).powf(k as f64 / 200.0))
            .map(|m| (m, 1.0 / m))
            .filter(|&(_, l)| l >= y0 && l <= y1)
            .collect()
    }
}

/// A chart of the log-log (M2/M1, L2/L1) plane.
type LogChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;

/// A log-log chart of the (M2/M1, L2/L1) plane with its axes drawn.
fn log_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    ax: &Axes,
) -> Result<LogChart<'a, DB>, String> {
    let (x0, x1, y0, y1) = ax.bounds();
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(de)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("M2 / M1")
        .y_desc("L2 / L1")
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .draw()
        .map_err(de)?;
    Ok(chart)
}

impl RegionMap {
    /// Writes the map to `png` and `svg`.
    pub fn render(&self, png: &Path, svg: &Path) -> Result<(), PlotError> {
        if self.points.is_empty() {
            return Err(PlotError::Empty("the map has no points".into()));
        }
        render_both(self, png, svg)
    }

    fn axes(&self) -> Axes {
        let (mass, mass_edges) = axis_edges(self.points.iter().map(|p| p.mass_ratio).collect());
        let (length, length_edges) =
            axis_edges(self.points.iter().map(|p| p.length_ratio).collect());
        Axes {
            mass,
            mass_edges,
            length,
            length_edges,
        }
    }

    /// Filled rectangles for all points, adjacent cells of one colour along
    /// the length axis merged into one (far smaller SVGs for large maps).
    fn runs(&self, ax: &Axes, color: impl Fn(&MapPoint) -> RGBColor) -> Vec<Rectangle<(f64, f64)>> {
        let nl = ax.length.len();
        let mut grid: Vec<Option<RGBColor>> = vec![None; ax.mass.len() * nl];
        for p in &self.points {
            let i = index_of(&ax.mass, p.mass_ratio);
            let j = index_of(&ax.length, p.length_ratio);
            grid[i * nl + j] = Some(color(p));
        }
        let mut out = Vec::new();
        for i in 0..ax.mass.len() {
            let mut j = 0;
            while j < nl {
                let Some(c) = grid[i * nl + j] else {
                    j += 1;
                    continue;
                };
                let start = j;
                while j + 1 < nl && grid[i * nl + j + 1] == Some(c) {
                    j += 1;
                }
                out.push(Rectangle::new(
                    [
                        (ax.mass_edges[i], ax.length_edges[start]),
                        (ax.mass_edges[i + 1], ax.length_edges[j + 1]),
                    ],
                    c.filled(),
                ));
                j += 1;
            }
        }
        out
    }

    fn draw_regions<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        ax: &Axes,
    ) -> Result<(), String> {
        let (x0, x1, y0, y1) = ax.bounds();
        let mut chart = log_chart(area, "Empirical sign of rho_dot (full model)", ax)?;
        chart
            .draw_series(self.runs(ax, |p| region_color(p.region)))
            .map_err(de)?;
        // Legend entries for each region present.
        for (region, text, color) in REGIONS {
            if self.points.iter().any(|p| p.region == region) {
                chart
                    .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
                    .map_err(de)?
                    .label(text)
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 6), (x + 14, y + 6)], color.filled())
                    });
            }
        }
        // Analytic boundaries: L2/L1 = 1 and M2 L2 = M1 L1.
        let line = ShapeStyle::from(&BLACK).stroke_width(2);
        if y0 < 1.0 && y1 > 1.0 {
            chart
                .draw_series(LineSeries::new(vec![(x0, 1.0), (x1, 1.0)], line))
                .map_err(de)?
                .label("analytic boundary L2/L1 = 1")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], line));
        }
        let diag = ax.diagonal();
        let dashed = ShapeStyle::from(&BLACK).stroke_width(2);
        if diag.len() > 1 {
            chart
                .draw_series(DashedLineSeries::new(diag, 8, 5, dashed))
                .map_err(de)?
                .label("analytic boundary M2 L2 = M1 L1")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], dashed));
        }
        let bad: Vec<&MapPoint> = self.points.iter().filter(|p| !p.agree).collect();
        if !bad.is_empty() {
            chart
                .draw_series(
                    bad.iter().map(|p| {
                        Cross::new((p.mass_ratio, p.length_ratio), 4, BLACK.stroke_width(2))
                    }),
                )
                .map_err(de)?
                .label(format!("disagrees with analytic ({} points)", bad.len()))
                .legend(|(x, y)| Cross::new((x + 7, y), 4, BLACK.stroke_width(2)));
        }
        self.draw_annotations(&mut chart)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()
            .map_err(de)?;
        Ok(())
    }

    fn draw_annotations<DB: DrawingBackend, X, Y>(
        &self,
        chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    ) -> Result<(), String>
    where
        X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
        Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    {
        chart
            .draw_series(self.annotations.iter().map(|a| {
                EmptyElement::at((a.mass_ratio, a.length_ratio))
                    + Circle::new((0, 0), 5, ShapeStyle::from(&BLACK).filled())
                    + Text::new(
                        a.label.clone(),
                        (7, -16),
                        (FONT, 14).into_font().color(&BLACK),
                    )
            }))
            .map_err(de)?;
        Ok(())
    }

    fn draw_displacement<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        ax: &Axes,
    ) -> Result<(), String> {
        let (bar, plot) = {
            let w = area.dim_in_pixel().0;
            let (p, b) = area.split_horizontally(w.saturating_sub(110));
            (b, p)
        };
        let (x0, x1, y0, y1) = ax.bounds();
        let mut chart = log_chart(&plot, "Mean net displacement in x over the gait family", ax)?;
        let vals: Vec<f64> = self.points.iter().filter_map(|p| p.mean_net_dx).collect();
        let max = vals.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut mags: Vec<f64> = vals.iter().map(|v| v.abs()).filter(|v| *v > 0.0).collect();
        mags.sort_by(f64::total_cmp);
        let scale = mags.get(mags.len() / 2).copied().unwrap_or(1.0).max(1e-12);
        chart
            .draw_series(self.runs(ax, |p| {
                p.mean_net_dx
                    .map_or(RGBColor(255, 255, 255), |v| diverging(v, scale, max))
            }))
            .map_err(de)?;
        let line = ShapeStyle::from(&BLACK).stroke_width(1);
        if y0 < 1.0 && y1 > 1.0 {
            chart
                .draw_series(LineSeries::new(vec![(x0, 1.0), (x1, 1.0)], line))
                .map_err(de)?;
        }
        let diag = ax.diagonal();
        if diag.len() > 1 {
            chart
                .draw_series(DashedLineSeries::new(diag, 8, 5, line))
                .map_err(de)?;
        }
        self.draw_annotations(&mut chart)?;
        // Colour bar.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(60)
            .margin_bottom(57)
            .margin_right(10)
            .y_label_area_size(70)
            .caption("x [m]", (FONT, 15))
            .build_cartesian_2d(0.0..1.0, -1.0..1.0)
            .map_err(de)?;
        let ticks = [-1.0, -0.5, 0.0, 0.5, 1.0];
        let to_value = move |t: f64| {
            if max > 0.0 {
                scale * (t * (max / scale).asinh()).sinh()
            } else {
                0.0
            }
        };
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(ticks.len())
            .y_label_formatter(&|t| format!("{:.3}", to_value(*t)))
            .label_style((FONT, 13))
            .draw()
            .map_err(de)?;
        let n = 100;
        cb.draw_series((0..n).map(|k| {
            let t0 = -1.0 + 2.0 * k as f64 / n as f64;
            let t1 = t0 + 2.0 / n as f64;
            Rectangle::new(
                [(0.0, t0), (1.0, t1)],
                diverging(to_value(0.5 * (t0 + t1)), scale, max).filled(),
            )
        }))
        .map_err(de)?;
        Ok(())
    }
}

impl Figure for RegionMap {
    fn size(&self) -> (u32, u32) {
        (1700, 820)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(de)?;
        let (head, body) = root.split_vertically(70);
        head.draw(&Text::new(
            self.title.clone(),
            (20, 10),
            (FONT, 26).into_font().color(&BLACK),
        ))
        .map_err(de)?;
        head.draw(&Text::new(
            self.subtitle.clone(),
            (20, 42),
            (FONT, 16).into_font().color(&BLACK),
        ))
        .map_err(de)?;
        let ax = self.axes();
        let (left, right) = body.split_horizontally(820);
        self.draw_regions(&left, &ax)?;
        self.draw_displacement(&right, &ax)?;
        root.present().map_err(de)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_are_geometric_midpoints() {
        let (v, e) = axis_edges(vec![1.0, 10.0, 0.1, 1.0]);
        assert_eq!(v, vec![0.1, 1.0, 10.0]);
        assert_eq!(e.len(), 4);
        assert!((e[1] - 0.1f64.sqrt()).abs() < 1e-15);
        assert!((e[3] - 10.0 * 10f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn renders_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let mut points = Vec::new();
        for i in 0..5 {
            for j in 0..5 {
                let (m, l) = (
                    10f64.powf(-1.0 + i as f64 / 2.0),
                    10f64.powf(-1.0 + j as f64 / 2.0),
                );
                points.push(MapPoint {
                    mass_ratio: m,
                    length_ratio: l,
                    region: Some(if l > 1.0 {
                        Region::Increasing
                    } else {
                        Region::Decreasing
                    }),
                    agree: i != 2,
                    mean_net_dx: Some(m - l),
                });
            }
        }
        let map = RegionMap {
            title: "t".into(),
            subtitle: "s".into(),
            points,
            annotations: vec![MapAnnotation {
                mass_ratio: 2.0,
                length_ratio: 2.0,
                label: "row 1".into(),
            }],
        };
        let (png, svg) = (dir.path().join("m.png"), dir.path().join("m.svg"));
        map.render(&png, &svg).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("<svg") && text.contains("M2 / M1"));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }
}
