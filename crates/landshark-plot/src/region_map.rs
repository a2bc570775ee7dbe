//! Fig. 2: the parameter-space partition, measured.

use std::path::Path;

use landshark_dynamics::Region;
use plotters::coord::Shift;
use plotters::prelude::*;

use plotters::coord::combinators::WithKeyPoints;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::{de, render_both, tick_label, Figure, PlotError, Rendered, FONT};

/// One grid point of the map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapPoint {
    /// M2/M1 of the grid point (or bin centre).
    pub mass_ratio: f64,
    /// L2/L1 of the grid point (or bin centre).
    pub length_ratio: f64,
    /// Empirical region; `None` when undetermined (no cell succeeded).
    pub region: Option<Region>,
    /// Whether it matches the analytic label for the family's range.
    pub agree: bool,
    /// Mean straight-line distance of the centre of mass from its start at
    /// the end of a run (m), over the point's successful cells.
    pub mean_net_distance: Option<f64>,
}

/// A labelled marker on the map (e.g. the Table 1 robots).
#[derive(Debug, Clone, PartialEq)]
pub struct MapAnnotation {
    /// M2/M1 of the marker.
    pub mass_ratio: f64,
    /// L2/L1 of the marker.
    pub length_ratio: f64,
    /// The marker's label.
    pub label: String,
}

/// A whole map.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionMap {
    /// Figure title.
    pub title: String,
    /// Line under the title.
    pub subtitle: String,
    /// The grid points (or bins) to colour.
    pub points: Vec<MapPoint>,
    /// Labelled markers drawn over the map.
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

/// A point whose measured region differs from Lemmas 1-3's. An
/// undetermined point (no cell succeeded) measured nothing to differ: it is
/// told by its colour, not marked as a disagreement.
fn disagrees(p: &MapPoint) -> bool {
    !p.agree && p.region.is_some()
}

/// Width of a column of the key's regions (px).
const REGION_COLUMN: i32 = 300;

/// Width of a column of the key's marks (px): the longest label,
/// "measured region disagrees with Lemmas 1-3 (N points)", fits.
const MARK_COLUMN: i32 = 500;

fn region_color(region: Option<Region>) -> RGBColor {
    REGIONS
        .iter()
        .find(|r| r.0 == region)
        .map_or(RGBColor(0, 0, 0), |r| r.2)
}

/// Sorted distinct values and the geometric cell edges around them.
pub(crate) fn axis_edges(mut v: Vec<f64>) -> (Vec<f64>, Vec<f64>) {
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

pub(crate) fn index_of(values: &[f64], x: f64) -> usize {
    values
        .binary_search_by(|v| v.total_cmp(&x))
        .unwrap_or_else(|i| i.min(values.len() - 1))
}

/// Diverging colour for a signed value on the asinh scale
/// `asinh(v / scale) / asinh(max / scale)`: linear within about `scale` of
/// zero and logarithmic beyond, so that displacements over orders of
/// magnitude stay visible. The colour bar says so.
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

/// The round numbers 1, 2, 5 x 10^k in `[lo, hi]`, ascending.
fn one_two_five(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
        return Vec::new();
    }
    let mut out = Vec::new();
    for k in (lo.log10().floor() as i32 - 1)..=(hi.log10().ceil() as i32) {
        for m in [1.0, 2.0, 5.0] {
            // Round to 12 significant digits so that 10^-1 * 2 prints as 0.2.
            let v: f64 = format!("{:.11e}", m * 10f64.powi(k)).parse().unwrap_or(0.0);
            if v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12) {
                out.push(v);
            }
        }
    }
    out
}

/// Ticks of a log axis over `[lo, hi]`: the round numbers in it, or, on an
/// axis too short to hold two, at most eight of the grid values themselves.
fn log_ticks(lo: f64, hi: f64, grid: &[f64]) -> Vec<f64> {
    let round = one_two_five(lo, hi);
    if round.len() >= 2 {
        return round;
    }
    let step = grid.len().div_ceil(8).max(1);
    grid.iter().step_by(step).copied().collect()
}

/// The smallest round number (1, 2, 5 x 10^k) at or above `v > 0`.
fn round_up(v: f64) -> f64 {
    let k = v.log10().floor() as i32;
    one_two_five(10f64.powi(k), 10f64.powi(k + 1))
        .into_iter()
        .find(|&r| r >= v * (1.0 - 1e-12))
        .unwrap_or(10f64.powi(k + 1))
}

/// The round number nearest to `v > 0` on a log scale.
fn round_near(v: f64) -> f64 {
    let k = v.log10().floor() as i32;
    one_two_five(10f64.powi(k), 10f64.powi(k + 1))
        .into_iter()
        .min_by(|a, b| (a / v).ln().abs().total_cmp(&(b / v).ln().abs()))
        .unwrap_or(v)
}

/// Colour-bar ticks on the asinh scale: zero and round values of both
/// signs, largest first, keeping only those at least `min_gap` apart in
/// bar position (`t` in [-1, 1]).
fn asinh_ticks(scale: f64, max: f64, min_gap: f64) -> Vec<f64> {
    let t = |v: f64| (v / scale).asinh() / (max / scale).asinh();
    let mut kept: Vec<f64> = vec![0.0];
    for v in one_two_five(scale / 10.0, max).into_iter().rev() {
        if kept.iter().all(|&k| (t(v) - t(k)).abs() >= min_gap) {
            kept.push(v);
        }
    }
    let mut all: Vec<f64> = kept.iter().filter(|v| **v > 0.0).map(|v| -v).collect();
    all.extend(kept);
    all.sort_by(f64::total_cmp);
    all
}

/// What a swatch of the legend under the maps shows.
#[derive(Clone, Copy)]
pub(crate) enum Swatch {
    Fill(RGBColor),
    Line { dashed: bool },
    Cross,
    Dot,
}

pub(crate) struct Axes {
    pub(crate) mass: Vec<f64>,
    pub(crate) mass_edges: Vec<f64>,
    pub(crate) length: Vec<f64>,
    pub(crate) length_edges: Vec<f64>,
}

impl Axes {
    /// The axes of a grid of these mass and length ratios (any order,
    /// repeats allowed), each cell spanning to its neighbours' midpoints.
    pub(crate) fn new(mass: Vec<f64>, length: Vec<f64>) -> Self {
        let (mass, mass_edges) = axis_edges(mass);
        let (length, length_edges) = axis_edges(length);
        Axes {
            mass,
            mass_edges,
            length,
            length_edges,
        }
    }

    /// `(x0, x1, y0, y1)` of the plotted area.
    pub(crate) fn bounds(&self) -> (f64, f64, f64, f64) {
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
    pub(crate) fn diagonal(&self) -> Vec<(f64, f64)> {
        let (x0, x1, y0, y1) = self.bounds();
        (0..=200)
            .map(|k| x0 * (x1 / x0).powf(k as f64 / 200.0))
            .map(|m| (m, 1.0 / m))
            .filter(|&(_, l)| l >= y0 && l <= y1)
            .collect()
    }
}

/// A chart of the log-log (M2/M1, L2/L1) plane.
pub(crate) type LogAxis = WithKeyPoints<LogCoord<f64>>;
pub(crate) type LogChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<LogAxis, LogAxis>>;

/// A log-log chart of the (M2/M1, L2/L1) plane with its axes drawn, ticked
/// at 1, 2 and 5 times the powers of ten (labels "0.2", "1", "5").
pub(crate) fn log_chart<'a, DB: DrawingBackend>(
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
        .build_cartesian_2d(
            (x0..x1)
                .log_scale()
                .with_key_points(log_ticks(x0, x1, &ax.mass)),
            (y0..y1)
                .log_scale()
                .with_key_points(log_ticks(y0, y1, &ax.length)),
        )
        .map_err(de)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("M2 / M1")
        .y_desc("L2 / L1")
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .draw()
        .map_err(de)?;
    Ok(chart)
}

/// The analytic boundaries `L2/L1 = 1` (solid) and `M2 L2 = M1 L1`
/// (dashed), where they cross the plotted area, `width` pixels wide.
pub(crate) fn draw_boundaries<DB: DrawingBackend>(
    chart: &mut LogChart<'_, DB>,
    ax: &Axes,
    width: u32,
) -> Result<(), String> {
    let (x0, x1, y0, y1) = ax.bounds();
    let line = ShapeStyle::from(&BLACK).stroke_width(width);
    if y0 < 1.0 && y1 > 1.0 {
        chart
            .draw_series(LineSeries::new(vec![(x0, 1.0), (x1, 1.0)], line))
            .map_err(de)?;
    }
    let diag = ax.diagonal();
    if diag.len() > 1 {
        chart
            .draw_series(DashedLineSeries::new(diag, DASH.0, DASH.1, line))
            .map_err(de)?;
    }
    Ok(())
}

/// How large an annotation's dot and label are drawn.
#[derive(Clone, Copy)]
pub(crate) struct AnnotationSize {
    radius: i32,
    font: u32,
    /// Label offset from the dot, in pixels.
    offset: (i32, i32),
}

impl AnnotationSize {
    /// On the full-size region map.
    pub(crate) const MAP: Self = AnnotationSize {
        radius: 5,
        font: 14,
        offset: (7, -16),
    };
    /// On the smaller panels of the slip map.
    pub(crate) const PANEL: Self = AnnotationSize {
        radius: 4,
        font: 13,
        offset: (6, -14),
    };
}

/// The annotations inside the plotted area (plotters would pin the others
/// to its edge, where they mean nothing).
fn visible_annotations<'a>(
    ax: &Axes,
    annotations: &'a [MapAnnotation],
) -> impl Iterator<Item = &'a MapAnnotation> {
    let (x0, x1, y0, y1) = ax.bounds();
    annotations
        .iter()
        .filter(move |a| (x0..=x1).contains(&a.mass_ratio) && (y0..=y1).contains(&a.length_ratio))
}

/// The annotations inside the plotted area, a dot and a label each.
pub(crate) fn draw_annotations<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    ax: &Axes,
    annotations: &[MapAnnotation],
    size: AnnotationSize,
) -> Result<(), String>
where
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    chart
        .draw_series(visible_annotations(ax, annotations).map(|a| {
            EmptyElement::at((a.mass_ratio, a.length_ratio))
                + Circle::new((0, 0), size.radius, ShapeStyle::from(&BLACK).filled())
                + Text::new(
                    a.label.clone(),
                    size.offset,
                    (FONT, size.font).into_font().color(&BLACK),
                )
        }))
        .map_err(de)?;
    Ok(())
}

impl RegionMap {
    /// Writes the map to `png` and `svg`.
    pub fn render(&self, png: &Path, svg: &Path) -> Result<(), PlotError> {
        self.rendered()?.write(png, svg)
    }

    /// The map drawn in memory, to write later.
    pub fn rendered(&self) -> Result<Rendered, PlotError> {
        if self.points.is_empty() {
            return Err(PlotError::Empty("the map has no points".into()));
        }
        render_both(self)
    }

    fn axes(&self) -> Axes {
        Axes::new(
            self.points.iter().map(|p| p.mass_ratio).collect(),
            self.points.iter().map(|p| p.length_ratio).collect(),
        )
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
        let mut chart = log_chart(area, "Measured sign of rho_dot (region)", ax)?;
        chart
            .draw_series(self.runs(ax, |p| region_color(p.region)))
            .map_err(de)?;
        draw_boundaries(&mut chart, ax, 2)?;
        chart
            .draw_series(
                self.points
                    .iter()
                    .filter(|p| disagrees(p))
                    .map(|p| Cross::new((p.mass_ratio, p.length_ratio), 4, BLACK.stroke_width(2))),
            )
            .map_err(de)?;
        draw_annotations(&mut chart, ax, &self.annotations, AnnotationSize::MAP)?;
        Ok(())
    }

    fn draw_displacement<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        ax: &Axes,
    ) -> Result<(), String> {
        let (bar, plot) = {
            let w = area.dim_in_pixel().0;
            let (p, b) = area.split_horizontally(w.saturating_sub(COLOR_BAR_WIDTH));
            (b, p)
        };
        let mut chart = log_chart(&plot, "Mean net distance of the centre of mass", ax)?;
        let vals: Vec<f64> = self
            .points
            .iter()
            .filter_map(|p| p.mean_net_distance)
            .collect();
        let (scale, max) = color_scale(&vals);
        chart
            .draw_series(self.runs(ax, |p| {
                p.mean_net_distance
                    .map_or(RGBColor(255, 255, 255), |v| diverging(v, scale, max))
            }))
            .map_err(de)?;
        draw_boundaries(&mut chart, ax, 1)?;
        draw_annotations(&mut chart, ax, &self.annotations, AnnotationSize::MAP)?;
        draw_color_bar(&bar, scale, max)
    }

    /// The key under both maps: what each colour, line and mark means.
    fn draw_key<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let font = (FONT, 15).into_font().color(&BLACK);
        let row = |i: usize| 34 + 22 * i as i32;
        area.draw(&Text::new(
            "Regions (+,-) etc.: the sign of rho_dot for gaits near phi = 0, then for gaits reaching |phi| near pi/2 (Lemmas 1-3).   \
             Right: mean distance from the start after each run (undirected: large gaits turn the robot round).",
            (20, 6),
            font.clone(),
        ))
        .map_err(de)?;
        let font = font.pos(Pos::new(HPos::Left, VPos::Center));
        let regions: Vec<(String, Swatch)> = REGIONS
            .iter()
            .filter(|(label, _, _)| self.points.iter().any(|p| p.region == *label))
            .map(|(_, text, color)| (text.to_string(), Swatch::Fill(*color)))
            .collect();
        let bad = self.points.iter().filter(|p| disagrees(p)).count();
        // Only what the maps show.
        let ax = self.axes();
        let (_, _, y0, y1) = ax.bounds();
        let mut marks = Vec::new();
        if y0 < 1.0 && y1 > 1.0 {
            marks.push((
                "analytic boundary L2/L1 = 1".to_string(),
                Swatch::Line { dashed: false },
            ));
        }
        if ax.diagonal().len() > 1 {
            marks.push((
                "analytic boundary M2 L2 = M1 L1".to_string(),
                Swatch::Line { dashed: true },
            ));
        }
        if bad > 0 {
            marks.push((
                format!("measured region disagrees with Lemmas 1-3 ({bad} points)"),
                Swatch::Cross,
            ));
        }
        if visible_annotations(&ax, &self.annotations).next().is_some() {
            marks.push((
                "T1 row n: the robots of the paper's Table 1".into(),
                Swatch::Dot,
            ));
        }
        // The key is three rows high: regions in columns of three, then the
        // marks in theirs.
        let mut x = 20;
        for (entries, width, gap) in [(&regions, REGION_COLUMN, 0), (&marks, MARK_COLUMN, 40)] {
            x += gap;
            for column in entries.chunks(3) {
                for (i, (text, swatch)) in column.iter().enumerate() {
                    draw_swatch(area, (x, row(i)), *swatch)?;
                    area.draw(&Text::new(text.clone(), (x + 40, row(i)), font.clone()))
                        .map_err(de)?;
                }
                x += width;
            }
        }
        Ok(())
    }
}

/// Dash and gap lengths (pixels) of the diagonal boundary, on the maps and
/// in the key alike.
pub(crate) const DASH: (u32, u32) = (8, 5);
const COLOR_BAR_WIDTH: u32 = 160;

/// `(scale, max)` of the colour scale: round numbers, `max` at or above
/// the largest magnitude, `scale` near the median one.
fn color_scale(vals: &[f64]) -> (f64, f64) {
    let max = vals.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(max > 0.0 && max.is_finite()) {
        return (1.0, 0.0);
    }
    let mut mags: Vec<f64> = vals.iter().map(|v| v.abs()).filter(|v| *v > 0.0).collect();
    mags.sort_by(f64::total_cmp);
    let median = mags.get(mags.len() / 2).copied().unwrap_or(max);
    let max = round_up(max);
    (round_near(median).min(max), max)
}

/// A 30 x 12 pixel legend swatch centred vertically on `(x, y)`.
pub(crate) fn draw_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    swatch: Swatch,
) -> Result<(), String> {
    let line = ShapeStyle::from(&BLACK).stroke_width(2);
    match swatch {
        Swatch::Fill(c) => {
            area.draw(&Rectangle::new([(x, y - 7), (x + 30, y + 7)], c.filled()))
                .map_err(de)?;
            area.draw(&Rectangle::new(
                [(x, y - 7), (x + 30, y + 7)],
                RGBColor(120, 120, 120),
            ))
            .map_err(de)
        }
        Swatch::Line { dashed: false } => area
            .draw(&PathElement::new(vec![(x, y), (x + 30, y)], line))
            .map_err(de),
        Swatch::Line { dashed: true } => {
            let (d, g) = (DASH.0 as i32, DASH.1 as i32);
            let mut a = x;
            while a < x + 30 {
                area.draw(&PathElement::new(
                    vec![(a, y), ((a + d).min(x + 30), y)],
                    line,
                ))
                .map_err(de)?;
                a += d + g;
            }
            Ok(())
        }
        Swatch::Cross => area
            .draw(&Cross::new((x + 15, y), 4, BLACK.stroke_width(2)))
            .map_err(de),
        Swatch::Dot => area
            .draw(&Circle::new((x + 15, y), 5, BLACK.filled()))
            .map_err(de),
    }
}

/// The colour bar of the distance map (values >= 0, so the upper half of
/// the diverging scale), with round tick values and a caption that says the
/// scale is asinh-compressed.
fn draw_color_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scale: f64,
    max: f64,
) -> Result<(), String> {
    let (_, h) = area.dim_in_pixel();
    let font = (FONT, 14).into_font().color(&BLACK);
    let small = (FONT, 13).into_font().color(&RGBColor(60, 60, 60));
    area.draw(&Text::new("mean distance [m]", (8, 8), font.clone()))
        .map_err(de)?;
    area.draw(&Text::new("asinh-compressed:", (8, 28), small.clone()))
        .map_err(de)?;
    area.draw(&Text::new(
        format!("linear below {} m", tick_label(scale)),
        (8, 44),
        small.clone(),
    ))
    .map_err(de)?;
    let (top, bottom) = (78, h as i32 - 57);
    let (left, right) = (10, 34);
    if max <= 0.0 || bottom <= top {
        return area
            .draw(&Text::new("no data", (8, top), small))
            .map_err(de);
    }
    let span = f64::from(bottom - top);
    let t_at = |py: i32| 1.0 - f64::from(py - top) / span;
    let to_value = |t: f64| scale * (t * (max / scale).asinh()).sinh();
    for py in top..bottom {
        let c = diverging(to_value(t_at(py) - 1.0 / span), scale, max);
        area.draw(&Rectangle::new([(left, py), (right, py + 1)], c.filled()))
            .map_err(de)?;
    }
    area.draw(&Rectangle::new([(left, top), (right, bottom)], BLACK))
        .map_err(de)?;
    // Ticks at least 22 px apart.
    let pos = |v: f64| {
        let t = (v / scale).asinh() / (max / scale).asinh();
        top + ((1.0 - t) * span).round() as i32
    };
    let label = font.pos(Pos::new(HPos::Left, VPos::Center));
    for v in asinh_ticks(scale, max, 22.0 / span)
        .into_iter()
        .filter(|v| *v >= 0.0)
    {
        let y = pos(v);
        area.draw(&PathElement::new(vec![(right, y), (right + 5, y)], BLACK))
            .map_err(de)?;
        area.draw(&Text::new(tick_label(v), (right + 9, y), label.clone()))
            .map_err(de)?;
    }
    Ok(())
}

impl Figure for RegionMap {
    fn size(&self) -> (u32, u32) {
        (1700, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(de)?;
        let (head, body) = root.split_vertically(90);
        crate::draw_heading(&head, &self.title, &self.subtitle)?;
        let (body, key) = body.split_vertically(body.dim_in_pixel().1.saturating_sub(100));
        self.draw_key(&key)?;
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
    fn log_ticks_are_one_two_five() {
        assert_eq!(
            one_two_five(0.08, 12.0),
            vec![0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0]
        );
        assert_eq!(one_two_five(0.3, 0.45), Vec::<f64>::new());
        // A short axis falls back on its grid values.
        assert_eq!(log_ticks(0.3, 0.45, &[0.32, 0.4]), vec![0.32, 0.4]);
        assert_eq!(log_ticks(0.05, 0.3, &[0.1]), vec![0.05, 0.1, 0.2]);
        assert_eq!(log_ticks(0.3, 0.45, &[0.3; 20]).len(), 7);
        assert_eq!(round_up(40.132), 50.0);
        assert_eq!(round_up(6.0), 10.0);
        assert_eq!(round_up(2.0), 2.0);
        assert_eq!(round_near(3.3), 5.0);
        assert_eq!(round_near(0.13), 0.1);
    }

    /// The colour bar's ticks: round, symmetric about a tick at zero,
    /// within the scale, and far enough apart not to overlap.
    #[test]
    fn colour_bar_ticks_are_round_symmetric_and_spaced() {
        for (scale, max) in [(2.0, 50.0), (0.01, 0.5), (1.0, 1.0), (0.5, 2000.0)] {
            let gap = 0.08;
            let ticks = asinh_ticks(scale, max, gap);
            assert!(ticks.contains(&0.0) && ticks.contains(&max), "{ticks:?}");
            let t = |v: f64| (v / scale).asinh() / (max / scale).asinh();
            for w in ticks.windows(2) {
                assert!(t(w[1]) - t(w[0]) >= gap - 1e-12, "{ticks:?}");
            }
            for v in &ticks {
                assert!(ticks.contains(&-v) && v.abs() <= max);
                if *v != 0.0 {
                    let m = v.abs() / 10f64.powf(v.abs().log10().floor());
                    assert!(
                        [1.0, 2.0, 5.0].iter().any(|r| (m - r).abs() < 1e-9),
                        "{v} is not round"
                    );
                }
            }
        }
        // Scales from data: round, and covering the largest value.
        let (scale, max) = color_scale(&[40.132, -6.552, 0.3, 1.1, -2.5]);
        assert_eq!((scale, max), (2.0, 50.0));
        assert_eq!(color_scale(&[]), (1.0, 0.0));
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
                    mean_net_distance: Some((m - l).abs()),
                });
                if (i, j) == (2, 0) {
                    // Undetermined: no cell succeeded.
                    let p = points.last_mut().unwrap();
                    p.region = None;
                    p.mean_net_distance = None;
                }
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
        // What a reader needs to read the figure is written on it.
        let texts = crate::svg_texts(&text);
        let says = |s: &str| texts.iter().any(|t| t.contains(s));
        assert!(says("Regions (+,-) etc.: the sign of rho_dot"), "{texts:?}");
        // The right panel is a distance (no direction), with a one-sided bar.
        assert!(says("Mean net distance") && says("mean distance [m]"));
        assert!(!texts.iter().any(|t| t.trim_start().starts_with('-')));
        assert!(
            says("asinh-compressed") && says("linear below"),
            "{texts:?}"
        );
        assert!(says("M2 L2 = M1 L1") && says("L2/L1 = 1"));
        assert!(says("disagrees") && says("Table 1"));
        // The undetermined point is not counted (nor crossed) as one that
        // disagrees, and it has its swatch.
        assert!(says("(4 points)") && says("undetermined"), "{texts:?}");
        // Every label lies inside the picture (four marks once overflowed
        // the key's three rows).
        let height = map.size().1 as f64;
        for part in text.split("<text").skip(1) {
            let y: f64 = part
                .split("y=\"")
                .nth(1)
                .and_then(|r| r.split('"').next())
                .and_then(|v| v.parse().ok())
                .expect("a text's y");
            assert!(
                y + 8.0 <= height,
                "a label at y = {y} of {height}: {part:.80}"
            );
        }
        for tick in ["0.1", "0.2", "0.5", "1", "2", "5", "10"] {
            assert!(texts.iter().any(|t| t == tick), "no {tick} tick: {texts:?}");
        }
        assert!(!texts.iter().any(|t| t == "-0" || t == "-0.0"));
    }
}
