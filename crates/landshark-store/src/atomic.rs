//! Write-then-rename files.

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::StoreError;

/// Prefix of temporary files; anything starting with it is an unfinished
/// write and may be deleted.
pub const TEMP_PREFIX: &str = ".landshark-tmp-";

/// A file that appears at its destination only when [`AtomicFile::commit`]
/// succeeds. Dropped without commit, the temporary file is removed.
pub struct AtomicFile {
    dest: PathBuf,
    tmp: PathBuf,
    writer: Option<BufWriter<File>>,
    committed: bool,
}

impl AtomicFile {
    /// Starts writing `dest`. Fails without touching anything when `dest`
    /// exists and `overwrite` is false.
    pub fn create(dest: &Path, overwrite: bool) -> Result<Self, StoreError> {
        if !overwrite && dest.exists() {
            return Err(StoreError::Exists {
                path: dest.to_path_buf(),
            });
        }
        let dir = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            return Err(StoreError::io(
                &dir,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "the output directory does not exist; create it first",
                ),
            ));
        }
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        // Unique across processes and hosts sharing a file system.
        let nonce = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let tmp = dir.join(format!(
            "{TEMP_PREFIX}{}-{nonce}-{name}",
            std::process::id()
        ));
        let file = File::create(&tmp).map_err(|e| StoreError::io(&tmp, e))?;
        Ok(Self {
            dest: dest.to_path_buf(),
            tmp,
            writer: Some(BufWriter::new(file)),
            committed: false,
        })
    }

    /// The destination path.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// The writer of the temporary file.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("writer present until commit")
    }

    /// Takes the writer out, for APIs that want to own it; give it back
    /// with [`AtomicFile::commit_writer`].
    pub fn take_writer(&mut self) -> BufWriter<File> {
        self.writer.take().expect("writer present until commit")
    }

    /// Flushes, syncs and renames into place.
    pub fn commit(mut self) -> Result<(), StoreError> {
        let w = self.take_writer();
        self.commit_writer(w)
    }

    /// Commits with a writer previously taken by [`AtomicFile::take_writer`].
    pub fn commit_writer(mut self, writer: BufWriter<File>) -> Result<(), StoreError> {
        let file = writer
            .into_inner()
            .map_err(|e| StoreError::io(&self.tmp, e.into_error()))?;
        file.sync_all().map_err(|e| StoreError::io(&self.tmp, e))?;
        drop(file);
        fs::rename(&self.tmp, &self.dest).map_err(|e| StoreError::io(&self.dest, e))?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.committed {
            drop(self.writer.take());
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` to `dest` atomically.
pub fn write_bytes(dest: &Path, bytes: &[u8], overwrite: bool) -> Result<(), StoreError> {
    let mut f = AtomicFile::create(dest, overwrite)?;
    let tmp = f.tmp.clone();
    f.writer()
        .write_all(bytes)
        .map_err(|e| StoreError::io(&tmp, e))?;
    f.commit()
}

/// Removes leftover temporary files of interrupted runs in `dir`.
pub fn clean_temporaries(dir: &Path) -> std::io::Result<usize> {
    let mut n = 0;
    if let Ok(entries) = fs::read_dir(dir) {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(TEMP_PREFIX) {
                fs::remove_file(e.path())?;
                n += 1;
            }
        }
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn appears_only_on_commit() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.txt");
        let mut f = AtomicFile::create(&dest, false).unwrap();
        f.writer().write_all(b"hello").unwrap();
        assert!(!dest.exists());
        f.commit().unwrap();
        assert_eq!(fs::read(&dest).unwrap(), b"hello");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn dropped_without_commit_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.txt");
        {
            let mut f = AtomicFile::create(&dest, false).unwrap();
            f.writer().write_all(b"partial").unwrap();
        }
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn existing_file_is_refused_and_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.txt");
        fs::write(&dest, b"keep").unwrap();
        let e = AtomicFile::create(&dest, false).err().unwrap();
        assert!(e.to_string().contains("--force"), "{e}");
        assert_eq!(fs::read(&dest).unwrap(), b"keep");
        write_bytes(&dest, b"new", true).unwrap();
        assert_eq!(fs::read(&dest).unwrap(), b"new");
    }
}
