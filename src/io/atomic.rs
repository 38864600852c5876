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
        let mut f = EarlyWriteback::new(std::fs::File::create(&tmp)?);
        fill(&mut f)?;
        f.file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(err)
}

/// A file that starts the kernel's writeback of what it was given every
/// [`EarlyWriteback::STEP`] bytes (Linux `sync_file_range(SYNC_FILE_RANGE_WRITE)`,
/// which does not wait), so that the disk writes while the rest is still being
/// produced and the final `fsync` only waits for the tail: for a 288 MB OBJ that
/// wait was 0.15 s. Elsewhere it is the plain file.
struct EarlyWriteback {
    file: std::fs::File,
    written: u64,
    started: u64,
}

impl EarlyWriteback {
    const STEP: u64 = 16 << 20;

    fn new(file: std::fs::File) -> Self {
        Self { file, written: 0, started: 0 }
    }

    fn kick(&mut self) {
        if self.written - self.started < Self::STEP {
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
                    self.started as libc::off64_t,
                    (self.written - self.started) as libc::off64_t,
                    libc::SYNC_FILE_RANGE_WRITE,
                );
            }
        }
        self.started = self.written;
    }
}

impl Write for EarlyWriteback {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.file.write(buf)?;
        self.written += n as u64;
        self.kick();
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}
