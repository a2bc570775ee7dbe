//! Times streaming a map-sized Parquet file row group by row group:
//! decoding the 4 columns the map raster needs vs all 21 (what the reader
//! decoded before it took a projection), the footer read once.
//!
//! `cargo run --release -p landshark-store --example read_projection`

use std::time::Instant;

use landshark_store::{for_each_row_group, ColumnKind, Field, TableWriter, Values};

const ROWS_PER_GROUP: usize = 32_768;
const GROUPS: usize = 32;

fn main() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let path = dir.path().join("wide.parquet");
    let names: Vec<&'static str> = (0..21)
        .map(|i| &*Box::leak(format!("c{i:02}").into_boxed_str()))
        .collect();
    let fields: Vec<Field> = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            Field::new(
                n,
                match i % 3 {
                    0 => ColumnKind::I64,
                    1 => ColumnKind::F64,
                    _ => ColumnKind::Str,
                },
            )
        })
        .collect();
    let mut w = TableWriter::create(&path, &fields, &[], false).expect("create");
    for g in 0..GROUPS {
        let cols: Vec<Values> = fields
            .iter()
            .map(|f| {
                let r = (0..ROWS_PER_GROUP).map(|k| (g * ROWS_PER_GROUP + k) as i64);
                match f.kind {
                    ColumnKind::I64 => Values::I64(r.collect()),
                    ColumnKind::F64 => Values::F64(r.map(|k| (k as f64).sin()).collect()),
                    _ => Values::Str(
                        r.map(|k| ["plus", "minus", "gait_dependent_plus"][k as usize % 3].into())
                            .collect(),
                    ),
                }
            })
            .collect();
        w.write(cols).expect("write");
    }
    w.finish().expect("finish");
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    println!(
        "{} rows x 21 columns in {GROUPS} row groups, {:.1} MB",
        ROWS_PER_GROUP * GROUPS,
        size as f64 / 1e6
    );
    for (label, wanted) in [
        ("4 of 21 columns", &fields[..4]),
        ("all 21 columns", &fields[..]),
    ] {
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let t = Instant::now();
            let mut rows = 0;
            for_each_row_group(&path, wanted, |t| {
                rows += t.rows();
                Ok(())
            })
            .expect("read");
            assert_eq!(rows, ROWS_PER_GROUP * GROUPS);
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!("{label}: {:.1} ms (best of 5)", best * 1e3);
    }
}
