//! The on-disk layout of a sweep's output directory, and what is complete,
//! missing or corrupt in it.
//!
//! ```text
//! DIR/.landshark.lock                 advisory lock, held by the run writing DIR
//! DIR/sweep.toml                      the canonical spec the outputs come from
//! DIR/cells.parquet, DIR/map.parquet  the results
//! DIR/complete.sha256                 completion marker: digests of the three above
//! DIR/chunks/cells-NNNNNN.arrow       chunk NNNNNN of a running or interrupted sweep,
//! DIR/chunks/map-NNNNNN.arrow           its map rows,
//! DIR/chunks/chunk-NNNNNN.xxh128        and its marker (XXH3-128 digests of the two)
//! DIR/shards/shard-IIII-of-NNNN.{cells,map}.parquet   slice I of N (`--shard I/N`),
//! DIR/shards/shard-IIII-of-NNNN.sha256                and its marker
//! DIR/.../.landshark-tmp-*            a file being written (or left by a killed run)
//! ```
//!
//! Every marker is a `sha256sum` file (an `xxhsum` one for a chunk's,
//! which only landshark reads back) written atomically after the files it lists: a
//! set (the results, a chunk, a shard) is complete exactly when its
//! marker exists and every digest matches, so that an interruption at any
//! instant leaves either a complete set or one that is recomputed. Every
//! read of a saved file is preceded by this verification, and the footer of
//! each file (spec hash, chunk index, shard `I/N` and chunk range, row
//! count) is checked against its name and the spec.

use std::path::{Path, PathBuf};

use landshark_store::manifest::{verify_manifest_with, Verified};
use landshark_store::read_footer;

use crate::grid::{Grid, Shard};
use crate::spec::SweepSpec;
use crate::SweepError;

/// The canonical spec in an output directory.
pub const SPEC_FILE: &str = "sweep.toml";
/// The cells table of a finished sweep.
pub const CELLS_FILE: &str = "cells.parquet";
/// The map table of a finished sweep.
pub const MAP_FILE: &str = "map.parquet";
/// The completion marker of the results.
pub const COMPLETE_FILE: &str = "complete.sha256";
/// Chunks of a running or interrupted sweep, with their markers.
pub const CHUNKS_DIR: &str = "chunks";
/// The outputs of `--shard` runs, with their markers, for [`crate::merge`].
pub const SHARDS_DIR: &str = "shards";

/// Footer key: SHA-256 of the canonical spec.
pub const HASH_KEY: &str = "landshark.spec_sha256";
/// Footer key: the table a file holds (`cells` or `map`).
pub const TABLE_KEY: &str = "landshark.table";
/// Footer key of chunk files: the chunk index.
pub const CHUNK_KEY: &str = "landshark.chunk";
/// Footer key of shard files: `I/N`.
pub const SHARD_KEY: &str = "landshark.shard";
/// Footer key of shard files: their chunk range `a..b`.
pub const CHUNKS_KEY: &str = "landshark.chunks";
/// Footer key: how many of the file's cells failed.
pub const FAILED_KEY: &str = "landshark.failed_cells";

/// Whether an error opening a file says it is not there: no such file, or
/// no such directory (a file stands where a directory of its path goes).
pub fn absent(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
    )
}

/// The text of `dir`'s spec file ([`SPEC_FILE`]), `None` when there is
/// none. Read only up to [`landshark_spec::MAX_SPEC_BYTES`]; a larger file,
/// or one that is not UTF-8, is refused by name.
pub fn dir_spec_text(dir: &Path) -> Result<Option<String>, SweepError> {
    let path = dir.join(SPEC_FILE);
    let max = landshark_spec::MAX_SPEC_BYTES;
    let bad = |reason: String| SweepError::BadSpecFile {
        path: path.clone(),
        reason,
    };
    // Only a regular file (or a link to one): a FIFO would block the
    // reader, a device has no end.
    match std::fs::metadata(&path) {
        // The caller's checks of DIR itself say what is wrong with it.
        Err(e) if absent(&e) => return Ok(None),
        Err(e) => return Err(SweepError::io(&path, e)),
        Ok(m) if m.is_dir() => return Err(bad("it is a directory, not a spec file".into())),
        Ok(m) if !m.is_file() => {
            return Err(bad("it is not a regular file (a FIFO, a device?)".into()))
        }
        Ok(_) => {}
    }
    match landshark_store::atomic::read_at_most(&path, max) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(SweepError::io(&path, e)),
        Ok(None) => Err(bad(format!(
            "it is larger than {} MiB, the most a spec may be",
            max >> 20
        ))),
        Ok(Some(bytes)) => String::from_utf8(bytes)
            .map(Some)
            .map_err(|_| bad("it is not UTF-8 text".into())),
    }
}

/// What of a sweep's outputs `dir` holds (the results or their marker, a
/// shard file, a saved chunk), named for a message; `None` when nothing.
/// A directory with outputs and no spec file cannot say which spec they
/// come from, so a run there must not take them for its own unverified.
pub fn outputs_in(dir: &Path) -> Option<&'static str> {
    if [COMPLETE_FILE, CELLS_FILE, MAP_FILE]
        .iter()
        .any(|f| dir.join(f).exists())
    {
        return Some("results");
    }
    let any_in = |sub: &str, keep: &dyn Fn(&str) -> bool| {
        std::fs::read_dir(dir.join(sub)).is_ok_and(|d| {
            d.filter_map(Result::ok)
                .any(|e| keep(&e.file_name().to_string_lossy()))
        })
    };
    if any_in(SHARDS_DIR, &|n| parse_shard_name(n).is_some()) {
        return Some("shard files");
    }
    if any_in(CHUNKS_DIR, &|n| n.starts_with("chunk-")) {
        return Some("saved chunks");
    }
    None
}

/// The spec in `dir`'s spec file, `None` when there is none; one that does
/// not parse is refused by the file's name.
pub fn dir_spec(dir: &Path) -> Result<Option<SweepSpec>, SweepError> {
    dir_spec_text(dir)?
        .map(|text| {
            SweepSpec::parse(&text).map_err(|source| SweepError::SpecFile {
                path: dir.join(SPEC_FILE),
                source,
            })
        })
        .transpose()
}

/// The value of [`CHUNK_KEY`] in chunk `k`'s footers: its number and its
/// grid points (and, for a split into cells, its cells), so that a chunk
/// saved by a run of another split (where chunk `k` holds other points or
/// cells) is never taken for this run's.
pub fn chunk_key(grid: &Grid, k: usize) -> String {
    let p = grid.chunk_points(k);
    if grid.splits_cells() {
        let c = grid.chunk_cells(k);
        return format!(
            "{k} (points {}..{}, cells {}..{})",
            p.start, p.end, c.start, c.end
        );
    }
    format!("{k} (points {}..{})", p.start, p.end)
}

/// A chunk's data file (`table` is `cells` or `map`): a scratch table
/// (Arrow IPC), decoded once into the results.
pub fn chunk_path(dir: &Path, table: &str, k: usize) -> PathBuf {
    dir.join(CHUNKS_DIR).join(format!("{table}-{k:06}.arrow"))
}

/// Where versions before the scratch tables saved chunk `k` (as Parquet);
/// such a chunk's marker names these files, so it is recomputed, and the
/// files are removed with the chunk.
pub fn legacy_chunk_path(dir: &Path, table: &str, k: usize) -> PathBuf {
    dir.join(CHUNKS_DIR).join(format!("{table}-{k:06}.parquet"))
}

/// A chunk's marker: XXH3-128 digests, as its scratch files are hashed.
pub fn chunk_marker(dir: &Path, k: usize) -> PathBuf {
    dir.join(CHUNKS_DIR).join(format!("chunk-{k:06}.xxh128"))
}

/// Where older versions put chunk `k`'s marker: SHA-256 (`.sha256`), then
/// BLAKE3 (`.b3`). Not read, so such a chunk is recomputed, and removed
/// with it.
pub fn legacy_chunk_markers(dir: &Path, k: usize) -> [PathBuf; 2] {
    ["sha256", "b3"].map(|ext| dir.join(CHUNKS_DIR).join(format!("chunk-{k:06}.{ext}")))
}

/// Paths of a shard's outputs.
pub fn shard_paths(dir: &Path, shard: Shard) -> (PathBuf, PathBuf) {
    let d = dir.join(SHARDS_DIR);
    (
        d.join(format!("{}.cells.parquet", shard.stem())),
        d.join(format!("{}.map.parquet", shard.stem())),
    )
}

/// A shard's marker.
pub fn shard_marker(dir: &Path, shard: Shard) -> PathBuf {
    dir.join(SHARDS_DIR)
        .join(format!("{}.sha256", shard.stem()))
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The state of a set of files (the results, a chunk or a shard).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum State {
    /// The marker is there and everything checks.
    Complete {
        /// The failed cells that the set's cells file records in its
        /// footer (read with the rest of the footer while verifying).
        failed_cells: usize,
    },
    /// No marker: never finished (its files, if any, are leftovers).
    Missing,
    /// The marker is there but `path` fails verification.
    Corrupt {
        /// The file that fails verification (or the marker).
        path: PathBuf,
        /// How it fails.
        reason: String,
    },
}

/// The reason of a [`State::Corrupt`] whose file is intact but was made
/// from another spec (its footer's spec hash differs), where DIR/sweep.toml
/// may have changed under it and the advice differs from that for damage.
const OTHER_SPEC: &str = "it was made from another spec";

impl State {
    /// True for [`State::Complete`].
    pub fn is_complete(&self) -> bool {
        matches!(self, State::Complete { .. })
    }
}

/// True for the reason of a [`State::Corrupt`] whose file was made from
/// another spec. Told by the reason alone, never by the path (which may
/// hold any text, "another spec" too).
pub fn is_other_spec_reason(reason: &str) -> bool {
    reason == OTHER_SPEC
}

fn corrupt(path: &Path, reason: impl Into<String>) -> State {
    State::Corrupt {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// What a file's footer must say.
struct Expect<'a> {
    /// The table it holds: a map file with the cells table in it (or the
    /// other way round) is caught here, not by the join that reads it.
    table: &'static str,
    hash: &'a str,
    rows: usize,
    keys: Vec<(&'static str, String)>,
}

/// Verifies the marker, then the footers of the listed data files (the
/// cells file first: its footer gives [`State::Complete`]'s failed cells).
fn verify_set(
    marker: &Path,
    files: &[(&Path, Expect<'_>)],
    others: &[&Path],
    given: &[(&str, &str)],
) -> Result<State, SweepError> {
    let mut names: Vec<String> = files.iter().map(|(p, _)| file_name(p)).collect();
    names.extend(others.iter().map(|p| file_name(p)));
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    match verify_manifest_with(marker, Some(&names), given)? {
        Verified::Absent => return Ok(State::Missing),
        Verified::Corrupt { path, reason } => return Ok(corrupt(&path, reason)),
        Verified::Intact(_) => {}
    }
    let mut failed_cells = None;
    for (path, want) in files {
        let (md, rows) = match read_footer(path) {
            Ok(f) => f,
            Err(e) => {
                // The error names the file, which the state names too.
                let text = e.to_string();
                let prefix = format!("{}: ", path.display());
                let reason = text.strip_prefix(&prefix).unwrap_or(&text);
                return Ok(corrupt(path, reason));
            }
        };
        let table = md.get(TABLE_KEY).map_or("nothing", String::as_str);
        if table != want.table {
            return Ok(corrupt(
                path,
                format!(
                    "it holds the {table} table, where the {} table belongs",
                    want.table
                ),
            ));
        }
        if md.get(HASH_KEY).map(String::as_str) != Some(want.hash) {
            return Ok(corrupt(path, OTHER_SPEC));
        }
        for (key, value) in &want.keys {
            let got = md.get(*key).map_or("nothing", String::as_str);
            if got != value {
                return Ok(corrupt(
                    path,
                    format!("its footer says {key} = {got}, its name and the spec say {value}"),
                ));
            }
        }
        if rows != want.rows {
            return Ok(corrupt(
                path,
                format!("it has {rows} rows, the spec gives {}", want.rows),
            ));
        }
        failed_cells
            .get_or_insert_with(|| md.get(FAILED_KEY).and_then(|v| v.parse().ok()).unwrap_or(0));
    }
    Ok(State::Complete {
        failed_cells: failed_cells.unwrap_or(0),
    })
}

/// Something that is not a directory where `dir`'s chunks or shard files
/// go: its path, what it is (`file` or `special file`), and what landshark
/// keeps there, for a message. A link to a directory (scratch on another
/// disk) is a directory.
pub fn subdir_in_the_way(dir: &Path) -> Option<(PathBuf, &'static str, &'static str)> {
    [(CHUNKS_DIR, "saved chunks"), (SHARDS_DIR, "shard files")]
        .into_iter()
        .find_map(|(sub, what)| {
            let p = dir.join(sub);
            let m = std::fs::metadata(&p).ok().filter(|m| !m.is_dir())?;
            Some((p, if m.is_file() { "file" } else { "special file" }, what))
        })
}

/// What `p` is when it is there and not a regular file (not followed).
pub(crate) fn not_regular(p: &Path) -> Option<&'static str> {
    let t = std::fs::symlink_metadata(p).ok()?.file_type();
    if t.is_file() {
        None
    } else if t.is_symlink() {
        Some("symbolic link")
    } else if t.is_dir() {
        Some("directory")
    } else {
        Some("special file")
    }
}

/// Cells and grid points of a range of chunks.
fn sizes(grid: &Grid, range: std::ops::Range<usize>) -> (usize, usize) {
    range.fold((0, 0), |(c, p), k| {
        (
            c + grid.chunk_cells(k).len(),
            p + grid.chunk_points(k).len(),
        )
    })
}

/// The state of chunk `k`.
pub fn chunk_state(
    dir: &Path,
    spec: &SweepSpec,
    grid: &Grid,
    k: usize,
) -> Result<State, SweepError> {
    let hash = spec.hash();
    let (cells, points) = sizes(grid, k..k + 1);
    let (c, m) = (chunk_path(dir, "cells", k), chunk_path(dir, "map", k));
    let keys = || vec![(CHUNK_KEY, chunk_key(grid, k))];
    let marker = chunk_marker(dir, k);
    // A chunk is removed once the results are made, and landshark removes
    // only regular files: a link (followed, its digest would pass) or a
    // directory in a chunk's place is refused here, before any work, not
    // after the results are written.
    for p in [&marker, &c, &m] {
        if let Some(kind) = not_regular(p) {
            return Ok(corrupt(
                p,
                format!(
                    "a {kind}, not a file landshark writes; remove it (landshark leaves it alone), \
                     and --resume computes the chunk again"
                ),
            ));
        }
    }
    let state = verify_set(
        &marker,
        &[
            (
                &c,
                Expect {
                    table: "cells",
                    hash: &hash,
                    rows: cells,
                    keys: keys(),
                },
            ),
            (
                &m,
                Expect {
                    table: "map",
                    hash: &hash,
                    rows: points,
                    keys: keys(),
                },
            ),
        ],
        &[],
        &[],
    )?;
    if state == State::Missing {
        if let Some(legacy) = legacy_chunk_markers(dir, k)
            .into_iter()
            .find(|m| m.exists())
        {
            // Saved by an older version: not trusted, as a chunk that fails
            // verification is not (so a run without --resume still refuses
            // to discard it).
            return Ok(corrupt(
                &legacy,
                "a marker of an older landshark (SHA-256 or BLAKE3), which chunks no longer have",
            ));
        }
    }
    Ok(state)
}

/// The state of the outputs of `shard` (cut into chunks as its split
/// cuts it).
pub fn shard_state(dir: &Path, spec: &SweepSpec, shard: Shard) -> Result<State, SweepError> {
    let hash = spec.hash();
    let grid = &Grid::split(spec, shard.count);
    let range = grid.shard_chunks(shard.index);
    let (cells, points) = sizes(grid, range.clone());
    let (c, m) = shard_paths(dir, shard);
    let keys = || {
        vec![
            (SHARD_KEY, shard.to_string()),
            (CHUNKS_KEY, format!("{}..{}", range.start, range.end)),
        ]
    };
    verify_set(
        &shard_marker(dir, shard),
        &[
            (
                &c,
                Expect {
                    table: "cells",
                    hash: &hash,
                    rows: cells,
                    keys: keys(),
                },
            ),
            (
                &m,
                Expect {
                    table: "map",
                    hash: &hash,
                    rows: points,
                    keys: keys(),
                },
            ),
        ],
        &[],
        &[],
    )
}

/// The state of the results `DIR/cells.parquet` and `DIR/map.parquet`.
pub fn results_state(dir: &Path, spec: &SweepSpec, grid: &Grid) -> Result<State, SweepError> {
    results_state_with(dir, spec, grid, &[])
}

/// [`results_state`], judging `DIR/sweep.toml` by the digest given
/// (`spec_file`) instead of the file on disk: whether the results would
/// verify with that spec file in place, before it is written.
pub fn results_state_with_spec_file(
    dir: &Path,
    spec: &SweepSpec,
    grid: &Grid,
    spec_file: &str,
) -> Result<State, SweepError> {
    results_state_with(dir, spec, grid, &[(SPEC_FILE, spec_file)])
}

fn results_state_with(
    dir: &Path,
    spec: &SweepSpec,
    grid: &Grid,
    given: &[(&str, &str)],
) -> Result<State, SweepError> {
    let hash = spec.hash();
    let (c, m) = (dir.join(CELLS_FILE), dir.join(MAP_FILE));
    verify_set(
        &dir.join(COMPLETE_FILE),
        &[
            (
                &c,
                Expect {
                    table: "cells",
                    hash: &hash,
                    rows: grid.cells(),
                    keys: vec![],
                },
            ),
            (
                &m,
                Expect {
                    table: "map",
                    hash: &hash,
                    rows: grid.points(),
                    keys: vec![],
                },
            ),
        ],
        &[&dir.join(SPEC_FILE)],
        given,
    )
}

/// What an output directory holds for a spec: the answer to "what is
/// done, what is left, what is damaged".
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Inventory {
    /// The results (`cells.parquet`, `map.parquet`).
    pub results: State,
    /// Saved chunks that verify.
    pub chunks_complete: Vec<usize>,
    /// Chunks with a marker that fails verification (file and reason).
    pub chunks_corrupt: Vec<(usize, PathBuf, String)>,
    /// Shards found in `DIR/shards` (by their marker or files) and their
    /// state.
    pub shards: Vec<(Shard, State)>,
}

/// Inspects `dir` against `spec` without changing anything.
pub fn inspect(dir: &Path, spec: &SweepSpec) -> Result<Inventory, SweepError> {
    let grid = Grid::new(spec);
    let results = results_state(dir, spec, &grid)?;
    let mut chunks_complete = Vec::new();
    let mut chunks_corrupt = Vec::new();
    for k in 0..grid.chunks() {
        if !chunk_marker(dir, k).exists() {
            continue;
        }
        match chunk_state(dir, spec, &grid, k)? {
            State::Complete { .. } => chunks_complete.push(k),
            State::Corrupt { path, reason } => chunks_corrupt.push((k, path, reason)),
            State::Missing => {}
        }
    }
    let mut found = std::collections::BTreeSet::new();
    if let Ok(entries) = std::fs::read_dir(dir.join(SHARDS_DIR)) {
        for e in entries.flatten() {
            if let Some(s) = parse_shard_name(&e.file_name().to_string_lossy()) {
                found.insert((s.count, s.index));
            }
        }
    }
    let mut shards = Vec::new();
    for (count, index) in found {
        let s = Shard { index, count };
        shards.push((s, shard_state(dir, spec, s)?));
    }
    Ok(Inventory {
        results,
        chunks_complete,
        chunks_corrupt,
        shards,
    })
}

/// The shard named by a file of `DIR/shards` (`shard-IIII-of-NNNN.*`).
pub fn parse_shard_name(name: &str) -> Option<Shard> {
    let rest = name.strip_prefix("shard-")?;
    let (i, rest) = rest.split_once("-of-")?;
    let (n, ext) = rest.split_once('.')?;
    if !["cells.parquet", "map.parquet", "sha256"].contains(&ext) {
        return None;
    }
    let s = Shard {
        index: i.parse().ok()?,
        count: n.parse().ok()?,
    };
    (s.count > 0 && s.index < s.count).then_some(s)
}

/// What a file of an output directory is to the sweep, from its path: the
/// fix for a file that fails verification depends on it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Role {
    /// A shard's file or marker, in `dir/shards/`.
    Shard {
        /// The sweep's output directory.
        dir: PathBuf,
        /// The shard.
        shard: Shard,
    },
    /// A chunk's file or marker, in `dir/chunks/`.
    Chunk {
        /// The sweep's output directory.
        dir: PathBuf,
    },
    /// Anything else: the results, their marker, the spec file.
    Results {
        /// The sweep's output directory.
        dir: PathBuf,
    },
}

/// The [`Role`] of `path` in its output directory.
pub fn role(path: &Path) -> Role {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let parent = path.parent().unwrap_or(Path::new("."));
    let above = || parent.parent().unwrap_or(Path::new(".")).to_path_buf();
    let in_dir = |d: &str| parent.file_name().is_some_and(|n| n == d);
    match parse_shard_name(&name) {
        Some(shard) if in_dir(SHARDS_DIR) => Role::Shard {
            dir: above(),
            shard,
        },
        _ if in_dir(CHUNKS_DIR) => Role::Chunk { dir: above() },
        _ => Role::Results {
            dir: parent.to_path_buf(),
        },
    }
}
