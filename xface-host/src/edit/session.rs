//! An editing session: the config being edited, its loaded meshes, undo/redo, and saving that
//! never loses what the file had.

use std::path::{Path, PathBuf};

use crate::config::{
    CONFIG_HEADER, ConfigError, ConfigFile, FaceCheck, FaceConfig, FapuConfig, MeshConfig,
    MeshSource, MorphSource, PartConfig, PartRole, PathRebase, Problem, SCHEMA_VERSION, check_face,
    to_ron,
};
use crate::files::{WriteError, write_atomic};
use crate::mesh::{MeshError, load_obj};

use super::ops::EditError;

/// Why a session could not open or save.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The config could not be read.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The mesh could not be read.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// An edit was refused.
    #[error(transparent)]
    Edit(#[from] EditError),
    /// Saving over the file would drop fields this build does not know.
    #[error(
        "{} has fields this editor does not know; saving would drop them, so it was not \
         saved. Save to another file, or remove them:\n{}",
        .file.display(),
        .fields.iter().map(|p| format!("  {p}")).collect::<Vec<_>>().join("\n")
    )]
    UnknownFields {
        /// The file.
        file: PathBuf,
        /// The unknown fields, located.
        fields: Vec<Problem>,
    },
    /// Saving over the file would drop its comments, and that was not confirmed.
    #[error(
        "{} has {count} comment line(s) that saving rewrites away; confirm to save anyway, \
         or save to another file",
        .file.display()
    )]
    WouldDropComments {
        /// The file.
        file: PathBuf,
        /// Lines with comments.
        count: usize,
    },
    /// The config's meshes do not load, so there is nothing to edit on.
    #[error("the meshes do not load: {0}")]
    MeshesDoNotLoad(String),
    /// A path with no folder that exists.
    #[error("cannot relate the config's paths to {}: {source}", .path.display())]
    Rebase {
        /// The new path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// A config being edited.
pub struct EditSession {
    file: ConfigFile,
    meshes: FaceCheck,
    undo: Vec<(String, FaceConfig)>,
    redo: Vec<(String, FaceConfig)>,
    saved: Option<FaceConfig>,
    unknown_fields: Vec<Problem>,
    comment_lines: usize,
}

/// Most undo steps kept.
const UNDO_LIMIT: usize = 500;

impl EditSession {
    /// Opens a face config, or starts a new one for a bare OBJ mesh (`MESH.obj`), to be saved
    /// as `new_config` (default: `<mesh name>.face.ron` in the current folder).
    pub fn open(path: &Path, new_config: Option<&Path>) -> Result<EditSession, SessionError> {
        let is_obj = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
        if is_obj {
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "face".to_owned());
            let target = new_config
                .map(Path::to_owned)
                .unwrap_or_else(|| PathBuf::from(format!("{stem}.face.ron")));
            return EditSession::for_mesh(path, &target, &stem);
        }
        let file = ConfigFile::read(path)?;
        let text = std::fs::read_to_string(path).unwrap_or_default();
        Ok(EditSession::start(file, Some(comment_lines(&text)), true))
    }

    /// A new config for the mesh at `mesh` (its largest part the skin), to be saved as
    /// `config_path`; its FAPU are to be computed from the feature points.
    pub fn for_mesh(
        mesh: &Path,
        config_path: &Path,
        name: &str,
    ) -> Result<EditSession, SessionError> {
        let obj = load_obj(mesh)?;
        let folder = folder_of(config_path);
        let mesh_abs = std::path::absolute(mesh).unwrap_or_else(|_| mesh.to_owned());
        let folder_abs = std::path::absolute(&folder).unwrap_or(folder);
        let relative = pathdiff::diff_paths(&mesh_abs, &folder_abs).unwrap_or(mesh_abs);
        let skin = obj
            .mesh
            .parts
            .iter()
            .max_by_key(|p| p.triangles.len())
            .map(|p| p.name.clone());
        let parts = obj
            .mesh
            .parts
            .iter()
            .map(|p| PartConfig {
                name: p.name.clone(),
                role: if Some(&p.name) == skin.as_ref() {
                    PartRole::Skin
                } else {
                    PartRole::Other
                },
                one_sided: false,
            })
            .collect();
        let config = FaceConfig {
            schema: SCHEMA_VERSION,
            name: name.to_owned(),
            meshes: vec![MeshConfig {
                source: MeshSource::File(relative.to_string_lossy().replace('\\', "/")),
                shape: None,
                parts,
            }],
            fapu: FapuConfig::Computed,
            fap_conventions: Default::default(),
            millimetres_per_unit: None,
            every_region: None,
            presets: Default::default(),
            feature_points: Vec::new(),
            regions: Vec::new(),
            pivots: Default::default(),
            stable_points: Vec::new(),
            morph_targets: Vec::new(),
            phoneme_maps: Vec::new(),
            view: None,
            camera: None,
        };
        Ok(EditSession::start(
            ConfigFile::from_config(config, config_path),
            None,
            false,
        ))
    }

    /// A session on a config already in memory (an `.fdp` just imported, say), unsaved.
    pub fn from_config(file: ConfigFile) -> EditSession {
        EditSession::start(file, None, false)
    }

    fn start(file: ConfigFile, comments: Option<usize>, saved: bool) -> EditSession {
        let meshes = check_face(&file);
        EditSession {
            unknown_fields: file.problems.clone(),
            saved: saved.then(|| file.config.clone()),
            comment_lines: comments.unwrap_or(0),
            file,
            meshes,
            undo: Vec::new(),
            redo: Vec::new(),
        }
    }

    /// The config as edited.
    pub fn config(&self) -> &FaceConfig {
        &self.file.config
    }

    /// The config with its path, for loading the face it describes.
    pub fn file(&self) -> &ConfigFile {
        &self.file
    }

    /// The meshes the config names, loaded when it was opened.
    pub fn meshes(&self) -> &FaceCheck {
        &self.meshes
    }

    /// Where the config is saved.
    pub fn path(&self) -> &Path {
        &self.file.path
    }

    /// Fields of the file this build does not know (they block saving over it).
    pub fn unknown_fields(&self) -> &[Problem] {
        &self.unknown_fields
    }

    /// Runs an edit as one undo step named `label`. A failed edit leaves the config as it
    /// was; an edit that changes nothing leaves no step.
    pub fn apply<T>(
        &mut self,
        label: &str,
        edit: impl FnOnce(&mut FaceConfig, &FaceCheck) -> Result<T, EditError>,
    ) -> Result<T, EditError> {
        let before = self.file.config.clone();
        match edit(&mut self.file.config, &self.meshes) {
            Ok(value) => {
                if self.file.config != before {
                    self.undo.push((label.to_owned(), before));
                    if self.undo.len() > UNDO_LIMIT {
                        self.undo.remove(0);
                    }
                    self.redo.clear();
                }
                Ok(value)
            }
            Err(e) => {
                self.file.config = before;
                Err(e)
            }
        }
    }

    /// Replaces the config by an edited copy (for widgets that edit a field in place). A run
    /// of replacements with the same label — a slider dragged, a number typed — is one undo
    /// step; nothing is recorded when the copy is unchanged.
    pub fn replace(&mut self, label: &str, edited: FaceConfig) {
        if edited == self.file.config {
            return;
        }
        let merges = self.redo.is_empty() && self.undo.last().is_some_and(|(l, _)| l == label);
        if merges {
            self.file.config = edited;
        } else {
            let before = std::mem::replace(&mut self.file.config, edited);
            self.undo.push((label.to_owned(), before));
            if self.undo.len() > UNDO_LIMIT {
                self.undo.remove(0);
            }
            self.redo.clear();
        }
    }

    /// Undoes the last edit; returns its label.
    pub fn undo(&mut self) -> Option<String> {
        let (label, before) = self.undo.pop()?;
        let after = std::mem::replace(&mut self.file.config, before);
        self.redo.push((label.clone(), after));
        Some(label)
    }

    /// Redoes the last undone edit; returns its label.
    pub fn redo(&mut self) -> Option<String> {
        let (label, after) = self.redo.pop()?;
        let before = std::mem::replace(&mut self.file.config, after);
        self.undo.push((label.clone(), before));
        Some(label)
    }

    /// The label of the edit [`EditSession::undo`] would undo.
    pub fn undo_label(&self) -> Option<&str> {
        self.undo.last().map(|(l, _)| l.as_str())
    }

    /// The label of the edit [`EditSession::redo`] would redo.
    pub fn redo_label(&self) -> Option<&str> {
        self.redo.last().map(|(l, _)| l.as_str())
    }

    /// True when the config differs from what was last saved (or was never saved).
    pub fn is_dirty(&self) -> bool {
        self.saved.as_ref() != Some(&self.file.config)
    }

    /// Saves over the config's own file, atomically. Refused while the file has fields this
    /// build does not know, and — unless `drop_comments` — while it has comments that the
    /// rewrite would lose; a new config (never saved) never replaces a file that exists.
    pub fn save(&mut self, drop_comments: bool) -> Result<PathBuf, SessionError> {
        let path = self.file.path.clone();
        if !self.unknown_fields.is_empty() {
            return Err(SessionError::UnknownFields {
                file: path,
                fields: self.unknown_fields.clone(),
            });
        }
        if self.comment_lines > 0 && !drop_comments {
            return Err(SessionError::WouldDropComments {
                file: path,
                count: self.comment_lines,
            });
        }
        // A config that never came from its file (a new one) must not replace a file there.
        let replace = self.saved.is_some();
        write_atomic(&path, to_ron(&self.file.config).as_bytes(), replace)?;
        self.saved = Some(self.file.config.clone());
        self.comment_lines = 0;
        Ok(path)
    }

    /// Saves to another file (`replace` to overwrite one that exists), rewriting the config's
    /// relative paths so they name the same files from there; the session then edits that file.
    pub fn save_as(&mut self, path: &Path, replace: bool) -> Result<PathBuf, SessionError> {
        if same_file(path, &self.file.path) {
            if !replace {
                return Err(WriteError::Exists(path.to_owned()).into());
            }
            return self.save(true);
        }
        let from = self.file.base_dir().to_owned();
        let to = folder_of(path);
        let rebase = PathRebase::new(&from, &to).map_err(|source| SessionError::Rebase {
            path: path.to_owned(),
            source,
        })?;
        let mut config = self.file.config.clone();
        rebase_paths(&mut config, &rebase);
        write_atomic(path, to_ron(&config).as_bytes(), replace)?;
        self.file = ConfigFile::from_config(config.clone(), path);
        self.saved = Some(config);
        self.unknown_fields.clear();
        self.comment_lines = 0;
        Ok(path.to_owned())
    }

    /// Reloads the meshes (after a morph target is attached, say).
    pub fn reload_meshes(&mut self) {
        self.meshes = check_face(&self.file);
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    a == b || matches!((a.canonicalize(), b.canonicalize()), (Ok(a), Ok(b)) if a == b)
}

fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.to_owned(),
        _ => PathBuf::from("."),
    }
}

/// Every file path in a config, rebased.
fn rebase_paths(config: &mut FaceConfig, rebase: &PathRebase) {
    for mesh in &mut config.meshes {
        if let MeshSource::File(file) = &mut mesh.source {
            *file = rebase.rebase(file);
        }
    }
    for target in &mut config.morph_targets {
        if let MorphSource::Meshes(files) = &mut target.source {
            for file in files {
                *file = rebase.rebase(file);
            }
        }
    }
}

/// Lines of RON text that hold a comment (`//` or `/*` outside a string), other than the
/// header the writer puts on every config.
pub(crate) fn comment_lines(text: &str) -> usize {
    text.lines()
        .filter(|line| line.trim() != CONFIG_HEADER)
        .filter(|line| {
            let mut in_string = false;
            let mut escaped = false;
            let bytes = line.as_bytes();
            for (i, &b) in bytes.iter().enumerate() {
                match b {
                    _ if escaped => escaped = false,
                    b'\\' if in_string => escaped = true,
                    b'"' => in_string = !in_string,
                    b'/' if !in_string && matches!(bytes.get(i + 1), Some(b'/' | b'*')) => {
                        return true;
                    }
                    _ => {}
                }
            }
            false
        })
        .count()
}
