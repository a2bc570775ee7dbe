//! The partition under slip (paper section 4.3): for each slip setting of
//! a sweep, where the ideal partition still predicts the sign of the net
//! momentum change, over the log-log (M2/M1, L2/L1) plane.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::region_map::{
    draw_annotations, draw_boundaries, draw_swatch, index_of, log_chart, AnnotationSize, Axes,
    Swatch,
};
use crate::{de, render_both, Figure, MapAnnotation, PlotError, Rendered, FONT};

/// One slip setting.
#[derive(Debug, Clone, PartialEq)]
pub struct SlipMapPanel {
    /// What the setting is (`pacejka, ice`).
    pub label: String,
    /// Grid points where the ideal partition predicts the sign.
    pub holds: u64,
    /// Grid points of the setting.
    pub points: u64,
    /// Row-major over (mass, length): `Some(true)` holds, `Some(false)`
    /// fails, `None` undetermined (no cell succeeded).
    pub cells: Vec<Option<bool>>,
}

/// The whole figure.
#[derive(Debug, Clone, PartialEq)]
pub struct SlipMap {
    /// Figure title.
    pub title: String,
    /// Line under the title.
    pub subtitle: String,
    /// M2/M1 of the columns of every panel's cells.
    pub mass_ratio: Vec<f64>,
    /// L2/L1 of the rows.
    pub length_ratio: Vec<f64>,
    /// One per slip setting.
    pub panels: Vec<SlipMapPanel>,
    /// Labelled markers drawn on every panel.
    pub annotations: Vec<MapAnnotation>,
}

const HOLDS: RGBColor = RGBColor(77, 182, 172);
const FAILS: RGBColor = RGBColor(239, 83, 80);
const PANEL: (u32, u32) = (560, 520);
const HEAD: u32 = 90;
const KEY: u32 = 70;

impl SlipMap {
    /// Writes the figure to `png` and `svg`.
    pub fn render(&self, png: &Path, svg: &Path) -> Result<(), PlotError> {
        self.rendered()?.write(png, svg)
    }

    /// The figure drawn in memory, to write later.
    pub fn rendered(&self) -> Result<Rendered, PlotError> {
        let n = self.mass_ratio.len() * self.length_ratio.len();
        if self.panels.is_empty() || n == 0 {
            return Err(PlotError::Empty(
                "the slip map has no panels or points".into(),
            ));
        }
        if let Some(p) = self.panels.iter().find(|p| p.cells.len() != n) {
            return Err(PlotError::Empty(format!(
                "panel `{}` has {} cells for a {n}-point grid",
                p.label,
                p.cells.len()
            )));
        }
        render_both(self)
    }

    fn columns(&self) -> usize {
        match self.panels.len() {
            n @ 0..=3 => n.max(1),
            4 => 2,
            n => n.isqrt() + usize::from(n.isqrt().pow(2) < n),
        }
    }

    fn axes(&self) -> Axes {
        Axes::new(self.mass_ratio.clone(), self.length_ratio.clone())
    }

    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        ax: &Axes,
        panel: &SlipMapPanel,
    ) -> Result<(), String> {
        let pct = if panel.points > 0 {
            100.0 * panel.holds as f64 / panel.points as f64
        } else {
            0.0
        };
        let caption = format!(
            "{}: {} of {} ({pct:.0} %)",
            panel.label, panel.holds, panel.points
        );
        let mut chart = log_chart(area, &caption, ax)?;
        let nl = self.length_ratio.len();
        let rects = panel.cells.iter().enumerate().filter_map(|(b, c)| {
            let color = match c {
                Some(true) => HOLDS,
                Some(false) => FAILS,
                None => return None,
            };
            let i = index_of(&ax.mass, self.mass_ratio[b / nl]);
            let j = index_of(&ax.length, self.length_ratio[b % nl]);
            Some(Rectangle::new(
                [
                    (ax.mass_edges[i], ax.length_edges[j]),
                    (ax.mass_edges[i + 1], ax.length_edges[j + 1]),
                ],
                color.filled(),
            ))
        });
        chart.draw_series(rects).map_err(de)?;
        draw_boundaries(&mut chart, ax, 2)?;
        draw_annotations(&mut chart, ax, &self.annotations, AnnotationSize::PANEL)
    }

    fn draw_key<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let font = (FONT, 15).into_font().color(&BLACK);
        area.draw(&Text::new(
            "A grid point holds when, for every gait of the family, the net change of rho under slip has the sign the ideal partition predicts (the ideal delta_rho of that gait).",
            (20, 6),
            font.clone(),
        ))
        .map_err(de)?;
        let font = font.pos(Pos::new(HPos::Left, VPos::Center));
        let y = 44;
        let items = [
            ("holds", Swatch::Fill(HOLDS)),
            ("fails (some gait flips sign)", Swatch::Fill(FAILS)),
            (
                "analytic boundary L2/L1 = 1",
                Swatch::Line { dashed: false },
            ),
            (
                "analytic boundary M2 L2 = M1 L1",
                Swatch::Line { dashed: true },
            ),
            ("T1 row n: the paper's Table 1 robots", Swatch::Dot),
        ];
        let mut x = 20;
        for (text, swatch) in items {
            draw_swatch(area, (x, y), swatch)?;
            area.draw(&Text::new(text, (x + 40, y), font.clone()))
                .map_err(de)?;
            x += 40 + 7 * text.len() as i32 + 30;
        }
        Ok(())
    }
}

impl Figure for SlipMap {
    fn size(&self) -> (u32, u32) {
        let cols = self.columns() as u32;
        let rows = (self.panels.len() as u32).div_ceil(cols);
        ((cols * PANEL.0).max(1300), HEAD + rows * PANEL.1 + KEY)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(de)?;
        let (head, body) = root.split_vertically(HEAD);
        crate::draw_heading(&head, &self.title, &self.subtitle)?;
        let (body, key) = body.split_vertically(body.dim_in_pixel().1.saturating_sub(KEY));
        self.draw_key(&key)?;
        let ax = self.axes();
        let cols = self.columns();
        for (k, panel) in self.panels.iter().enumerate() {
            let (r, c) = ((k / cols) as i32, (k % cols) as i32);
            let area = body
                .clone()
                .shrink((c * PANEL.0 as i32, r * PANEL.1 as i32), (PANEL.0, PANEL.1));
            self.draw_panel(&area, &ax, panel)?;
        }
        root.present().map_err(de)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_one_panel_per_setting_with_its_fraction() {
        let dir = tempfile::tempdir().unwrap();
        let v = vec![0.1, 1.0, 10.0];
        let panels = (0..4)
            .map(|k| SlipMapPanel {
                label: format!("s{k}"),
                holds: 9 - k,
                points: 9,
                cells: (0..9).map(|b| (b != 4).then_some(b as u64 >= k)).collect(),
            })
            .collect();
        let map = SlipMap {
            title: "t".into(),
            subtitle: "s".into(),
            mass_ratio: v.clone(),
            length_ratio: v,
            panels,
            annotations: Vec::new(),
        };
        let (png, svg) = (dir.path().join("m.png"), dir.path().join("m.svg"));
        map.render(&png, &svg).unwrap();
        assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
        let texts = crate::svg_texts(&std::fs::read_to_string(&svg).unwrap());
        for k in 0..4 {
            let want = format!("s{k}: {} of 9", 9 - k);
            assert!(
                texts.iter().any(|t| t.starts_with(&want)),
                "{want}: {texts:?}"
            );
        }
        // A panel of the wrong size is refused, and nothing is written.
        let mut bad = map.clone();
        bad.panels[1].cells.pop();
        let other = dir.path().join("x.png");
        assert!(bad.render(&other, &dir.path().join("x.svg")).is_err());
        assert!(!other.exists());
    }
}
