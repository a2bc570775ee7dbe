//! Sweeps with `[slip]` end to end: determinism, shards, failures, the
//! columns the cells record, and the physics of the answer (stiff tyres
//! tend to the ideal prediction, soft ones do not).

mod common;
use common::*;

use std::fs;
use std::path::Path;

use landshark_dynamics::SlipLaw;
use landshark_store::{read_table, Table, Values};
use landshark_sweep::engine::{NoProgress, CELLS_FILE, MAP_FILE};
use landshark_sweep::tables::{raster_slip_map, CELLS_SLIP, MAP_SLIP};
use landshark_sweep::{merge, run, Shard, SweepSpec};

/// Ice and snow tyres: about a millisecond per cell.
const SPEC: &str = r#"
name = "slip-test"
model = "full"
rtol = 1e-8
chunk_cells = 5
[grid]
mass_ratio = { logspace = [0.2, 5.0, 3] }
length_ratio = { values = [0.3, 1.6, 4.0] }
[gait]
amplitude = [0.6, 1.2]
omega = [2.0]
cycles = 1
[slip]
model = "pacejka"
surface = ["ice", "snow"]
"#;

fn spec(text: &str) -> SweepSpec {
    SweepSpec::parse(text).unwrap()
}

fn cells(dir: &Path) -> Table {
    read_table(&dir.join(CELLS_FILE), &CELLS_SLIP.fields()).unwrap()
}

fn map(dir: &Path) -> Table {
    read_table(&dir.join(MAP_FILE), &MAP_SLIP.fields()).unwrap()
}

fn i64s(t: &Table, name: &str) -> Vec<i64> {
    match t.column(name) {
        Some(Values::I64(v)) => v.clone(),
        other => panic!("{name}: {other:?}"),
    }
}

fn opt_i64s(t: &Table, name: &str) -> Vec<Option<i64>> {
    match t.column(name) {
        Some(Values::OptI64(v)) => v.clone(),
        other => panic!("{name}: {other:?}"),
    }
}

fn opt_f64s(t: &Table, name: &str) -> Vec<Option<f64>> {
    match t.column(name) {
        Some(Values::OptF64(v)) => v.clone(),
        other => panic!("{name}: {other:?}"),
    }
}

fn bools(t: &Table, name: &str) -> Vec<bool> {
    match t.column(name) {
        Some(Values::Bool(v)) => v.clone(),
        other => panic!("{name}: {other:?}"),
    }
}

#[test]
fn slip_sweep_same_bytes_whatever_the_thread_count() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let s = spec(SPEC);
    let out = with_threads(1, || {
        run(&s, &opts(a.path(), Shard::WHOLE), &NoProgress).unwrap()
    });
    with_threads(2, || {
        run(&s, &opts(b.path(), Shard::WHOLE), &NoProgress).unwrap()
    });
    // 9 points x 2 surfaces x 2 gaits, 2 map rows (4 cells) per chunk.
    assert_eq!(out.total_cells, 36);
    assert!(out.complete && out.computed_chunks == 9, "{out:?}");
    assert_eq!(bytes(a.path(), CELLS_FILE), bytes(b.path(), CELLS_FILE));
    assert_eq!(bytes(a.path(), MAP_FILE), bytes(b.path(), MAP_FILE));
}

#[test]
fn cells_and_map_rows_record_their_slip_settings() {
    let dir = tempfile::tempdir().unwrap();
    let s = spec(SPEC);
    run(&s, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap();
    let c = cells(dir.path());
    // cell = (point * slips + slip) * gaits + gait.
    let (point, slip) = (i64s(&c, "point"), i64s(&c, "slip"));
    let surface = c.strs("surface").unwrap();
    let d = opt_f64s(&c, "D");
    for k in 0..36 {
        assert_eq!(point[k], (k / 4) as i64);
        assert_eq!(slip[k], ((k / 2) % 2) as i64);
        let (name, peak) = if slip[k] == 0 {
            ("ice", 0.1)
        } else {
            ("snow", 0.3)
        };
        assert_eq!(surface[k], name);
        assert_eq!(d[k], Some(peak));
    }
    assert!(opt_f64s(&c, "a1").iter().all(Option::is_none));
    assert!(c.strs("slip_model").unwrap().iter().all(|m| m == "pacejka"));
    // The ideal prediction is the same for both surfaces of a point and
    // gait; the measured signs exist for every successful cell.
    let ideal = opt_f64s(&c, "delta_rho_ideal");
    for k in (0..36).step_by(4) {
        assert_eq!(ideal[k], ideal[k + 2]);
        assert_eq!(ideal[k + 1], ideal[k + 3]);
    }
    assert!(opt_i64s(&c, "delta_rho_sign").iter().all(Option::is_some));
    // Map rows: one per point and surface, and their counts are those of
    // their cells.
    let m = map(dir.path());
    assert_eq!(
        i64s(&m, "point"),
        (0..18).map(|u| u / 2).collect::<Vec<_>>()
    );
    assert_eq!(i64s(&m, "slip"), (0..18).map(|u| u % 2).collect::<Vec<_>>());
    let (ms, mi) = (
        opt_i64s(&c, "delta_rho_sign"),
        opt_i64s(&c, "delta_rho_sign_ideal"),
    );
    let kept = i64s(&m, "cells_sign_preserved");
    let holds = bools(&m, "ideal_predicts_sign");
    for u in 0..18 {
        let n = (2 * u..2 * u + 2).filter(|&k| ms[k] == mi[k]).count() as i64;
        assert_eq!(kept[u], n);
        assert_eq!(holds[u], n == 2);
    }
    // The drawn panels count the same rows.
    let r = raster_slip_map(&dir.path().join(MAP_FILE), 200)
        .unwrap()
        .unwrap();
    assert_eq!(r.panels.len(), 2);
    for (s, p) in r.panels.iter().enumerate() {
        assert_eq!(p.points, 9);
        let want = (0..9).filter(|&q| holds[2 * q + s]).count() as u64;
        assert_eq!(p.holds, want);
    }
    assert_eq!(r.panels[0].label, "pacejka, ice");
}

#[test]
fn slip_shards_merge_into_the_unsharded_bytes() {
    let s = spec(SPEC);
    let whole = tempfile::tempdir().unwrap();
    run(&s, &opts(whole.path(), Shard::WHOLE), &NoProgress).unwrap();
    // Shards of map rows (3), and of cells (more shards than the 18 map
    // rows: shards cut a grid point's slip settings apart).
    for count in [3, 25] {
        let dir = tempfile::tempdir().unwrap();
        for index in (0..count).rev() {
            let o = run(&s, &opts(dir.path(), Shard { index, count }), &NoProgress).unwrap();
            assert!(!o.complete);
        }
        assert!(merge(dir.path()).unwrap().complete);
        assert_eq!(
            bytes(whole.path(), CELLS_FILE),
            bytes(dir.path(), CELLS_FILE),
            "{count} shards"
        );
        assert_eq!(bytes(whole.path(), MAP_FILE), bytes(dir.path(), MAP_FILE));
    }
}

#[test]
fn failed_slip_cells_are_recorded_with_their_reason() {
    // Ice cells of these gaits take a few hundred steps, dry ones a few
    // thousand: a budget between fails the dry cells only, and the sweep
    // goes on.
    let text = SPEC
        .replace("chunk_cells = 5", "chunk_cells = 5\nmax_steps = 1200")
        .replace("[\"ice\", \"snow\"]", "[\"ice\", \"dry\"]");
    let s = spec(&text);
    let dir = tempfile::tempdir().unwrap();
    let out = run(&s, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap();
    assert!(out.complete);
    let c = cells(dir.path());
    let status = c.strs("status").unwrap();
    let slip = i64s(&c, "slip");
    let failed: Vec<usize> = (0..status.len()).filter(|&k| status[k] != "ok").collect();
    assert_eq!(failed.len(), out.failed_cells);
    assert!(!failed.is_empty() && failed.iter().all(|&k| slip[k] == 1));
    assert!(status[failed[0]].contains("1200"), "{}", status[failed[0]]);
    let (sign, ideal) = (
        opt_i64s(&c, "delta_rho_sign"),
        opt_i64s(&c, "delta_rho_sign_ideal"),
    );
    assert!(failed
        .iter()
        .all(|&k| sign[k].is_none() && ideal[k].is_some()));
    // Map rows count them; a row without a successful cell does not hold.
    let m = map(dir.path());
    let (ok, bad) = (i64s(&m, "cells_ok"), i64s(&m, "cells_failed"));
    let holds = bools(&m, "ideal_predicts_sign");
    assert_eq!(bad.iter().sum::<i64>() as usize, out.failed_cells);
    for u in 0..18 {
        assert_eq!(ok[u] + bad[u], 2);
        if ok[u] == 0 {
            assert!(!holds[u]);
        }
    }
}

/// Sweeps the same grid with Magic-Formula tyres of peak factor `d` (the
/// dry preset's B, C, E) and returns, per cell, the simulated delta_rho,
/// the ideal prediction, and whether the signs agree.
fn tyre_sweep(d: f64) -> Vec<(f64, f64, bool)> {
    let text = SPEC.replace(
        "surface = [\"ice\", \"snow\"]",
        &format!("B = 10\nC = 1.9\nD = {d}\nE = 0.97"),
    );
    let s = spec(&text);
    assert!(matches!(
        s.slip.as_ref().unwrap().settings[0].law,
        SlipLaw::Pacejka { tyre, .. } if tyre.d == d
    ));
    let dir = tempfile::tempdir().unwrap();
    let out = run(&s, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap();
    assert_eq!(out.failed_cells, 0);
    let c = cells(dir.path());
    let (m, i) = (opt_f64s(&c, "delta_rho"), opt_f64s(&c, "delta_rho_ideal"));
    let (ms, is) = (
        opt_i64s(&c, "delta_rho_sign"),
        opt_i64s(&c, "delta_rho_sign_ideal"),
    );
    (0..m.len())
        .map(|k| (m[k].unwrap(), i[k].unwrap(), ms[k] == is[k]))
        .collect()
}

#[test]
fn stiff_tyres_tend_to_the_ideal_prediction_and_soft_ones_do_not() {
    // The ideal prediction (quadrature of K phi_dot^2) and the slip
    // simulations are independent: as the tyres stiffen the measured
    // delta_rho must approach the prediction, ultimately like 1/D.
    let runs: Vec<Vec<(f64, f64, bool)>> = [1.0, 10.0, 100.0].map(tyre_sweep).into();
    let err = |d: usize, k: usize| (runs[d][k].0 - runs[d][k].1).abs();
    for (k, cell) in runs[0].iter().enumerate() {
        assert_eq!(
            cell.1, runs[2][k].1,
            "the prediction does not depend on the tyres"
        );
        let floor = 1e-9 * cell.1.abs();
        assert!(
            err(1, k) < err(0, k) + floor,
            "cell {k}: {} then {}",
            err(0, k),
            err(1, k)
        );
        assert!(
            err(2, k) <= err(1, k) / 4.0 + floor,
            "cell {k}: error {} at D = 100 against {} at D = 10",
            err(2, k),
            err(1, k)
        );
    }
    // Stiff tyres: the ideal partition predicts every sign.
    assert!(runs[2].iter().all(|c| c.2), "{:?}", runs[2]);
    // Soft tyres (a tenth of the peak force): the prediction fails somewhere
    // (the measure can fail).
    let soft = tyre_sweep(0.1);
    assert!(soft.iter().any(|c| !c.2), "{soft:?}");
}

/// Progress that aborts the run (by panicking in a worker) after `n` cells.
struct KillAfter(u64, std::sync::atomic::AtomicU64);

impl landshark_sweep::Progress for KillAfter {
    fn advance(&self, cells: u64) {
        use std::sync::atomic::Ordering;
        if self.1.fetch_add(cells, Ordering::SeqCst) + cells >= self.0 {
            panic!("killed");
        }
    }
}

#[test]
fn an_interrupted_slip_sweep_resumes_to_the_same_bytes_and_another_slip_axis_is_another_spec() {
    let (full, cut) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let s = spec(SPEC);
    run(&s, &opts(full.path(), Shard::WHOLE), &NoProgress).unwrap();
    let killed = std::panic::catch_unwind(|| {
        with_threads(1, || {
            run(
                &s,
                &opts(cut.path(), Shard::WHOLE),
                &KillAfter(14, std::sync::atomic::AtomicU64::new(0)),
            )
        })
    });
    assert!(killed.is_err());
    assert!(!cut.path().join(CELLS_FILE).exists());
    // Chunks of 4 cells (2 map rows): the three finished before the kill.
    let markers = fs::read_dir(cut.path().join(landshark_sweep::engine::CHUNKS_DIR))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .ends_with(".xxh128")
        })
        .count();
    assert_eq!(markers, 3);
    // The same directory with another slip axis is another spec.
    let other = spec(&SPEC.replace("[\"ice\", \"snow\"]", "[\"ice\", \"wet\"]"));
    assert_ne!(other.hash(), s.hash());
    let mut o = opts(cut.path(), Shard::WHOLE);
    o.resume = true;
    let e = run(&other, &o, &NoProgress).unwrap_err();
    assert!(e.to_string().contains("another sweep spec"), "{e}");
    let out = run(&s, &o, &NoProgress).unwrap();
    assert_eq!((out.reused_chunks, out.computed_chunks), (3, 6));
    assert_eq!(
        bytes(full.path(), CELLS_FILE),
        bytes(cut.path(), CELLS_FILE)
    );
    assert_eq!(bytes(full.path(), MAP_FILE), bytes(cut.path(), MAP_FILE));
}
