//! Writing files so that nothing the user had is lost: never replacing a file unasked, and
//! never leaving one half-written.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use crate::limits::MAX_INPUT_BYTES;

/// Why a file was not written. The file, if it existed, is untouched.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The file exists and replacing it was not asked for.
    #[error("{} already exists; pass --force to replace it", .0.display())]
    Exists(PathBuf),
    /// The path names a device, a FIFO or a folder: replacing it with a file would destroy it.
    #[error("{} is {kind}, not a file to write; name a file", .path.display())]
    NotAFile {
        /// The path.
        path: PathBuf,
        /// What is there.
        kind: &'static str,
    },
    /// The output is one of the command's inputs: writing it would destroy what is read.
    #[error("{} is also an input of this command; write the output elsewhere", .0.display())]
    IsAnInput(PathBuf),
    /// Writing or renaming failed.
    #[error("cannot write {}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// Opens a file to read as input: a regular file (or a pipe) of at most
/// [`MAX_INPUT_BYTES`]; a device (`/dev/zero`) or a folder is refused, so no input can be
/// endless.
pub fn open_input(path: &Path) -> std::io::Result<std::io::Take<std::fs::File>> {
    let file = std::fs::File::open(path)?;
    let metadata = file.metadata()?;
    let kind = metadata.file_type();
    if kind.is_dir() {
        return Err(invalid("is a folder, not a file"));
    }
    if !kind.is_file() && !is_pipe(&kind) {
        return Err(invalid("is not a regular file (a device?)"));
    }
    if metadata.len() > MAX_INPUT_BYTES {
        return Err(too_large());
    }
    Ok(file.take(MAX_INPUT_BYTES + 1))
}

/// Reads an input file whole ([`open_input`]'s checks).
pub fn read_input(path: &Path) -> std::io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    open_input(path)?.read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(too_large());
    }
    Ok(bytes)
}

/// Reads an input file whole as UTF-8 text ([`open_input`]'s checks).
pub fn read_input_text(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_input(path)?).map_err(|_| invalid("is not UTF-8 text"))
}

fn invalid(message: &str) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidInput, message.to_owned())
}

fn too_large() -> std::io::Error {
    invalid(&format!(
        "is over {} MiB, the most a reader takes (limits::MAX_INPUT_BYTES)",
        MAX_INPUT_BYTES / (1024 * 1024)
    ))
}

/// What a file that is not a plain file is, for messages: `a folder`, `a FIFO`, `a device`.
pub fn kind_of(kind: &std::fs::FileType) -> &'static str {
    if kind.is_dir() {
        "a folder"
    } else if is_pipe(kind) {
        "a FIFO"
    } else if kind.is_file() {
        "a plain file"
    } else {
        "a device or socket"
    }
}

#[cfg(unix)]
fn is_pipe(kind: &std::fs::FileType) -> bool {
    use std::os::unix::fs::FileTypeExt;
    kind.is_fifo()
}

#[cfg(not(unix))]
fn is_pipe(_: &std::fs::FileType) -> bool {
    false
}

/// [`refuse_existing`] for each of `paths` (the files one command will write), in order.
pub fn refuse_any_existing<P: AsRef<Path>>(
    paths: impl IntoIterator<Item = P>,
    replace: bool,
) -> Result<(), WriteError> {
    paths
        .into_iter()
        .try_for_each(|path| refuse_existing(path.as_ref(), replace))
}

/// Fails when `path` exists and replacing it was not asked for: the check a command makes
/// before work that would end by writing there.
pub fn refuse_existing(path: &Path, replace: bool) -> Result<(), WriteError> {
    let Ok(metadata) = std::fs::metadata(path) else {
        return Ok(());
    };
    if !metadata.is_file() {
        let kind = kind_of(&metadata.file_type());
        return Err(WriteError::NotAFile {
            path: path.to_owned(),
            kind,
        });
    }
    if !replace {
        return Err(WriteError::Exists(path.to_owned()));
    }
    Ok(())
}

/// Fails when `output` is one of `inputs` (after following links): `--force` replaces
/// outputs, never what the command reads.
pub fn refuse_input_as_output<'a>(
    output: &Path,
    inputs: impl IntoIterator<Item = &'a Path>,
) -> Result<(), WriteError> {
    let Ok(written) = output.canonicalize() else {
        return Ok(());
    };
    for input in inputs {
        if input.canonicalize().is_ok_and(|read| read == written) {
            return Err(WriteError::IsAnInput(output.to_owned()));
        }
    }
    Ok(())
}

/// Writes `contents` to `path`, refusing to replace an existing file unless `replace`. The
/// bytes go to a temporary file of its own in the same folder, are synced, then renamed over
/// `path`: a failure leaves the old file as it was, and two writers never share a temporary
/// file.
pub fn write_atomic(path: &Path, contents: &[u8], replace: bool) -> Result<(), WriteError> {
    refuse_existing(path, replace)?;
    let io = |source| WriteError::Io {
        path: path.to_owned(),
        source,
    };
    let folder = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    let mut file = tempfile::NamedTempFile::new_in(folder).map_err(io)?;
    // The temporary file is private (0600); the result gets the replaced file's permissions,
    // or a new file's usual ones.
    let permissions = match std::fs::metadata(path) {
        Ok(old) => old.permissions(),
        Err(_) => new_file_permissions(file.as_file()).map_err(io)?,
    };
    file.write_all(contents)
        .and_then(|()| file.as_file().set_permissions(permissions))
        .and_then(|()| file.as_file().sync_all())
        .map_err(io)?;
    file.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

#[cfg(unix)]
fn new_file_permissions(file: &std::fs::File) -> std::io::Result<std::fs::Permissions> {
    use std::os::unix::fs::PermissionsExt;
    let mut permissions = file.metadata()?.permissions();
    permissions.set_mode(0o644);
    Ok(permissions)
}

#[cfg(not(unix))]
fn new_file_permissions(file: &std::fs::File) -> std::io::Result<std::fs::Permissions> {
    Ok(file.metadata()?.permissions())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn devices_and_folders_are_no_input() {
        let err = read_input(Path::new("/dev/zero")).unwrap_err();
        assert_eq!(err.to_string(), "is not a regular file (a device?)");
        let dir = tempfile::tempdir().unwrap();
        let err = read_input(dir.path()).unwrap_err();
        assert_eq!(err.to_string(), "is a folder, not a file");
        let text = dir.path().join("a.txt");
        std::fs::write(&text, "ok").unwrap();
        assert_eq!(read_input_text(&text).unwrap(), "ok");
    }

    #[test]
    fn written_files_are_readable_and_keep_the_old_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write_atomic(&path, b"one", false).unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&path), 0o644);
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_atomic(&path, b"two", true).unwrap();
        assert_eq!(mode(&path), 0o640);
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        let err = write_atomic(&path, b"three", false).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "{} already exists; pass --force to replace it",
                path.display()
            )
        );
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
    }
}
