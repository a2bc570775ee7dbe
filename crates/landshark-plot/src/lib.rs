//! # landshark-plot
//!
//! Pictures of landshark results, as PNG and SVG, written atomically:
//!
//! * [`region_map`]: the paper's Fig. 2 from a sweep: empirical regions in
//!   the log-log (M2/M1, L2/L1) plane with the analytic boundaries drawn
//!   over them and disagreements marked, beside a panel of mean net
//!   displacement;
//! * [`slip_map`]: the partition under slip: one panel per slip setting,
//!   showing where the ideal partition still predicts the sign of the net
//!   momentum change;
//! * [`panels`]: line plots in a grid of panels (Fig. 3, Fig. 4).
//!
//! Text is rendered with the embedded DejaVu Sans font, so nothing depends
//! on the fonts installed on the machine.

mod error;
pub mod panels;
pub mod region_map;
pub mod slip_map;

use std::path::Path;
use std::sync::Once;

pub use error::PlotError;
pub use panels::{Line, Marker, MarkerShape, Panel, PanelFigure};
pub use region_map::{MapAnnotation, MapPoint, RegionMap};
pub use slip_map::{SlipMap, SlipMapPanel};

/// The font family name used by every plot.
pub(crate) const FONT: &str = "sans-serif";

pub(crate) fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        use plotters::style::FontStyle;
        // The bytes are a valid font shipped by the `dejavu` crate.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Something that can draw itself on any plotters backend.
pub(crate) trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: plotters::drawing::DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String>;
}

/// A figure drawn in memory, as PNG bytes and SVG text, for its caller to
/// write when it is ready: a sweep draws its map while it still joins its
/// cells, and writes the pictures once the results are complete.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rendered {
    /// The encoded PNG.
    pub png: Vec<u8>,
    /// The SVG document.
    pub svg: String,
}

impl Rendered {
    /// Writes the two files, each moved into place only when complete.
    pub fn write(&self, png: &Path, svg: &Path) -> Result<(), PlotError> {
        landshark_store::atomic::write_bytes(png, &self.png, true)?;
        landshark_store::atomic::write_bytes(svg, self.svg.as_bytes(), true)?;
        Ok(())
    }
}

/// Renders a figure twice, as PNG and SVG.
pub(crate) fn render_both(fig: &(impl Figure + Sync)) -> Result<Rendered, PlotError> {
    register_fonts();
    // The two renderings are independent: on two threads, a sweep's last
    // serial step is about half as long. On rayon's pool, so that a pool of
    // one thread (`--threads 1`) renders them one after the other.
    let (png, svg) = rayon::join(|| render_png(fig), || render_svg(fig));
    Ok(Rendered {
        png: png?,
        svg: svg?,
    })
}

/// The PNG: rendered into a buffer, encoded.
fn render_png(fig: &impl Figure) -> Result<Vec<u8>, PlotError> {
    use plotters::prelude::*;
    let size = fig.size();
    let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        fig.draw(root).map_err(|e| PlotError::Render("PNG", e))?;
    }
    let img = image::RgbImage::from_raw(size.0, size.1, buf)
        .ok_or_else(|| PlotError::Render("PNG", "bad buffer".into()))?;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| PlotError::Render("PNG", e.to_string()))?;
    Ok(bytes)
}

/// The SVG: rendered into a string.
fn render_svg(fig: &impl Figure) -> Result<String, PlotError> {
    use plotters::prelude::*;
    let size = fig.size();
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        fig.draw(root).map_err(|e| PlotError::Render("SVG", e))?;
    }
    Ok(text)
}

/// Tick labels with as many decimals as the value needs (the ticks are
/// round numbers), and never a "-0".
pub(crate) fn tick_label(v: f64) -> String {
    if v.abs() < 1e-12 {
        return "0".into();
    }
    if !(1e-4..1e6).contains(&v.abs()) {
        return format!("{v:e}");
    }
    let s = format!("{v:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Maps any displayable drawing error to a string.
/// A figure's heading: its title, then its subtitle in as many lines as
/// its width needs, broken after its "; " separators (a long gait list
/// would otherwise run off the right edge). The area must leave 20 px per
/// subtitle line below 42 px.
pub(crate) fn draw_heading<DB: plotters::prelude::DrawingBackend>(
    head: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    subtitle: &str,
) -> Result<(), String> {
    use plotters::prelude::*;
    head.draw(&Text::new(
        title.to_string(),
        (20, 10),
        (FONT, 26).into_font().color(&BLACK),
    ))
    .map_err(de)?;
    let font = (FONT, 16).into_font().color(&BLACK);
    let room = head.dim_in_pixel().0.saturating_sub(40);
    for (k, line) in wrap_subtitle(subtitle, |t| {
        head.estimate_text_size(t, &font).map_or(0, |(w, _)| w) <= room
    })
    .iter()
    .enumerate()
    {
        head.draw(&Text::new(
            line.clone(),
            (20, 42 + 20 * k as i32),
            font.clone(),
        ))
        .map_err(de)?;
    }
    Ok(())
}

/// `text` in lines that `fits`, broken after "; " (a part that does not fit
/// alone gets a line of its own).
pub(crate) fn wrap_subtitle(text: &str, fits: impl Fn(&str) -> bool) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for part in text.split_inclusive("; ") {
        match lines.last_mut() {
            Some(last) if fits(format!("{last}{part}").trim_end()) => last.push_str(part),
            _ => lines.push(part.to_string()),
        }
    }
    lines.iter().map(|l| l.trim_end().to_string()).collect()
}

pub(crate) fn de<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// The texts of an SVG's `<text>` elements, for tests of what a figure says.
#[cfg(test)]
pub(crate) fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..];
            Some(body[..body.find("</text>")?].trim().to_string())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn long_subtitles_break_after_their_separators() {
        let fits = |t: &str| t.len() <= 18;
        let lines = super::wrap_subtitle("aaaa; bbbbbbbbbbbbb; cc; dddddddddddddddddddddd", fits);
        assert_eq!(
            lines,
            ["aaaa;", "bbbbbbbbbbbbb; cc;", "dddddddddddddddddddddd"]
        );
        assert_eq!(super::wrap_subtitle("short; text", fits), ["short; text"]);
    }

    use super::tick_label;

    #[test]
    fn tick_labels_are_short_and_never_minus_zero() {
        assert_eq!(tick_label(-0.0), "0");
        assert_eq!(tick_label(-1e-17), "0");
        assert_eq!(tick_label(0.15000000000000002), "0.15");
        assert_eq!(tick_label(-0.05), "-0.05");
        assert_eq!(tick_label(10.0), "10");
        assert_eq!(tick_label(0.2), "0.2");
        assert_eq!(tick_label(2.5e-6), "2.5e-6");
    }
}
