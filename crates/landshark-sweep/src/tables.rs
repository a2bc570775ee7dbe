//! The columns of `cells.parquet` and `map.parquet`, and conversions.

use std::path::Path;

use landshark_dynamics::{Partition, Region, Robot};
use landshark_store::{read_table, ColumnKind as K, Field, StoreError, Table, Values};

use crate::cell::CellResult;
use crate::classify::{MapRow, UNDETERMINED};

/// Columns of `cells.parquet`, one row per grid point x gait.
pub const CELL_FIELDS: [Field; 29] = [
    Field::new("cell", K::I64),
    Field::new("point", K::I64),
    Field::new("mass_ratio", K::F64),
    Field::new("length_ratio", K::F64),
    Field::new("amplitude", K::F64),
    Field::new("omega", K::F64),
    Field::new("phase", K::F64),
    Field::new("offset", K::F64),
    Field::new("t_end", K::F64),
    Field::new("rho_dot_min", K::OptF64),
    Field::new("rho_dot_max", K::OptF64),
    Field::new("frac_rho_dot_positive", K::OptF64),
    Field::new("frac_rho_dot_negative", K::OptF64),
    Field::new("rho_dot_floor", K::OptF64),
    Field::new("rho_dot_sign_low", K::OptI64),
    Field::new("phi_abs_low", K::OptF64),
    Field::new("rho_dot_sign_high", K::OptI64),
    Field::new("phi_abs_high", K::OptF64),
    Field::new("delta_rho", K::OptF64),
    Field::new("net_dx", K::OptF64),
    Field::new("net_dy", K::OptF64),
    Field::new("net_dtheta", K::OptF64),
    Field::new("net_distance", K::OptF64),
    Field::new("final_speed", K::OptF64),
    Field::new("steps", K::OptI64),
    Field::new("region_analytic", K::Str),
    Field::new("region_analytic_in_range", K::Str),
    Field::new("lambda", K::OptF64),
    Field::new("status", K::Str),
];

/// Columns of `map.parquet`, one row per grid point.
pub const MAP_FIELDS: [Field; 21] = [
    Field::new("point", K::I64),
    Field::new("mass_ratio", K::F64),
    Field::new("length_ratio", K::F64),
    Field::new("lambda", K::OptF64),
    Field::new("region_analytic", K::Str),
    Field::new("region_analytic_in_range", K::Str),
    Field::new("region_empirical", K::Str),
    Field::new("agree", K::Bool),
    Field::new("mti_angle", K::OptF64),
    Field::new("critical_amplitude", K::OptF64),
    Field::new("phi_abs_min", K::F64),
    Field::new("phi_abs_max", K::F64),
    Field::new("rho_dot_sign_low", K::I64),
    Field::new("rho_dot_sign_high", K::I64),
    Field::new("mean_net_dx", K::OptF64),
    Field::new("mean_net_distance", K::OptF64),
    Field::new("mean_delta_rho", K::OptF64),
    Field::new("cells_ok", K::I64),
    Field::new("cells_failed", K::I64),
    Field::new("analytic_lemma", K::Str),
    Field::new("critical_amplitude_in_family", K::Bool),
];

/// What the columns mean, for the footer.
pub const CELLS_DESCRIPTION: &str = "One row per grid point x gait. rho_dot_* are sampled along the trajectory \
(from full-model states and accelerations when model = full); a sample is positive or negative only beyond \
rho_dot_floor. rho_dot_sign_low/high: sign of rho_dot at the smallest/largest |phi| where it is significant \
(phi_abs_low/high). net_*: change of x, y, theta over the cell; final_speed: centre-of-mass speed at t_end. \
region_analytic: the label of the grid point; region_analytic_in_range: the label for this gait's |phi| range. \
status: ok or the failure reason.";

pub const MAP_DESCRIPTION: &str = "One row per grid point (M2/M1, L2/L1). region_empirical is classified from \
the simulated signs of rho_dot across the gait family (rho_dot_sign_low at the smallest significant |phi|, rho_dot_sign_high \
at the largest); region_analytic_in_range is Lemmas 1-3 restricted to the |phi| range [phi_abs_min, \
phi_abs_max] the family reaches; agree compares the two. critical_amplitude: amplitude of a sin(wt) at which \
the net change of rho per cycle changes sign.";

fn lemma(region: Region) -> &'static str {
    match region {
        Region::Increasing => "lemma1",
        Region::Decreasing => "lemma2",
        Region::GaitDependentPlus | Region::GaitDependentMinus => "lemma3",
        Region::Neutral => "none",
    }
}

/// Cells as columns, in [`CELL_FIELDS`] order.
pub fn cell_columns(cells: &[CellResult]) -> Vec<Values> {
    let m = |f: &dyn Fn(&crate::cell::CellMeasures) -> f64| {
        Values::OptF64(
            cells
                .iter()
                .map(|c| c.outcome.as_ref().ok().map(f))
                .collect(),
        )
    };
    let mi = |f: &dyn Fn(&crate::cell::CellMeasures) -> Option<i64>| {
        Values::OptI64(
            cells
                .iter()
                .map(|c| c.outcome.as_ref().ok().and_then(f))
                .collect(),
        )
    };
    let p = |f: &dyn Fn(&CellResult) -> f64| Values::F64(cells.iter().map(f).collect());
    let labels: Vec<(String, String, Option<f64>)> = cells
        .iter()
        .map(|c| {
            let robot =
                Robot::paper(c.params.mass_ratio, c.params.length_ratio).expect("validated");
            let part = Partition::new(&robot);
            let s = c.params.gait.waveform();
            (
                part.region().label().to_string(),
                part.region_in_range(s.min_abs_phi(), s.max_abs_phi())
                    .label()
                    .to_string(),
                part.lambda(),
            )
        })
        .collect();
    vec![
        Values::I64(cells.iter().map(|c| c.params.index as i64).collect()),
        Values::I64(cells.iter().map(|c| c.params.point as i64).collect()),
        p(&|c| c.params.mass_ratio),
        p(&|c| c.params.length_ratio),
        p(&|c| c.params.gait.amplitude),
        p(&|c| c.params.gait.omega),
        p(&|c| c.params.gait.phase),
        p(&|c| c.params.gait.offset),
        p(&|c| c.t_end),
        m(&|x| x.rho_dot_min),
        m(&|x| x.rho_dot_max),
        m(&|x| x.frac_rho_dot_positive),
        m(&|x| x.frac_rho_dot_negative),
        m(&|x| x.rho_dot_floor),
        mi(&|x| x.low.map(|l| l.1 as i64)),
        Values::OptF64(
            cells
                .iter()
                .map(|c| c.outcome.as_ref().ok().and_then(|x| x.low.map(|l| l.0)))
                .collect(),
        ),
        mi(&|x| x.high.map(|h| h.1 as i64)),
        Values::OptF64(
            cells
                .iter()
                .map(|c| c.outcome.as_ref().ok().and_then(|x| x.high.map(|h| h.0)))
                .collect(),
        ),
        m(&|x| x.delta_rho),
        m(&|x| x.net_dx),
        m(&|x| x.net_dy),
        m(&|x| x.net_dtheta),
        m(&|x| x.net_distance),
        m(&|x| x.final_speed),
        mi(&|x| Some(x.steps as i64)),
        Values::Str(labels.iter().map(|l| l.0.clone()).collect()),
        Values::Str(labels.iter().map(|l| l.1.clone()).collect()),
        Values::OptF64(labels.iter().map(|l| l.2).collect()),
        Values::Str(
            cells
                .iter()
                .map(|c| match &c.outcome {
                    Ok(_) => "ok".to_string(),
                    Err(e) => e.clone(),
                })
                .collect(),
        ),
    ]
}

/// Map rows as columns, in [`MAP_FIELDS`] order.
pub fn map_columns(rows: &[MapRow], max_amplitude: f64) -> Vec<Values> {
    let f = |g: &dyn Fn(&MapRow) -> f64| Values::F64(rows.iter().map(g).collect());
    let o = |g: &dyn Fn(&MapRow) -> Option<f64>| Values::OptF64(rows.iter().map(g).collect());
    let s = |g: &dyn Fn(&MapRow) -> String| Values::Str(rows.iter().map(g).collect());
    let i = |g: &dyn Fn(&MapRow) -> i64| Values::I64(rows.iter().map(g).collect());
    vec![
        i(&|r| r.point as i64),
        f(&|r| r.mass_ratio),
        f(&|r| r.length_ratio),
        o(&|r| r.lambda),
        s(&|r| r.region_analytic.label().into()),
        s(&|r| r.region_analytic_in_range.label().into()),
        s(&|r| {
            r.region_empirical
                .map_or(UNDETERMINED.into(), |x| x.label().into())
        }),
        Values::Bool(rows.iter().map(|r| r.agree).collect()),
        o(&|r| r.mti_angle),
        o(&|r| r.critical_amplitude),
        f(&|r| r.phi_abs_min),
        f(&|r| r.phi_abs_max),
        i(&|r| r.rho_dot_sign_low as i64),
        i(&|r| r.rho_dot_sign_high as i64),
        o(&|r| r.mean_net_dx),
        o(&|r| r.mean_net_distance),
        o(&|r| r.mean_delta_rho),
        i(&|r| r.cells_ok as i64),
        i(&|r| r.cells_failed as i64),
        s(&|r| lemma(r.region_analytic).into()),
        Values::Bool(
            rows.iter()
                .map(|r| r.critical_amplitude.is_some_and(|a| a <= max_amplitude))
                .collect(),
        ),
    ]
}

/// A map read back, for plotting and comparisons.
#[derive(Debug, Clone, PartialEq)]
pub struct MapTable {
    pub mass_ratio: Vec<f64>,
    pub length_ratio: Vec<f64>,
    pub region_empirical: Vec<String>,
    pub region_analytic: Vec<String>,
    pub region_analytic_in_range: Vec<String>,
    pub agree: Vec<bool>,
    pub mean_net_dx: Vec<Option<f64>>,
    pub metadata: std::collections::BTreeMap<String, String>,
}

/// Reads `map.parquet`.
pub fn read_map(path: &Path) -> Result<MapTable, StoreError> {
    let t: Table = read_table(path, &MAP_FIELDS)?;
    let strs = |n: &str| t.strs(n).expect("checked").to_vec();
    Ok(MapTable {
        mass_ratio: t.f64s("mass_ratio").expect("checked").to_vec(),
        length_ratio: t.f64s("length_ratio").expect("checked").to_vec(),
        region_empirical: strs("region_empirical"),
        region_analytic: strs("region_analytic"),
        region_analytic_in_range: strs("region_analytic_in_range"),
        agree: match t.column("agree") {
            Some(Values::Bool(v)) => v.clone(),
            _ => unreachable!("checked by read_table"),
        },
        mean_net_dx: match t.column("mean_net_dx") {
            Some(Values::OptF64(v)) => v.clone(),
            _ => unreachable!("checked by read_table"),
        },
        metadata: t.metadata.clone(),
    })
}

/// The map reduced to at most `max_bins` x `max_bins` cells for drawing,
/// read one row group at a time: memory is bounded whatever the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct MapRaster {
    /// Bin centres (geometric means of the grid values in each bin).
    pub mass_ratio: Vec<f64>,
    pub length_ratio: Vec<f64>,
    /// Row-major over (mass bin, length bin).
    pub cells: Vec<RasterCell>,
    /// Grid points whose empirical region agrees with the analytic one.
    pub agree: u64,
    pub points: u64,
    pub metadata: std::collections::BTreeMap<String, String>,
}

/// One drawn cell: the most common empirical region of its grid points.
#[derive(Debug, Clone, PartialEq)]
pub struct RasterCell {
    pub region: String,
    /// False when any of its grid points disagrees.
    pub agree: bool,
    pub mean_net_dx: Option<f64>,
}

const LABELS: [&str; 6] = [
    "increasing",
    "decreasing",
    "gait_dependent_plus",
    "gait_dependent_minus",
    "neutral",
    UNDETERMINED,
];

/// Bins a grid axis of `n` values into at most `max` bins.
fn bin_of(i: usize, n: usize, max: usize) -> usize {
    if n <= max {
        i
    } else {
        i * max / n
    }
}

/// Reads `map.parquet` into a raster of at most `max_bins` per axis.
pub fn raster_map(path: &Path, max_bins: usize) -> Result<MapRaster, crate::SweepError> {
    let meta = landshark_store::read_metadata(path)?;
    let spec = meta.get("landshark.spec").ok_or_else(|| {
        crate::SweepError::Merge(format!("{} carries no sweep spec", path.display()))
    })?;
    let spec = crate::SweepSpec::parse(spec)?;
    let (mv, lv) = (spec.mass_ratio.values(), spec.length_ratio.values());
    let (nb_m, nb_l) = (mv.len().min(max_bins), lv.len().min(max_bins));
    let centres = |v: &[f64], nb: usize| -> Vec<f64> {
        let mut sum = vec![0.0; nb];
        let mut count = vec![0usize; nb];
        for (i, x) in v.iter().enumerate() {
            let b = bin_of(i, v.len(), max_bins);
            sum[b] += x.ln();
            count[b] += 1;
        }
        sum.iter()
            .zip(&count)
            .map(|(s, c)| (s / *c as f64).exp())
            .collect()
    };
    let mut counts = vec![[0u32; 6]; nb_m * nb_l];
    let mut agree_all = vec![true; nb_m * nb_l];
    let mut dx = vec![(0.0f64, 0u32); nb_m * nb_l];
    let (mut agree, mut points) = (0u64, 0u64);
    let fields = [
        landshark_store::Field::new("point", K::I64),
        landshark_store::Field::new("region_empirical", K::Str),
        landshark_store::Field::new("agree", K::Bool),
        landshark_store::Field::new("mean_net_dx", K::OptF64),
    ];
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
            t.column("mean_net_dx"),
        )
        else {
            unreachable!("checked by for_each_row_group")
        };
        for k in 0..p.len() {
            let point = p[k] as usize;
            let (i, j) = (point / lv.len(), point % lv.len());
            let b = bin_of(i, mv.len(), max_bins) * nb_l + bin_of(j, lv.len(), max_bins);
            let label = LABELS.iter().position(|l| *l == r[k]).unwrap_or(5);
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
    let cells = (0..nb_m * nb_l)
        .map(|b| {
            let best = (0..6)
                .max_by_key(|&l| (counts[b][l], std::cmp::Reverse(l)))
                .unwrap_or(5);
            RasterCell {
                region: LABELS[best].to_string(),
                agree: agree_all[b],
                mean_net_dx: (dx[b].1 > 0).then(|| dx[b].0 / dx[b].1 as f64),
            }
        })
        .collect();
    Ok(MapRaster {
        mass_ratio: centres(&mv, nb_m),
        length_ratio: centres(&lv, nb_l),
        cells,
        agree,
        points,
        metadata: meta,
    })
}
