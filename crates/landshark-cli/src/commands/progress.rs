//! The sweep progress bar: a fixed-width line with a whole-number rate and
//! no ETA until one can be estimated.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use landshark_sweep::engine::stage;
use landshark_sweep::Progress;

/// Progress on stderr; hidden when quiet or when stderr is not a terminal.
pub struct Bar(ProgressBar);

/// Cells this run must compute, and seconds it must run, before the bar
/// shows an ETA: the first cells include thread start-up and the rate of
/// a handful of cells says little about the rest.
const ETA_MIN_CELLS: u64 = 64;
const ETA_MIN_SECS: f64 = 2.0;

/// The rate readout, always 13 columns: a whole number of cells per second,
/// or a dash before any cell is done.
fn rate_text(per_sec: f64) -> String {
    if per_sec.is_finite() && per_sec > 0.0 {
        format!("{per_sec:>6.0} cells/s")
    } else {
        format!("{:>6} cells/s", "-")
    }
}

/// The ETA readout, always 12 columns (`ETA hh:mm:ss`): dashes until the run
/// has computed enough cells for long enough to estimate the rest.
fn eta_text(computed: u64, remaining: u64, secs: f64, per_sec: f64) -> String {
    let known = computed >= ETA_MIN_CELLS && secs >= ETA_MIN_SECS && per_sec > 0.0;
    if !known || !per_sec.is_finite() {
        return "ETA --:--:--".into();
    }
    let left = (remaining as f64 / per_sec).round().min(359_999.0) as u64;
    format!(
        "ETA {:02}:{:02}:{:02}",
        left / 3600,
        left / 60 % 60,
        left % 60
    )
}

impl Bar {
    pub fn new(quiet: bool) -> Self {
        let target = if quiet || !std::io::stderr().is_terminal() {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        };
        Bar(ProgressBar::with_draw_target(None, target))
    }

    /// A fixed-width line (it does not jump as numbers grow or the terminal
    /// resizes); `done` cells were saved by an earlier run and do not count
    /// towards the rate.
    fn style(total: u64, done: u64) -> ProgressStyle {
        let w = total.to_string().len();
        let started = Instant::now();
        ProgressStyle::with_template(&format!(
            "{{spinner}} [{{elapsed_precise}}] {{bar:40}} {{pos:>{w}}}/{{len}} cells  {{rate}}  {{eta_known}}"
        ))
        .expect("valid template")
        .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = w.write_str(&rate_text(s.per_sec()));
        })
        .with_key(
            "eta_known",
            move |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                let computed = s.pos().saturating_sub(done);
                let remaining = s.len().unwrap_or(0).saturating_sub(s.pos());
                let secs = started.elapsed().as_secs_f64();
                let _ = w.write_str(&eta_text(computed, remaining, secs, s.per_sec()));
            },
        )
    }
}

impl Progress for Bar {
    fn start(&self, total: u64, done: u64) {
        self.0.set_style(Bar::style(total, done));
        self.0.set_length(total);
        self.0.set_position(done);
        self.0.reset_eta();
    }
    fn advance(&self, cells: u64) {
        self.0.inc(cells);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
    fn stage(&self, name: &str) {
        crate::exit::test_stop(name);
    }
}

/// `sweep --timings`: when each step of a run ended, printed on stderr at
/// the end. The start and the end of a sweep are serial around its
/// parallel middle; these marks are how docs/BENCHMARKS.md measures them.
pub struct Timings {
    started: Instant,
    marks: Mutex<Vec<(&'static str, f64)>>,
}

/// The steps [`Timings`] marks, in order, with what ends at each.
const STEPS: [(&str, &str); 9] = [
    (SET_UP, "locks, checks of what DIR holds, the spec file"),
    (stage::CHUNKS_SAVED, "every chunk computed and saved"),
    (
        stage::MAP_WRITTEN,
        "chunks verified, map.parquet written and synced",
    ),
    (
        stage::CELLS_JOINING,
        "first row group of cells.parquet joined",
    ),
    (stage::CELLS_WRITTEN, "cells.parquet written and synced"),
    (stage::MARKER_WRITTEN, "complete.sha256 written"),
    (stage::CHUNKS_REMOVING, "the first chunk removed"),
    (
        FINISHED,
        "the engine is done (outputs in place, chunks removed)",
    ),
    (PLOTTED, "map.png and map.svg drawn"),
];

/// The steps that are not the engine's stages, marked by the command:
/// the set-up before the chunks, and the two after the last stage.
pub const SET_UP: &str = "set-up";
pub const FINISHED: &str = "finished";
pub const PLOTTED: &str = "plotted";

impl Timings {
    /// Times from `started`.
    pub fn new(started: Instant) -> Self {
        Self {
            started,
            marks: Mutex::new(Vec::new()),
        }
    }

    /// Marks the end of step `name` (one of [`STEPS`]; others are ignored).
    pub fn mark(&self, name: &str) {
        let Some(&(step, _)) = STEPS.iter().find(|(s, _)| *s == name) else {
            return;
        };
        let at = self.started.elapsed().as_secs_f64();
        self.marks
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .push((step, at));
    }

    /// One line per step reached: seconds since the start, the step's own
    /// seconds, its name and what ended there. A finished sweep run again
    /// reaches only the last steps.
    pub fn report(&self) -> String {
        let marks = self
            .marks
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut out =
            String::from("timings (seconds since the sweep started, then the step's own):\n");
        let mut last = 0.0;
        for (step, at) in marks.iter() {
            let what = STEPS.iter().find(|(s, _)| s == step).map_or("", |(_, w)| w);
            out.push_str(&format!(
                "  {at:>9.3}  {:>+8.3}  {step:<16} {what}\n",
                at - last
            ));
            last = *at;
        }
        out
    }
}

#[cfg(test)]
mod bar_tests {
    use super::*;

    #[test]
    fn rate_is_a_whole_number_of_fixed_width() {
        assert_eq!(rate_text(11234.567), " 11235 cells/s");
        assert_eq!(rate_text(3.4), "     3 cells/s");
        assert_eq!(rate_text(0.0), "     - cells/s");
        assert_eq!(rate_text(f64::NAN), "     - cells/s");
        assert_eq!(rate_text(12.0).len(), rate_text(99999.0).len());
    }

    #[test]
    fn no_eta_until_it_can_be_estimated() {
        // Too few cells, too soon, or no rate yet: dashes.
        assert_eq!(eta_text(10, 1000, 10.0, 100.0), "ETA --:--:--");
        assert_eq!(eta_text(1000, 1000, 0.5, 100.0), "ETA --:--:--");
        assert_eq!(eta_text(1000, 1000, 10.0, 0.0), "ETA --:--:--");
        // Then the remaining cells at the current rate.
        assert_eq!(eta_text(1000, 3725, 10.0, 1.0), "ETA 01:02:05");
        assert_eq!(eta_text(1000, 0, 10.0, 50.0), "ETA 00:00:00");
        // Same width either way, and bounded.
        assert_eq!(
            eta_text(0, 1, 0.0, 0.0).len(),
            eta_text(1000, u64::MAX, 10.0, 1e-9).len()
        );
    }
}
