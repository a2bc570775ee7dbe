//! Write-then-rename files, their digests, and the temporaries they leave.
//!
//! Every file landshark writes goes to a temporary beside its destination
//! (`tempfile`'s [`NamedTempFile`], named `.landshark-tmp-NAME-XXXXXX`),
//! is synced, then moved into place by `persist` (or `persist_noclobber`,
//! which refuses atomically when the destination appeared meanwhile), and
//! the directory is synced so that the rename itself survives a crash.
//! Scratch files ([`Durability::Scratch`]: a sweep's chunks and their
//! markers, always verified against their digests before they are read
//! again) skip the two syncs: the rename is as atomic, and a file lost or
//! garbled by a crash of the machine costs a recomputation, never a wrong
//! result.
//!
//! While a temporary is being written its writer holds an exclusive
//! advisory lock on it. A temporary whose lock can be taken therefore
//! belongs to a process that died (kill -9, power loss): the next run
//! removes it ([`clean_stale_temporaries`]) without touching the
//! temporaries of runs still writing beside it (other shards of a job
//! array). Temporaries of this process are also listed in a registry, so
//! that a signal handler can remove them ([`remove_live_temporaries`]).

use std::collections::BTreeSet;
use std::fs::{self, File};
use std::io::{self, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use sha2::{Digest, Sha256};
use tempfile::NamedTempFile;

use crate::StoreError;

/// Prefix of temporary files; anything starting with it is an unfinished
/// write of landshark.
pub const TEMP_PREFIX: &str = ".landshark-tmp-";

/// Temporaries of this process not yet persisted or removed.
static LIVE: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

fn live() -> std::sync::MutexGuard<'static, BTreeSet<PathBuf>> {
    // A panic while holding the lock leaves a usable set.
    LIVE.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Removes every temporary file this process is writing. Only for signal
/// handlers and other exits, just before the process ends: nothing
/// half-written stays. The set stays locked afterwards, so that no thread
/// can start a temporary between this removal and the exit (a 1-thread
/// sweep interrupted as it began `cells.parquet` kept that file's
/// temporary, once in three tries); a thread that tries waits until the
/// process is gone. Returns how many were removed.
pub fn remove_live_temporaries() -> usize {
    let mut set = live();
    let removed = remove_from(&mut set, |_| true);
    std::mem::forget(set);
    removed
}

/// [`remove_live_temporaries`] for the temporaries that `select` picks.
/// The set stays usable.
pub fn remove_live_temporaries_where(select: impl Fn(&Path) -> bool) -> usize {
    remove_from(&mut live(), select)
}

/// Removes the temporaries of `set` that `select` picks, from the set and
/// from the disk; how many files were removed.
fn remove_from(set: &mut BTreeSet<PathBuf>, select: impl Fn(&Path) -> bool) -> usize {
    let chosen: Vec<PathBuf> = set.iter().filter(|p| select(p)).cloned().collect();
    chosen
        .iter()
        .filter(|p| {
            set.remove(*p);
            fs::remove_file(p).is_ok()
        })
        .count()
}

/// The bytes of `path` if it holds at most `max`, `None` if it holds more
/// (read no further: a path such as /dev/zero would otherwise be read
/// until memory runs out).
pub fn read_at_most(path: &Path, max: u64) -> io::Result<Option<Vec<u8>>> {
    let mut bytes = Vec::new();
    File::open(path)?
        .take(max.saturating_add(1))
        .read_to_end(&mut bytes)?;
    Ok((bytes.len() as u64 <= max).then_some(bytes))
}

/// Hex SHA-256 of a byte string.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// The hash a file's digest is taken with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DigestKind {
    /// SHA-256: results, their markers, shards, plots and specs, which
    /// users check with `sha256sum -c`.
    #[default]
    Sha256,
    /// XXH3-128: scratch files only landshark reads back (a sweep's
    /// chunks), hashed when written and again when verified, against
    /// accidental damage (a torn write, a flipped bit, a stale file), not
    /// against someone who could rewrite the marker beside them as easily.
    /// It hashes about 4x faster than BLAKE3 here, and chunks are most of
    /// the bytes a sweep writes (docs/BENCHMARKS.md, eighteenth pass);
    /// `xxhsum -c` checks their markers.
    Xxh3,
}

impl DigestKind {
    /// The digest a manifest lists: XXH3-128 for `*.xxh128` (xxhsum's
    /// name for such a file), else SHA-256.
    pub fn of_manifest(path: &Path) -> Self {
        match path.extension() {
            Some(e) if e == "xxh128" => DigestKind::Xxh3,
            _ => DigestKind::Sha256,
        }
    }

    /// Its name, for messages.
    pub fn label(self) -> &'static str {
        match self {
            DigestKind::Sha256 => "SHA-256",
            DigestKind::Xxh3 => "XXH3-128",
        }
    }

    /// Hex digits of its digest in a manifest.
    pub fn hex_len(self) -> usize {
        match self {
            DigestKind::Sha256 => 64,
            DigestKind::Xxh3 => 32,
        }
    }

    fn hasher(self) -> Hasher {
        match self {
            DigestKind::Sha256 => Hasher::Sha256(Box::default()),
            DigestKind::Xxh3 => Hasher::Xxh3(Box::default()),
        }
    }
}

/// A running digest of either kind (boxed: a hasher's state is larger
/// than the writer it rides in).
enum Hasher {
    Sha256(Box<Sha256>),
    Xxh3(Box<xxhash_rust::xxh3::Xxh3>),
}

impl Hasher {
    fn update(&mut self, bytes: &[u8]) {
        match self {
            Hasher::Sha256(h) => h.update(bytes),
            Hasher::Xxh3(h) => h.update(bytes),
        }
    }

    fn finish_hex(self) -> String {
        match self {
            Hasher::Sha256(h) => hex(&h.finalize()),
            // Big-endian, as xxhsum prints it (its canonical form).
            Hasher::Xxh3(h) => hex(&h.digest128().to_be_bytes()),
        }
    }
}

/// Hex SHA-256 of a file's contents, read in pieces.
pub fn sha256_file(path: &Path) -> Result<String, StoreError> {
    digest_file(path, DigestKind::Sha256)
}

/// Hex digest of a file's contents, read in pieces.
pub fn digest_file(path: &Path, kind: DigestKind) -> Result<String, StoreError> {
    let mut f = File::open(path).map_err(|e| StoreError::io(path, e))?;
    let mut h = kind.hasher();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).map_err(|e| StoreError::io(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finish_hex())
}

/// A writer that hashes what passes through it, so that a file's digest
/// is known when it is written without reading it back.
pub struct HashingWriter<W: Write> {
    inner: W,
    hasher: Hasher,
}

impl<W: Write> HashingWriter<W> {
    fn new(inner: W, kind: DigestKind) -> Self {
        Self {
            inner,
            hasher: kind.hasher(),
        }
    }
}

impl<W: Write> Write for HashingWriter<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// The writer of an [`AtomicFile`]: buffered, then hashed as it goes into
/// the temporary. The hasher sits under the buffer so that it sees 64 KiB
/// at a time rather than an encoder's every small write: a hash's
/// per-call cost then falls on 64 KiB, not on a few bytes (BLAKE3, used
/// for scratch files until the eighteenth pass, hashed long inputs several
/// 1 KiB chunks at once, short ones one at a time: docs/BENCHMARKS.md,
/// eleventh pass).
pub type AtomicWriter = BufWriter<HashingWriter<NamedTempFile>>;

/// What kind of thing a path is, for refusals.
fn kind_of(meta: &fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_symlink() {
        return "symbolic link";
    }
    if t.is_dir() {
        return "directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "FIFO";
        }
        if t.is_char_device() {
            return "character device";
        }
        if t.is_block_device() {
            return "block device";
        }
        if t.is_socket() {
            return "socket";
        }
    }
    "special file"
}

/// Checks that `dest` is absent or a regular file that may be replaced.
pub fn check_replaceable(dest: &Path, overwrite: bool) -> Result<(), StoreError> {
    match fs::symlink_metadata(dest) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(StoreError::io(dest, e)),
        Ok(m) if !m.file_type().is_file() => Err(StoreError::NotRegular {
            path: dest.to_path_buf(),
            kind: kind_of(&m),
        }),
        Ok(_) if !overwrite => Err(StoreError::Exists {
            path: dest.to_path_buf(),
        }),
        Ok(_) => Ok(()),
    }
}

/// The directory a destination lives in.
fn parent_dir(dest: &Path) -> PathBuf {
    match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Syncs a directory, so that a rename in it is durable.
pub fn sync_dir(dir: &Path) -> Result<(), StoreError> {
    #[cfg(unix)]
    {
        File::open(dir)
            .and_then(|d| d.sync_all())
            .map_err(|e| StoreError::io(dir, e))?;
    }
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

fn taken(tmp: &Path) -> StoreError {
    StoreError::io(
        tmp,
        io::Error::other("the writer was taken and not given back"),
    )
}

/// How far [`AtomicFile::commit`] pushes a file towards the disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Durability {
    /// The file is synced before the rename and its directory after it:
    /// the file survives a crash of the machine (power loss, kernel panic)
    /// once committed. For results, markers of results, plots and specs.
    #[default]
    Synced,
    /// Renamed into place without either sync: the file survives the death
    /// of the process (kill -9; the kernel keeps what was written) but not
    /// necessarily a crash of the machine, after which it may be missing,
    /// empty or stale. Only for scratch files that are verified against a
    /// digest before they are read again (a sweep's chunks and their
    /// markers), where such a loss costs a recomputation. The syncs cost
    /// the saving thread waits on the disk, and a synced file also costs
    /// more to remove (docs/BENCHMARKS.md, seventh pass).
    Scratch,
}

/// A file that appears at its destination only when [`AtomicFile::commit`]
/// succeeds. Dropped without commit, the temporary file is removed.
pub struct AtomicFile {
    dest: PathBuf,
    tmp: PathBuf,
    overwrite: bool,
    durability: Durability,
    writer: Option<AtomicWriter>,
    writeback: Background,
}

/// Where an [`AtomicFile`]'s background syncs stand.
enum Background {
    /// None asked for yet.
    NotStarted,
    Syncing(Writeback),
    /// The thread or its handle could not be had: the commit's own sync
    /// does all the work, as it would without background syncs.
    Unavailable,
}

/// Syncs a file's data on a thread of its own while the file is still
/// being written, so that the sync before the rename finds little left to
/// write: the disk works while the encoder does. Requests that arrive
/// during a sync are served by one more sync. fig2's `cells.parquet`
/// (11.6 MB) waited 18-21 ms on its final sync; 736 MB (the 1025^2 sweep)
/// take 0.85 s to sync at once on this machine (docs/BENCHMARKS.md,
/// twelfth pass).
struct Writeback {
    requests: std::sync::mpsc::Sender<()>,
    thread: std::thread::JoinHandle<io::Result<()>>,
}

impl Writeback {
    fn start(file: File) -> io::Result<Self> {
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("landshark-writeback".into())
            .spawn(move || {
                while rx.recv().is_ok() {
                    while rx.try_recv().is_ok() {}
                    file.sync_data()?;
                }
                Ok(())
            })?;
        Ok(Self {
            requests: tx,
            thread,
        })
    }

    fn request(&self) {
        // A thread that stopped on an error reports it at `finish`.
        let _ = self.requests.send(());
    }

    /// Waits for the syncs asked for; the first error of any of them.
    fn finish(self) -> io::Result<()> {
        let Self { requests, thread } = self;
        // No more requests: the thread ends after its last sync.
        drop(requests);
        thread
            .join()
            .unwrap_or_else(|_| Err(io::Error::other("the background sync's thread panicked")))
    }
}

impl AtomicFile {
    /// Starts writing `dest`. Fails without touching anything when `dest`
    /// exists and `overwrite` is false, and always when `dest` is not a
    /// regular file (a symlink, FIFO, device or directory is never replaced).
    pub fn create(dest: &Path, overwrite: bool) -> Result<Self, StoreError> {
        Self::create_with_digest(dest, overwrite, DigestKind::Sha256)
    }

    /// [`AtomicFile::create`], with the digest [`AtomicFile::commit`]
    /// returns taken by `digest`.
    pub fn create_with_digest(
        dest: &Path,
        overwrite: bool,
        digest: DigestKind,
    ) -> Result<Self, StoreError> {
        check_replaceable(dest, overwrite)?;
        let dir = parent_dir(dest);
        if !dir.is_dir() {
            return Err(StoreError::NoDirectory { path: dir });
        }
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let prefix = format!("{TEMP_PREFIX}{name}-");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix);
        // Results are shared: the permissions of an ordinary new file
        // (0666 less the umask), not the 0600 of a private temporary.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(fs::Permissions::from_mode(0o666));
        }
        // The set of live temporaries is held from before the file exists
        // until it is in the set: a signal handler's
        // `remove_live_temporaries` (on another thread) waits for it, so
        // no temporary is ever on disk without being in the set.
        let mut live_set = live();
        let tmp = builder.tempfile_in(&dir).map_err(|e| {
            // Named after the file asked for: the temporary's random name
            // means nothing to the reader.
            let text = e.to_string();
            let why = text.split(" at path ").next().unwrap_or(&text);
            StoreError::io(
                dest,
                io::Error::new(
                    e.kind(),
                    format!(
                        "cannot create a file in {} to write it: {why}",
                        dir.display()
                    ),
                ),
            )
        })?;
        // Held until the file is persisted or dropped: tells a later run
        // that this temporary is still being written.
        tmp.as_file()
            .try_lock()
            .map_err(|e| StoreError::io(tmp.path(), io::Error::other(e.to_string())))?;
        let path = tmp.path().to_path_buf();
        live_set.insert(path.clone());
        drop(live_set);
        Ok(Self {
            dest: dest.to_path_buf(),
            tmp: path,
            overwrite,
            durability: Durability::Synced,
            writer: Some(BufWriter::with_capacity(
                1 << 16,
                HashingWriter::new(tmp, digest),
            )),
            writeback: Background::NotStarted,
        })
    }

    /// Asks for what has reached the temporary so far to be synced in the
    /// background ([`Durability::Synced`] files only; a scratch file is
    /// never synced), so that [`AtomicFile::commit`]'s sync has less to
    /// wait for. An error of such a sync fails the commit (after a failed
    /// sync the kernel may call the pages clean, so a later sync would not
    /// tell). When no thread or handle can be had, nothing is synced
    /// early and the commit's sync does it all.
    pub fn sync_in_background(&mut self) {
        if self.durability != Durability::Synced {
            return;
        }
        if let Background::NotStarted = self.writeback {
            // A handle of its own: the writer may be owned by an encoder.
            let started = fs::OpenOptions::new()
                .write(true)
                .open(&self.tmp)
                .and_then(Writeback::start);
            self.writeback = match started {
                Ok(wb) => Background::Syncing(wb),
                Err(_) => Background::Unavailable,
            };
        }
        if let Background::Syncing(wb) = &self.writeback {
            wb.request();
        }
    }

    /// Sets how the commit syncs ([`Durability::Synced`] unless set).
    pub fn set_durability(&mut self, durability: Durability) {
        self.durability = durability;
    }

    /// The destination path.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// The writer of the temporary file.
    pub fn writer(&mut self) -> Result<&mut AtomicWriter, StoreError> {
        let tmp = &self.tmp;
        self.writer.as_mut().ok_or_else(|| taken(tmp))
    }

    /// Takes the writer out, for APIs that want to own it; give it back
    /// with [`AtomicFile::commit_writer`].
    pub fn take_writer(&mut self) -> Result<AtomicWriter, StoreError> {
        self.writer.take().ok_or_else(|| taken(&self.tmp))
    }

    /// Flushes, syncs (as its [`Durability`] says) and moves into place;
    /// returns the digest (hex; SHA-256 unless
    /// [`AtomicFile::create_with_digest`] chose another) of the contents.
    pub fn commit(mut self) -> Result<String, StoreError> {
        let w = self.take_writer()?;
        self.commit_writer(w)
    }

    /// Commits with a writer previously taken by [`AtomicFile::take_writer`].
    pub fn commit_writer(mut self, writer: AtomicWriter) -> Result<String, StoreError> {
        let HashingWriter { inner: tmp, hasher } = writer
            .into_inner()
            .map_err(|e| StoreError::write(&self.dest, e.into_error()))?;
        if let Background::Syncing(wb) =
            std::mem::replace(&mut self.writeback, Background::NotStarted)
        {
            wb.finish().map_err(|e| StoreError::write(&self.dest, e))?;
        }
        let digest = hasher.finish_hex();
        let synced = self.durability == Durability::Synced;
        if synced {
            tmp.as_file()
                .sync_all()
                .map_err(|e| StoreError::write(&self.dest, e))?;
        }
        let result = if self.overwrite {
            check_replaceable(&self.dest, true)?;
            tmp.persist(&self.dest)
        } else {
            tmp.persist_noclobber(&self.dest)
        };
        match result {
            Ok(_) => {}
            Err(e) if e.error.kind() == io::ErrorKind::AlreadyExists => {
                return Err(StoreError::Exists {
                    path: self.dest.clone(),
                })
            }
            Err(e) => return Err(StoreError::write(&self.dest, e.error)),
        }
        live().remove(&self.tmp);
        if synced {
            sync_dir(&parent_dir(&self.dest))?;
        }
        Ok(digest)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // The NamedTempFile, if still here, removes itself.
        drop(self.writer.take());
        live().remove(&self.tmp);
    }
}

/// Writes `bytes` to `dest` atomically and synced; returns their SHA-256
/// (hex).
pub fn write_bytes(dest: &Path, bytes: &[u8], overwrite: bool) -> Result<String, StoreError> {
    write_bytes_with(dest, bytes, overwrite, Durability::Synced)
}

/// [`write_bytes`] with the given [`Durability`].
pub fn write_bytes_with(
    dest: &Path,
    bytes: &[u8],
    overwrite: bool,
    durability: Durability,
) -> Result<String, StoreError> {
    let mut f = AtomicFile::create(dest, overwrite)?;
    f.set_durability(durability);
    let d = f.dest.clone();
    f.writer()?
        .write_all(bytes)
        .map_err(|e| StoreError::write(&d, e))?;
    f.commit()
}

/// Removes the temporaries left in `dir` by landshark processes that died
/// (their lock is free); leaves those still being written. Returns the
/// paths removed.
pub fn clean_stale_temporaries(dir: &Path) -> Result<Vec<PathBuf>, StoreError> {
    let mut removed = Vec::new();
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(removed),
        Err(e) => return Err(StoreError::io(dir, e)),
    };
    for e in entries.flatten() {
        if !e.file_name().to_string_lossy().starts_with(TEMP_PREFIX)
            || !e.file_type().is_ok_and(|t| t.is_file())
        {
            continue;
        }
        let path = e.path();
        let Ok(f) = File::open(&path) else { continue };
        if f.try_lock().is_ok() {
            fs::remove_file(&path).map_err(|e| StoreError::io(&path, e))?;
            removed.push(path);
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn appears_only_on_commit_with_its_digest() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.txt");
        let mut f = AtomicFile::create(&dest, false).unwrap();
        f.writer().unwrap().write_all(b"hello").unwrap();
        assert!(!dest.exists());
        let d = f.commit().unwrap();
        assert_eq!(fs::read(&dest).unwrap(), b"hello");
        assert_eq!(names(dir.path()), ["a.txt"]);
        assert_eq!(d, sha256_file(&dest).unwrap());
        assert_eq!(d, sha256_hex(b"hello"));
        assert_eq!(
            d,
            "2cf24dba5fb0a30e26e83b2ac5b9e29e1b161e5c1fa7425e73043362938b9824"
        );
    }

    /// A file created for an XXH3-128 digest commits with it. The expected
    /// digests are the reference implementation's (Python's `xxhash` 4.1.0
    /// on libxxhash 0.8.4, `xxh3_128_hexdigest`), for a short input and
    /// for one longer than the writer's 64 KiB buffer, written in uneven
    /// pieces, so that the streaming update is checked too.
    #[test]
    fn an_xxh3_digest_is_the_reference_implementations() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.txt");
        let mut f = AtomicFile::create_with_digest(&dest, false, DigestKind::Xxh3).unwrap();
        f.writer().unwrap().write_all(b"hello").unwrap();
        let d = f.commit().unwrap();
        assert_eq!(d, "b5e9c1ad071b3e7fc779cfaa5e523818");
        assert_eq!(d, digest_file(&dest, DigestKind::Xxh3).unwrap());
        assert_ne!(d, sha256_file(&dest).unwrap());
        let long: Vec<u8> = (0..200_000u32).map(|i| ((i * 7) % 251) as u8).collect();
        let dest = dir.path().join("b.bin");
        let mut f = AtomicFile::create_with_digest(&dest, false, DigestKind::Xxh3).unwrap();
        for piece in long.chunks(9_999) {
            f.writer().unwrap().write_all(piece).unwrap();
        }
        let d = f.commit().unwrap();
        assert_eq!(d, "73c62650ae930dd5e721d023f1ec7ef6");
        assert_eq!(d, digest_file(&dest, DigestKind::Xxh3).unwrap());
        assert_eq!(
            DigestKind::of_manifest(Path::new("x/chunk-000001.xxh128")),
            DigestKind::Xxh3
        );
        assert_eq!(
            DigestKind::of_manifest(Path::new("x/chunk-000001.b3")),
            DigestKind::Sha256
        );
        assert_eq!(
            DigestKind::of_manifest(Path::new("complete.sha256")),
            DigestKind::Sha256
        );
    }

    /// Skipping the syncs changes nothing a process can see: the file
    /// appears only on commit, whole, with the same digest, refusing an
    /// existing destination the same way, and leaves no temporary.
    #[test]
    fn a_scratch_commit_is_a_synced_one_without_the_syncs() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.bin"), dir.path().join("b.bin"));
        let bytes: Vec<u8> = (0..200_000u32).map(|i| (i * 7 % 251) as u8).collect();
        let synced = write_bytes(&a, &bytes, false).unwrap();
        let mut f = AtomicFile::create(&b, false).unwrap();
        f.set_durability(Durability::Scratch);
        f.writer().unwrap().write_all(&bytes).unwrap();
        assert!(!b.exists(), "nothing under the final name before commit");
        let scratch = f.commit().unwrap();
        assert_eq!(scratch, synced);
        assert_eq!(fs::read(&b).unwrap(), bytes);
        assert_eq!(sha256_file(&b).unwrap(), scratch);
        assert_eq!(names(dir.path()), ["a.bin", "b.bin"]);
        let e = write_bytes_with(&b, b"x", false, Durability::Scratch).unwrap_err();
        assert!(matches!(e, StoreError::Exists { .. }), "{e}");
        assert_eq!(
            fs::read(&b).unwrap(),
            bytes,
            "the refused write left it as it was"
        );
    }

    #[cfg(unix)]
    #[test]
    fn results_get_the_permissions_of_an_ordinary_new_file() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let ours = dir.path().join("ours.txt");
        write_bytes(&ours, b"x", false).unwrap();
        let plain = dir.path().join("plain.txt");
        fs::write(&plain, b"x").unwrap();
        let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&ours), mode(&plain));
    }

    #[test]
    fn dropped_without_commit_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.txt");
        {
            let mut f = AtomicFile::create(&dest, false).unwrap();
            f.writer().unwrap().write_all(b"partial").unwrap();
        }
        assert!(names(dir.path()).is_empty());
    }

    /// Syncs asked for while the file is written change nothing in what
    /// is committed, and a file dropped after them still leaves nothing.
    #[test]
    fn background_syncs_change_nothing_committed() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.bin");
        let mut f = AtomicFile::create(&dest, false).unwrap();
        let mut expected = Vec::new();
        for i in 0..5u8 {
            let part = vec![i; 100_000];
            f.writer().unwrap().write_all(&part).unwrap();
            f.writer().unwrap().flush().unwrap();
            expected.extend_from_slice(&part);
            f.sync_in_background();
            f.sync_in_background();
        }
        assert!(matches!(f.writeback, Background::Syncing(_)));
        let digest = f.commit().unwrap();
        assert_eq!(fs::read(&dest).unwrap(), expected);
        assert_eq!(digest, sha256_hex(&expected));
        assert_eq!(names(dir.path()), ["a.bin"]);

        let other = dir.path().join("b.bin");
        {
            let mut f = AtomicFile::create(&other, false).unwrap();
            f.writer().unwrap().write_all(b"partial").unwrap();
            f.sync_in_background();
        }
        assert_eq!(names(dir.path()), ["a.bin"]);
    }

    /// A scratch file is never synced, in the background either.
    #[test]
    fn a_scratch_file_is_not_synced_in_the_background() {
        let dir = tempfile::tempdir().unwrap();
        let mut f = AtomicFile::create(&dir.path().join("s.bin"), false).unwrap();
        f.set_durability(Durability::Scratch);
        f.writer().unwrap().write_all(b"scratch").unwrap();
        f.sync_in_background();
        assert!(matches!(f.writeback, Background::NotStarted));
        f.commit().unwrap();
    }

    #[test]
    fn existing_file_is_refused_and_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.txt");
        fs::write(&dest, b"keep").unwrap();
        let e = AtomicFile::create(&dest, false).err().unwrap();
        assert!(matches!(e, StoreError::Exists { .. }), "{e}");
        assert!(!e.to_string().contains("--force"), "no CLI words: {e}");
        assert_eq!(fs::read(&dest).unwrap(), b"keep");
        write_bytes(&dest, b"new", true).unwrap();
        assert_eq!(fs::read(&dest).unwrap(), b"new");
    }

    #[test]
    fn a_destination_that_appears_meanwhile_is_not_clobbered() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.txt");
        let mut f = AtomicFile::create(&dest, false).unwrap();
        f.writer().unwrap().write_all(b"mine").unwrap();
        fs::write(&dest, b"theirs").unwrap();
        assert!(matches!(f.commit(), Err(StoreError::Exists { .. })));
        assert_eq!(fs::read(&dest).unwrap(), b"theirs");
        assert_eq!(names(dir.path()), ["a.txt"]);
    }

    #[cfg(unix)]
    #[test]
    fn special_files_are_never_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("target.txt");
        fs::write(&target, b"keep").unwrap();
        let link = dir.path().join("link.txt");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let e = write_bytes(&link, b"x", true).unwrap_err();
        assert!(e.to_string().contains("symbolic link"), "{e}");
        let e = write_bytes(Path::new("/dev/null"), b"x", true).unwrap_err();
        assert!(e.to_string().contains("character device"), "{e}");
        let e = write_bytes(dir.path(), b"x", true).unwrap_err();
        assert!(e.to_string().contains("directory"), "{e}");
        assert_eq!(fs::read(&target).unwrap(), b"keep");
        assert!(fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
    }

    #[test]
    fn stale_temporaries_are_cleaned_and_live_ones_kept() {
        let dir = tempfile::tempdir().unwrap();
        // A temporary of a dead writer: nobody holds its lock.
        let stale = dir.path().join(format!("{TEMP_PREFIX}x.parquet-abc"));
        fs::write(&stale, b"half").unwrap();
        let mut live_file = AtomicFile::create(&dir.path().join("y.txt"), false).unwrap();
        live_file.writer().unwrap().write_all(b"writing").unwrap();
        let removed = clean_stale_temporaries(dir.path()).unwrap();
        assert_eq!(removed, vec![stale.clone()]);
        assert!(!stale.exists());
        assert_eq!(names(dir.path()).len(), 1, "the live temporary stays");
        live_file.commit().unwrap();
        assert_eq!(names(dir.path()), ["y.txt"]);
    }

    #[test]
    fn live_temporaries_can_be_removed_by_a_signal_handler() {
        let dir = tempfile::tempdir().unwrap();
        let mut f = AtomicFile::create(&dir.path().join("z.txt"), false).unwrap();
        f.writer().unwrap().write_all(b"partial").unwrap();
        assert_eq!(names(dir.path()).len(), 1);
        let here = dir.path().to_path_buf();
        assert_eq!(remove_live_temporaries_where(|p| p.starts_with(&here)), 1);
        assert!(names(dir.path()).is_empty());
    }
}
