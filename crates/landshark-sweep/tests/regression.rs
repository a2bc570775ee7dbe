//! CI regression of the region boundaries, from a coarse full-model sweep
//! (sweeps/ci-coarse.toml):
//!
//! 1. wherever two neighbouring grid points have different empirical
//!    regions, an analytic boundary (L2/L1 = 1 or M2 L2 = M1 L1) passes
//!    within one grid cell;
//! 2. the map matches the committed golden map point by point, as
//!    `landshark compare` compares maps
//!    (results/golden/ci-coarse-map.csv; regenerate with
//!    `LANDSHARK_BLESS=1 cargo test --release -p landshark-sweep --test regression`).

use std::path::PathBuf;

use landshark_dynamics::Region;
use landshark_sweep::engine::{NoProgress, MAP_FILE};
use landshark_sweep::tables::{read_map, region_label, MapTable};
use landshark_sweep::{run, RunOptions, Shard, SweepSpec};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn coarse_map() -> (SweepSpec, MapTable) {
    let text = std::fs::read_to_string(root().join("sweeps/ci-coarse.toml")).unwrap();
    let spec = SweepSpec::parse(&text).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        dir: dir.path().to_path_buf(),
        shard: Shard::WHOLE,
        resume: false,
        force: false,
    };
    run(&spec, &opts, &NoProgress).unwrap();
    (spec, read_map(&dir.path().join(MAP_FILE)).unwrap())
}

/// Distance in log10 units from `(mu, ell)` to the nearest analytic line.
fn distance_to_boundary(mu: f64, ell: f64) -> f64 {
    let d_ell = ell.log10().abs();
    let d_diag = (mu.log10() + ell.log10()).abs() / 2f64.sqrt();
    d_ell.min(d_diag)
}

#[test]
fn empirical_boundaries_lie_on_the_analytic_lines() {
    let (spec, map) = coarse_map();
    let m = spec.mass_ratio.values();
    let l = spec.length_ratio.values();
    let cell = (m[1] / m[0]).log10().max((l[1] / l[0]).log10());
    let n = l.len();
    let at = |i: usize, j: usize| i * n + j;
    let mut boundary_pairs = 0;
    for i in 0..m.len() {
        for j in 0..n {
            let here = map.region_empirical[at(i, j)];
            assert!(here.is_some(), "undetermined at ({}, {})", m[i], l[j]);
            for (ii, jj) in [(i + 1, j), (i, j + 1)] {
                if ii >= m.len() || jj >= n {
                    continue;
                }
                if map.region_empirical[at(ii, jj)] != here {
                    boundary_pairs += 1;
                    let d =
                        distance_to_boundary(m[i], l[j]).min(distance_to_boundary(m[ii], l[jj]));
                    assert!(
                        d <= cell * (1.0 + 1e-9),
                        "regions change between ({}, {}) and ({}, {}), {d:.3} decades from any analytic line",
                        m[i], l[j], m[ii], l[jj]
                    );
                }
            }
            // Away from the lines the empirical region is Lemmas 1-3.
            if distance_to_boundary(m[i], l[j]) > cell {
                assert_eq!(
                    here,
                    Some(map.region_analytic[at(i, j)]),
                    "at ({}, {})",
                    m[i],
                    l[j]
                );
            }
        }
    }
    // All four regions and both lines are really there.
    assert!(boundary_pairs > 2 * n, "{boundary_pairs}");
    for region in [
        Region::Increasing,
        Region::Decreasing,
        Region::GaitDependentPlus,
        Region::GaitDependentMinus,
    ] {
        assert!(
            map.region_empirical.contains(&Some(region)),
            "{region} missing"
        );
    }
    assert!(map.agree.iter().all(|a| *a));
}

#[test]
fn map_matches_the_golden_map() {
    let (_, map) = coarse_map();
    let mut text =
        String::from("mass_ratio,length_ratio,region_empirical,region_analytic_in_range\n");
    for i in 0..map.mass_ratio.len() {
        text.push_str(&format!(
            "{:?},{:?},{},{}\n",
            map.mass_ratio[i],
            map.length_ratio[i],
            region_label(map.region_empirical[i]),
            map.region_analytic_in_range[i]
        ));
    }
    let golden = root().join("results/golden/ci-coarse-map.csv");
    if std::env::var_os("LANDSHARK_BLESS").is_some() {
        std::fs::write(&golden, &text).unwrap();
    }
    assert!(
        golden.is_file(),
        "golden map missing; run with LANDSHARK_BLESS=1"
    );
    // Compared as `landshark compare` compares it, point by point; the
    // text written above must also be the committed file, byte for byte.
    let tmp = tempfile::tempdir().unwrap();
    let now = tmp.path().join("now.csv");
    std::fs::write(&now, &text).unwrap();
    let columns = ["region_empirical", "region_analytic_in_range"].map(String::from);
    let c = landshark_sweep::compare::compare_maps(&now, &golden, &columns).unwrap();
    assert_eq!(c.common, map.mass_ratio.len(), "{c:?}");
    assert!(c.same(), "the map moved from the golden map: {c:#?}");
    assert_eq!(std::fs::read_to_string(&golden).unwrap(), text);
}
