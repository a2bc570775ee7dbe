//! From the cells of one grid point to one row of the map.
//!
//! **Empirical region.** The region labels say what sign `rho_dot` has near
//! `phi = 0` and near `|phi| = pi/2`. Over the gait family, the smallest and
//! the largest `|phi|` at which `rho_dot` was significantly non-zero (see
//! [`crate::cell`] for the noise floor) are found; the signs of `rho_dot`
//! there are the empirical "low" and "high" signs, and
//! [`Region::from_end_signs`] turns them into a label, exactly as the
//! analytic classification does with the signs of `G` at the ends of the
//! range. No significant sample at all gives `neutral`; no successful cell
//! gives `undetermined`.
//!
//! **Analytic region in range.** The family reaches `|phi|` in
//! `[lo, hi]` (from the gait parameters); `region_analytic_in_range` is the
//! analytic label for that range. A family whose largest amplitude stays
//! below pi/2 sees the sign near `|phi| = hi`, so near `L2 = L1` its
//! boundary is the curve `G(hi) = 0`, not the line: that is what `agree`
//! compares against.

use landshark_dynamics::{Partition, Region};

use crate::cell::CellResult;
use crate::grid::{GaitParams, Grid};
use crate::spec::SlipSetting;

/// Dead band of the sign of a net momentum change, relative to `K0 (a
/// omega)^2 t_end` (the largest change `rho_dot`'s natural scale could
/// build over the run): a change smaller than this counts as zero. It is
/// far above the integration error (rtol ~1e-8 of the same scale) and far
/// below the changes of the runs away from a critical amplitude.
pub const DELTA_RHO_FLOOR: f64 = 1e-6;

/// What the ideal partition predicts for one cell's run under slip: the
/// ideal model's net change of the scaled momentum over the cell's gait and
/// duration, `int_0^t_end K(phi) phi_dot^2 dt` (exact for the ideal
/// constraints, where `rho_dot = K(phi) phi_dot^2` whatever rho; computed by
/// quadrature, [`Partition::rho_change`], not by simulation). Its sign is
/// `+` in the increasing region and `-` in the decreasing one whatever the
/// gait (Lemmas 1-2); in the gait-dependent regions it is the sign the
/// critical amplitude assigns (for whole cycles about `phi = 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdealReference {
    /// The ideal net change of rho over the run (kg m/s).
    pub delta_rho: f64,
    /// The dead band of the signs: [`DELTA_RHO_FLOOR`] `K0 (a omega)^2
    /// t_end` (kg m/s).
    pub floor: f64,
}

impl IdealReference {
    /// The prediction for a run of `gait` over `[0, t_end]` at the grid
    /// point analysed by `point`.
    pub fn new(point: &Partition, gait: &GaitParams, t_end: f64) -> Self {
        Self {
            delta_rho: point.rho_change(&gait.waveform(), 0.0, t_end),
            floor: DELTA_RHO_FLOOR * point.rho_dot_scale(gait.amplitude, gait.omega) * t_end,
        }
    }

    /// The sign of a net change of rho, zero within the dead band.
    pub fn sign_of(&self, delta_rho: f64) -> i8 {
        if delta_rho > self.floor {
            1
        } else if delta_rho < -self.floor {
            -1
        } else {
            0
        }
    }

    /// The predicted sign.
    pub fn sign(&self) -> i8 {
        self.sign_of(self.delta_rho)
    }
}

/// A cell's measured sign of the net change of rho and the predicted one;
/// `None` without slip or when the cell failed.
pub fn sign_pair(c: &CellResult) -> Option<(i8, i8)> {
    let r = c.ideal?;
    let m = c.outcome.as_ref().ok()?;
    Some((r.sign_of(m.delta_rho), r.sign()))
}

/// One row of the map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapRow {
    /// Grid point number.
    pub point: usize,
    /// M2/M1.
    pub mass_ratio: f64,
    /// L2/L1.
    pub length_ratio: f64,
    /// The paper's Lambda; `None` when M1 = M2.
    pub lambda: Option<f64>,
    /// Region by Lemmas 1-3.
    pub region_analytic: Region,
    /// Region by Lemmas 1-3 for the `|phi|` range the family reaches.
    pub region_analytic_in_range: Region,
    /// `None` when no cell succeeded.
    pub region_empirical: Option<Region>,
    /// `region_empirical == Some(region_analytic_in_range)`.
    pub agree: bool,
    /// The MTI angle (rad), when `-1 < Lambda < 1`.
    pub mti_angle: Option<f64>,
    /// The critical amplitude (rad), where there is one.
    pub critical_amplitude: Option<f64>,
    /// The critical amplitude exists and the family reaches it.
    pub critical_amplitude_in_family: bool,
    /// Smallest `|phi|` the family reaches (rad).
    pub phi_abs_min: f64,
    /// Largest `|phi|` the family reaches (rad).
    pub phi_abs_max: f64,
    /// Sign of `rho_dot` at the smallest significant `|phi|` over the cells (0: none).
    pub rho_dot_sign_low: i8,
    /// Sign of `rho_dot` at the largest significant `|phi|` over the cells (0: none).
    pub rho_dot_sign_high: i8,
    /// Mean net x displacement of the successful cells (m).
    pub mean_net_dx: Option<f64>,
    /// Mean net distance of the successful cells (m).
    pub mean_net_distance: Option<f64>,
    /// Mean `delta_rho` of the successful cells (kg m/s).
    pub mean_delta_rho: Option<f64>,
    /// Cells that succeeded.
    pub cells_ok: u64,
    /// Cells that failed.
    pub cells_failed: u64,
    /// The slip setting of the row; `None` for the ideal constraints.
    pub slip: Option<SlipSetting>,
    /// With slip: successful cells whose net change of rho has the sign
    /// the ideal partition predicts ([`IdealReference`]).
    pub cells_sign_preserved: u64,
}

/// Aggregates the cells of map row `point` (a grid point without slip, a
/// grid point and a slip setting with), whose analysis is `part` (from
/// [`Grid::partition`]).
pub fn classify_point(grid: &Grid, point: usize, part: &Partition, cells: &[CellResult]) -> MapRow {
    let (mass_ratio, length_ratio) = grid.point(point);
    let row = point;
    let point = grid.row(row).0;
    let (phi_lo, phi_hi) = grid.phi_range();
    let ok: Vec<_> = cells
        .iter()
        .filter_map(|c| c.outcome.as_ref().ok())
        .collect();
    let mut low: Option<(f64, i8)> = None;
    let mut high: Option<(f64, i8)> = None;
    for m in &ok {
        if let Some(l) = m.low {
            if low.is_none_or(|b| l.0 < b.0) {
                low = Some(l);
            }
        }
        if let Some(h) = m.high {
            if high.is_none_or(|b| h.0 > b.0) {
                high = Some(h);
            }
        }
    }
    let rho_dot_sign_low = low.map_or(0, |l| l.1);
    let rho_dot_sign_high = high.map_or(0, |h| h.1);
    let region_empirical =
        (!ok.is_empty()).then(|| Region::from_end_signs(rho_dot_sign_low, rho_dot_sign_high));
    let region_analytic_in_range = part.region_in_range(phi_lo, phi_hi);
    let mean = |f: &dyn Fn(&&crate::cell::CellMeasures) -> f64| {
        (!ok.is_empty()).then(|| ok.iter().map(f).sum::<f64>() / ok.len() as f64)
    };
    let critical_amplitude = part.critical_amplitude();
    MapRow {
        point,
        mass_ratio,
        length_ratio,
        lambda: part.lambda(),
        region_analytic: part.region(),
        region_analytic_in_range,
        region_empirical,
        agree: region_empirical == Some(region_analytic_in_range),
        mti_angle: part.mti_angle(),
        critical_amplitude,
        critical_amplitude_in_family: critical_amplitude.is_some_and(|a| a <= grid.max_amplitude()),
        phi_abs_min: phi_lo,
        phi_abs_max: phi_hi,
        rho_dot_sign_low,
        rho_dot_sign_high,
        mean_net_dx: mean(&|m| m.net_dx),
        mean_net_distance: mean(&|m| m.net_distance),
        mean_delta_rho: mean(&|m| m.delta_rho),
        cells_ok: ok.len() as u64,
        cells_failed: (cells.len() - ok.len()) as u64,
        slip: grid.row(row).1,
        cells_sign_preserved: cells
            .iter()
            .filter_map(sign_pair)
            .filter(|(m, p)| m == p)
            .count() as u64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::simulate_cell;
    use crate::spec::SweepSpec;

    #[test]
    fn the_ideal_prediction_is_what_the_ideal_model_does() {
        // The quadrature of K(phi) phi_dot^2 against the full model's
        // simulated delta_rho, over gaits with offsets, phases and a
        // fraction of a cycle, in every region.
        let s = SweepSpec::parse(
            r#"
name = "t"
[grid]
mass_ratio = { values = [0.48, 1.0, 2.1] }
length_ratio = { values = [0.5, 2.0] }
[gait]
amplitude = [0.3, 1.2]
omega = [2.0, 3.0]
phase = [0.0, 0.9]
offset = [0.0, 0.2]
cycles = 1.3
"#,
        )
        .unwrap();
        let g = Grid::new(&s);
        for c in 0..g.cells() {
            let p = g.cell(c);
            let part = g.partition(p.row).unwrap();
            let r = simulate_cell(&s, &part, p);
            assert!(r.ideal.is_none(), "no prediction columns without slip");
            let want = IdealReference::new(&part, &p.gait, r.t_end);
            let got = r.outcome.unwrap().delta_rho;
            let scale = want.floor / DELTA_RHO_FLOOR;
            assert!(
                (got - want.delta_rho).abs() < 1e-6 * scale,
                "cell {c}: simulated {got}, predicted {}",
                want.delta_rho
            );
            assert_eq!(want.sign_of(got), want.sign(), "cell {c}");
        }
    }
}
