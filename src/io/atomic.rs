//! Atomic output: write to a temporary file in the target folder, then rename,
//! so an error midway never leaves a partial file.
use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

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
    let result = (|| {
        let mut f = OutputFile::new(std::fs::File::create(&tmp)?);
        fill(&mut f)?;
        let file = f.finish()?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(err)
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
