//! Manifests: the digests of a set of files, written atomically after the
//! files themselves, in the format of `sha256sum` (one line `HEX  NAME` per
//! file, names relative to the manifest's directory), so that
//! `sha256sum -c` checks them too. A manifest named `*.xxh128` lists
//! XXH3-128 digests instead ([`DigestKind::of_manifest`]; `xxhsum -c`
//! checks it): those of scratch files, which only landshark reads back.
//!
//! A manifest is both a completion marker and the record against which
//! every later read is verified: the files it lists are trusted only when
//! the manifest exists and every digest matches.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use crate::atomic::{digest_file, write_bytes_with, DigestKind, Durability};
use crate::StoreError;

/// Largest manifest read (a manifest lists a handful of files).
const MAX_MANIFEST_BYTES: u64 = 1 << 20;

/// One line of a manifest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    /// The file's name, relative to the manifest's directory.
    pub name: String,
    /// Its digest, hex (the manifest's [`DigestKind`]).
    pub digest: String,
}

/// Writes the manifest `path` listing `entries` (atomically, replacing,
/// synced).
pub fn write_manifest(path: &Path, entries: &[Entry]) -> Result<(), StoreError> {
    write_manifest_with(path, entries, Durability::Synced)
}

/// [`write_manifest`] with the given [`Durability`]: a manifest of scratch
/// files may itself be scratch, since a lost or garbled one only makes its
/// files untrusted.
pub fn write_manifest_with(
    path: &Path,
    entries: &[Entry],
    durability: Durability,
) -> Result<(), StoreError> {
    let mut text = String::new();
    for e in entries {
        text.push_str(&format!("{}  {}\n", e.digest, e.name));
    }
    write_bytes_with(path, text.as_bytes(), true, durability)?;
    Ok(())
}

/// Reads a manifest: `Ok(None)` when there is none.
pub fn read_manifest(path: &Path) -> Result<Option<Vec<Entry>>, StoreError> {
    let meta = match fs::metadata(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(StoreError::io(path, e)),
        Ok(m) => m,
    };
    let bad = |why: String| StoreError::Corrupt {
        path: path.to_path_buf(),
        reason: why,
    };
    if meta.len() > MAX_MANIFEST_BYTES {
        return Err(bad(format!(
            "{} bytes, more than any manifest ({MAX_MANIFEST_BYTES})",
            meta.len()
        )));
    }
    let text = fs::read_to_string(path).map_err(|_| bad("not UTF-8 text".into()))?;
    let mut entries = Vec::new();
    let digits = DigestKind::of_manifest(path).hex_len();
    for (i, line) in text.lines().enumerate() {
        let (sha, name) = line
            .split_once("  ")
            .filter(|(s, n)| {
                s.len() == digits && s.bytes().all(|b| b.is_ascii_hexdigit()) && !n.is_empty()
            })
            .ok_or_else(|| {
                bad(format!(
                    "line {} is not `DIGEST  NAME` ({digits} hex digits, two spaces, a name)",
                    i + 1
                ))
            })?;
        if name.contains('/') || name.contains('\\') || name == ".." {
            return Err(bad(format!(
                "line {} names a path ({name}), not a file beside the manifest",
                i + 1
            )));
        }
        entries.push(Entry {
            name: name.to_string(),
            digest: sha.to_ascii_lowercase(),
        });
    }
    Ok(Some(entries))
}

/// What a manifest says about its files.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verified {
    /// No manifest: the set was never completed.
    Absent,
    /// Every listed file is there with the recorded digest.
    Intact(Vec<Entry>),
    /// A listed file is missing or differs from its digest (or the manifest
    /// itself is damaged): `path` is the first such file.
    Corrupt {
        /// The first file that fails (or the manifest).
        path: PathBuf,
        /// How it fails.
        reason: String,
    },
}

/// Checks a manifest against the files it lists, which must be exactly
/// `expected` (in any order) when given.
pub fn verify_manifest(path: &Path, expected: Option<&[&str]>) -> Result<Verified, StoreError> {
    verify_manifest_with(path, expected, &[])
}

/// [`verify_manifest`], with the digests of some listed files given
/// (`(name, digest)`) instead of read from disk: what the marker vouches
/// for, judged against a file about to be written.
pub fn verify_manifest_with(
    path: &Path,
    expected: Option<&[&str]>,
    given: &[(&str, &str)],
) -> Result<Verified, StoreError> {
    let entries = match read_manifest(path) {
        Ok(None) => return Ok(Verified::Absent),
        Ok(Some(e)) => e,
        Err(StoreError::Corrupt { path, reason }) => return Ok(Verified::Corrupt { path, reason }),
        Err(e) => return Err(e),
    };
    if let Some(names) = expected {
        let mut got: Vec<&str> = entries.iter().map(|e| e.name.as_str()).collect();
        let mut want = names.to_vec();
        got.sort_unstable();
        want.sort_unstable();
        if got != want {
            return Ok(Verified::Corrupt {
                path: path.to_path_buf(),
                reason: format!("lists {got:?}, not {want:?}"),
            });
        }
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let kind = DigestKind::of_manifest(path);
    for e in &entries {
        let file = dir.join(&e.name);
        let given = given.iter().find(|(n, _)| *n == e.name);
        let actual =
            match given.map_or_else(|| digest_file(&file, kind), |(_, d)| Ok(d.to_string())) {
                Ok(d) => d,
                Err(StoreError::Io { source, .. }) if source.kind() == io::ErrorKind::NotFound => {
                    return Ok(Verified::Corrupt {
                        path: file,
                        reason: format!("missing, though {} lists it", path.display()),
                    })
                }
                Err(e) => return Err(e),
            };
        if actual != e.digest {
            return Ok(Verified::Corrupt {
                path: file,
                reason: format!(
                    "its {} is {actual}, not {} as recorded in {} when it was written",
                    kind.label(),
                    e.digest,
                    path.display()
                ),
            });
        }
    }
    Ok(Verified::Intact(entries))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::write_bytes;

    /// A given digest stands for its file: the file on disk is not read
    /// (the set verifies with the right digest whatever the file holds,
    /// and fails with a wrong one), and the other files are still read.
    #[test]
    fn a_given_digest_stands_for_its_file() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.bin"), dir.path().join("b.bin"));
        let da = write_bytes(&a, b"aye", false).unwrap();
        let db = write_bytes(&b, b"bee", false).unwrap();
        let m = dir.path().join("set.sha256");
        let entries = vec![
            Entry {
                name: "a.bin".into(),
                digest: da.clone(),
            },
            Entry {
                name: "b.bin".into(),
                digest: db,
            },
        ];
        write_manifest(&m, &entries).unwrap();
        fs::write(&a, b"changed").unwrap();
        assert!(matches!(
            verify_manifest(&m, None).unwrap(),
            Verified::Corrupt { .. }
        ));
        let given = verify_manifest_with(&m, None, &[("a.bin", da.as_str())]).unwrap();
        assert_eq!(given, Verified::Intact(entries));
        let wrong = verify_manifest_with(&m, None, &[("a.bin", "00")]).unwrap();
        assert!(matches!(wrong, Verified::Corrupt { path, .. } if path == a));
        fs::write(&b, b"also changed").unwrap();
        let other = verify_manifest_with(&m, None, &[("a.bin", da.as_str())]).unwrap();
        assert!(matches!(other, Verified::Corrupt { path, .. } if path == b));
    }

    #[test]
    fn verifies_and_catches_one_flipped_bit_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.bin");
        let b = dir.path().join("b.bin");
        let entries = vec![
            Entry {
                name: "a.bin".into(),
                digest: write_bytes(&a, &[7u8; 1000], false).unwrap(),
            },
            Entry {
                name: "b.bin".into(),
                digest: write_bytes(&b, b"bee", false).unwrap(),
            },
        ];
        let m = dir.path().join("set.sha256");
        assert_eq!(verify_manifest(&m, None).unwrap(), Verified::Absent);
        write_manifest(&m, &entries).unwrap();
        let text = fs::read_to_string(&m).unwrap();
        assert!(text.starts_with(&format!("{}  a.bin\n", entries[0].digest)));
        assert_eq!(
            verify_manifest(&m, Some(&["b.bin", "a.bin"])).unwrap(),
            Verified::Intact(entries.clone())
        );
        assert!(matches!(
            verify_manifest(&m, Some(&["a.bin"])).unwrap(),
            Verified::Corrupt { path, .. } if path == m
        ));
        let mut bytes = fs::read(&a).unwrap();
        bytes[500] ^= 0x10;
        fs::write(&a, bytes).unwrap();
        match verify_manifest(&m, None).unwrap() {
            Verified::Corrupt { path, reason } => {
                assert_eq!(path, a);
                assert!(reason.contains("SHA-256"), "{reason}");
            }
            v => panic!("{v:?}"),
        }
        fs::remove_file(&b).unwrap();
        fs::write(&m, "not a manifest\n").unwrap();
        assert!(matches!(
            verify_manifest(&m, None).unwrap(),
            Verified::Corrupt { path, .. } if path == m
        ));
    }

    /// A `*.xxh128` manifest is checked with XXH3-128: the digests of
    /// scratch files pass (the reference implementation's, as in
    /// `atomic`'s test), a SHA-256 digest is no line of it, another file's
    /// digest is named with the right hash, and a SHA-256 manifest still
    /// takes SHA-256.
    #[test]
    fn an_xxh128_manifest_is_checked_with_xxh3() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.bin");
        let mut f = crate::AtomicFile::create_with_digest(&a, false, DigestKind::Xxh3).unwrap();
        std::io::Write::write_all(f.writer().unwrap(), &[9u8; 5000]).unwrap();
        let xx = f.commit().unwrap();
        // Python: xxhash.xxh3_128_hexdigest(bytes([9]) * 5000).
        assert_eq!(xx, "586578583af17deaa3c36e256302c9a7");
        let entry = |digest: &str| Entry {
            name: "a.bin".into(),
            digest: digest.into(),
        };
        let m = dir.path().join("set.xxh128");
        write_manifest(&m, &[entry(&xx)]).unwrap();
        assert_eq!(
            verify_manifest(&m, Some(&["a.bin"])).unwrap(),
            Verified::Intact(vec![entry(&xx)])
        );
        let sha = crate::atomic::sha256_file(&a).unwrap();
        write_manifest(&m, &[entry(&sha)]).unwrap();
        assert!(matches!(
            verify_manifest(&m, None).unwrap(),
            Verified::Corrupt { path, reason } if path == m && reason.contains("32 hex digits")
        ));
        // Python: xxhash.xxh3_128_hexdigest(b"hello").
        write_manifest(&m, &[entry("b5e9c1ad071b3e7fc779cfaa5e523818")]).unwrap();
        assert!(matches!(
            verify_manifest(&m, None).unwrap(),
            Verified::Corrupt { path, reason } if path == a && reason.contains("XXH3-128")
        ));
        // The SHA-256 digest passes in a `*.sha256` manifest.
        let m = dir.path().join("set.sha256");
        write_manifest(&m, &[entry(&sha)]).unwrap();
        assert!(matches!(
            verify_manifest(&m, None).unwrap(),
            Verified::Intact(_)
        ));
    }
}
