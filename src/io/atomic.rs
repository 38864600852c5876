//! Atomic output: write to a temporary file in the target folder, then rename,
//! so an error midway never leaves a partial file; and output *sets*: the files
//! of one run, swapped in together only when the whole set is complete.
//!
//! A run that writes several files (surface, pattern, report) opens an
//! [`OutputSet`] on its folder. While it is open, [`write_atomic_with`] into that
//! folder writes and syncs the temporary file but does not rename it: the
//! renames wait for [`OutputSet::commit`], which also removes what an earlier run
//! left under the set's names and did not write again. Until then the folder holds
//! the previous complete set, whatever happens to the run: an error drops the set
//! (its temporary files are removed), and [`interrupt`] (what a Ctrl-C handler
//! calls) removes every temporary file of the process, waiting for a commit in
//! progress to finish first, so an interruption never leaves half of each set.
use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// What the process is writing: every temporary file, with the set it belongs to
/// (`None`: a lone atomic write) and whether it is complete and synced.
struct Staged {
    tmp: PathBuf,
    target: PathBuf,
    set: Option<u64>,
    ready: bool,
}

struct Registry {
    /// open sets: id and folder (canonical)
    sets: Vec<(u64, PathBuf)>,
    staged: Vec<Staged>,
    next_id: u64,
    /// set by [`interrupt`]: nothing more is written or committed
    interrupted: bool,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry { sets: Vec::new(), staged: Vec::new(), next_id: 1, interrupted: false });

fn registry() -> std::sync::MutexGuard<'static, Registry> {
    // (a writer that panicked left the list consistent: every change is one push or retain)
    REGISTRY.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Stops all writing for good: removes every temporary file of the process (the
/// open sets' staged files and any lone atomic write in progress) and makes later
/// writes and commits fail. A commit in progress finishes first, so each folder
/// holds either its previous set or the new one whole. For a Ctrl-C handler, which
/// then exits.
pub fn interrupt() {
    let mut reg = registry();
    reg.interrupted = true;
    for s in reg.staged.drain(..) {
        let _ = std::fs::remove_file(&s.tmp);
    }
}

/// The files of one run in one folder, replaced together. See the module docs.
///
/// `names` are the file names the run may write there; on commit, those of them
/// the run did not write again are removed (a refusal leaves its report and no
/// stale surface beside it), except `keep` (the input, whatever its name).
#[derive(Debug)]
pub struct OutputSet {
    id: u64,
    dir: PathBuf,
    names: Vec<String>,
    keep: Option<PathBuf>,
}

impl OutputSet {
    /// Opens a set on `dir` (created if missing).
    ///
    /// # Errors
    /// [`Error::Output`] when the folder cannot be made.
    pub fn begin(dir: &Path, names: &[&str], keep: Option<&Path>) -> Result<Self> {
        let err = |e: std::io::Error| Error::Output { path: dir.to_path_buf(), reason: e.to_string() };
        std::fs::create_dir_all(dir).map_err(err)?;
        let canonical = std::fs::canonicalize(dir).map_err(err)?;
        let mut reg = registry();
        let id = reg.next_id;
        reg.next_id += 1;
        reg.sets.push((id, canonical.clone()));
        Ok(OutputSet { id, dir: canonical, names: names.iter().map(|n| n.to_string()).collect(), keep: keep.and_then(|k| std::fs::canonicalize(k).ok()) })
    }

    /// Whether a complete file of this name is staged.
    pub fn has(&self, name: &str) -> bool {
        registry().staged.iter().any(|s| s.set == Some(self.id) && s.ready && s.target.file_name().is_some_and(|n| n == name))
    }

    /// Drops what the set has staged so far (a write failed midway: the run writes
    /// a refusal instead); the set stays open.
    pub fn discard(&self) {
        let mut reg = registry();
        reg.staged.retain(|s| {
            let mine = s.set == Some(self.id);
            if mine {
                let _ = std::fs::remove_file(&s.tmp);
            }
            !mine
        });
    }

    /// Swaps the staged files in: removes the files of the set's names that were
    /// not written again (never `keep`), then renames each staged file over its
    /// name, `report.json` last. Holds the registry meanwhile, so [`interrupt`]
    /// waits until the folder holds the whole new set.
    ///
    /// # Errors
    /// [`Error::Output`] when a rename fails, or when the run was interrupted.
    pub fn commit(self) -> Result<()> {
        let mut reg = registry();
        if reg.interrupted {
            return Err(Error::Output { path: self.dir.clone(), reason: "interrupted".into() });
        }
        let mut mine: Vec<Staged> = Vec::new();
        let mut rest = Vec::new();
        for s in reg.staged.drain(..) {
            if s.set == Some(self.id) {
                mine.push(s);
            } else {
                rest.push(s);
            }
        }
        reg.staged = rest;
        for name in &self.names {
            let p = self.dir.join(name);
            let written = mine.iter().any(|s| s.ready && s.target.file_name().is_some_and(|n| n == name.as_str()));
            if !written && p.is_file() && std::fs::canonicalize(&p).ok() != self.keep {
                let _ = std::fs::remove_file(&p);
            }
        }
        // the report describes the set: it arrives last
        mine.sort_by_key(|s| s.target.file_name().is_some_and(|n| n == "report.json"));
        let mut failed = None;
        for s in &mine {
            if !s.ready {
                let _ = std::fs::remove_file(&s.tmp);
                continue;
            }
            if failed.is_some() {
                let _ = std::fs::remove_file(&s.tmp);
                continue;
            }
            if let Err(e) = std::fs::rename(&s.tmp, &s.target) {
                let _ = std::fs::remove_file(&s.tmp);
                failed = Some(Error::Output { path: s.target.clone(), reason: e.to_string() });
            }
        }
        match failed {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

impl Drop for OutputSet {
    // an uncommitted set leaves nothing behind; a committed one has nothing staged
    fn drop(&mut self) {
        self.discard();
        registry().sets.retain(|(id, _)| *id != self.id);
    }
}

/// Write `bytes` to `path` atomically (temp file in the same folder, fsync, rename).
///
/// # Errors
/// [`Error::Output`] naming the file when the folder is not writable or the disk is full.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Write to `path` atomically what `fill` writes into the temporary file (for
/// outputs produced piece by piece, so they need not be held in memory whole).
/// The file appears under its name only after `fill` succeeded and the data is on
/// disk; on any error the temporary file is removed.
///
/// # Errors
/// [`Error::Output`] naming the file when the folder is not writable, the disk is
/// full, or `fill` fails.
pub fn write_atomic_with<F>(path: &Path, fill: F) -> Result<()>
where
    F: FnOnce(&mut (dyn Write + Send)) -> std::io::Result<()>,
{
    let err = |e: std::io::Error| Error::Output { path: path.to_path_buf(), reason: e.to_string() };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let canonical_dir = std::fs::canonicalize(dir).ok();
    // the temporary file is made and listed under the registry's lock, so an
    // interruption either sees it (and removes it) or stops it being made
    let (file, set) = {
        let mut reg = registry();
        if reg.interrupted {
            return Err(err(std::io::Error::new(std::io::ErrorKind::Interrupted, "interrupted")));
        }
        let set = reg.sets.iter().rev().find(|(_, d)| Some(d) == canonical_dir.as_ref()).map(|(id, _)| *id);
        let file = std::fs::File::create(&tmp).map_err(err)?;
        reg.staged.retain(|s| s.tmp != tmp);
        reg.staged.push(Staged { tmp: tmp.clone(), target: path.to_path_buf(), set, ready: false });
        (file, set)
    };
    let unlist = |tmp: &Path| registry().staged.retain(|s| s.tmp != tmp);
    let result = (|| {
        let mut f = OutputFile::new(file);
        fill(&mut f)?;
        let file = f.finish()?;
        file.sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        unlist(&tmp);
        return Err(err(e));
    }
    if set.is_some() {
        // the set's commit renames it
        let mut reg = registry();
        match reg.staged.iter_mut().find(|s| s.tmp == tmp) {
            Some(s) => s.ready = true,
            // interrupted meanwhile: the file is gone
            None => return Err(err(std::io::Error::new(std::io::ErrorKind::Interrupted, "interrupted"))),
        }
        return Ok(());
    }
    let renamed = std::fs::rename(&tmp, path);
    if renamed.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    unlist(&tmp);
    renamed.map_err(err)
}

/// Alignment of direct writes: of the buffer, the file offset and the length (a
/// multiple of the logical block sizes in use, 512 and 4096 bytes).
const DIRECT_ALIGN: usize = 4096;

/// One aligned block of the staging buffer.
#[repr(C, align(4096))]
#[derive(Clone, Copy)]
struct Block([u8; DIRECT_ALIGN]);

/// The output file behind [`write_atomic_with`]. What it is given is staged in an
/// aligned buffer of [`OutputFile::STAGE`] bytes. A file that fills the buffer is
/// written with `O_DIRECT` on Linux, one full buffer at a time (the tail without
/// it): the data then goes from the buffer to the disk without the kernel copying
/// it into the page cache, which for the 288 MB OBJ of a 10⁶-vertex mesh took
/// ~0.2 CPU-s and page-cache reclaim besides. Where the file system refuses
/// direct writes, and for files smaller than the buffer, the writes go through the
/// page cache, and writeback is started every [`OutputFile::KICK`] bytes
/// (`sync_file_range(SYNC_FILE_RANGE_WRITE)`, which does not wait) so that the
/// final `fsync` only waits for the tail.
struct OutputFile {
    file: std::fs::File,
    /// staged bytes: the first `staged` bytes of the blocks
    blocks: Vec<Block>,
    staged: usize,
    /// whether direct writes were tried, and whether the descriptor has `O_DIRECT`
    tried_direct: bool,
    direct: bool,
    /// bytes written, and where the writeback last started (buffered writes)
    written: u64,
    kicked: u64,
}

impl OutputFile {
    const STAGE: usize = 8 << 20;
    const KICK: u64 = 16 << 20;

    fn new(file: std::fs::File) -> Self {
        Self { file, blocks: Vec::new(), staged: 0, tried_direct: false, direct: false, written: 0, kicked: 0 }
    }

    /// Writes the first `len` staged bytes (all of them direct: `len` a multiple of
    /// [`DIRECT_ALIGN`]).
    fn write_staged(&mut self, len: usize) -> std::io::Result<()> {
        let full = len / DIRECT_ALIGN;
        let part = len % DIRECT_ALIGN;
        let mut slices: Vec<std::io::IoSlice> = self.blocks[..full].iter().map(|b| std::io::IoSlice::new(&b.0)).collect();
        if part > 0 {
            slices.push(std::io::IoSlice::new(&self.blocks[full].0[..part]));
        }
        let mut rest = &mut slices[..];
        while !rest.is_empty() {
            // at most IOV_MAX slices per call
            let n = rest.len().min(1024);
            match self.file.write_vectored(&rest[..n]) {
                Ok(0) => return Err(std::io::ErrorKind::WriteZero.into()),
                Ok(k) => {
                    self.written += k as u64;
                    std::io::IoSlice::advance_slices(&mut rest, k);
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                // a file system that takes O_DIRECT at open but not these writes (or
                // a short write that left the offset unaligned): the page cache then
                Err(e) if self.direct && e.raw_os_error() == Some(EINVAL) => {
                    set_direct(&self.file, false);
                    self.direct = false;
                }
                Err(e) => return Err(e),
            }
        }
        if !self.direct {
            self.kick();
        }
        Ok(())
    }

    /// Goes on through the page cache.
    fn buffered(&mut self) {
        set_direct(&self.file, false);
        self.direct = false;
    }

    /// Starts the writeback of what was written through the page cache since the
    /// last start, once that is [`OutputFile::KICK`] bytes.
    fn kick(&mut self) {
        if self.written - self.kicked < Self::KICK {
            return;
        }
        #[cfg(target_os = "linux")]
        {
            use std::os::fd::AsRawFd;
            // SAFETY: a valid descriptor and range; the call only schedules writeback
            // (its failure is harmless: the final fsync writes everything anyway)
            unsafe {
                libc::sync_file_range(
                    self.file.as_raw_fd(),
                    self.kicked as libc::off64_t,
                    (self.written - self.kicked) as libc::off64_t,
                    libc::SYNC_FILE_RANGE_WRITE,
                );
            }
        }
        self.kicked = self.written;
    }

    /// Writes what is staged and returns the file (not yet synced).
    fn finish(mut self) -> std::io::Result<std::fs::File> {
        let aligned = self.staged / DIRECT_ALIGN * DIRECT_ALIGN;
        if self.direct && aligned > 0 {
            self.write_staged(aligned)?;
            // the tail, through the page cache (direct writes need whole blocks)
            if self.staged > aligned {
                self.buffered();
                let tail = self.blocks[aligned / DIRECT_ALIGN].0[..self.staged - aligned].to_vec();
                self.file.write_all(&tail)?;
            }
        } else {
            if self.direct {
                self.buffered();
            }
            self.write_staged(self.staged)?;
        }
        Ok(self.file)
    }
}

impl Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let mut rest = buf;
        while !rest.is_empty() {
            if self.staged == Self::STAGE {
                if !self.tried_direct {
                    self.tried_direct = true;
                    self.direct = set_direct(&self.file, true);
                }
                self.write_staged(Self::STAGE)?;
                self.staged = 0;
            }
            let (b, at) = (self.staged / DIRECT_ALIGN, self.staged % DIRECT_ALIGN);
            if b == self.blocks.len() {
                self.blocks.push(Block([0; DIRECT_ALIGN]));
            }
            let n = rest.len().min(DIRECT_ALIGN - at);
            self.blocks[b].0[at..at + n].copy_from_slice(&rest[..n]);
            self.staged += n;
            rest = &rest[n..];
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[cfg(target_os = "linux")]
const EINVAL: i32 = libc::EINVAL;
#[cfg(not(target_os = "linux"))]
const EINVAL: i32 = 22;

/// Sets or clears `O_DIRECT` on the file's descriptor; whether it is now set.
fn set_direct(file: &std::fs::File, on: bool) -> bool {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        let fd = file.as_raw_fd();
        // SAFETY: fcntl on a valid descriptor with F_GETFL / F_SETFL only reads or
        // changes its status flags
        unsafe {
            let flags = libc::fcntl(fd, libc::F_GETFL);
            if flags < 0 {
                return false;
            }
            let want = if on { flags | libc::O_DIRECT } else { flags & !libc::O_DIRECT };
            libc::fcntl(fd, libc::F_SETFL, want) == 0 && on
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (file, on);
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_set_appears_whole_on_commit_and_never_before() {
        let dir = tempfile::tempdir().expect("temp dir");
        let d = dir.path();
        let names = ["a.txt", "b.txt", "report.json"];
        // an earlier complete set
        for n in names {
            write_atomic(&d.join(n), b"old").expect("write");
        }
        let list = |d: &Path| {
            let mut v: Vec<String> = std::fs::read_dir(d).expect("list").map(|e| e.expect("entry").file_name().to_string_lossy().into_owned()).collect();
            v.sort();
            v
        };
        // a run that fails midway: the old set stays, nothing of the new one
        {
            let set = OutputSet::begin(d, &names, None).expect("set");
            write_atomic(&d.join("a.txt"), b"new").expect("write");
            assert!(set.has("a.txt"));
            assert_eq!(std::fs::read(d.join("a.txt")).expect("read"), b"old");
        }
        assert_eq!(list(d), ["a.txt", "b.txt", "report.json"]);
        assert_eq!(std::fs::read(d.join("a.txt")).expect("read"), b"old");
        // a run that stages a and the report, then drops them and writes a refusal:
        // a and b (not written again) go on commit
        let set = OutputSet::begin(d, &names, None).expect("set");
        write_atomic(&d.join("a.txt"), b"new").expect("write");
        write_atomic(&d.join("report.json"), b"new report").expect("write");
        assert_eq!(std::fs::read(d.join("report.json")).expect("read"), b"old");
        // discard drops what was staged; the set goes on
        set.discard();
        assert!(!set.has("a.txt"));
        write_atomic(&d.join("report.json"), b"refusal").expect("write");
        set.commit().expect("commit");
        assert_eq!(list(d), ["report.json"]);
        assert_eq!(std::fs::read(d.join("report.json")).expect("read"), b"refusal");
        // a file outside any set is renamed at once
        let other = tempfile::tempdir().expect("temp dir");
        let _set = OutputSet::begin(d, &names, None).expect("set");
        write_atomic(&other.path().join("x"), b"x").expect("write");
        assert_eq!(std::fs::read(other.path().join("x")).expect("read"), b"x");
    }

    #[test]
    fn a_commit_never_removes_the_file_it_keeps() {
        let dir = tempfile::tempdir().expect("temp dir");
        let input = dir.path().join("surface.obj");
        std::fs::write(&input, b"v 0 0 0").expect("write");
        let set = OutputSet::begin(dir.path(), &["surface.obj", "report.json"], Some(&input)).expect("set");
        write_atomic(&dir.path().join("report.json"), b"{}").expect("write");
        set.commit().expect("commit");
        assert_eq!(std::fs::read(&input).expect("read"), b"v 0 0 0");
    }

    #[test]
    fn large_and_small_outputs_are_written_whole() {
        let dir = tempfile::tempdir().expect("temp dir");
        // sizes around the staging buffer and the block size
        for len in [0usize, 1, 4095, 4096, 4097, OutputFile::STAGE - 1, OutputFile::STAGE, OutputFile::STAGE + 1, 3 * OutputFile::STAGE + 12345] {
            let data: Vec<u8> = (0..len).map(|i| (i * 7 + i / 4096) as u8).collect();
            let path = dir.path().join(format!("out{len}.bin"));
            // written in uneven pieces
            write_atomic_with(&path, |w| {
                for piece in data.chunks(1 << 20 | 123) {
                    w.write_all(piece)?;
                }
                Ok(())
            })
            .expect("write");
            let back = std::fs::read(&path).expect("read back");
            assert!(back == data, "length {len}: {} bytes read back", back.len());
        }
        // no temporary file is left
        let names: Vec<String> = std::fs::read_dir(dir.path()).expect("list").map(|e| e.expect("entry").file_name().to_string_lossy().into_owned()).collect();
        assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
    }
}
