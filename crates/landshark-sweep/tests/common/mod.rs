//! What the engine's tests share: run options, the bytes of an output, a
//! pool of a given size.
#![allow(dead_code)] // each test file uses some of these

use std::path::Path;

use landshark_sweep::{RunOptions, Shard};

/// A fresh run of `shard` into `dir` (no resume, no force).
pub fn opts(dir: &Path, shard: Shard) -> RunOptions {
    RunOptions {
        dir: dir.to_path_buf(),
        shard,
        resume: false,
        force: false,
    }
}

/// The same results (cells, map and their marker) in `a` and in `b`.
pub fn same_results(a: &Path, b: &Path) {
    for f in ["cells.parquet", "map.parquet", "complete.sha256"] {
        assert_eq!(bytes(a, f), bytes(b, f), "{f}");
    }
}

/// The options of a `--resume` run of the whole sweep into `dir`.
pub fn resume_opts(dir: &Path) -> RunOptions {
    RunOptions {
        resume: true,
        ..opts(dir, Shard::WHOLE)
    }
}

/// The bytes of `dir/name`.
pub fn bytes(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap()
}

/// `f` on a rayon pool of `n` threads.
pub fn with_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
        .install(f)
}

/// Copies the shard files of `from`'s shards directory into `to`'s (made
/// if missing): shards of one run beside the outputs of another.
pub fn copy_shards(from: &Path, to: &Path) {
    let (src, dst) = (from.join("shards"), to.join("shards"));
    std::fs::create_dir_all(&dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), dst.join(e.file_name())).unwrap();
    }
}
