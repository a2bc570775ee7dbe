//! One cell: a robot at one grid point driven by one gait of the family.
//!
//! `rho_dot` is sampled where the sign decision is made ([`sample_times`]):
//! at every zero crossing of `phi`, on a ladder of instants beside every
//! turning point of the joint, and at the instants of the even grid of
//! `samples_per_cycle` per period that lie within two grid steps of either
//! (read between the steps, so sampling never changes the trajectory). With
//! the full model it is measured from full-model states and accelerations,
//! never from eq. 24. With ideal wheels the states are read off each step's
//! cubic Hermite interpolant, which costs no evaluation, because on the
//! constraints `rho_dot` depends on the gait alone (see [`Read`]); with slip
//! they are read off DOP853's dense output. The instants depend only on the
//! gait, so a batch computes them once for each run of like gaits.
//!
//! rho_dot is measured at the sampled state moved onto the constraints (the
//! kinetic-energy projection, [`Probe::rho_and_rate_on_constraints`]): the
//! integrated state drifts off them at the tolerance, and that drift, not
//! physics, would otherwise be most of the noise in rho_dot. A sample
//! counts as positive or negative only when `|rho_dot|` exceeds the floor
//! `1e-9 K0 (a omega)^2`, where `K0 (a omega)^2` is the natural scale of
//! `rho_dot` for this robot and gait ([`Partition::rho_dot_scale`]). The
//! remaining noise is rounding, about 1e-14 of that scale, so it never flips
//! a sign; a zero of
//! `rho_dot` (`phi_dot = 0`, or `G(phi) = 0` on a region boundary) reads
//! as zero.

use std::rc::Rc;

use landshark_dynamics::full::FULL_DIM;
use landshark_dynamics::integrate::{
    integrate, Flow, Integrated, NoObserver, Observer, Scales, Step, Tolerance,
};
use landshark_dynamics::lanes::{
    integrate_lanes, rho_and_rate_on_constraints, LaneSample, LaneTask,
};
use landshark_dynamics::se2;
use landshark_dynamics::simulate::{ModelTask, Probe};
use landshark_dynamics::{FullModel, Gait, Initial, ModelKind, Partition, Region, Robot, SimError};

use crate::grid::{CellParams, GaitParams};
use crate::spec::SweepSpec;

/// Noise floor of the sign classification, relative to `K0 (a omega)^2`:
/// five orders of magnitude above the rounding noise of rho_dot measured on
/// the constraints (examples/rho_dot_noise.rs in landshark-dynamics).
pub const NOISE_FLOOR: f64 = 1e-9;

/// What a cell measures, beside what Lemmas 1-3 predict for it.
#[derive(Debug, Clone, PartialEq)]
pub struct CellResult {
    /// The cell: its grid point and gait.
    pub params: CellParams,
    /// Its duration (s).
    pub t_end: f64,
    /// The analytic region of the grid point (Lemmas 1-3).
    pub region_analytic: Region,
    /// The analytic region for the `|phi|` range this cell's gait reaches.
    pub region_analytic_in_range: Region,
    /// The paper's Lambda of the grid point (`None` when `M1 = M2`).
    pub lambda: Option<f64>,
    /// `Ok` or why the cell failed (a failed cell never stops the sweep).
    pub outcome: Result<CellMeasures, String>,
    /// With slip: what the ideal partition predicts for this cell's run
    /// (see [`crate::classify::IdealReference`]).
    pub ideal: Option<crate::classify::IdealReference>,
}

/// The measurements of a successful cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellMeasures {
    /// Smallest sampled `rho_dot` (kg m/s^2).
    pub rho_dot_min: f64,
    /// Largest sampled `rho_dot` (kg m/s^2).
    pub rho_dot_max: f64,
    /// Fraction of samples with `rho_dot` above the floor.
    pub frac_rho_dot_positive: f64,
    /// Fraction of samples with `rho_dot` below minus the floor.
    pub frac_rho_dot_negative: f64,
    /// The noise floor below which `rho_dot` counts as zero.
    pub rho_dot_floor: f64,
    /// Sign of `rho_dot` at the smallest `|phi|` where it is significant,
    /// and that `|phi|` (`None` when `rho_dot` is nowhere significant).
    pub low: Option<(f64, i8)>,
    /// Same at the largest `|phi|`.
    pub high: Option<(f64, i8)>,
    /// `rho(t_end) - rho(0)` (kg m/s).
    pub delta_rho: f64,
    /// x of the centre of mass at `t_end` (m); the cell starts at the origin.
    pub net_dx: f64,
    /// y of the centre of mass at `t_end` (m).
    pub net_dy: f64,
    /// theta at `t_end` (rad); the cell starts at 0.
    pub net_dtheta: f64,
    /// Distance of the centre of mass from its start at `t_end` (m).
    pub net_distance: f64,
    /// Speed of the centre of mass at `t_end` (m/s).
    pub final_speed: f64,
    /// Accepted integrator steps.
    pub steps: u64,
}

/// Offsets (in gait phase, rad) of the extra samples on either side of each
/// turning point of the joint. rho_dot vanishes there with phi_dot, and near
/// the largest |phi| a sign change of `G` at `phi*` shows only in a window
/// `a cos(offset) > phi*` where `phi_dot^2 ~ offset^2` is still large enough
/// to lift rho_dot above the noise floor: a geometric ladder of offsets puts
/// a sample in that window for any `a - phi*` down to about 1e-5 rad, where
/// the even grid alone misses everything above `a cos(pi / samples per
/// cycle)`.
const TURNING_OFFSETS: [f64; 4] = [1e-3, 4e-3, 1.6e-2, 6.4e-2];

/// Instants of the even grid kept on either side of each decision point.
const GRID_STEPS_KEPT: f64 = 2.0;

/// The instants where the sign decision is made, for the sinusoid `gait`
/// over `[0, t_end)`: the first is 0, then, increasing,
///
/// * every zero crossing of `phi` (the smallest `|phi|`, where `rho_dot =
///   K(0) phi_dot^2` has the sign of the low end),
/// * the ladder [`TURNING_OFFSETS`] beside every turning point of the joint
///   (the largest and smallest `|phi|`, where `phi_dot` vanishes),
/// * and the instants of the even grid of `n` instants over `[0, t_end)`
///   (`k t_end / n`, as a full even sampling would place them) that lie
///   within [`GRID_STEPS_KEPT`] grid steps of either kind of point.
///
/// `rho_dot = K(phi) phi_dot^2` on the constraints and the sign of `K` is
/// monotone in `|phi|`, so the samples that decide a cell's `low` and
/// `high` (the significant ones at the smallest and largest `|phi|`) lie
/// next to these points: at a zero crossing `phi_dot` is largest, and the
/// grid neighbours (`|phi| ~ a sin(2 pi / samples_per_cycle)`) decide where
/// `K(0)` itself is below the floor (the line `M2 L2 = M1 L1`); beside a
/// turning point the ladder and the grid neighbours reach 2 grid steps in.
/// Samples farther from both would be significant only when every one of
/// these is not, which happens only where `rho_dot` vanishes identically
/// (tested against an evenly sampled reference in
/// `decisions_match_the_even_sampling`).
///
/// Only the instants before `sampling.end` are kept (see [`Sampling`]), and
/// with `sampling.one_sided` only one side of each turning point's ladder.
fn sample_times(gait: &GaitParams, t_end: f64, n: usize, sampling: &Sampling) -> Vec<f64> {
    let end = t_end.min(sampling.end);
    use std::f64::consts::{FRAC_PI_2, PI, TAU};
    let (a, w, psi, off) = (gait.amplitude, gait.omega, gait.phase, gait.offset);
    let dt = t_end / n as f64;
    let mut times = vec![0.0];
    let keep_grid_around = |times: &mut Vec<f64>, centre: f64| {
        let lo = ((centre / dt) - GRID_STEPS_KEPT).ceil().max(0.0) as usize;
        let hi = ((centre / dt) + GRID_STEPS_KEPT).floor();
        if hi >= 0.0 {
            let hi = (hi as usize).min(n - 1);
            times.extend((lo..=hi).map(|k| k as f64 * t_end / n as f64));
        }
    };
    // Instants t = (theta + 2 pi k - psi) / w of the gait phase theta, over
    // the run (with a margin for the ladder and the grid neighbours).
    let margin = (TURNING_OFFSETS[3] / w).max(GRID_STEPS_KEPT * dt);
    let phase_instants = |theta: f64| {
        let first = ((psi - theta - margin * w) / TAU).floor() as i64;
        (first..)
            .map(move |k| (theta + TAU * k as f64 - psi) / w)
            .skip_while(move |t| *t < -margin)
            .take_while(move |t| *t < t_end + margin)
    };
    for theta in [FRAC_PI_2, 3.0 * FRAC_PI_2] {
        for centre in phase_instants(theta) {
            keep_grid_around(&mut times, centre);
            for off in TURNING_OFFSETS {
                let (before, after) = (centre - off / w, centre + off / w);
                if !sampling.one_sided {
                    times.extend([before, after]);
                } else if after >= 0.0 && after < end {
                    times.push(after);
                } else {
                    times.push(before);
                }
            }
        }
    }
    if off.abs() < a {
        let theta0 = (-off / a).asin();
        for theta in [theta0, PI - theta0] {
            for centre in phase_instants(theta) {
                keep_grid_around(&mut times, centre);
                times.push(centre);
            }
        }
    }
    times.retain(|t| *t >= 0.0 && *t < end);
    // Unstable is enough (equal instants are equal bits) and allocates no
    // scratch buffer, as the stable sort does per cell.
    times.sort_unstable_by(f64::total_cmp);
    times.dedup();
    times
}

/// How a cell's sign decision is sampled: at which instants, and how the
/// states there are read.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sampling {
    /// Instants before this (the end state is measured as well).
    end: f64,
    /// One side of each turning point's ladder instead of both.
    one_sided: bool,
    /// How the states are read between the steps.
    read: Read,
}

impl Sampling {
    /// The sampling of a cell of duration `t_end`. With ideal wheels, one
    /// period of the gait, one side of each turning point, Hermite reads:
    /// `rho_dot = K(phi) phi_dot^2` on the constraints is a function of the
    /// gait's phase alone, which every later period repeats, and a sinusoid
    /// takes the same `|phi|` and `phi_dot^2` at equal offsets on either
    /// side of a turning point, so the other samples would repeat these
    /// values (to rounding), and a read off the trajectory measures the
    /// same value (the states' `rho` and pose, which differ, do not enter:
    /// `hermite_reads_measure_the_same_rho_dot`, and
    /// `decisions_match_the_even_sampling` against every instant of the
    /// run). With slip `rho_dot` depends on the whole state: the whole run,
    /// both sides, DOP853's dense output.
    fn of(params: &CellParams, t_end: f64) -> Self {
        if params.slip.is_none() {
            Sampling {
                end: t_end.min(std::f64::consts::TAU / params.gait.omega),
                one_sided: true,
                read: Read::Hermite,
            }
        } else {
            Self::whole(t_end)
        }
    }

    /// Every instant of a run of duration `t_end`, both sides, read off the
    /// dense output.
    fn whole(t_end: f64) -> Self {
        Sampling {
            end: t_end,
            one_sided: false,
            read: Read::Method,
        }
    }
}

/// Simulates one cell of the grid point whose analysis is `point` (from
/// [`crate::Grid::partition`]): a full-model cell in the batched integrator
/// (a batch of one), as [`simulate_cells`] simulates it in any batch, so
/// that a cell has one result whatever its partners; other models with the
/// scalar integrator.
pub fn simulate_cell(spec: &SweepSpec, point: &Partition, params: CellParams) -> CellResult {
    // `simulate_cells` alone decides which integrator a cell takes.
    simulate_cells(spec, &[(point, params)])
        .pop()
        .expect("simulate_cells gives one result per cell")
}

/// [`simulate_cell`] with the scalar integrator.
fn simulate_cell_alone(spec: &SweepSpec, point: &Partition, params: CellParams) -> CellResult {
    let t_end = params.gait.t_end(spec.family.duration);
    let robot = *point.robot();
    let waveform = params.gait.waveform();
    let outcome = Gait::single(waveform)
        .map_err(|e| e.to_string())
        .and_then(|gait| {
            let sampling = Sampling::of(&params, t_end);
            let times = sample_times(
                &params.gait,
                t_end,
                grid_instants(spec, &params, t_end),
                &sampling,
            );
            let run = params.model(spec).with_model(
                &robot,
                Measure {
                    robot: &robot,
                    gait: &gait,
                    t_end,
                    times,
                    spec,
                    read: sampling.read,
                },
            );
            let (samples, end) = run.map_err(|e| failure(&e, spec))?;
            Ok(summarise(&samples, floor(point, &params), end))
        });
    cell_result(point, params, t_end, outcome)
}

/// The even grid's instant count over the cell.
fn grid_instants(spec: &SweepSpec, params: &CellParams, t_end: f64) -> usize {
    let periods = t_end * params.gait.omega / std::f64::consts::TAU;
    ((periods * spec.samples_per_cycle as f64).ceil() as usize).max(2)
}

fn floor(point: &Partition, params: &CellParams) -> f64 {
    point.rho_dot_scale(params.gait.amplitude, params.gait.omega) * NOISE_FLOOR
}

fn cell_result(
    point: &Partition,
    params: CellParams,
    t_end: f64,
    outcome: Result<CellMeasures, String>,
) -> CellResult {
    let waveform = params.gait.waveform();
    CellResult {
        params,
        t_end,
        region_analytic: point.region(),
        region_analytic_in_range: point
            .region_in_range(waveform.min_abs_phi(), waveform.max_abs_phi()),
        lambda: point.lambda(),
        outcome,
        ideal: params
            .slip
            .map(|_| crate::classify::IdealReference::new(point, &params.gait, t_end)),
    }
}

/// Why a cell failed, with the spec's step budget when that was the limit.
fn failure(e: &SimError, spec: &SweepSpec) -> String {
    match e {
        SimError::Integration { reason, .. } if reason.starts_with("too many steps") => format!(
            "{e} (more than max_steps = {} steps; raise max_steps in the spec)",
            spec.max_steps
        ),
        _ => e.to_string(),
    }
}

/// Simulates `cells` (each beside the analysis of its grid point), with
/// the same results as [`simulate_cell`] one by one: full-model cells go
/// [`landshark_dynamics::lanes::LANES`] at a time through the batched
/// integrator ([`landshark_dynamics::lanes`]: a lane's result does not
/// depend on its partners or on the batch), other models one by one
/// through the scalar one.
pub fn simulate_cells(spec: &SweepSpec, cells: &[(&Partition, CellParams)]) -> Vec<CellResult> {
    // Only the ideal full model has a batched integrator; the others (the
    // reduced model, a slip law) go one by one, and the results go back in
    // order.
    let (full, other): (Vec<usize>, Vec<usize>) =
        (0..cells.len()).partition(|&i| cells[i].1.model(spec) == ModelKind::Full);
    if !other.is_empty() {
        let mut results: Vec<Option<CellResult>> = vec![None; cells.len()];
        for &i in &other {
            let (p, c) = cells[i];
            results[i] = Some(simulate_cell_alone(spec, p, c));
        }
        if !full.is_empty() {
            let batch: Vec<(&Partition, CellParams)> = full.iter().map(|&i| cells[i]).collect();
            for (&i, r) in full.iter().zip(simulate_cells(spec, &batch)) {
                results[i] = Some(r);
            }
        }
        return results.into_iter().flatten().collect();
    }
    // The lanes take the cells in turn, each the next as soon as its own
    // ends, and the work of a cell follows its gait far more than its
    // robot: cells of the most work first (so that the last cells, run
    // with lanes idle beside them, are short ones), like gaits side by side
    // (they share their sampling instants); then the results go back in
    // order.
    let mut order: Vec<usize> = (0..cells.len()).collect();
    order.sort_by(|&a, &b| work_order(spec, &cells[b].1, &cells[a].1));
    let sorted: Vec<(&Partition, CellParams)> = order.iter().map(|&i| cells[i]).collect();
    let times = shared_sample_times(spec, &sorted);
    let mut results: Vec<Option<CellResult>> = vec![None; cells.len()];
    let batched = simulate_batch(spec, &sorted, &times);
    for (&i, r) in order.iter().zip(batched) {
        results[i] = Some(r);
    }
    results.into_iter().flatten().collect()
}

/// The sampling instants of each cell. They depend only on the cell's gait,
/// duration, grid instant count and [`Sampling`], which few cells differ
/// in, so each thread keeps the last [`INSTANT_SETS`] sets it used (a
/// fig2 task of 64 cells holds seven points' nine gaits, and computing the
/// nine sets again in every task was 2 % of fig2's instructions). The
/// cells of a task come in runs of like gaits, so the set used last is
/// tried first.
fn shared_sample_times(spec: &SweepSpec, cells: &[(&Partition, CellParams)]) -> Vec<Rc<[f64]>> {
    INSTANTS.with_borrow_mut(|known| {
        cells
            .iter()
            .map(|(_, c)| {
                let t_end = c.gait.t_end(spec.family.duration);
                let n = grid_instants(spec, c, t_end);
                let sampling = Sampling::of(c, t_end);
                let key = InstantsKey::new(&c.gait, t_end, n, &sampling);
                if let Some((k, times)) = known.last() {
                    if *k == key {
                        return Rc::clone(times);
                    }
                }
                // Least recently used first: a set found again goes last.
                let entry = match known.iter().position(|(k, _)| *k == key) {
                    Some(i) => known.remove(i),
                    None => {
                        if known.len() == INSTANT_SETS {
                            known.remove(0);
                        }
                        (key, sample_times(&c.gait, t_end, n, &sampling).into())
                    }
                };
                let times = Rc::clone(&entry.1);
                known.push(entry);
                times
            })
            .collect()
    })
}

/// How many sets of sampling instants a thread keeps: as many as an
/// engine task can have gaits (`CELLS_PER_TASK`), so that a task's like
/// gaits never push each other out.
const INSTANT_SETS: usize = crate::engine::CELLS_PER_TASK;

thread_local! {
    /// The sampling instants this thread computed last, by what they
    /// depend on.
    static INSTANTS: std::cell::RefCell<Vec<(InstantsKey, Rc<[f64]>)>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// Everything [`sample_times`] depends on, to the bit (so `-0.0` is not
/// `0.0`, and equal keys give equal instants).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct InstantsKey {
    gait: [u64; 4],
    t_end: u64,
    n: usize,
    end: u64,
    one_sided: bool,
}

impl InstantsKey {
    fn new(g: &GaitParams, t_end: f64, n: usize, sampling: &Sampling) -> Self {
        InstantsKey {
            gait: [g.amplitude, g.omega, g.phase, g.offset].map(f64::to_bits),
            t_end: t_end.to_bits(),
            n,
            end: sampling.end.to_bits(),
            one_sided: sampling.one_sided,
        }
    }
}

/// Cells in order of their gaits (duration, then amplitude times rate,
/// then the rest), whose work grows with the first two.
fn work_order(spec: &SweepSpec, a: &CellParams, b: &CellParams) -> std::cmp::Ordering {
    let key = |c: &CellParams| {
        let g = &c.gait;
        [
            g.t_end(spec.family.duration),
            g.amplitude * g.omega,
            g.omega,
            g.phase,
            g.offset,
        ]
    };
    let (ka, kb) = (key(a), key(b));
    ka.iter()
        .zip(&kb)
        .map(|(x, y)| x.total_cmp(y))
        .find(|o| o.is_ne())
        .unwrap_or(std::cmp::Ordering::Equal)
}

/// A full-model cell ready to integrate.
struct Prepared {
    model: FullModel,
    gait: Gait,
    tol: Tolerance<FULL_DIM>,
    y0: [f64; FULL_DIM],
    t_end: f64,
    times: Rc<[f64]>,
    read: Read,
}

fn prepare(
    spec: &SweepSpec,
    point: &Partition,
    params: &CellParams,
    times: Rc<[f64]>,
) -> Result<Prepared, String> {
    let t_end = params.gait.t_end(spec.family.duration);
    let robot = *point.robot();
    let gait = Gait::single(params.gait.waveform()).map_err(|e| e.to_string())?;
    let model = FullModel::new(&robot);
    let mut tol = Tolerance::for_model(&model, spec.rtol, &Scales::new(&robot, &gait))
        .map_err(|e| e.to_string())?;
    tol.max_steps = spec.max_steps as usize;
    let y0 = model.initial_state(&Initial::default(), &gait.eval(0.0));
    Ok(Prepared {
        model,
        gait,
        tol,
        y0,
        t_end,
        times,
        read: Sampling::of(params, t_end).read,
    })
}

/// The trajectories of prepared cells, as tasks of the batched integrator.
fn lane_tasks<'p>(ready: &[&'p Prepared]) -> Vec<LaneTask<'p>> {
    ready
        .iter()
        .map(|p| LaneTask {
            model: &p.model,
            waveform: p.gait.segments()[0].waveform,
            y0: p.y0,
            t_end: p.t_end,
            tol: p.tol,
        })
        .collect()
}

/// The end states of full-model cells integrated as [`simulate_cells`]
/// integrates them, in lanes, but with nothing sampled or classified: what
/// `examples/cell_timing.rs` subtracts from a cell to price its
/// classification. A cell that cannot be prepared or integrated gives why.
pub fn bare_trajectories(
    spec: &SweepSpec,
    cells: &[(&Partition, CellParams)],
) -> Vec<Result<[f64; FULL_DIM], String>> {
    let no_times: Rc<[f64]> = Rc::from(Vec::new());
    let prepared: Vec<Result<Prepared, String>> = cells
        .iter()
        .map(|(p, c)| prepare(spec, p, c, Rc::clone(&no_times)))
        .collect();
    let ready: Vec<&Prepared> = prepared.iter().filter_map(|p| p.as_ref().ok()).collect();
    let mut observers: Vec<NoObserver> = ready.iter().map(|_| NoObserver).collect();
    let mut ends = integrate_lanes(&lane_tasks(&ready), &mut observers).into_iter();
    prepared
        .iter()
        .map(|p| match p {
            Err(e) => Err(e.clone()),
            Ok(_) => match ends.next() {
                Some(Ok(end)) => Ok(end.state),
                Some(Err(e)) => Err(failure(&e, spec)),
                None => Err("internal: the batch lost a cell".to_string()),
            },
        })
        .collect()
}

fn simulate_batch(
    spec: &SweepSpec,
    batch: &[(&Partition, CellParams)],
    times: &[Rc<[f64]>],
) -> Vec<CellResult> {
    let prepared: Vec<Result<Prepared, String>> = batch
        .iter()
        .zip(times)
        .map(|((p, c), times)| prepare(spec, p, c, Rc::clone(times)))
        .collect();
    let ready: Vec<&Prepared> = prepared.iter().filter_map(|p| p.as_ref().ok()).collect();
    let tasks = lane_tasks(&ready);
    let mut recorders: Vec<StateRecorder<'_, FULL_DIM>> = ready
        .iter()
        .map(|p| StateRecorder::new(&p.times, p.read))
        .collect();
    let ends = integrate_lanes(&tasks, &mut recorders);
    // The end state is measured with the samples.
    for ((r, end), p) in recorders.iter_mut().zip(&ends).zip(&ready) {
        if let Ok(end) = end {
            r.states.push((p.t_end, end.state));
        }
    }
    let (measured, starts) = measure_recorded(&ready, &recorders);
    let per_cell = starts.windows(2).map(|w| &measured[w[0]..w[1]]);
    let mut done = ends.into_iter().zip(per_cell).zip(&ready);
    batch
        .iter()
        .zip(&prepared)
        .map(|((point, params), p)| {
            let t_end = params.gait.t_end(spec.family.duration);
            let outcome = match p {
                Err(e) => Err(e.clone()),
                Ok(_) => match done.next() {
                    Some(((Ok(end), samples), p)) => {
                        let end = finish_full(&p.model, &p.gait, t_end, samples, &end);
                        Ok(summarise(samples, floor(point, params), end))
                    }
                    Some(((Err(e), _), _)) => Err(failure(&e, spec)),
                    None => Err("internal: the batch lost a cell".to_string()),
                },
            };
            cell_result(point, *params, t_end, outcome)
        })
        .collect()
}

/// The state of the trajectory at its end.
struct End {
    rho0: f64,
    rho: f64,
    x: f64,
    y: f64,
    theta: f64,
    speed: f64,
    steps: u64,
}

impl End {
    /// The end of a trajectory whose measured samples (`[|phi|, rho,
    /// rho_dot]`, the first at the start) are `samples`, with `rho`, the
    /// pose `[x, y, theta]` and the planar velocity at its end.
    fn new<const N: usize>(
        samples: &[[f64; 3]],
        rho: f64,
        [x, y, theta]: [f64; 3],
        v: [f64; 2],
        end: &Integrated<N>,
    ) -> Self {
        End {
            rho0: samples.first().map_or(0.0, |s| s[1]),
            rho,
            x,
            y,
            theta,
            speed: v[0].hypot(v[1]),
            steps: end.stats.accepted as u64,
        }
    }
}

/// [`measure`] for whichever model the spec names.
struct Measure<'a> {
    robot: &'a Robot,
    gait: &'a Gait,
    t_end: f64,
    times: Vec<f64>,
    spec: &'a SweepSpec,
    read: Read,
}

impl ModelTask for Measure<'_> {
    type Output = Result<(Vec<[f64; 3]>, End), SimError>;
    fn run<const N: usize, P: Probe<N>>(self, model: &P) -> Self::Output {
        measure(
            model,
            self.robot,
            self.gait,
            self.t_end,
            &self.times,
            self.spec,
            self.read,
        )
    }
}

fn measure<const N: usize, P: Probe<N>>(
    probe: &P,
    robot: &Robot,
    gait: &Gait,
    t_end: f64,
    times: &[f64],
    spec: &SweepSpec,
    read: Read,
) -> Result<(Vec<[f64; 3]>, End), SimError> {
    let mut tol = Tolerance::for_model(probe, spec.rtol, &Scales::new(robot, gait))?;
    tol.max_steps = spec.max_steps as usize;
    let y0 = probe.initial_state(&Initial::default(), &gait.eval(0.0));
    let mut recorder = StateRecorder::new(times, read);
    let end = integrate(probe, gait, (0.0, y0), t_end, &tol, &mut recorder)?;
    recorder.states.push((t_end, end.state));
    let samples: Vec<[f64; 3]> = recorder
        .states
        .iter()
        .map(|(t, y)| {
            let joint = gait.eval(*t);
            let (rho, rho_dot) = probe.rho_and_rate_on_constraints(y, &joint);
            [joint.phi.abs(), rho, rho_dot]
        })
        .collect();
    let end = finish(probe, gait, t_end, &samples, &end);
    Ok((samples, end))
}

/// How a cell's states are read between the integrator's steps (chosen by
/// [`Sampling::of`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Read {
    /// The step's cubic Hermite interpolant
    /// ([`landshark_dynamics::integrate::Dense::hermite_at`]), free of
    /// evaluations, and far from the trajectory over the sweep's long steps
    /// (up to 1e-2 in `rho` and the pose in the test cells). The projection
    /// puts the read on the constraints, where with ideal wheels `rho_dot`
    /// depends on neither: `hermite_reads_measure_the_same_rho_dot` finds
    /// both reads' `rho_dot` within 2.3e-15 of its scale.
    Hermite,
    /// DOP853's seventh-order dense output (three evaluations more per step
    /// read).
    Method,
}

/// The states of a cell at its sampling instants (the first at `t = 0`),
/// read between the steps and measured afterwards: one by one for a cell
/// alone, many cells at once for a batch.
struct StateRecorder<'a, const N: usize> {
    times: &'a [f64],
    read: Read,
    next: usize,
    states: Vec<(f64, [f64; N])>,
}

impl<'a, const N: usize> StateRecorder<'a, N> {
    fn new(times: &'a [f64], read: Read) -> Self {
        StateRecorder {
            times,
            read,
            next: 0,
            // The instants, and the end state that joins them.
            states: Vec::with_capacity(times.len() + 1),
        }
    }
}

impl<const N: usize> Observer<N> for StateRecorder<'_, N> {
    fn segment_start(&mut self, t: f64, state: &[f64; N], _segment: usize) -> Flow {
        if self.next == 0 {
            self.states.push((t, *state));
            self.next = 1;
        }
        Flow::Continue
    }

    fn step(&mut self, step: &mut Step<'_, N>) -> Flow {
        while self.next < self.times.len() && self.times[self.next] < step.t {
            let t = self.times[self.next];
            let state = match self.read {
                Read::Hermite => step.dense.hermite_at(t),
                Read::Method => step.dense.at(t),
            };
            self.states.push((t, state));
            self.next += 1;
        }
        Flow::Continue
    }

    fn wants_dense(&self, t: f64) -> bool {
        self.read == Read::Method && self.times.get(self.next).is_some_and(|&next| next < t)
    }
}

/// The measured `[|phi|, rho, rho_dot]` of every cell of a batch, at its
/// recorded states (bit for bit the one-by-one measure of `measure`), and
/// where each cell's begin: cell `i`'s are `measured[starts[i]..starts[i + 1]]`.
fn measure_recorded(
    ready: &[&Prepared],
    recorders: &[StateRecorder<'_, FULL_DIM>],
) -> (Vec<[f64; 3]>, Vec<usize>) {
    let mut starts = Vec::with_capacity(recorders.len() + 1);
    let mut total = 0;
    starts.push(total);
    for r in recorders {
        total += r.states.len();
        starts.push(total);
    }
    let mut samples = Vec::with_capacity(total);
    for (p, r) in ready.iter().zip(recorders) {
        let waveform = p.gait.segments()[0].waveform;
        samples.extend(r.states.iter().map(|&(t, state)| LaneSample {
            model: &p.model,
            waveform,
            t,
            state,
        }));
    }
    (rho_and_rate_on_constraints(&samples), starts)
}

/// The end of an integrated cell whose measured samples (`[|phi|, rho,
/// rho_dot]`, the first at the start, the last at the end) are `samples`.
fn finish<const N: usize, P: Probe<N>>(
    probe: &P,
    gait: &Gait,
    t_end: f64,
    samples: &[[f64; 3]],
    end: &Integrated<N>,
) -> End {
    let joint = gait.eval(t_end);
    let last = probe.sample(t_end, &end.state, &joint);
    End::new(
        samples,
        last.rho,
        [last.x, last.y, last.theta],
        last.velocity(),
        end,
    )
}

/// [`finish`] of a full-model cell, without the full sample's solve for
/// the accelerations and multipliers, which the end does not use: `rho`
/// (`Probe::rho`) and the velocity (through the body frame and back) in
/// the operations of `FullModel`'s sample, so the same bits
/// (`the_full_models_end_is_its_samples`).
fn finish_full(
    model: &FullModel,
    gait: &Gait,
    t_end: f64,
    samples: &[[f64; 3]],
    end: &Integrated<FULL_DIM>,
) -> End {
    let st = &end.state;
    let xi = se2::body_from_spatial(st[2], [st[3], st[4], st[5]]);
    let v = se2::spatial_from_body(st[2], xi);
    let rho = model.rho(st, &gait.eval(t_end));
    End::new(samples, rho, [st[0], st[1], st[2]], [v[0], v[1]], end)
}

fn sign(v: f64, floor: f64) -> i8 {
    if v > floor {
        1
    } else if v < -floor {
        -1
    } else {
        0
    }
}

/// The cell's measures from its samples (`[|phi|, rho, rho_dot]`) and end.
fn summarise(samples: &[[f64; 3]], floor: f64, end: End) -> CellMeasures {
    let n = samples.len() as f64;
    let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut pos, mut neg) = (0usize, 0usize);
    let mut low: Option<(f64, i8)> = None;
    let mut high: Option<(f64, i8)> = None;
    for &[phi, _, rd] in samples {
        min = min.min(rd);
        max = max.max(rd);
        let s = sign(rd, floor);
        match s {
            1 => pos += 1,
            -1 => neg += 1,
            _ => continue,
        }
        if low.is_none_or(|(p, _)| phi < p) {
            low = Some((phi, s));
        }
        if high.is_none_or(|(p, _)| phi > p) {
            high = Some((phi, s));
        }
    }
    CellMeasures {
        rho_dot_min: min,
        rho_dot_max: max,
        frac_rho_dot_positive: pos as f64 / n,
        frac_rho_dot_negative: neg as f64 / n,
        rho_dot_floor: floor,
        low,
        high,
        delta_rho: end.rho - end.rho0,
        net_dx: end.x,
        net_dy: end.y,
        net_dtheta: end.theta,
        net_distance: end.x.hypot(end.y),
        final_speed: end.speed,
        steps: end.steps,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use landshark_dynamics::Robot;

    fn spec(model: &str) -> SweepSpec {
        SweepSpec::parse(&format!(
            r#"
name = "t"
model = "{model}"
[grid]
mass_ratio = {{ values = [2.1] }}
length_ratio = {{ values = [0.5] }}
[gait]
amplitude = [0.1, 1.0]
omega = [2.0]
cycles = 2
"#
        ))
        .unwrap()
    }

    #[test]
    fn gait_dependent_cell_sees_both_signs_in_order() {
        let s = spec("full");
        let g = Grid::new(&s);
        let small = simulate_cell(&s, &g.partition(0).unwrap(), g.cell(0))
            .outcome
            .unwrap();
        let large = simulate_cell(&s, &g.partition(0).unwrap(), g.cell(1))
            .outcome
            .unwrap();
        // Small amplitude: only positive (below the MTI angle 0.264).
        assert!(small.frac_rho_dot_negative == 0.0 && small.frac_rho_dot_positive > 0.9);
        assert_eq!(small.low.unwrap().1, 1);
        // Large amplitude: + near phi = 0, - near |phi| = 1.
        assert_eq!(large.low.unwrap().1, 1);
        assert_eq!(large.high.unwrap().1, -1);
        assert!(large.high.unwrap().0 > 0.99);
        assert!(large.rho_dot_min < 0.0 && large.rho_dot_max > 0.0);
    }

    #[test]
    fn samples_flank_every_turning_point() {
        let g = GaitParams {
            amplitude: 0.7,
            omega: 2.0,
            phase: 0.4,
            offset: 0.1,
        };
        let t_end = g.t_end(crate::spec::Duration::Cycles(2.5));
        let times = sample_times(&g, t_end, 320, &Sampling::whole(t_end));
        assert_eq!(times[0], 0.0);
        assert!(times.windows(2).all(|w| w[0] < w[1]) && *times.last().unwrap() < t_end);
        // Five turning points in 2.5 cycles, each flanked on both sides at
        // the smallest offset.
        let near: Vec<f64> = times
            .iter()
            .map(|t| (g.omega * t + g.phase).cos().abs())
            .filter(|c| *c < 2e-3)
            .collect();
        assert_eq!(near.len(), 10, "{near:?}");
        assert!(near
            .iter()
            .all(|c| (c - TURNING_OFFSETS[0].sin()).abs() < 1e-9));
    }

    /// The sampling the decision instants replace: every instant of the
    /// even grid, and the ladder beside every turning point.
    fn even_sample_times(g: &GaitParams, t_end: f64, n: usize) -> Vec<f64> {
        let mut times: Vec<f64> = (0..n).map(|k| k as f64 * t_end / n as f64).collect();
        times.extend(sample_times(g, t_end, n, &Sampling::whole(t_end)));
        times.sort_by(f64::total_cmp);
        times.dedup();
        times
    }

    #[test]
    fn zero_crossings_and_turning_points_are_sampled() {
        let g = GaitParams {
            amplitude: 0.7,
            omega: 2.0,
            phase: 0.4,
            offset: 0.1,
        };
        let t_end = g.t_end(crate::spec::Duration::Cycles(2.5));
        let times = sample_times(&g, t_end, 128, &Sampling::whole(t_end));
        let phi = |t: f64| g.offset + g.amplitude * (g.omega * t + g.phase).sin();
        // Five zero crossings of phi in 2.5 cycles, each sampled exactly.
        assert_eq!(times.iter().filter(|t| phi(**t).abs() < 1e-12).count(), 5);
        // A fraction of the even sampling.
        assert!(times.len() < even_sample_times(&g, t_end, 320).len() / 3);
    }

    #[test]
    fn decisions_match_the_even_sampling() {
        // The signs (and where they are read) of cells across the regions,
        // on both boundary lines (M2 L2 = M1 L1, L2 = L1), at the neutral
        // point, and with the MTI angle just below the amplitude, against
        // the same cell sampled at every instant of the even grid.
        let near_mti = Partition::new(&Robot::paper(2.1, 0.5).unwrap())
            .mti_angle()
            .unwrap();
        let mut checked = 0;
        for (mu, ell) in [
            (2.1, 0.5),
            (0.48, 2.0),
            (1.0, 1.0),
            (2.0, 0.5),
            (0.5, 1.0),
            (3.0, 4.0),
        ] {
            let robot = Robot::paper(mu, ell).unwrap();
            let point = Partition::new(&robot);
            for (a, phase, offset) in [
                (0.05, 0.0, 0.0),
                (0.5, 0.0, 0.0),
                (1.2, 0.0, 0.0),
                (near_mti + 1e-3, 0.0, 0.0),
                (0.6, 0.7, 0.2),
                (0.3, 0.0, 0.5),
            ] {
                let gp = GaitParams {
                    amplitude: a,
                    omega: 2.0,
                    phase,
                    offset,
                };
                let s = spec("full");
                let t_end = gp.t_end(crate::spec::Duration::Cycles(2.0));
                let gait = Gait::single(gp.waveform()).unwrap();
                let floor = point.rho_dot_scale(a, 2.0) * NOISE_FLOOR;
                let run = |times: Vec<f64>| {
                    let model = landshark_dynamics::FullModel::new(&robot);
                    let (samples, end) =
                        measure(&model, &robot, &gait, t_end, &times, &s, Read::Hermite).unwrap();
                    summarise(&samples, floor, end)
                };
                let n = 256;
                // As an ideal cell samples it: one period, one side.
                let sampling = Sampling {
                    end: t_end.min(std::f64::consts::TAU / gp.omega),
                    one_sided: true,
                    read: Read::Hermite,
                };
                let new = run(sample_times(&gp, t_end, n, &sampling));
                let reference = run(even_sample_times(&gp, t_end, n));
                let what = format!("({mu}, {ell}) a {a} phase {phase} offset {offset}");
                assert_eq!(new.low.map(|l| l.1), reference.low.map(|l| l.1), "{what}");
                assert_eq!(new.high.map(|l| l.1), reference.high.map(|l| l.1), "{what}");
                if let (Some(x), Some(y)) = (new.low, reference.low) {
                    assert!(
                        x.0 <= y.0 + 1e-12,
                        "{what}: low read at {} against {}",
                        x.0,
                        y.0
                    );
                }
                if let (Some(x), Some(y)) = (new.high, reference.high) {
                    assert!(
                        x.0 >= y.0 - 1e-12,
                        "{what}: high read at {} against {}",
                        x.0,
                        y.0
                    );
                }
                assert_eq!(new.delta_rho.to_bits(), reference.delta_rho.to_bits());
                checked += 1;
            }
        }
        assert_eq!(checked, 36);
    }

    #[test]
    fn hermite_reads_measure_the_same_rho_dot() {
        // The Hermite interpolant is off the trajectory by far more than
        // rounding, yet with ideal wheels rho_dot on the constraints is a
        // function of the gait alone: both reads must measure it alike.
        let s = spec("full");
        let (mut widest_state_gap, mut widest_rho_gap) = (0.0f64, 0.0f64);
        for (mu, ell) in [(2.1, 0.5), (0.48, 2.0), (1.0, 1.0), (3.0, 4.0)] {
            let robot = Robot::paper(mu, ell).unwrap();
            let point = Partition::new(&robot);
            let model = FullModel::new(&robot);
            for (a, phase, offset) in [(0.5, 0.0, 0.0), (1.2, 0.3, 0.0), (0.6, 0.7, 0.2)] {
                let gp = GaitParams {
                    amplitude: a,
                    omega: 2.0,
                    phase,
                    offset,
                };
                let t_end = gp.t_end(crate::spec::Duration::Cycles(2.0));
                let gait = Gait::single(gp.waveform()).unwrap();
                let times = sample_times(&gp, t_end, 256, &Sampling::whole(t_end));
                let record = |read| {
                    let tol =
                        Tolerance::for_model(&model, s.rtol, &Scales::new(&robot, &gait)).unwrap();
                    let y0 = model.initial_state(&Initial::default(), &gait.eval(0.0));
                    let mut r = StateRecorder::new(&times, read);
                    integrate(&model, &gait, (0.0, y0), t_end, &tol, &mut r).unwrap();
                    r.states
                };
                let (hermite, method) = (record(Read::Hermite), record(Read::Method));
                assert_eq!(hermite.len(), times.len());
                let scale = point.rho_dot_scale(a, 2.0);
                for ((t, yh), (_, ym)) in hermite.iter().zip(&method) {
                    let joint = gait.eval(*t);
                    let (rho_h, rate_h) = model.rho_and_rate_on_constraints(yh, &joint);
                    let (rho_m, rate_m) = model.rho_and_rate_on_constraints(ym, &joint);
                    let gap = yh
                        .iter()
                        .zip(ym)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                    widest_state_gap = widest_state_gap.max(gap);
                    widest_rho_gap = widest_rho_gap.max((rho_h - rho_m).abs());
                    assert!(
                        (rate_h - rate_m).abs() <= 1e-12 * scale,
                        "({mu}, {ell}) a {a} t {t}: rho_dot {rate_h} against {rate_m}"
                    );
                }
            }
        }
        // The reads differ by far more than rounding (about 1e-2 here: the
        // cubic is poor over these long steps), so a rho_dot that depended
        // on the state would differ too (measured: 2.3e-15 of the scale).
        assert!(
            widest_state_gap > 1e-8 && widest_rho_gap > 1e-8,
            "state gap {widest_state_gap}, rho gap {widest_rho_gap}"
        );
    }

    /// The grid of `s` and the partition of each of its points.
    fn grid_points(s: &SweepSpec) -> (Grid, Vec<Partition>) {
        let g = Grid::new(s);
        let parts = (0..g.points()).map(|p| g.partition(p).unwrap()).collect();
        (g, parts)
    }

    /// Every cell of `g`, with its point's partition.
    fn every_cell<'p>(g: &Grid, parts: &'p [Partition]) -> Vec<(&'p Partition, CellParams)> {
        (0..g.cells())
            .map(|c| (&parts[g.cell(c).point], g.cell(c)))
            .collect()
    }

    #[test]
    fn bare_trajectories_end_where_the_scalar_integrator_does() {
        // The lanes with nothing observed (cell_timing's baseline) are
        // still the cells' trajectories: the scalar DOP853's end states, for
        // robots and gaits of very different step counts, to the rounding
        // (the lanes round each multiply-add once, the scalar code twice;
        // landshark-dynamics' lane tests bound the difference) and in the
        // same number of steps.
        let s = SweepSpec::parse(
            r#"
name = "t"
[grid]
mass_ratio = { values = [0.3, 2.1, 7.0] }
length_ratio = { values = [0.5, 4.0] }
[gait]
amplitude = [0.1, 1.4]
omega = [2.0]
cycles = 2
"#,
        )
        .unwrap();
        let (g, parts) = grid_points(&s);
        let cells = every_cell(&g, &parts);
        let bare = bare_trajectories(&s, &cells);
        assert_eq!(bare.len(), cells.len());
        for ((part, c), lanes) in cells.iter().zip(&bare) {
            let p = prepare(&s, part, c, Rc::from(Vec::new())).unwrap();
            let scalar = integrate(
                &p.model,
                &p.gait,
                (0.0, p.y0),
                p.t_end,
                &p.tol,
                &mut NoObserver,
            )
            .unwrap();
            let lanes = lanes.as_ref().unwrap();
            let length = p.model.constraints.l1 + p.model.constraints.l2;
            for (k, (a, b)) in lanes.iter().zip(&scalar.state).enumerate() {
                // Lengths and speeds of order one here (rates up to 2.8/s).
                let scale = if k == 2 { 1.0 } else { length * 3.0 };
                assert!(
                    (a - b).abs() <= 1e-9 * (scale + b.abs()),
                    "{c:?} component {k}: {a} against {b}"
                );
            }
        }
    }

    #[test]
    fn kept_sampling_instants_are_each_cells_own() {
        // Specs that differ in what the instants depend on (the even
        // grid's count, the duration), one with more gaits than a thread
        // keeps instants for, in turn on this thread: every cell gets the
        // instants computed for it.
        let spec_with = |samples_per_cycle: u32, cycles: u32, gaits: usize, extra: &str| {
            let amplitudes: Vec<String> = (0..gaits)
                .map(|k| format!("{:.4}", 0.05 + 1.3 * k as f64 / gaits as f64))
                .collect();
            SweepSpec::parse(&format!(
                r#"
name = "t"
samples_per_cycle = {samples_per_cycle}
[grid]
mass_ratio = {{ values = [2.1] }}
length_ratio = {{ values = [0.5, 3.0] }}
[gait]
amplitude = [{}]
omega = [2.0]
cycles = {cycles}
{extra}
"#,
                amplitudes.join(", ")
            ))
            .unwrap()
        };
        // The gaits of all but the last fit together in what a thread
        // keeps, so a key that missed a difference would show; the last
        // has more gaits than that.
        let specs = [
            spec_with(128, 2, 3, ""),
            spec_with(40, 2, 3, ""),
            spec_with(128, 3, 3, ""),
            // The first's even-grid count, over twice the time.
            spec_with(64, 4, 3, ""),
            // Gaits that differ in their offset or phase alone.
            spec_with(128, 2, 1, "offset = [0.0, 0.2]\nphase = [0.0, 0.5]"),
            spec_with(128, 2, INSTANT_SETS + 4, ""),
        ];
        // Each cell's instants as computed afresh, and as this thread hands
        // them out, round after round, the specs in turn.
        let direct = |s: &SweepSpec| -> Vec<Vec<u64>> {
            let (g, parts) = grid_points(s);
            every_cell(&g, &parts)
                .iter()
                .map(|(_, c)| {
                    let t_end = c.gait.t_end(s.family.duration);
                    let n = grid_instants(s, c, t_end);
                    let times = sample_times(&c.gait, t_end, n, &Sampling::of(c, t_end));
                    times.iter().map(|t| t.to_bits()).collect()
                })
                .collect()
        };
        let want: Vec<Vec<Vec<u64>>> = specs.iter().map(direct).collect();
        for k in 1..4 {
            assert_ne!(want[0][0], want[k][0], "spec {k}'s instants are its own");
        }
        for round in 0..3 {
            for (s, want) in specs.iter().zip(&want) {
                let (g, parts) = grid_points(s);
                let got: Vec<Vec<u64>> = shared_sample_times(s, &every_cell(&g, &parts))
                    .iter()
                    .map(|times| times.iter().map(|t| t.to_bits()).collect())
                    .collect();
                assert_eq!(&got, want, "round {round}");
            }
        }
    }

    #[test]
    fn batched_cells_are_the_single_cells() {
        // Every batch size and offset, over cells of different robots and
        // gaits: the same results, bit for bit, as one cell at a time; and
        // the same as the scalar integrator's cells to the rounding.
        let s = SweepSpec::parse(
            r#"
name = "t"
[grid]
mass_ratio = { values = [0.3, 2.1] }
length_ratio = { values = [0.5, 4.0] }
[gait]
amplitude = [0.1, 0.9, 1.4]
omega = [2.0]
phase = [0.0, 0.5]
cycles = 2
"#,
        )
        .unwrap();
        let (g, parts) = grid_points(&s);
        let cells = every_cell(&g, &parts);
        let single: Vec<CellResult> = cells
            .iter()
            .map(|(p, c)| simulate_cell(&s, p, *c))
            .collect();
        for skip in 0..landshark_dynamics::lanes::LANES {
            let mut batched = single[..skip].to_vec();
            batched.extend(simulate_cells(&s, &cells[skip..]));
            assert_eq!(batched, single, "batches offset by {skip}");
        }
        assert!(single.iter().all(|r| r.outcome.is_ok()));
        for (r, (p, c)) in single.iter().zip(&cells) {
            let alone = simulate_cell_alone(&s, p, *c);
            let (a, b) = (r.outcome.as_ref().unwrap(), alone.outcome.as_ref().unwrap());
            assert_eq!(
                (a.low, a.high),
                (b.low, b.high),
                "{c:?}: the signs and where"
            );
            assert_eq!(a.steps, b.steps, "{c:?}");
            let close = |x: f64, y: f64, scale: f64| (x - y).abs() <= 1e-9 * (scale + y.abs());
            let rate_scale = a.rho_dot_max.abs().max(a.rho_dot_min.abs());
            assert!(close(a.rho_dot_max, b.rho_dot_max, rate_scale), "{c:?}");
            assert!(close(a.rho_dot_min, b.rho_dot_min, rate_scale), "{c:?}");
            assert!(close(a.net_distance, b.net_distance, 1.0), "{c:?}");
        }
    }

    #[test]
    fn a_batch_mixing_models_gives_each_cell_its_own_result() {
        // Full-model cells beside cells of another model (here slip cells,
        // half of them made ideal by hand; a spec has one model per sweep):
        // each full-model cell takes the batched integrator whatever batch
        // it is in, so that its result does not depend on its partners.
        let s = SweepSpec::parse(
            r#"
name = "t"
[grid]
mass_ratio = { values = [0.3, 2.1] }
length_ratio = { values = [0.5] }
[gait]
amplitude = [0.3, 1.2]
omega = [2.0]
cycles = 1
[slip]
model = "linear"
a = { values = [0.1] }
"#,
        )
        .unwrap();
        let (g, parts) = grid_points(&s);
        let mut cells = every_cell(&g, &parts);
        for (_, c) in cells.iter_mut().step_by(2) {
            c.slip = None;
        }
        assert!(cells.iter().any(|(_, c)| c.model(&s) == ModelKind::Full));
        assert!(cells.iter().any(|(_, c)| c.model(&s) != ModelKind::Full));
        let single: Vec<CellResult> = cells
            .iter()
            .map(|(p, c)| simulate_cell(&s, p, *c))
            .collect();
        for skip in 0..cells.len() {
            let mut batched = single[..skip].to_vec();
            batched.extend(simulate_cells(&s, &cells[skip..]));
            assert_eq!(batched, single, "batches offset by {skip}");
        }
    }

    #[test]
    fn full_and_reduced_cells_agree() {
        let (f, r) = (spec("full"), spec("reduced"));
        let g = Grid::new(&f);
        for c in 0..2 {
            let a = simulate_cell(&f, &g.partition(0).unwrap(), g.cell(c))
                .outcome
                .unwrap();
            let b = simulate_cell(&r, &g.partition(0).unwrap(), g.cell(c))
                .outcome
                .unwrap();
            // Both at rtol 1e-8: agreement to a few rtol of the motion's scale.
            assert!((a.delta_rho - b.delta_rho).abs() < 1e-5 * a.delta_rho.abs().max(1e-2));
            assert!((a.net_dx - b.net_dx).abs() < 1e-6);
            assert_eq!(a.low.map(|l| l.1), b.low.map(|l| l.1));
            assert_eq!(a.high.map(|l| l.1), b.high.map(|l| l.1));
        }
    }

    #[test]
    fn the_full_models_end_is_its_samples() {
        // States off the constraints, so that nothing cancels, robots of
        // every kind, and a gait with every term.
        let gait = Gait::single(
            GaitParams {
                amplitude: 0.7,
                omega: 1.3,
                phase: 0.4,
                offset: 0.1,
            }
            .waveform(),
        )
        .unwrap();
        let robots = [
            Robot::paper(2.1, 0.5).unwrap(),
            Robot::paper(0.48, 2.0).unwrap(),
            Robot::new(1.3, 0.4, 0.8, 1.9, Some(0.2), Some(2.0)).unwrap(),
        ];
        let samples = [[0.3, -0.8, 0.1]];
        for robot in &robots {
            let model = landshark_dynamics::FullModel::new(robot);
            for k in 0..12 {
                let x = k as f64;
                let end = Integrated {
                    t: 0.0,
                    state: [
                        0.4 * x - 1.0,
                        0.3 - 0.2 * x,
                        (1.7 * x).sin() * 3.0,
                        (0.7 * x).cos(),
                        (0.9 * x).sin(),
                        0.3 - 0.05 * x,
                    ],
                    stopped: false,
                    stats: Default::default(),
                };
                let t_end = 0.37 * x;
                let a = finish(&model, &gait, t_end, &samples, &end);
                let b = finish_full(&model, &gait, t_end, &samples, &end);
                let bits = |e: &End| [e.rho0, e.rho, e.x, e.y, e.theta, e.speed].map(f64::to_bits);
                assert_eq!(bits(&a), bits(&b), "state {k}");
                assert_eq!(a.steps, b.steps);
            }
        }
    }
}
