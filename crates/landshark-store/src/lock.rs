//! Advisory locks on output directories.
//!
//! A run holds a lock file (`.landshark.lock` in the directory it writes)
//! for its whole life, through the operating system's advisory file locks
//! (`flock` on Unix): the lock goes away with the process, even after
//! kill -9, so there is never a stale lock to remove by hand. An exclusive
//! holder writes who it is into the file, so that the refusal of a second
//! run can name the first.

use std::fs::{self, File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::StoreError;

/// Name of the lock file in a locked directory.
pub const LOCK_FILE: &str = ".landshark.lock";

/// Shared (many holders) or exclusive (one holder).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LockMode {
    /// Many holders at once (the shards of one job array).
    Shared,
    /// One holder (a whole run, a merge, one shard's own lock).
    Exclusive,
}

/// A held lock; released on drop (or when the process ends).
#[derive(Debug)]
pub struct DirLock {
    _file: File,
    path: PathBuf,
}

impl DirLock {
    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Takes the lock `name` in `dir` without waiting. `who` describes this
    /// run (written into the file when exclusive); when another run holds
    /// the lock the error says what it wrote.
    pub fn acquire(dir: &Path, name: &str, mode: LockMode, who: &str) -> Result<Self, StoreError> {
        let path = dir.join(name);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| StoreError::io(&path, e))?;
        let taken = match mode {
            LockMode::Shared => file.try_lock_shared(),
            LockMode::Exclusive => file.try_lock(),
        };
        match taken {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                return Err(StoreError::Locked {
                    path: dir.to_path_buf(),
                    holder: if holder.is_empty() {
                        "another landshark run".into()
                    } else {
                        holder.to_string()
                    },
                });
            }
            Err(fs::TryLockError::Error(e)) => return Err(StoreError::io(&path, e)),
        }
        if mode == LockMode::Exclusive {
            // Best effort: the note only improves the message of a refusal.
            let _ = file
                .set_len(0)
                .and_then(|_| file.seek(SeekFrom::Start(0)))
                .and_then(|_| writeln!(file, "{who}"));
        }
        Ok(Self { _file: file, path })
    }
}

/// A description of this process for lock files: pid, host and command.
pub fn this_run() -> String {
    let host = fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| fs::read_to_string("/etc/hostname"))
        .map(|h| h.trim().to_string())
        .unwrap_or_default();
    let args: Vec<String> = std::env::args().collect();
    format!(
        "pid {}{}: {}",
        std::process::id(),
        if host.is_empty() {
            String::new()
        } else {
            format!(" on {host}")
        },
        args.join(" ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exclusive_excludes_and_names_the_holder() {
        let dir = tempfile::tempdir().unwrap();
        let a = DirLock::acquire(dir.path(), LOCK_FILE, LockMode::Exclusive, "run A").unwrap();
        let e = DirLock::acquire(dir.path(), LOCK_FILE, LockMode::Exclusive, "run B").unwrap_err();
        assert!(
            matches!(&e, StoreError::Locked { holder, .. } if holder == "run A"),
            "{e}"
        );
        assert!(DirLock::acquire(dir.path(), LOCK_FILE, LockMode::Shared, "run C").is_err());
        drop(a);
        let s1 = DirLock::acquire(dir.path(), LOCK_FILE, LockMode::Shared, "s1").unwrap();
        let s2 = DirLock::acquire(dir.path(), LOCK_FILE, LockMode::Shared, "s2").unwrap();
        assert!(DirLock::acquire(dir.path(), LOCK_FILE, LockMode::Exclusive, "x").is_err());
        drop((s1, s2));
        DirLock::acquire(dir.path(), LOCK_FILE, LockMode::Exclusive, "x").unwrap();
    }
}
