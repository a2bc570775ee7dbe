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
        // Something else where the lock file goes (a directory, a FIFO) is
        // in the way, not an I/O failure: named, and left alone.
        if let Ok(m) = fs::metadata(&path) {
            if !m.is_file() {
                return Err(StoreError::NotRegular {
                    path,
                    kind: if m.is_dir() {
                        "directory"
                    } else {
                        "special file"
                    },
                });
            }
        }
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
                        "shard runs, which share a directory and leave no note of themselves".into()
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

/// Who holds a lock, as [`held`] finds it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Holder {
    /// Exclusive (a whole run, a merge, one shard) or shared (the shards of
    /// a job array in one directory).
    pub mode: LockMode,
    /// The processes that hold it.
    pub pids: Vec<u32>,
    /// What an exclusive holder wrote about itself (pid, host, command);
    /// empty for a shared lock, whose file names only its last exclusive
    /// holder.
    pub note: String,
}

impl Holder {
    /// Who holds the lock: the note, when it names a process that holds the
    /// lock now (it is the last exclusive holder's, which [`this_run`]
    /// writes as `pid N ...`, and may be stale), else the first pid.
    pub fn who(&self) -> String {
        let named = self
            .note
            .strip_prefix("pid ")
            .and_then(|rest| rest.split(|c: char| !c.is_ascii_digit()).next())
            .and_then(|pid| pid.parse::<u32>().ok());
        match named {
            Some(pid) if self.pids.contains(&pid) => self.note.clone(),
            _ => format!("pid {}", self.pids.first().copied().unwrap_or_default()),
        }
    }
}

/// Most bytes of the kernel's lock table that [`held`] reads: one line is
/// about 50 bytes, so this is some 80 000 locks on the machine.
const MAX_LOCK_TABLE_BYTES: u64 = 4 << 20;

/// Whether a process holds the lock `name` in `dir`, found without taking
/// it: a `status` that took the lock, however briefly, could make a run
/// starting at that instant refuse to start. Read from the kernel's lock
/// table (`/proc/locks`, Linux); `None` when nobody holds it, and also
/// where that table is not to be had (other systems, or a file system
/// whose locks it lists under other device numbers): the answer only
/// improves what `status` says, it never decides what a run may do.
pub fn held(dir: &Path, name: &str) -> Option<Holder> {
    let path = dir.join(name);
    // Followed, as a run's `open` and `flock` follow a symlinked lock file.
    let meta = fs::metadata(&path).ok()?;
    if !meta.file_type().is_file() {
        return None;
    }
    let (mode, pids) = lock_table_entries(&meta)?;
    if pids.is_empty() {
        return None;
    }
    let note = if mode == LockMode::Exclusive {
        let mut text = String::new();
        let _ = File::open(&path).and_then(|f| f.take(4096).read_to_string(&mut text));
        text.trim().to_string()
    } else {
        String::new()
    };
    Some(Holder { mode, pids, note })
}

#[cfg(target_os = "linux")]
fn lock_table_entries(meta: &fs::Metadata) -> Option<(LockMode, Vec<u32>)> {
    use std::os::unix::fs::MetadataExt;
    let mut table = String::new();
    File::open("/proc/locks")
        .ok()?
        .take(MAX_LOCK_TABLE_BYTES)
        .read_to_string(&mut table)
        .ok()?;
    // The kernel prints a lock's file as MAJOR:MINOR:INODE, the device
    // numbers in hex (glibc's split of the device number).
    let dev = meta.dev();
    let major = ((dev >> 8) & 0xfff) | ((dev >> 32) & !0xfff);
    let minor = (dev & 0xff) | ((dev >> 12) & !0xff);
    let file = format!("{major:02x}:{minor:02x}:{}", meta.ino());
    Some(parse_lock_table(&table, &file))
}

#[cfg(not(target_os = "linux"))]
fn lock_table_entries(_meta: &fs::Metadata) -> Option<(LockMode, Vec<u32>)> {
    None
}

/// The `flock` holders of `file` (`MAJOR:MINOR:INODE`) in a `/proc/locks`
/// text: lines like `1: FLOCK  ADVISORY  WRITE 1834 fe:00:5325694 0 EOF`;
/// those with `->` are processes waiting for a lock, not holding one.
fn parse_lock_table(table: &str, file: &str) -> (LockMode, Vec<u32>) {
    let mut mode = LockMode::Shared;
    let mut pids = Vec::new();
    for line in table.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() < 6 || f[1] == "->" || f[1] != "FLOCK" || f[5] != file {
            continue;
        }
        let Ok(pid) = f[4].parse::<u32>() else {
            continue;
        };
        if f[3] == "WRITE" {
            mode = LockMode::Exclusive;
        }
        pids.push(pid);
    }
    (mode, pids)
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

    #[test]
    fn a_directory_where_the_lock_file_goes_is_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        fs::create_dir(dir.path().join(LOCK_FILE)).unwrap();
        let e = DirLock::acquire(dir.path(), LOCK_FILE, LockMode::Exclusive, "a").unwrap_err();
        assert!(
            matches!(
                &e,
                StoreError::NotRegular {
                    kind: "directory",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains(LOCK_FILE), "{e}");
    }

    #[test]
    fn a_holders_note_is_trusted_only_when_it_names_a_holder() {
        let h = |note: &str, pids: &[u32]| Holder {
            mode: LockMode::Exclusive,
            pids: pids.to_vec(),
            note: note.into(),
        };
        for note in [
            "pid 12",
            "pid 12 on node: landshark sweep",
            "pid 12: landshark merge",
        ] {
            assert_eq!(h(note, &[12]).who(), note);
        }
        // A stale note (another process, or one whose pid merely starts
        // the same) gives way to the holder's pid.
        assert_eq!(h("pid 123 on node", &[12]).who(), "pid 12");
        assert_eq!(h("pid 1 on node", &[12]).who(), "pid 12");
        assert_eq!(h("someone", &[7]).who(), "pid 7");
    }

    #[test]
    fn the_lock_table_is_read_for_holders_not_waiters() {
        let table = "1: FLOCK  ADVISORY  WRITE 1834 fe:00:5325694 0 EOF\n\
                     1: -> FLOCK  ADVISORY  WRITE 1900 fe:00:5325694 0 EOF\n\
                     2: POSIX  ADVISORY  WRITE 77 fe:00:5325694 0 EOF\n\
                     3: FLOCK  ADVISORY  READ 12 fe:00:42 0 EOF\n\
                     4: FLOCK  ADVISORY  READ 13 fe:00:42 0 EOF\n";
        assert_eq!(
            parse_lock_table(table, "fe:00:5325694"),
            (LockMode::Exclusive, vec![1834])
        );
        assert_eq!(
            parse_lock_table(table, "fe:00:42"),
            (LockMode::Shared, vec![12, 13])
        );
        assert_eq!(parse_lock_table(table, "fe:01:42").1, Vec::<u32>::new());
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_held_lock_is_seen_without_taking_it() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(held(dir.path(), LOCK_FILE), None, "no lock file");
        let a = DirLock::acquire(dir.path(), LOCK_FILE, LockMode::Exclusive, "run A").unwrap();
        let h = held(dir.path(), LOCK_FILE).expect("held");
        assert_eq!(h.mode, LockMode::Exclusive);
        assert_eq!(h.pids, vec![std::process::id()]);
        assert_eq!(h.note, "run A");
        // Looking did not take it: it is still held, and still refuses.
        assert!(DirLock::acquire(dir.path(), LOCK_FILE, LockMode::Shared, "b").is_err());
        drop(a);
        assert_eq!(held(dir.path(), LOCK_FILE), None, "released");
        let s1 = DirLock::acquire(dir.path(), LOCK_FILE, LockMode::Shared, "s1").unwrap();
        let s2 = DirLock::acquire(dir.path(), LOCK_FILE, LockMode::Shared, "s2").unwrap();
        let h = held(dir.path(), LOCK_FILE).expect("held");
        assert_eq!(
            (h.mode, h.pids.len(), h.note.as_str()),
            (LockMode::Shared, 2, "")
        );
        drop((s1, s2));
        assert_eq!(held(dir.path(), LOCK_FILE), None);
    }
}
