//! The layout of `cells.parquet` and `map.parquet`, each defined once
//! ([`CELLS`], [`MAP`]: every column's name, type, unit, meaning and value
//! together), and the readers that turn them back into typed values.
//!
//! Nothing here computes physics: every value is read off a [`CellResult`]
//! or a [`MapRow`], which the sweep computed. Regions are a
//! [`Region`] everywhere but in the files, where they are labels
//! ([`region_label`], [`parse_region`]).

use std::path::Path;

use landshark_dynamics::{MagicFormula, Region, SlipLaw};
use landshark_store::{read_table, ColumnDef, Extract, TableDef, Values};

use crate::cell::{CellMeasures, CellResult};
use crate::classify::MapRow;
use crate::spec::{SlipSetting, SweepSpec};
use crate::SweepError;

/// The label written for a grid point without an empirical region (none of
/// its cells succeeded).
pub const UNDETERMINED: &str = "undetermined";

/// The label of an empirical region in the files: the region's own label,
/// or [`UNDETERMINED`].
pub fn region_label(region: Option<Region>) -> &'static str {
    region.map_or(UNDETERMINED, |r| r.label())
}

/// The inverse of [`region_label`]: `Ok(None)` for [`UNDETERMINED`], an
/// error for a label no sweep writes.
pub fn parse_region(label: &str) -> Result<Option<Region>, String> {
    if label == UNDETERMINED {
        return Ok(None);
    }
    label.parse().map(Some)
}

const fn column<R>(
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    value: Extract<R>,
) -> ColumnDef<R> {
    ColumnDef {
        name,
        unit,
        description,
        value,
    }
}

fn measured(c: &CellResult) -> Option<&CellMeasures> {
    c.outcome.as_ref().ok()
}

fn cell_slip(c: &CellResult) -> Option<SlipSetting> {
    c.params.slip
}

fn row_slip(r: &MapRow) -> Option<SlipSetting> {
    r.slip
}

fn linear_a(s: Option<SlipSetting>, i: usize) -> Option<f64> {
    match s?.law {
        SlipLaw::Linear { a, .. } | SlipLaw::LinearDirectional { a, .. } => Some(a[i]),
        SlipLaw::Pacejka { .. } => None,
    }
}

fn tyre(s: Option<SlipSetting>) -> Option<MagicFormula> {
    match s?.law {
        SlipLaw::Pacejka { tyre, .. } => Some(tyre),
        SlipLaw::Linear { .. } | SlipLaw::LinearDirectional { .. } => None,
    }
}

fn gravity(s: Option<SlipSetting>) -> Option<f64> {
    match s?.law {
        SlipLaw::Pacejka { g, .. } => Some(g),
        SlipLaw::Linear { .. } | SlipLaw::LinearDirectional { .. } => None,
    }
}

fn v_eps(s: Option<SlipSetting>) -> f64 {
    match s.map(|s| s.law) {
        Some(
            SlipLaw::Linear { v_eps, .. }
            | SlipLaw::LinearDirectional { v_eps, .. }
            | SlipLaw::Pacejka { v_eps, .. },
        ) => v_eps,
        None => f64::NAN,
    }
}

fn surface(s: Option<SlipSetting>) -> &'static str {
    match s {
        Some(SlipSetting {
            surface: Some(p), ..
        }) => p.as_str(),
        Some(SlipSetting {
            law: SlipLaw::Pacejka { .. },
            ..
        }) => "custom",
        _ => "",
    }
}

/// The columns of a row's slip setting, read through `$get` (a row's
/// `Option<SlipSetting>`).
macro_rules! with_slip_columns {
    ($get:ident => $table:ident!($notes:expr, $row:expr; $($extra:tt)*)) => {
        $table!($notes, $row;
        column("slip", "", "slip setting number, from 0: the settings are the cartesian product of the [slip] keys' values in the key order a, a1, a2, surface, B, C, D, E, g, v_eps (first key outermost)", Extract::I64(|x| $get(x).map_or(0, |s| s.index as i64))),
        column("slip_model", "", "the slip law: `linear` (the paper's skid angle delta = a lambda, eqs. 26-29), `linear-directional` (the same times sign(u), whichever way the wheel rolls) or `pacejka` (Magic-Formula tyres after Sidek & Sarkar)", Extract::Str(|x| $get(x).map_or("none", |s| s.law.name()))),
        column("surface", "", "pacejka: the surface preset that gave B, C, D, E (dry, wet, snow, ice), or `custom` when they were given; empty for the linear laws", Extract::Str(|x| surface($get(x)))),
        column("a1", "rad/N", "linear, linear-directional: skid compliance of wheel pair 1 (link 1); null for pacejka", Extract::OptF64(|x| linear_a($get(x), 0))),
        column("a2", "rad/N", "linear, linear-directional: skid compliance of wheel pair 2 (link 2); null for pacejka", Extract::OptF64(|x| linear_a($get(x), 1))),
        column("B", "", "pacejka: Magic-Formula stiffness factor; null for linear", Extract::OptF64(|x| tyre($get(x)).map(|t| t.b))),
        column("C", "", "pacejka: Magic-Formula shape factor; null for linear", Extract::OptF64(|x| tyre($get(x)).map(|t| t.c))),
        column("D", "", "pacejka: Magic-Formula peak factor (peak lateral force / normal load); null for linear", Extract::OptF64(|x| tyre($get(x)).map(|t| t.d))),
        column("E", "", "pacejka: Magic-Formula curvature factor; null for linear", Extract::OptF64(|x| tyre($get(x)).map(|t| t.e))),
        column("g", "m/s^2", "pacejka: gravitational acceleration of the normal loads N_i = M_i g; null for linear", Extract::OptF64(|x| gravity($get(x)))),
        column("v_eps", "m/s", "regularisation speed of the slip law (linear: of the force at wheel rest; pacejka: of the slip angle at zero rolling speed)", Extract::F64(|x| v_eps($get(x)))),
        $($extra)*)
    };
}

/// The cells table with extra columns at the end.
macro_rules! cells_table {
    ($notes:expr, $row:expr; $($extra:tt)*) => {
        TableDef {
    file: "cells.parquet",
    row: $row,
    notes: $notes,
    columns: &[
        column("cell", "", "cell number, point-major: `cell = point * gaits + gait`", Extract::I64(|c| c.params.index as i64)),
        column(
            "point",
            "",
            "grid point number, mass-ratio-major: `point = i * n_length_ratio + j` for the i-th mass ratio and the j-th length ratio",
            Extract::I64(|c| c.params.point as i64),
        ),
        column("mass_ratio", "", "M2/M1 (the robot has M1 = 1 kg, L1 = 1 m and J_i = M_i L_i^2)", Extract::F64(|c| c.params.mass_ratio)),
        column("length_ratio", "", "L2/L1 (L_i is half the length of link i: the distance from the joint to its wheel pair)", Extract::F64(|c| c.params.length_ratio)),
        column("amplitude", "rad", "gait amplitude: phi(t) = offset + amplitude sin(omega t + phase)", Extract::F64(|c| c.params.gait.amplitude)),
        column("omega", "rad/s", "gait frequency", Extract::F64(|c| c.params.gait.omega)),
        column("phase", "rad", "gait phase at t = 0", Extract::F64(|c| c.params.gait.phase)),
        column("offset", "rad", "gait offset (mean joint angle)", Extract::F64(|c| c.params.gait.offset)),
        column("t_end", "s", "duration of the cell (`[gait] cycles` periods of its gait, or `[gait] t_end`)", Extract::F64(|c| c.t_end)),
        column(
            "rho_dot_min",
            "kg m/s^2",
            "smallest sampled rho_dot (null when the cell failed)",
            Extract::OptF64(|c| measured(c).map(|m| m.rho_dot_min)),
        ),
        column(
            "rho_dot_max",
            "kg m/s^2",
            "largest sampled rho_dot (null when the cell failed)",
            Extract::OptF64(|c| measured(c).map(|m| m.rho_dot_max)),
        ),
        column(
            "frac_rho_dot_positive",
            "",
            "fraction of the rho_dot samples with rho_dot > rho_dot_floor (see the notes for why it and frac_rho_dot_negative do not sum to 1)",
            Extract::OptF64(|c| measured(c).map(|m| m.frac_rho_dot_positive)),
        ),
        column(
            "frac_rho_dot_negative",
            "",
            "fraction of the rho_dot samples with rho_dot < -rho_dot_floor",
            Extract::OptF64(|c| measured(c).map(|m| m.frac_rho_dot_negative)),
        ),
        column(
            "rho_dot_floor",
            "kg m/s^2",
            "noise floor of the sign classification: 1e-9 K0 (amplitude omega)^2, with K0 = 2 L1 L2 (L1 L2 (M1 + M2) + L1^2 M1 + L2^2 M2) / (L1 + L2)^3 the natural scale of K(phi) in rho_dot = K(phi) phi_dot^2",
            Extract::OptF64(|c| measured(c).map(|m| m.rho_dot_floor)),
        ),
        column(
            "rho_dot_sign_low",
            "",
            "sign of rho_dot (+1 or -1) at the smallest |phi| where a sample is significant (beyond rho_dot_floor); null when no sample is significant or the cell failed",
            Extract::OptI64(|c| measured(c).and_then(|m| m.low).map(|l| i64::from(l.1))),
        ),
        column(
            "phi_abs_low",
            "rad",
            "that smallest significant |phi|",
            Extract::OptF64(|c| measured(c).and_then(|m| m.low).map(|l| l.0)),
        ),
        column(
            "rho_dot_sign_high",
            "",
            "sign of rho_dot (+1 or -1) at the largest |phi| where a sample is significant; null as rho_dot_sign_low",
            Extract::OptI64(|c| measured(c).and_then(|m| m.high).map(|h| i64::from(h.1))),
        ),
        column(
            "phi_abs_high",
            "rad",
            "that largest significant |phi|",
            Extract::OptF64(|c| measured(c).and_then(|m| m.high).map(|h| h.0)),
        ),
        column(
            "delta_rho",
            "kg m/s",
            "change of the scaled momentum over the cell, rho(t_end) - rho(0); every cell starts at rest (rho(0) = 0), so this is also rho at t_end",
            Extract::OptF64(|c| measured(c).map(|m| m.delta_rho)),
        ),
        column(
            "net_dx",
            "m",
            "x of the centre of mass at t_end; every cell starts at the origin with theta = 0, so this is the net displacement along the initial heading",
            Extract::OptF64(|c| measured(c).map(|m| m.net_dx)),
        ),
        column(
            "net_dy",
            "m",
            "y of the centre of mass at t_end (the net sideways displacement)",
            Extract::OptF64(|c| measured(c).map(|m| m.net_dy)),
        ),
        column(
            "net_dtheta",
            "rad",
            "theta at t_end (the net turn; theta is not wrapped)",
            Extract::OptF64(|c| measured(c).map(|m| m.net_dtheta)),
        ),
        column(
            "net_distance",
            "m",
            "straight-line distance of the centre of mass from its start at t_end, hypot(net_dx, net_dy)",
            Extract::OptF64(|c| measured(c).map(|m| m.net_distance)),
        ),
        column(
            "final_speed",
            "m/s",
            "speed of the centre of mass at t_end",
            Extract::OptF64(|c| measured(c).map(|m| m.final_speed)),
        ),
        column(
            "steps",
            "",
            "accepted integrator steps (null when the cell failed)",
            Extract::OptI64(|c| measured(c).map(|m| m.steps as i64)),
        ),
        column(
            "region_analytic",
            "",
            "region of the grid point by Lemmas 1-3: one of increasing, decreasing, gait_dependent_plus, gait_dependent_minus, neutral",
            Extract::Str(|c| c.region_analytic.label()),
        ),
        column(
            "region_analytic_in_range",
            "",
            "region by Lemmas 1-3 restricted to the |phi| range this cell's gait reaches, [|offset| - amplitude clipped at 0, |offset| + amplitude]: what the cell can show",
            Extract::Str(|c| c.region_analytic_in_range.label()),
        ),
        column(
            "lambda",
            "",
            "the paper's Lambda = (L1^2 M1 - L2^2 M2) / (L1 L2 (M2 - M1)) at the grid point; null when M1 = M2",
            Extract::OptF64(|c| c.lambda),
        ),
        column(
            "status",
            "",
            "`ok`, or why the cell failed (the integrator's message); a failed cell has nulls in every measured column",
            Extract::Str(|c| match &c.outcome {
                Ok(_) => "ok",
                Err(e) => e,
            }),
        ),
            $($extra)*
    ],
        }
    };
}

macro_rules! cells_notes {
    () => {
        "\
`rho_dot` is sampled where the sign decision is made: at `t = 0` and `t_end`, at every zero \
crossing of `phi`, at 8 instants beside every turning point of the joint (at gait phase offsets \
of 1e-3, 4e-3, 1.6e-2 and 6.4e-2 rad on either side), and at the instants of the even grid of \
`samples_per_cycle` per gait period that lie within two grid steps of a zero crossing or a \
turning point. With ideal wheels only the first gait period is sampled (and `t_end`), and \
one side of each turning point: there `rho_dot` on the constraints depends on the gait's \
phase alone, which later periods repeat, and a sinusoid takes the same `|phi|` and \
`phi_dot^2` on either side of a turning point (e.g. 28 samples and the end for a cell of \
`a sin(omega t)` of any number of cycles at 128 per cycle); with slip, the whole run and both \
sides (72 and the end for 2 cycles). Those \
are the samples that decide `rho_dot_sign_low` and `rho_dot_sign_high` (`rho_dot = K(phi) \
phi_dot^2`, and the sign of `K` is monotone in `|phi|`); the fractions, the minimum and the \
maximum are over these samples, not over time. With `model = \"full\"` it is \
measured from full-model states (moved onto the constraints) and accelerations, never from \
eq. 24. A sample counts as positive or negative only when `|rho_dot|` exceeds `rho_dot_floor`.

**Why `frac_rho_dot_positive + frac_rho_dot_negative` is less than 1.** Both count \
samples beyond the floor, out of all samples; the rest have `|rho_dot| <= rho_dot_floor`. \
Since `rho_dot = K(phi) phi_dot^2`, those are samples at a turning point of the joint \
(`phi_dot = 0`: with `phase = 0` and `samples_per_cycle` a multiple of 4, the grid instant \
at every turning point is kept, e.g. 2 of the 29 samples of an ideal cell at 128 samples per \
cycle), samples where `K(phi)` is nearly zero (near the MTI angle, and \
near `phi = 0` or `|phi| = pi/2` on the region boundary lines, where `rho_dot` touches zero), \
and every sample of the neutral point `M1 = M2, L1 = L2`, where `rho_dot` vanishes \
identically (there the sum is 0)."
    };
}

const CELLS_NOTES: &str = cells_notes!();

/// The map table with extra columns at the end.
macro_rules! map_table {
    ($notes:expr, $row:expr; $($extra:tt)*) => {
        TableDef {
    file: "map.parquet",
    row: $row,
    notes: $notes,
    columns: &[
        column("point", "", "grid point number (as in cells.parquet)", Extract::I64(|r| r.point as i64)),
        column("mass_ratio", "", "M2/M1", Extract::F64(|r| r.mass_ratio)),
        column("length_ratio", "", "L2/L1", Extract::F64(|r| r.length_ratio)),
        column(
            "lambda",
            "",
            "the paper's Lambda = (L1^2 M1 - L2^2 M2) / (L1 L2 (M2 - M1)); null when M1 = M2",
            Extract::OptF64(|r| r.lambda),
        ),
        column("region_analytic", "", "region by Lemmas 1-3: one of increasing, decreasing, gait_dependent_plus, gait_dependent_minus, neutral", Extract::Str(|r| r.region_analytic.label())),
        column(
            "region_analytic_in_range",
            "",
            "region by Lemmas 1-3 restricted to the |phi| range [phi_abs_min, phi_abs_max] the gait family reaches",
            Extract::Str(|r| r.region_analytic_in_range.label()),
        ),
        column(
            "region_empirical",
            "",
            "region read off the simulations: rho_dot_sign_low and rho_dot_sign_high turned into a label by the rule of the notes; `neutral` when no sample of any cell is significant, `undetermined` when no cell succeeded",
            Extract::Str(|r| region_label(r.region_empirical)),
        ),
        column(
            "agree",
            "",
            "region_empirical equals region_analytic_in_range",
            Extract::Bool(|r| r.agree),
        ),
        column(
            "mti_angle",
            "rad",
            "the MTI angle phi* in (0, pi/2) with cos 2phi* = Lambda, where rho_dot changes sign; null unless the point is gait-dependent (`region_analytic` gait_dependent_plus or gait_dependent_minus, where -1 < Lambda < 1; on the boundary lines, where Lambda is 1 to rounding, null)",
            Extract::OptF64(|r| r.mti_angle),
        ),
        column(
            "critical_amplitude",
            "rad",
            "smallest amplitude a of phi = a sin(omega t) at which the net change of rho over a cycle changes sign (independent of omega); null where it keeps its sign up to pi/2",
            Extract::OptF64(|r| r.critical_amplitude),
        ),
        column(
            "phi_abs_min",
            "rad",
            "smallest |phi| any gait of the family reaches",
            Extract::F64(|r| r.phi_abs_min),
        ),
        column(
            "phi_abs_max",
            "rad",
            "largest |phi| any gait of the family reaches",
            Extract::F64(|r| r.phi_abs_max),
        ),
        column(
            "rho_dot_sign_low",
            "",
            "over the point's successful cells, the sign of rho_dot (+1, -1) at the smallest significant |phi| (the cells' phi_abs_low); 0 when no sample is significant",
            Extract::I64(|r| i64::from(r.rho_dot_sign_low)),
        ),
        column(
            "rho_dot_sign_high",
            "",
            "the same at the largest significant |phi| (the cells' phi_abs_high)",
            Extract::I64(|r| i64::from(r.rho_dot_sign_high)),
        ),
        column(
            "mean_net_dx",
            "m",
            "mean of net_dx over the point's successful cells (their sum in cell order, divided by their count: DuckDB's avg gives the same bits, polars' mean may differ in the last one); null when none succeeded",
            Extract::OptF64(|r| r.mean_net_dx),
        ),
        column(
            "mean_net_distance",
            "m",
            "mean of net_distance over the point's successful cells",
            Extract::OptF64(|r| r.mean_net_distance),
        ),
        column(
            "mean_delta_rho",
            "kg m/s",
            "mean of delta_rho over the point's successful cells",
            Extract::OptF64(|r| r.mean_delta_rho),
        ),
        column("cells_ok", "", "cells of the point that succeeded", Extract::I64(|r| r.cells_ok as i64)),
        column("cells_failed", "", "cells of the point that failed", Extract::I64(|r| r.cells_failed as i64)),
        column(
            "analytic_lemma",
            "",
            "the lemma that names region_analytic: `lemma1`, `lemma2`, `lemma3`, or `none` (the neutral point)",
            Extract::Str(|r| r.region_analytic.lemma_label()),
        ),
        column(
            "critical_amplitude_in_family",
            "",
            "critical_amplitude exists and is at most the family's largest amplitude",
            Extract::Bool(|r| r.critical_amplitude_in_family),
        ),
            $($extra)*
    ],
        }
    };
}

macro_rules! map_notes {
    () => {
        "\
**From signs to a region.** The sign of `rho_dot` is the sign of `G(phi)`, which is monotone \
in `|phi|`, so the signs at the smallest and the largest `|phi|` decide the region. A grid \
point's empirical region comes from `(rho_dot_sign_low, rho_dot_sign_high)`, its analytic \
region from the signs of `G` at the ends of the range, by the same rule: `(+,+)` increasing, \
`(-,-)` decreasing, `(+,-)` gait_dependent_plus, `(-,+)` gait_dependent_minus, `(0,0)` \
neutral; a 0 at one end (a boundary line, where `rho_dot` touches zero) takes the sign of the \
other end."
    };
}

const MAP_NOTES: &str = map_notes!();

/// `cells.parquet` of an ideal sweep: one row per cell (grid point x gait).
pub const CELLS: TableDef<CellResult> = cells_table!(CELLS_NOTES, CELLS_ROW;);

/// `cells.parquet` of a sweep with `[slip]`: the columns of [`CELLS`], then
/// the cell's slip setting and the sign of its net momentum change beside
/// the sign the ideal partition predicts.
pub const CELLS_SLIP: TableDef<CellResult> = with_slip_columns!(cell_slip => cells_table!(CELLS_SLIP_NOTES, CELLS_SLIP_ROW;
    column(
        "delta_rho_ideal",
        "kg m/s",
        "the ideal model's net change of rho over this cell's gait and duration, int_0^t_end K(phi) phi_dot^2 dt (exact under the ideal constraints, where rho_dot = K(phi) phi_dot^2 whatever rho; by quadrature, not simulation)",
        Extract::OptF64(|c| c.ideal.map(|r| r.delta_rho)),
    ),
    column(
        "delta_rho_floor",
        "kg m/s",
        "dead band of the two signs below: 1e-6 K0 (amplitude omega)^2 t_end, K0 as in rho_dot_floor",
        Extract::OptF64(|c| c.ideal.map(|r| r.floor)),
    ),
    column(
        "delta_rho_sign_ideal",
        "",
        "the sign the ideal partition predicts for the net change of rho of this cell (+1, -1, 0 within delta_rho_floor): the sign of delta_rho_ideal; +1 in the increasing and -1 in the decreasing region whatever the gait (Lemmas 1-2), set by the critical amplitude in the gait-dependent regions",
        Extract::OptI64(|c| c.ideal.map(|r| i64::from(r.sign()))),
    ),
    column(
        "delta_rho_sign",
        "",
        "the sign of the simulated delta_rho under slip (+1, -1, 0 within delta_rho_floor); null when the cell failed",
        Extract::OptI64(|c| crate::classify::sign_pair(c).map(|(m, _)| i64::from(m))),
    ),
));

/// `map.parquet` of an ideal sweep: one row per grid point.
pub const MAP: TableDef<MapRow> = map_table!(MAP_NOTES, MAP_ROW;);

/// `map.parquet` of a sweep with `[slip]`: one row per grid point and slip
/// setting; the columns of [`MAP`], then the setting and whether the ideal
/// partition still predicts the sign of the net momentum change.
pub const MAP_SLIP: TableDef<MapRow> = with_slip_columns!(row_slip => map_table!(MAP_SLIP_NOTES, MAP_SLIP_ROW;
    column(
        "cells_sign_preserved",
        "",
        "successful cells of the row whose delta_rho_sign equals delta_rho_sign_ideal (cells.parquet)",
        Extract::I64(|r| r.cells_sign_preserved as i64),
    ),
    column(
        "frac_sign_preserved",
        "",
        "cells_sign_preserved / cells_ok; null when no cell succeeded",
        Extract::OptF64(|r| (r.cells_ok > 0).then(|| r.cells_sign_preserved as f64 / r.cells_ok as f64)),
    ),
    column(
        "ideal_predicts_sign",
        "",
        "the ideal partition still predicts the sign of the net momentum change under this slip setting at this grid point: at least one cell succeeded and every successful cell (every gait of the family) has delta_rho_sign = delta_rho_sign_ideal",
        Extract::Bool(|r| r.cells_ok > 0 && r.cells_sign_preserved == r.cells_ok),
    ),
));

/// The cells table of `spec`'s outputs ([`CELLS_SLIP`] with a `[slip]`).
pub fn cells_table(spec: &SweepSpec) -> &'static TableDef<CellResult> {
    if spec.slip.is_some() {
        &CELLS_SLIP
    } else {
        &CELLS
    }
}

/// The map table of `spec`'s outputs ([`MAP_SLIP`] with a `[slip]`).
pub fn map_table(spec: &SweepSpec) -> &'static TableDef<MapRow> {
    if spec.slip.is_some() {
        &MAP_SLIP
    } else {
        &MAP
    }
}

const CELLS_ROW: &str = "cell: one grid point (M2/M1, L2/L1) driven by one gait of the family, \
numbered point-major (`cell = point * gaits + gait`, the gait index running over the \
family's cartesian product with amplitude outermost)";

const CELLS_SLIP_ROW: &str = "cell of a sweep with `[slip]`: one grid point (M2/M1, L2/L1) with \
one slip setting driven by one gait of the family, numbered `cell = (point * slips + slip) * \
gaits + gait` (the slip settings of a grid point are neighbours)";

const MAP_ROW: &str = "grid point (M2/M1, L2/L1), numbered mass-ratio-major as in cells.parquet; it aggregates the point's cells";

const MAP_SLIP_ROW: &str = "grid point (M2/M1, L2/L1) and slip setting, in the order `point * slips + slip`; it aggregates the cells of that point and setting (one per gait)";

macro_rules! slip_notes {
    () => {
        "\
**Slip.** The cells are simulated with the slip law of their setting (docs/derivation.md, \
\"Wheel skid\") in place of the ideal constraints; `rho` keeps its ideal-model definition, \
computed from the state, and `delta_rho = rho(t_end) - rho(0)` is its net change from rest. \
**Does the ideal partition still predict the sign?** For every cell the ideal prediction is \
`delta_rho_sign_ideal`, the sign of the ideal model's net change over the same gait and \
duration (`delta_rho_ideal`, by quadrature of `K(phi) phi_dot^2`); the measurement is \
`delta_rho_sign`, the sign of the simulated `delta_rho` under slip; both are 0 within \
`delta_rho_floor`. The map's `ideal_predicts_sign` holds where they agree for every gait. \
The `rho_dot` columns are measured under slip too (without the projection onto the \
constraints, which slip states do not satisfy), so their noise is the integration error."
    };
}

const CELLS_SLIP_NOTES: &str = concat!(cells_notes!(), "\n\n", slip_notes!());
const MAP_SLIP_NOTES: &str = concat!(map_notes!(), "\n\n", slip_notes!());

/// The columns `slip` adds to `base`, as Markdown table rows.
fn extra_rows<R>(slip: &TableDef<R>, base: &TableDef<R>) -> String {
    let mut out = String::from("| column | type | unit | meaning |\n|---|---|---|---|\n");
    for c in slip
        .columns
        .iter()
        .filter(|c| base.column(c.name).is_none())
    {
        out.push_str(&format!(
            "| `{}` | {} | {} | {} |\n",
            c.name,
            landshark_store::schema::type_name(c.kind()),
            if c.unit.is_empty() { "-" } else { c.unit },
            c.description.replace('|', "\\|")
        ));
    }
    out
}

/// The section on sweeps with `[slip]`: what a row is and the columns
/// added after those of the ideal tables.
fn slip_markdown() -> String {
    format!(
        "## Sweeps with `[slip]`\n\n\
A sweep spec with a `[slip]` table (docs/SPEC.md) writes the same two files with the columns \
above and, after them, the columns below. `cells.parquet`: one row per {}. `map.parquet`: one \
row per {}.\n\n{}\n\n### Columns added to `cells.parquet`\n\n{}\n### Columns added to `map.parquet`\n\n{}",
        CELLS_SLIP_ROW,
        MAP_SLIP_ROW,
        slip_notes!(),
        extra_rows(&CELLS_SLIP, &CELLS),
        extra_rows(&MAP_SLIP, &MAP),
    )
}

/// The region labels, with their meaning, for the docs.
fn region_labels_markdown() -> String {
    let mut out = String::from(
        "## Region labels

The `region_*` columns hold one of these labels \
(`(low, high)` are the signs of `rho_dot` near `phi = 0` and near `|phi| = pi/2`):

\
| label | signs | meaning |\n|---|---|---|\n",
    );
    for r in Region::ALL {
        let (signs, meaning) = match r {
            Region::Increasing => (
                "(+,+)",
                "rho_dot > 0 for every gait (Lemma 1): the momentum only builds up",
            ),
            Region::Decreasing => (
                "(-,-)",
                "rho_dot < 0 for every gait (Lemma 2): the momentum only drains",
            ),
            Region::GaitDependentPlus => (
                "(+,-)",
                "rho_dot > 0 below the MTI angle, < 0 above it (Lemma 3; Table 1 row 3)",
            ),
            Region::GaitDependentMinus => (
                "(-,+)",
                "rho_dot < 0 below the MTI angle, > 0 above it (Lemma 3; Table 1 row 4)",
            ),
            Region::Neutral => ("(0,0)", "rho_dot = 0 identically (M1 = M2 and L1 = L2)"),
        };
        out.push_str(&format!("| `{}` | {signs} | {meaning} |\n", r.label()));
    }
    out.push_str(&format!(
        "| `{UNDETERMINED}` | | `region_empirical` only: no cell of the grid point succeeded |\n"
    ));
    out
}

/// Every key of the outputs' footers (a test checks it against the files).
const FOOTER_KEYS: &str = "\
## Footer keys

Every Parquet file that landshark writes carries these keys in its Parquet key-value \
metadata and, the same, in the metadata of the Arrow schema it embeds: DuckDB reads them with \
`parquet_kv_metadata(path)`, pyarrow and pandas with `pyarrow.parquet.read_table(path).schema.metadata` \
(or `read_metadata(path).metadata`), and a table that pyarrow writes again keeps them. Values \
are text; numbers in them read back as the same f64. CSV files have no footer.

| key | in | holds |
|---|---|---|
| `landshark.command` | every file | the command that wrote it: `sweep` (also after `merge`), `simulate`, `stop` or `reproduce` |
| `landshark.version` | every file | landshark's version |
| `landshark.spec` | every file | the spec it was made from, as TOML: a sweep's in canonical form (every default written out); `simulate`'s and `stop`'s as given; `reproduce`'s a simulate spec that reruns the file |
| `landshark.description` | every file | this page's description of the file's columns, as Markdown |
| `landshark.model` | every file | the model: `full` or `reduced`; for a sweep with `[slip]`, e.g. `full with slip (pacejka, 4 settings)`; for a `simulate` or `reproduce` slip run, the law (`linear`, `linear-directional`, `pacejka`) |
| `landshark.slip` | `simulate` and `stop` runs with `[slip]` | the law as it ran, as a `[slip]` table with every default resolved (appended to the spec without its `[slip]` table, it reruns the file) |
| `landshark.t_stop` | `stop` | the instant the joint was halted (s) |
| `landshark.spec_sha256` | sweep files | SHA-256 of `landshark.spec`: what `--resume`, `merge` and `status` match files by |
| `landshark.table` | sweep files | `cells` or `map` |
| `landshark.grid` | sweep files | the grid in words: its axes' lengths, the cells and the chunks |
| `landshark.failed_cells` | `cells.parquet`, shards' cells files | the number of cells that failed (`status` is not `ok`) |
| `landshark.shard` | shard files (`DIR/shards/`) | the shard, `I/N` |
| `landshark.chunks` | shard files | the chunks of the grid the shard holds, `first..end` |

Byte-for-byte comparisons of results across versions fail on `landshark.version` alone; \
compare the tables (`landshark compare` does it for maps) instead.

**Statistics.** Every column chunk has min/max statistics. Those of the float64 columns are \
written in the IEEE 754 total order of Parquet format 2.11 (by the `parquet` crate 60): \
DuckDB prunes row groups with them; pyarrow 26 does not know that order yet and ignores them \
(`statistics.has_min_max` is False), so a pyarrow filter on a float column reads every row \
group. Integer and text columns' statistics are read by both.
";

/// docs/SCHEMA.md: every column of every output, generated from [`CELLS`],
/// [`MAP`], [`landshark_store::trajectory::TRAJECTORY`] and
/// [`landshark_store::trajectory::SLIP_TRAJECTORY`]. A test checks
/// that the committed file equals this; regenerate it with
/// `LANDSHARK_BLESS=1 cargo test --release -p landshark-sweep --test schema_doc`.
pub fn schema_markdown() -> String {
    let mut out = String::from(
        "<!-- Generated from the table definitions (landshark_sweep::tables::{CELLS, MAP}, \
landshark_store::trajectory::{TRAJECTORY, SLIP_TRAJECTORY}); do not edit. Regenerate with \
`LANDSHARK_BLESS=1 cargo test --release -p landshark-sweep --test schema_doc`. -->\n\n\
# Output schema\n\n\
What every column of landshark's outputs holds: its type (as Arrow, pandas, polars and DuckDB \
see it), its unit and its meaning. `landshark sweep` writes `DIR/cells.parquet` and \
`DIR/map.parquet`; `landshark simulate` and `landshark stop` write one time series. Units \
are SI; sweeps use the paper's robot with M1 = 1 kg and L1 = 1 m, so their masses, lengths \
and momenta are in units of M1 and L1. A nullable column is null where the quantity does \
not exist (a failed cell, Lambda at M1 = M2). Every Parquet file carries the same \
descriptions in its footer (`landshark.description`, and the Arrow field metadata `unit` \
and `description`) and the spec it was made from (`landshark.spec`); all footer keys are \
listed under [Footer keys](#footer-keys).\n\n\
**pandas and nullable integers.** pandas' default reader turns an int64 column that holds a \
null into float64 (`rho_dot_sign_low` of a sweep with the neutral point, `steps` once a cell \
fails), so its dtype depends on the data; `pd.read_parquet(path, dtype_backend=\"pyarrow\")` \
(or `\"numpy_nullable\"`) keeps the types listed here. polars, pyarrow and DuckDB keep them \
anyway.\n\n",
    );
    for section in [
        CELLS.markdown(),
        MAP.markdown(),
        slip_markdown(),
        region_labels_markdown(),
        landshark_store::trajectory::TRAJECTORY.markdown(),
        landshark_store::trajectory::SLIP_TRAJECTORY.markdown(),
        FOOTER_KEYS.to_string(),
    ] {
        out.push_str(&section);
        out.push('\n');
    }
    out.pop();
    out
}

/// A map read back, for plotting and comparisons.
#[derive(Debug, Clone, PartialEq)]
pub struct MapTable {
    /// M2/M1 of each grid point.
    pub mass_ratio: Vec<f64>,
    /// L2/L1 of each grid point.
    pub length_ratio: Vec<f64>,
    /// `None` where no cell succeeded (`undetermined` in the file).
    pub region_empirical: Vec<Option<Region>>,
    /// Region by Lemmas 1-3.
    pub region_analytic: Vec<Region>,
    /// Region by Lemmas 1-3 for the family's `|phi|` range.
    pub region_analytic_in_range: Vec<Region>,
    /// Whether the empirical region agrees with it.
    pub agree: Vec<bool>,
    /// Mean net x displacement (m).
    pub mean_net_dx: Vec<Option<f64>>,
    /// The footer's key-value metadata.
    pub metadata: std::collections::BTreeMap<String, String>,
}

/// Parses a label column of `map.parquet`.
fn regions(
    path: &Path,
    column: &'static str,
    labels: &[String],
) -> Result<Vec<Option<Region>>, SweepError> {
    labels
        .iter()
        .map(|l| {
            parse_region(l).map_err(|_| SweepError::Label {
                path: path.to_path_buf(),
                column,
                value: l.clone(),
            })
        })
        .collect()
}

/// Parses a label column that always holds a region.
fn analytic_regions(
    path: &Path,
    column: &'static str,
    labels: &[String],
) -> Result<Vec<Region>, SweepError> {
    regions(path, column, labels)?
        .into_iter()
        .zip(labels)
        .map(|(r, l)| {
            r.ok_or_else(|| SweepError::Label {
                path: path.to_path_buf(),
                column,
                value: l.clone(),
            })
        })
        .collect()
}

/// The fields of [`MAP`] called `names` (what a reader needs of the file).
fn map_fields(names: &[&str]) -> Vec<landshark_store::Field> {
    MAP.fields()
        .into_iter()
        .filter(|f| names.contains(&f.name))
        .collect()
}

/// Reads `map.parquet`.
pub fn read_map(path: &Path) -> Result<MapTable, SweepError> {
    let fields = map_fields(&[
        "mass_ratio",
        "length_ratio",
        "region_empirical",
        "region_analytic",
        "region_analytic_in_range",
        "agree",
        "mean_net_dx",
    ]);
    let mut t = read_table(path, &fields)?;
    let mut take = |name: &str| {
        t.columns
            .iter_mut()
            .find(|c| c.name == name)
            .map(|c| std::mem::replace(&mut c.values, Values::Bool(Vec::new())))
    };
    let (
        Some(Values::F64(mass_ratio)),
        Some(Values::F64(length_ratio)),
        Some(Values::Str(empirical)),
        Some(Values::Str(analytic)),
        Some(Values::Str(in_range)),
        Some(Values::Bool(agree)),
        Some(Values::OptF64(mean_net_dx)),
    ) = (
        take("mass_ratio"),
        take("length_ratio"),
        take("region_empirical"),
        take("region_analytic"),
        take("region_analytic_in_range"),
        take("agree"),
        take("mean_net_dx"),
    )
    else {
        return Err(SweepError::Store(landshark_store::StoreError::Schema {
            path: path.to_path_buf(),
            message: "its columns do not have the types of map.parquet".into(),
        }));
    };
    Ok(MapTable {
        region_empirical: regions(path, "region_empirical", &empirical)?,
        region_analytic: analytic_regions(path, "region_analytic", &analytic)?,
        region_analytic_in_range: analytic_regions(path, "region_analytic_in_range", &in_range)?,
        mass_ratio,
        length_ratio,
        agree,
        mean_net_dx,
        metadata: std::mem::take(&mut t.metadata),
    })
}

/// The map reduced to at most `max_bins` x `max_bins` cells for drawing,
/// read one row group at a time: memory is bounded whatever the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct MapRaster {
    /// Bin centres (geometric means of the grid values in each bin).
    pub mass_ratio: Vec<f64>,
    /// L2/L1 bin centres.
    pub length_ratio: Vec<f64>,
    /// Row-major over (mass bin, length bin).
    pub cells: Vec<RasterCell>,
    /// Grid points whose empirical region agrees with the analytic one.
    pub agree: u64,
    /// Grid points read.
    pub points: u64,
    /// The spec the map was made from (its footer's `landshark.spec`).
    pub spec: SweepSpec,
}

/// One drawn cell: the most common empirical region of its grid points.
#[derive(Debug, Clone, PartialEq)]
pub struct RasterCell {
    /// `None`: undetermined (no cell of its grid points succeeded).
    pub region: Option<Region>,
    /// False when any of its grid points disagrees.
    pub agree: bool,
    /// Mean net distance of the centre of mass from its start, over its
    /// grid points (m).
    pub mean_net_distance: Option<f64>,
}

/// The regions a raster cell can show, in tie-breaking order.
const LABELS: [Option<Region>; 6] = [
    Some(Region::Increasing),
    Some(Region::Decreasing),
    Some(Region::GaitDependentPlus),
    Some(Region::GaitDependentMinus),
    Some(Region::Neutral),
    None,
];

/// Bins a grid axis of `n` values into at most `max` bins.
fn bin_of(i: usize, n: usize, max: usize) -> usize {
    if n <= max {
        i
    } else {
        i * max / n
    }
}

/// The spec a results file was made from, out of its footer's metadata.
pub(crate) fn spec_in(
    path: &Path,
    meta: &std::collections::BTreeMap<String, String>,
) -> Result<SweepSpec, SweepError> {
    let text = meta
        .get("landshark.spec")
        .ok_or_else(|| SweepError::NoSpec {
            path: path.to_path_buf(),
        })?;
    Ok(SweepSpec::parse(text)?)
}

/// A sweep's (mass, length) grid reduced to at most `max` bins per axis:
/// what the map rasters share.
struct Bins {
    /// Grid values of each axis.
    n_m: usize,
    n_l: usize,
    max: usize,
    /// Bin centres, geometric means of each bin's grid values.
    mass_ratio: Vec<f64>,
    length_ratio: Vec<f64>,
}

impl Bins {
    fn new(spec: &SweepSpec, max: usize) -> Self {
        let (mv, lv) = (spec.mass_ratio.values(), spec.length_ratio.values());
        let centres = |v: &[f64]| -> Vec<f64> {
            let nb = v.len().min(max);
            let mut sum = vec![0.0; nb];
            let mut count = vec![0usize; nb];
            for (i, x) in v.iter().enumerate() {
                let b = bin_of(i, v.len(), max);
                sum[b] += x.ln();
                count[b] += 1;
            }
            sum.iter()
                .zip(&count)
                .map(|(s, c)| (s / *c as f64).exp())
                .collect()
        };
        Bins {
            n_m: mv.len(),
            n_l: lv.len(),
            max,
            mass_ratio: centres(&mv),
            length_ratio: centres(&lv),
        }
    }

    /// Raster cells, row-major over (mass bin, length bin).
    fn len(&self) -> usize {
        self.mass_ratio.len() * self.length_ratio.len()
    }

    /// The raster cell of grid point `point` (row-major over the grid).
    fn of(&self, point: usize) -> usize {
        let (i, j) = (point / self.n_l, point % self.n_l);
        bin_of(i, self.n_m, self.max) * self.length_ratio.len() + bin_of(j, self.n_l, self.max)
    }
}

/// Reads `map.parquet` into a raster of at most `max_bins` per axis.
pub fn raster_map(path: &Path, max_bins: usize) -> Result<MapRaster, crate::SweepError> {
    let meta = landshark_store::read_metadata(path)?;
    let spec = spec_in(path, &meta)?;
    let bins = Bins::new(&spec, max_bins);
    let mut counts = vec![[0u32; 6]; bins.len()];
    let mut agree_all = vec![true; bins.len()];
    let mut dx = vec![(0.0f64, 0u32); bins.len()];
    let (mut agree, mut points) = (0u64, 0u64);
    let fields = map_fields(&["point", "region_empirical", "agree", "mean_net_distance"]);
    landshark_store::for_each_row_group(path, &fields, |t| {
        let (
            Some(Values::I64(p)),
            Some(Values::Str(r)),
            Some(Values::Bool(a)),
            Some(Values::OptF64(d)),
        ) = (
            t.column("point"),
            t.column("region_empirical"),
            t.column("agree"),
            t.column("mean_net_distance"),
        )
        else {
            unreachable!("checked by for_each_row_group")
        };
        for k in 0..p.len() {
            let b = bins.of(p[k] as usize);
            let region = parse_region(&r[k]).map_err(|_| landshark_store::StoreError::Schema {
                path: path.to_path_buf(),
                message: format!(
                    "column `region_empirical` holds \"{}\", which is not a region label",
                    r[k]
                ),
            })?;
            let label = LABELS.iter().position(|l| *l == region).unwrap_or(5);
            counts[b][label] += 1;
            agree_all[b] &= a[k];
            if let Some(v) = d[k] {
                dx[b].0 += v;
                dx[b].1 += 1;
            }
            agree += a[k] as u64;
            points += 1;
        }
        Ok(())
    })?;
    let cells = (0..bins.len())
        .map(|b| {
            let best = (0..6)
                .max_by_key(|&l| (counts[b][l], std::cmp::Reverse(l)))
                .unwrap_or(5);
            RasterCell {
                region: LABELS[best],
                agree: agree_all[b],
                mean_net_distance: (dx[b].1 > 0).then(|| dx[b].0 / dx[b].1 as f64),
            }
        })
        .collect();
    Ok(MapRaster {
        mass_ratio: bins.mass_ratio,
        length_ratio: bins.length_ratio,
        cells,
        agree,
        points,
        spec,
    })
}

/// A short name of each slip setting of `settings`: the model, then the
/// keys whose values differ between the settings (all of them for a single
/// setting), e.g. `pacejka, ice` or `linear, a = 0.001 rad/N`.
pub fn slip_labels(settings: &[SlipSetting]) -> Vec<String> {
    let keys = |s: &SlipSetting| -> Vec<(&'static str, String)> {
        let mut out = Vec::new();
        match s.law {
            SlipLaw::Linear { a, v_eps } | SlipLaw::LinearDirectional { a, v_eps } => {
                if a[0] == a[1] {
                    out.push(("a", format!("a = {} rad/N", a[0])));
                } else {
                    out.push(("a", format!("a1 = {}, a2 = {} rad/N", a[0], a[1])));
                }
                out.push(("v_eps", format!("v_eps = {v_eps} m/s")));
            }
            SlipLaw::Pacejka { tyre, g, v_eps } => {
                match s.surface {
                    Some(p) => out.push(("surface", p.as_str().to_string())),
                    None => out.push((
                        "surface",
                        format!(
                            "B, C, D, E = {}, {}, {}, {}",
                            tyre.b, tyre.c, tyre.d, tyre.e
                        ),
                    )),
                }
                out.push(("g", format!("g = {g} m/s^2")));
                out.push(("v_eps", format!("v_eps = {v_eps} m/s")));
            }
        }
        out
    };
    let all: Vec<Vec<(&'static str, String)>> = settings.iter().map(keys).collect();
    settings
        .iter()
        .zip(&all)
        .map(|(s, mine)| {
            let mut parts = vec![s.law.name().to_string()];
            for (k, text) in mine {
                let varies = all
                    .iter()
                    .any(|o| o.iter().find(|(k2, _)| k2 == k).map(|(_, t)| t) != Some(text));
                // A single setting: say what it is (without the defaults
                // nobody changes, g and v_eps).
                let single = settings.len() == 1 && (*k == "a" || *k == "surface");
                if varies || single {
                    parts.push(text.clone());
                }
            }
            parts.join(", ")
        })
        .collect()
}

/// One slip setting of a slip sweep's map, drawn: where the ideal
/// partition still predicts the sign of the net momentum change.
#[derive(Debug, Clone, PartialEq)]
pub struct SlipPanel {
    /// What the setting is ([`slip_labels`]).
    pub label: String,
    /// Grid points of this setting read.
    pub points: u64,
    /// Grid points where `ideal_predicts_sign` holds.
    pub holds: u64,
    /// Row-major over (mass bin, length bin): `Some(true)` where it holds
    /// at every grid point of the bin, `Some(false)` where it fails at one,
    /// `None` where no cell of the bin succeeded.
    pub cells: Vec<Option<bool>>,
}

/// A slip sweep's map reduced for drawing: one panel per slip setting.
#[derive(Debug, Clone, PartialEq)]
pub struct SlipRaster {
    /// M2/M1 bin centres.
    pub mass_ratio: Vec<f64>,
    /// L2/L1 bin centres.
    pub length_ratio: Vec<f64>,
    /// One per slip setting, in setting order.
    pub panels: Vec<SlipPanel>,
    /// The spec the map was made from.
    pub spec: SweepSpec,
}

/// Reads the `map.parquet` of a sweep with `[slip]` into one raster per
/// slip setting of at most `max_bins` per axis, one row group at a time;
/// `Ok(None)` for an ideal sweep.
pub fn raster_slip_map(path: &Path, max_bins: usize) -> Result<Option<SlipRaster>, SweepError> {
    let meta = landshark_store::read_metadata(path)?;
    let spec = spec_in(path, &meta)?;
    let Some(slip) = &spec.slip else {
        return Ok(None);
    };
    let labels = slip_labels(&slip.settings);
    let bins = Bins::new(&spec, max_bins);
    let mut panels: Vec<SlipPanel> = labels
        .into_iter()
        .map(|label| SlipPanel {
            label,
            points: 0,
            holds: 0,
            cells: vec![None; bins.len()],
        })
        .collect();
    let fields: Vec<landshark_store::Field> = MAP_SLIP
        .fields()
        .into_iter()
        .filter(|f| ["point", "slip", "cells_ok", "ideal_predicts_sign"].contains(&f.name))
        .collect();
    landshark_store::for_each_row_group(path, &fields, |t| {
        let (
            Some(Values::I64(p)),
            Some(Values::I64(s)),
            Some(Values::I64(ok)),
            Some(Values::Bool(h)),
        ) = (
            t.column("point"),
            t.column("slip"),
            t.column("cells_ok"),
            t.column("ideal_predicts_sign"),
        )
        else {
            unreachable!("checked by for_each_row_group")
        };
        for k in 0..p.len() {
            let point = p[k] as usize;
            let Some(panel) = usize::try_from(s[k]).ok().and_then(|s| panels.get_mut(s)) else {
                return Err(landshark_store::StoreError::Schema {
                    path: path.to_path_buf(),
                    message: format!(
                        "column `slip` holds {}, which is not a setting of its spec",
                        s[k]
                    ),
                });
            };
            let b = bins.of(point);
            panel.points += 1;
            panel.holds += u64::from(h[k]);
            if ok[k] > 0 {
                panel.cells[b] = Some(panel.cells[b].unwrap_or(true) && h[k]);
            }
        }
        Ok(())
    })?;
    Ok(Some(SlipRaster {
        mass_ratio: bins.mass_ratio,
        length_ratio: bins.length_ratio,
        panels,
        spec,
    }))
}
