//! The files a server may read and write on behalf of clients: `LOAD_*` paths inside the
//! allowed folders, uploads only as plain names inside the upload folder.

use std::path::{Path, PathBuf};

use thiserror::Error;

/// Why a client's path was refused.
#[derive(Debug, Error, PartialEq)]
pub enum PathError {
    /// The path is empty.
    #[error("no path given")]
    Empty,
    /// Nothing is there.
    #[error("`{path}` does not exist or cannot be read: {reason}")]
    Missing {
        /// The path as given.
        path: String,
        /// What the system said.
        reason: String,
    },
    /// The file lies outside the allowed folders.
    #[error("`{path}` is outside the folders this server may read ({allowed})")]
    Outside {
        /// The path as given.
        path: String,
        /// The allowed folders.
        allowed: String,
    },
    /// Not a plain file: a folder, a FIFO, a device.
    #[error("`{path}` is {kind}, not a plain file")]
    NotAFile {
        /// The path as given.
        path: String,
        /// What it is.
        kind: &'static str,
    },
    /// An upload name with folders in it, or hidden.
    #[error(
        "upload name `{0}` must be a plain file name (no folders, not hidden, at most 128 bytes)"
    )]
    UploadName(String),
}

/// Folders whose files clients may load, resolved once (symbolic links followed).
#[derive(Clone, Debug)]
pub struct Confinement {
    allowed: Vec<PathBuf>,
}

impl Confinement {
    /// Confines reads to `folders` (each must exist).
    pub fn new(folders: &[&Path]) -> std::io::Result<Confinement> {
        let allowed = folders
            .iter()
            .map(|f| f.canonicalize())
            .collect::<Result<_, _>>()?;
        Ok(Confinement { allowed })
    }

    /// The folders, resolved.
    pub fn folders(&self) -> &[PathBuf] {
        &self.allowed
    }

    /// Resolves a client's path: relative paths against the first folder; the file must
    /// exist and lie, after following links, inside one of the folders.
    pub fn resolve(&self, path: &str) -> Result<PathBuf, PathError> {
        if path.trim().is_empty() {
            return Err(PathError::Empty);
        }
        let given = Path::new(path);
        let joined = match self.allowed.first() {
            Some(first) if given.is_relative() => first.join(given),
            _ => given.to_owned(),
        };
        let real = joined.canonicalize().map_err(|e| PathError::Missing {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
        if !self.allowed.iter().any(|folder| real.starts_with(folder)) {
            return Err(PathError::Outside {
                path: path.to_owned(),
                allowed: self
                    .allowed
                    .iter()
                    .map(|f| f.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        // A FIFO or a device would block the one player thread on open or read.
        match std::fs::metadata(&real) {
            Ok(meta) if meta.is_file() => Ok(real),
            Ok(meta) => Err(PathError::NotAFile {
                path: path.to_owned(),
                kind: crate::files::kind_of(&meta.file_type()),
            }),
            Err(e) => Err(PathError::Missing {
                path: path.to_owned(),
                reason: e.to_string(),
            }),
        }
    }
}

/// Where an upload named `name` goes in `folder`: only a plain file name is accepted.
pub fn upload_path(folder: &Path, name: &str) -> Result<PathBuf, PathError> {
    let plain = !name.is_empty()
        && name.len() <= 128
        && !name.starts_with('.')
        && !name.contains(['/', '\\', '\0', ':'])
        && Path::new(name).file_name() == Some(name.as_ref());
    if plain {
        Ok(folder.join(name))
    } else {
        Err(PathError::UploadName(name.to_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_inside_resolve_and_traversal_is_refused() {
        let root = tempfile::tempdir().unwrap();
        let outside = tempfile::tempdir().unwrap();
        std::fs::create_dir(root.path().join("faps")).unwrap();
        std::fs::write(root.path().join("faps/joy.fap"), "x").unwrap();
        std::fs::write(outside.path().join("secret"), "x").unwrap();
        let confinement = Confinement::new(&[root.path()]).unwrap();
        let inside = confinement.resolve("faps/joy.fap").unwrap();
        assert!(inside.ends_with("faps/joy.fap"));
        let secret = outside.path().join("secret").display().to_string();
        assert!(matches!(
            confinement.resolve(&secret),
            Err(PathError::Outside { .. })
        ));
        let climb = format!(
            "faps/../../{}/secret",
            outside.path().file_name().unwrap().to_string_lossy()
        );
        assert!(matches!(
            confinement.resolve(&climb),
            Err(PathError::Outside { .. })
        ));
        assert_eq!(confinement.resolve(" "), Err(PathError::Empty));
        assert!(matches!(
            confinement.resolve("nothing.fap"),
            Err(PathError::Missing { .. })
        ));
    }

    #[cfg(unix)]
    #[test]
    fn a_link_inside_pointing_outside_is_refused() {
        let root = tempfile::tempdir().unwrap();
        let outside = tempfile::tempdir().unwrap();
        std::fs::write(outside.path().join("secret"), "x").unwrap();
        std::os::unix::fs::symlink(outside.path().join("secret"), root.path().join("link"))
            .unwrap();
        let confinement = Confinement::new(&[root.path()]).unwrap();
        assert!(matches!(
            confinement.resolve("link"),
            Err(PathError::Outside { .. })
        ));
    }

    #[test]
    fn upload_names_must_be_plain() {
        let folder = Path::new("/srv/uploads");
        assert_eq!(
            upload_path(folder, "speech.wav").unwrap(),
            folder.join("speech.wav")
        );
        for bad in ["", "../x.wav", "a/b.wav", ".hidden", "..", "c:\\x", "a\0b"] {
            assert_eq!(
                upload_path(folder, bad),
                Err(PathError::UploadName(bad.into())),
                "{bad:?}"
            );
        }
    }
}
