//! Resource limits for the mesh importers.
//!
//! Every importer compares the sizes an input file *declares* (a glTF accessor
//! count, a GLB chunk length, the number of `v` lines of an OBJ) with these limits
//! and with the bytes that are really there *before* it allocates memory for them,
//! so a small hostile file cannot make the process reserve gigabytes.
use crate::error::{Error, Result};
use std::io::Read;
use std::path::Path;

/// Upper bounds applied while importing a mesh.
///
/// The defaults are far above any mesh the fitting pipeline can use; lower them
/// when reading files from untrusted sources on a small machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImportLimits {
    /// Largest input file (and, for glTF, largest external buffer file) read, in bytes.
    /// Default 2 GiB.
    pub max_file_bytes: u64,
    /// Largest number of vertices in the resulting mesh. Default 50 million.
    pub max_vertices: usize,
    /// Largest number of triangles in the resulting mesh. Default 100 million.
    pub max_triangles: usize,
    /// Deepest node hierarchy followed in a glTF scene (a root node has depth 1).
    /// Default 64.
    pub max_nesting: usize,
}

impl Default for ImportLimits {
    fn default() -> Self {
        ImportLimits { max_file_bytes: 2 * 1024 * 1024 * 1024, max_vertices: 50_000_000, max_triangles: 100_000_000, max_nesting: 64 }
    }
}

impl ImportLimits {
    /// Error unless `count` vertices fit within [`ImportLimits::max_vertices`].
    ///
    /// `path` and `at` (where the count comes from, e.g. "line 12" or "accessor 3")
    /// are used for the message.
    ///
    /// # Errors
    /// [`Error::Input`] when the limit is exceeded.
    pub fn check_vertices(&self, path: &Path, at: &str, count: u64) -> Result<()> {
        if count > self.max_vertices as u64 {
            return Err(Error::Input {
                path: path.to_path_buf(),
                reason: format!("{at}: {count} vertices exceed the import limit of {} vertices", self.max_vertices),
            });
        }
        Ok(())
    }

    /// Error unless `count` triangles fit within [`ImportLimits::max_triangles`].
    ///
    /// # Errors
    /// [`Error::Input`] when the limit is exceeded.
    pub fn check_triangles(&self, path: &Path, at: &str, count: u64) -> Result<()> {
        if count > self.max_triangles as u64 {
            return Err(Error::Input {
                path: path.to_path_buf(),
                reason: format!("{at}: {count} triangles exceed the import limit of {} triangles", self.max_triangles),
            });
        }
        Ok(())
    }

    /// Read a whole file, refusing files larger than [`ImportLimits::max_file_bytes`].
    ///
    /// The size is checked from the file's metadata before reading, and the read
    /// itself is capped, so a file that grows while being read cannot exceed it.
    /// Errors name `report_path` (the model file) and, via `what`, the file actually
    /// read (for example `buffer 0 (uri "data/cone.bin")`); pass `""` when the file
    /// read is the model itself.
    ///
    /// # Errors
    /// [`Error::Input`] when the file cannot be opened or read, is not a regular
    /// file, or is too large.
    pub fn read_file(&self, file: &Path, report_path: &Path, what: &str) -> Result<Vec<u8>> {
        let what = if what.is_empty() { String::new() } else { format!("{what}: ") };
        let err = |reason: String| Error::Input { path: report_path.to_path_buf(), reason };
        // Check the kind before opening: opening a FIFO or a device could block.
        let kind = std::fs::metadata(file).map_err(|e| err(format!("{what}cannot open: {e}")))?;
        if !kind.is_file() {
            return Err(err(format!("{what}not a regular file")));
        }
        let f = std::fs::File::open(file).map_err(|e| err(format!("{what}cannot open: {e}")))?;
        let meta = f.metadata().map_err(|e| err(format!("{what}cannot read metadata: {e}")))?;
        if !meta.is_file() {
            return Err(err(format!("{what}not a regular file")));
        }
        if meta.len() > self.max_file_bytes {
            return Err(err(format!("{what}file of {} bytes exceeds the import limit of {} bytes", meta.len(), self.max_file_bytes)));
        }
        // A large file is read in pieces on all threads (its pages copied and the
        // buffer's pages faulted in side by side); if its length is not what the
        // metadata said by the end, it is read again below, in one stream.
        #[cfg(unix)]
        if meta.len() >= 16 << 20 {
            use rayon::prelude::*;
            use std::os::unix::fs::FileExt;
            if let Ok(n) = usize::try_from(meta.len()) {
                let mut bytes = vec![0u8; n];
                let piece = 4 << 20;
                let read = bytes.par_chunks_mut(piece).enumerate().all(|(k, chunk)| f.read_exact_at(chunk, (k * piece) as u64).is_ok());
                let mut probe = [0u8; 1];
                if read && f.read_at(&mut probe, meta.len()).is_ok_and(|r| r == 0) {
                    return Ok(bytes);
                }
            }
        }
        // The metadata length is at most max_file_bytes here, so this reservation is bounded.
        let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).map_or(0, |n| n));
        f.take(self.max_file_bytes.saturating_add(1)).read_to_end(&mut bytes).map_err(|e| err(format!("{what}read failed: {e}")))?;
        if bytes.len() as u64 > self.max_file_bytes {
            return Err(err(format!("{what}file exceeds the import limit of {} bytes", self.max_file_bytes)));
        }
        Ok(bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type TestResult = std::result::Result<(), Box<dyn std::error::Error>>;

    fn message<T>(r: Result<T>) -> String {
        match r {
            Ok(_) => String::from("<no error>"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn defaults() {
        let l = ImportLimits::default();
        assert_eq!(l.max_file_bytes, 2 << 30);
        assert_eq!(l.max_vertices, 50_000_000);
        assert_eq!(l.max_triangles, 100_000_000);
        assert_eq!(l.max_nesting, 64);
    }

    #[test]
    fn checks_name_the_position() {
        let l = ImportLimits { max_vertices: 10, max_triangles: 5, ..ImportLimits::default() };
        let p = Path::new("m.obj");
        assert!(l.check_vertices(p, "line 3", 10).is_ok());
        let e = message(l.check_vertices(p, "line 3", 11));
        assert!(e.contains("m.obj") && e.contains("line 3") && e.contains("limit"), "{e}");
        let e = message(l.check_triangles(p, "accessor 2", 6));
        assert!(e.contains("accessor 2") && e.contains("limit"), "{e}");
    }

    #[test]
    fn read_file_respects_size_limit() -> TestResult {
        let dir = tempfile::tempdir()?;
        let f = dir.path().join("big.bin");
        std::fs::write(&f, [0u8; 100])?;
        let l = ImportLimits { max_file_bytes: 99, ..ImportLimits::default() };
        let e = message(l.read_file(&f, &f, "input"));
        assert!(e.contains("big.bin") && e.contains("limit"), "{e}");
        let l = ImportLimits { max_file_bytes: 100, ..ImportLimits::default() };
        assert_eq!(l.read_file(&f, &f, "input")?.len(), 100);
        let e = message(l.read_file(dir.path(), dir.path(), "input"));
        assert!(e.contains("not a regular file") || e.contains("cannot"), "{e}");
        Ok(())
    }
}
