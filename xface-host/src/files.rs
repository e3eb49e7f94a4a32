//! Writing files so that nothing the user had is lost: never replacing a file unasked, and
//! never leaving one half-written.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Why a file was not written. The file, if it existed, is untouched.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The file exists and replacing it was not asked for.
    #[error("{} already exists; pass --force to replace it", .0.display())]
    Exists(PathBuf),
    /// Writing or renaming failed.
    #[error("cannot write {}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// Writes `contents` to `path`, refusing to replace an existing file unless `replace`. The
/// bytes go to a temporary file of its own in the same folder, are synced, then renamed over
/// `path`: a failure leaves the old file as it was, and two writers never share a temporary
/// file.
pub fn write_atomic(path: &Path, contents: &[u8], replace: bool) -> Result<(), WriteError> {
    if path.exists() && !replace {
        return Err(WriteError::Exists(path.to_owned()));
    }
    let io = |source| WriteError::Io {
        path: path.to_owned(),
        source,
    };
    let folder = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    let mut file = tempfile::NamedTempFile::new_in(folder).map_err(io)?;
    file.write_all(contents)
        .and_then(|()| file.as_file().sync_all())
        .map_err(io)?;
    file.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}
