//! `landshark sweep` and `landshark merge`: parameter sweeps on all cores.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::Context;
use landshark_plot::{MapAnnotation, MapPoint, RegionMap, Rendered, SlipMap, SlipMapPanel};
use landshark_sweep::engine::{stage, PLOT_FILES};
use landshark_sweep::tables::{raster_map, raster_slip_map, SlipRaster};
use landshark_sweep::{Outcome, Progress, RunOptions, Shard, SweepSpec};

use super::progress::{Bar, Timings, FINISHED, PLOTTED, SET_UP};
use super::read_spec;
use crate::exit::{
    input, on_interrupt, set_interrupt_note, set_interrupt_note_once, test_stop, AllFailed,
};

/// Sweep a grid of (M2/M1, L2/L1, gait) and map the sign of rho_dot.
///
/// Every grid point x gait of the family is simulated (on all cores) and
/// aggregated into DIR/cells.parquet (one row per cell: rho_dot statistics,
/// net displacement, analytic region, status) and DIR/map.parquet (one row
/// per grid point: Lambda, analytic region, the analytic region for the
/// |phi| range the family reaches, the empirical region classified from the
/// simulated signs of rho_dot, whether they agree, the critical amplitude,
/// mean net displacement), drawn as DIR/map.png and DIR/map.svg (the
/// paper's Fig. 2). See sweeps/fig2.toml for the spec format.
///
/// Finished chunks are saved as they complete, each with a marker holding
/// the XXH3-128 digests of its files: after Ctrl-C, a kill or a crash at any instant,
/// run the same command with --resume to finish without recomputing them
/// (a saved chunk that fails verification is computed again). The results
/// are complete when DIR/complete.sha256 exists (`sha256sum -c` checks it);
/// running a finished sweep again only verifies and summarises it. One run
/// at a time writes DIR: another is refused (exit status 4).
/// With --shard I/N the sweep computes only slice I (from 0) of N into
/// DIR/shards/, for cluster job arrays; `landshark merge DIR` joins the
/// slices into the same files an unsharded run writes.
#[derive(clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// The sweep spec (TOML).
    spec: PathBuf,
    /// Output directory (default: [output] dir of the spec).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Compute only slice I of N (I from 0 to N-1), into DIR/shards/;
    /// `auto`: the slice of this Slurm job-array task (SLURM_ARRAY_TASK_ID
    /// of SLURM_ARRAY_TASK_COUNT, checked against DIR/slurm/plan.json).
    #[arg(long, value_name = "I/N|auto")]
    shard: Option<String>,
    /// Finish an interrupted sweep, keeping the chunks it saved.
    #[arg(long)]
    resume: bool,
    /// Discard what this sweep already wrote in DIR and start over.
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
    /// Threads to work on (default: RAYON_NUM_THREADS, else all cores). Results do not depend on it.
    ///
    /// Each thread computes cells and saves the chunks it finished. With 2 or more, the final
    /// assembly adds a thread that reads the chunks and one that draws the plots beside it;
    /// with 1, everything runs on that one thread (and a sync of the results waits on the
    /// disk in the background, using no CPU to speak of).
    #[arg(long)]
    threads: Option<usize>,
    /// Print on stderr, at the end, when each step of the run ended (the
    /// set-up, the chunks, each file of the final assembly, the plots).
    #[arg(long)]
    timings: bool,
}

/// Merge the shards of a sweep (DIR/shards/) into DIR/cells.parquet and
/// DIR/map.parquet, and draw DIR/map.png and DIR/map.svg.
///
/// Refuses when a shard is missing or unfinished, came from another spec,
/// fails verification against its marker (exit status 3, naming the file),
/// or says in its footer another slice than its name.
#[derive(clap::Args)]
#[command(verbatim_doc_comment)]
pub struct MergeArgs {
    /// The sweep's output directory.
    dir: PathBuf,
}

/// Most worker threads accepted by --threads.
pub(crate) const MAX_THREADS: usize = 1024;

impl Args {
    /// Whether `--threads` was given (it overrides `RAYON_NUM_THREADS`).
    pub(crate) fn threads_given(&self) -> bool {
        self.threads.is_some()
    }
}

/// Refuses a `RAYON_NUM_THREADS` beyond [`MAX_THREADS`], as `--threads`
/// is refused: rayon would start that many threads (10 000 of them took
/// minutes before a small sweep's first cell). Rayon itself takes 0 and
/// what it cannot parse for "every core", so those pass.
pub(crate) fn check_thread_env() -> anyhow::Result<()> {
    let Ok(text) = std::env::var("RAYON_NUM_THREADS") else {
        return Ok(());
    };
    match text.trim().parse::<usize>() {
        Ok(n) if n > MAX_THREADS => Err(input(format!(
            "RAYON_NUM_THREADS={n}: give 1 to {MAX_THREADS}, or unset it to use every core \
             (`landshark sweep --threads N` overrides it)"
        ))),
        _ => Ok(()),
    }
}

/// The four robots of the paper's Table 1, marked on every map.
fn table1_annotations() -> Vec<MapAnnotation> {
    [
        (2.0, 2.0, "T1 row 1"),
        (1.0, 0.5, "T1 row 2"),
        (2.1, 0.5, "T1 row 3"),
        (0.48, 2.0, "T1 row 4"),
    ]
    .into_iter()
    .map(|(m, l, s)| MapAnnotation {
        mass_ratio: m,
        length_ratio: l,
        label: s.into(),
    })
    .collect()
}

/// Grid points per axis beyond which the map is drawn binned: finer grids
/// cannot be told apart on the picture, and the bound keeps memory (and
/// the SVG) the same size whatever the grid.
const MAX_DRAWN_BINS: usize = 200;

/// Draws the map of DIR/map.parquet (for DIR/map.png and DIR/map.svg);
/// also returns how many of its points agree with Lemmas 1-3, of how many.
fn render_map(map_path: &Path) -> anyhow::Result<(Rendered, (u64, u64))> {
    let raster = raster_map(map_path, MAX_DRAWN_BINS)?;
    let nl = raster.length_ratio.len();
    let points: Vec<MapPoint> = raster
        .cells
        .iter()
        .enumerate()
        .map(|(b, c)| MapPoint {
            mass_ratio: raster.mass_ratio[b / nl],
            length_ratio: raster.length_ratio[b % nl],
            region: c.region,
            agree: c.agree,
            mean_net_distance: c.mean_net_distance,
        })
        .collect();
    let (agree, total) = (raster.agree, raster.points);
    let binned = if (points.len() as u64) < total {
        format!(" (drawn in {} x {} bins)", raster.mass_ratio.len(), nl)
    } else {
        String::new()
    };
    let s = &raster.spec;
    let subtitle = format!(
        "{} model, rtol {:e}; gaits: amplitude {:?} rad, omega {:?} rad/s; {agree} of {total} points agree with Lemmas 1-3 for the |phi| range reached{binned}; black lines: analytic boundaries",
        s.model, s.rtol, s.family.amplitude, s.family.omega
    );
    let title = format!(
        "Fig. 2, measured: sign of rho_dot over the parameter space ({})",
        s.name
    );
    let fig = RegionMap {
        title,
        subtitle,
        points,
        annotations: table1_annotations(),
    };
    Ok((fig.rendered()?, (agree, total)))
}

/// Draws the map of a sweep with `[slip]` (for DIR/map.png and
/// DIR/map.svg): one panel per slip setting, where the ideal partition
/// still predicts the sign of the net momentum change.
fn render_slip_map(raster: &SlipRaster) -> anyhow::Result<Rendered> {
    let s = &raster.spec;
    let nl = raster.length_ratio.len();
    let binned = if raster.mass_ratio.len() * nl < s.mass_ratio.len() * s.length_ratio.len() {
        format!("; drawn in {} x {nl} bins", raster.mass_ratio.len())
    } else {
        String::new()
    };
    let fig = SlipMap {
        title: format!(
            "The partition under slip: does the ideal partition predict the sign of delta rho? ({})",
            s.name
        ),
        subtitle: format!(
            "{} model with slip, rtol {:e}; gaits: amplitude {:?} rad, omega {:?} rad/s, from rest; per panel: grid points where it holds{binned}",
            s.model, s.rtol, s.family.amplitude, s.family.omega
        ),
        mass_ratio: raster.mass_ratio.clone(),
        length_ratio: raster.length_ratio.clone(),
        panels: raster
            .panels
            .iter()
            .map(|p| SlipMapPanel {
                label: p.label.clone(),
                holds: p.holds,
                points: p.points,
                cells: p.cells.clone(),
            })
            .collect(),
        annotations: table1_annotations(),
    };
    Ok(fig.rendered()?)
}

/// What a sweep's report takes from its map.parquet: the pictures, when
/// they are to be drawn, and the figures it prints.
struct MapDrawing {
    plots: Option<Rendered>,
    agree: u64,
    total: u64,
    slip: Option<SlipRaster>,
}

/// Reads the map at `map` and draws it when `redraw`.
fn draw(map: &Path, redraw: bool) -> anyhow::Result<MapDrawing> {
    let slip = raster_slip_map(map, MAX_DRAWN_BINS)?;
    let (plots, (agree, total)) = match (&slip, redraw) {
        (Some(raster), _) => {
            let plots = redraw.then(|| render_slip_map(raster)).transpose()?;
            let r = raster_map(map, 1)?;
            (plots, (r.agree, r.points))
        }
        (None, true) => {
            let (plots, counts) = render_map(map)?;
            (Some(plots), counts)
        }
        (None, false) => {
            let r = raster_map(map, 1)?;
            (None, (r.agree, r.points))
        }
    };
    Ok(MapDrawing {
        plots,
        agree,
        total,
        slip,
    })
}

/// Draws a whole run's map as soon as the engine has put map.parquet in
/// place ([`stage::MAP_WRITTEN`]), on a thread of its own, while the engine
/// joins the cells (which leaves a core partly idle): the drawing is most
/// of what was left after the results. The pictures are written only once
/// the run is complete, so a failed run leaves none.
struct EarlyDrawing {
    map: PathBuf,
    drawing: Mutex<Option<std::thread::JoinHandle<anyhow::Result<MapDrawing>>>>,
}

impl EarlyDrawing {
    fn new(map: PathBuf) -> Self {
        Self {
            map,
            drawing: Mutex::new(None),
        }
    }

    /// Starts drawing when the run reaches `stage::MAP_WRITTEN`, when it
    /// has more than one thread (one thread means one core: the map is
    /// then drawn after the join).
    fn at_stage(&self, name: &str) {
        if name == stage::MAP_WRITTEN && rayon::current_num_threads() > 1 {
            let map = self.map.clone();
            let handle = std::thread::spawn(move || draw(&map, true));
            *self
                .drawing
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner) = Some(handle);
        }
    }

    /// The drawing started during the run, if it was.
    fn take(&self) -> Option<anyhow::Result<MapDrawing>> {
        let handle = self
            .drawing
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take()?;
        Some(
            handle
                .join()
                .unwrap_or_else(|p| std::panic::resume_unwind(p)),
        )
    }
}

/// A sweep's progress as the CLI follows it: the bar, the `--timings`
/// marks, and the map drawn early (whole runs only: a shard draws nothing).
struct RunProgress<'a> {
    bar: &'a Bar,
    /// The run's completion marker (the results', or the shard's).
    marker: PathBuf,
    timings: Option<&'a Timings>,
    early: Option<&'a EarlyDrawing>,
}

impl RunProgress<'_> {
    /// Marks a step for `--timings`, when it was asked for.
    fn mark(&self, step: &str) {
        if let Some(t) = self.timings {
            t.mark(step);
        }
    }

    /// What an interruption says once the marker is written: only the
    /// removal of the chunks and the drawing are left.
    fn complete_note(&self) -> String {
        if self.early.is_some() {
            format!(
                "interrupted after the results were complete ({} written); run the same command again to draw map.png and map.svg",
                self.marker.display()
            )
        } else {
            format!(
                "interrupted after the shard was complete ({} written); nothing is lost",
                self.marker.display()
            )
        }
    }
}

impl Progress for RunProgress<'_> {
    fn start(&self, total: u64, done: u64) {
        self.mark(SET_UP);
        self.bar.start(total, done);
    }
    fn advance(&self, cells: u64) {
        self.bar.advance(cells);
    }
    fn finish(&self) {
        self.bar.finish();
    }
    fn stage(&self, name: &str) {
        self.mark(name);
        if let Some(e) = self.early {
            e.at_stage(name);
        }
        if name == stage::CELLS_WRITTEN {
            // The marker is next: from the moment it is in place.
            set_interrupt_note_once(self.marker.clone(), self.complete_note());
        }
        if name == stage::MARKER_WRITTEN {
            set_interrupt_note(self.complete_note());
        }
        // Last: the bar's test hook may end the process here.
        self.bar.stage(name);
    }
}

/// The answer of a slip sweep, one line per slip setting.
fn slip_summary(raster: &SlipRaster) -> String {
    let mut out = String::from(
        "the ideal partition predicts the sign of delta_rho under slip (every gait) at:",
    );
    for p in &raster.panels {
        let pct = if p.points > 0 {
            100.0 * p.holds as f64 / p.points as f64
        } else {
            0.0
        };
        out.push_str(&format!(
            "\n  {}: {} of {} grid points ({pct:.1} %)",
            p.label, p.holds, p.points
        ));
    }
    out
}

fn plots_missing(dir: &Path) -> bool {
    PLOT_FILES.iter().any(|f| !dir.join(f).is_file())
}

/// Prints what a run did, and writes its pictures: from `drawing` when the
/// run drew them early, else drawn now.
fn report(
    outcome: &Outcome,
    dir: &Path,
    started: Instant,
    drawing: Option<anyhow::Result<MapDrawing>>,
) -> anyhow::Result<()> {
    let secs = started.elapsed().as_secs_f64();
    super::note_removed_temporaries(&outcome.cleaned_temporaries);
    if let Some(p) = &outcome.restored_spec_file {
        eprintln!(
            "note: {} was missing or not this spec, yet the outputs there verify against this spec (any damaged chunk is computed again): it is this spec again",
            p.display()
        );
    }
    if let Some(p) = &outcome.rebuilt {
        eprintln!(
            "note: {} failed verification against its marker; the outputs were rebuilt from the saved chunks",
            p.display()
        );
    }
    for p in &outcome.recomputed_corrupt {
        eprintln!(
            "note: {} could not be trusted (damaged, an older version's or another spec's); its chunk was computed again",
            p.display()
        );
    }
    let failures = format!(
        "{} cells ({} failed)",
        outcome.total_cells, outcome.failed_cells
    );
    if !outcome.complete {
        if outcome.already_complete {
            println!(
                "shard already complete (verified): {failures} in {} and {}; to compute it again pass --force; run `landshark merge {}` when all shards are done",
                outcome.cells.display(),
                outcome.map.display(),
                dir.display()
            );
        } else {
            println!(
                "shard done: {failures} in {:.1} s [{} chunks computed, {} reused] -> {} and {}; run `landshark merge {}` when all shards are done",
                secs,
                outcome.computed_chunks,
                outcome.reused_chunks,
                outcome.cells.display(),
                outcome.map.display(),
                dir.display()
            );
        }
        return all_failed(outcome);
    }
    // Drawn from map.parquet, which the engine verified (or wrote) just now.
    let redraw = !outcome.already_complete || plots_missing(dir);
    let drawing = match drawing {
        Some(d) if !outcome.already_complete => d?,
        _ => draw(&outcome.map, redraw)?,
    };
    if let Some(plots) = &drawing.plots {
        plots.write(&dir.join(PLOT_FILES[0]), &dir.join(PLOT_FILES[1]))?;
    }
    let MapDrawing {
        agree, total, slip, ..
    } = drawing;
    let head = match (outcome.already_complete, outcome.merged_shards) {
        (true, _) => format!(
            "already complete (verified against {}): {failures}{}",
            dir.join(landshark_sweep::engine::COMPLETE_FILE).display(),
            if redraw { "; plots redrawn" } else { "" }
        ),
        (false, Some(n)) => format!("merged {n} shards: {failures} in {secs:.1} s"),
        (false, None) => format!(
            "{failures} in {secs:.1} s [{} chunks computed, {} reused]",
            outcome.computed_chunks, outcome.reused_chunks
        ),
    };
    let rows = if slip.is_some() {
        "rows (grid point, slip setting); rho_dot is measured under slip"
    } else {
        "grid points"
    };
    println!(
        "{head}\n  {}\n  {}\n  {}\n  {}\nempirical region agrees with the analytic one (for the |phi| range reached) at {agree} of {total} {rows}",
        outcome.cells.display(),
        outcome.map.display(),
        dir.join(PLOT_FILES[0]).display(),
        dir.join(PLOT_FILES[1]).display(),
    );
    if let Some(raster) = &slip {
        println!("{}", slip_summary(raster));
    }
    if outcome.already_complete {
        println!("to compute it again, run the same command with --force");
    }
    all_failed(outcome)
}

/// Every cell failed: the files say so, and so does the exit status.
fn all_failed(outcome: &Outcome) -> anyhow::Result<()> {
    if outcome.total_cells > 0 && outcome.failed_cells == outcome.total_cells {
        return Err(anyhow::Error::new(AllFailed(format!(
            "every one of the {} cells failed (see the status column of {}); check the gait family and max_steps",
            outcome.total_cells,
            outcome.cells.display()
        ))));
    }
    Ok(())
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let text = read_spec(&args.spec)?;
    let spec =
        SweepSpec::parse(&text).with_context(|| format!("invalid spec {}", args.spec.display()))?;
    let dir = match (&args.out, &spec.output_dir) {
        (Some(d), _) => d.clone(),
        (None, Some(d)) => PathBuf::from(d),
        (None, None) => return Err(input("give --out DIR or [output] dir in the spec")),
    };
    if dir.as_os_str().is_empty() {
        return Err(input(
            "the output directory is empty (\"\"); give --out DIR or a non-empty [output] dir",
        ));
    }
    super::refuse_file_as_dir("--out ", &dir, "give --out a directory")?;
    let shard = match args.shard.as_deref() {
        Some("auto") => {
            let recorded = super::slurm::RecordedPlan::read(&dir)?.map(|p| p.tasks);
            super::slurm::auto_shard(&|k| std::env::var(k).ok(), recorded).map_err(input)?
        }
        Some(s) => s
            .parse::<Shard>()
            .map_err(|e| input(format!("--shard {e}")))?,
        None => Shard::WHOLE,
    };
    if let Some(n) = args.threads {
        if n == 0 || n > MAX_THREADS {
            return Err(input(format!(
                "--threads {n}: give 1 to {MAX_THREADS} (this machine has {} cores; the default uses them all)",
                std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
            )));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("cannot start the worker threads")?;
    }
    on_interrupt(format!(
        "interrupted: finished chunks are saved in {}; run the same command with --resume to finish",
        dir.join(landshark_sweep::engine::CHUNKS_DIR).display()
    ));
    let started = Instant::now();
    let opts = RunOptions {
        dir: dir.clone(),
        shard,
        resume: args.resume,
        force: args.force,
    };
    let bar = Bar::new(args.quiet);
    let timings = args.timings.then(|| Timings::new(started));
    let early = EarlyDrawing::new(dir.join(landshark_sweep::engine::MAP_FILE));
    let progress = RunProgress {
        bar: &bar,
        marker: if shard.is_whole() {
            dir.join(landshark_sweep::engine::COMPLETE_FILE)
        } else {
            landshark_sweep::layout::shard_marker(&dir, shard)
        },
        timings: timings.as_ref(),
        early: shard.is_whole().then_some(&early),
    };
    let outcome = landshark_sweep::run(&spec, &opts, &progress)?;
    progress.mark(FINISHED);
    let reported = report(&outcome, &dir, started, early.take());
    // A shard draws nothing.
    if outcome.complete {
        progress.mark(PLOTTED);
    }
    if let Some(t) = &timings {
        eprint!("{}", t.report());
    }
    reported
}

/// Only the test-only stop hook: merge has no progress bar.
struct MergeStages;

impl Progress for MergeStages {
    fn stage(&self, name: &str) {
        test_stop(name);
    }
}

pub fn merge(args: MergeArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    on_interrupt(String::new());
    let outcome = landshark_sweep::merge::merge_with(&args.dir, &MergeStages)?;
    report(&outcome, &args.dir, started, None)
}
