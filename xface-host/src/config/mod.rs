//! The face config (RON, schema v1): reading with located errors, checking, and conversion
//! from and to Xface's `.fdp`.
//!
//! **Invariant:** a config is never trusted half-read. Reading collects every unknown field;
//! [`check_face`] then collects every semantic problem (missing files, indices out of range,
//! unknown feature points or parts, FAP numbers outside 1..68), each with the file, line and
//! column of the value at fault.

mod check;
pub mod fdp;
mod schema;

use std::fmt;
use std::path::{Path, PathBuf};

pub use check::{FaceCheck, MeshStatus, PartSummary, check_face};
pub use located_ron::Step;
pub use schema::*;

use crate::diag::Location;
use located_ron::Node;
pub(crate) use xface_core::located_ron;

/// Something wrong in a config, with where it is.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct Problem {
    /// The value's place in the file, when the config came from a file.
    pub location: Option<Location>,
    /// The value's path in the config, e.g. `regions[0].points[3].zone`.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.location {
            Some(location) => write!(f, "{location}: {}", self.message),
            None if self.path.is_empty() => f.write_str(&self.message),
            None => write!(f, "{}: {}", self.path, self.message),
        }
    }
}

/// Why a config could not be read at all.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The text is not a config: a syntax or type error, with every unknown field found.
    #[error("{}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n"))]
    Invalid(Vec<Problem>),
    /// `builtin:NAME` names no face the binary carries.
    #[error(transparent)]
    UnknownFace(#[from] crate::builtin::UnknownBuiltin),
}

/// How a face config is named in messages: its path, or the built-in head's.
pub fn config_name(path: Option<&Path>) -> String {
    path.map_or_else(
        || format!("the default face ({})", crate::builtin::HEAD_CONFIG_NAME),
        |path| path.display().to_string(),
    )
}

/// A config read from a file, with its source kept for locating problems.
#[derive(Clone, Debug)]
pub struct ConfigFile {
    /// The config.
    pub config: FaceConfig,
    /// The file as the user named it.
    pub path: PathBuf,
    /// Problems found while reading (unknown fields) that did not stop it.
    pub problems: Vec<Problem>,
    text: String,
    tree: Option<Node>,
}

impl ConfigFile {
    /// Reads and parses a config file; `builtin:NAME` (e.g. `builtin:procedural`) is a face
    /// the binary carries ([`crate::builtin::FACES`]).
    pub fn read(path: &Path) -> Result<ConfigFile, ConfigError> {
        if let Some(carried) = path.to_str().and_then(crate::builtin::carried_face) {
            let (file, text) = carried?;
            return ConfigFile::parse(text.to_owned(), Path::new(file));
        }
        let text = crate::files::read_input_text(path).map_err(|source| ConfigError::Io {
            file: path.display().to_string(),
            source,
        })?;
        ConfigFile::parse(text, path)
    }

    /// Reads a config file, or with none given the built-in head's, which the library carries.
    pub fn read_or_builtin(path: Option<&Path>) -> Result<ConfigFile, ConfigError> {
        match path {
            Some(path) => ConfigFile::read(path),
            None => ConfigFile::parse(
                crate::builtin::HEAD_CONFIG.to_owned(),
                Path::new(crate::builtin::HEAD_CONFIG_NAME),
            ),
        }
    }

    /// Parses config text; `path` names it and anchors its relative paths.
    pub fn parse(text: String, path: &Path) -> Result<ConfigFile, ConfigError> {
        let file = path.display().to_string();
        let at = |offset: usize| Some(Location::of_offset(file.clone(), &text, offset));
        let tree = located_ron::parse(&text).map_err(|e| {
            let location = e.span.as_ref().and_then(|s| at(s.start));
            ConfigError::Invalid(vec![Problem {
                location,
                path: String::new(),
                message: e.message,
            }])
        })?;
        let (result, unknown) = located_ron::deserialize::<FaceConfig>(&text, &tree);
        let mut problems: Vec<Problem> = unknown
            .iter()
            .map(|field| {
                let hint = field
                    .suggestion()
                    .map(|s| format!("; did you mean `{s}`?"))
                    .unwrap_or_default();
                let valid: Vec<String> = field.expected.iter().map(|f| format!("`{f}`")).collect();
                Problem {
                    location: at(field.span.start),
                    path: String::new(),
                    message: format!(
                        "unknown field `{}`{hint} (valid fields: {})",
                        field.name,
                        valid.join(", ")
                    ),
                }
            })
            .collect();
        match result {
            Ok(config) => Ok(ConfigFile {
                config,
                path: path.to_owned(),
                problems,
                text,
                tree: Some(tree),
            }),
            Err(e) => {
                let location = e.span.as_ref().and_then(|s| at(s.start));
                problems.insert(
                    0,
                    Problem {
                        location,
                        path: String::new(),
                        message: e.message,
                    },
                );
                problems.sort_by_key(|p| p.location.as_ref().map(|l| (l.line, l.column)));
                Err(ConfigError::Invalid(problems))
            }
        }
    }

    /// A config built in memory (e.g. by `.fdp` import), with paths relative to `path`'s folder.
    pub fn from_config(config: FaceConfig, path: &Path) -> ConfigFile {
        ConfigFile {
            config,
            path: path.to_owned(),
            problems: Vec::new(),
            text: String::new(),
            tree: None,
        }
    }

    /// The folder relative paths in the config resolve against.
    pub(crate) fn base_dir(&self) -> &Path {
        match self.path.parent() {
            Some(dir) if !dir.as_os_str().is_empty() => dir,
            _ => Path::new("."),
        }
    }

    /// A config-relative path resolved against [`ConfigFile::base_dir`].
    pub(crate) fn resolve(&self, relative: &str) -> PathBuf {
        normalize(&self.base_dir().join(relative))
    }

    /// A problem at `path`, located in the file when there is one.
    pub(crate) fn problem(&self, path: &[Step], message: impl Into<String>) -> Problem {
        self.problem_within(path, None, message)
    }

    /// A problem at a `(line, column)` (from 1) inside the value at `path`, such as a place
    /// in a deformer's params.
    pub(crate) fn problem_within(
        &self,
        path: &[Step],
        within: Option<(u32, u32)>,
        message: impl Into<String>,
    ) -> Problem {
        let location = self.tree.as_ref().map(|tree| {
            let node = tree.locate(path);
            let file = self.path.display().to_string();
            let mut location = Location::of_offset(file, &self.text, node.span.start);
            if let Some((line, column)) = within {
                let (line, column) = (line.max(1) as usize, column.max(1) as usize);
                location.column = if line == 1 {
                    location.column + column - 1
                } else {
                    column
                };
                location.line += line - 1;
            }
            location
        });
        Problem {
            location,
            path: path_text(path),
            message: message.into(),
        }
    }
}

/// Rewrites paths relative to one folder into paths relative to another, so that a file
/// converted from one place to another (an `.fdp` into a config, a config into an `.fdp`) still
/// names the same mesh files.
#[derive(Clone, Debug, Default)]
pub struct PathRebase {
    folders: Option<(PathBuf, PathBuf)>,
}

impl PathRebase {
    /// Paths stay as they are (both files in one folder).
    pub fn identity() -> PathRebase {
        PathRebase::default()
    }

    /// From paths relative to `from` to paths relative to `to`; both folders must exist.
    pub(crate) fn new(from: &Path, to: &Path) -> std::io::Result<PathRebase> {
        let (from, to) = (from.canonicalize()?, to.canonicalize()?);
        Ok(PathRebase {
            folders: (from != to).then_some((from, to)),
        })
    }

    /// From paths written in the file `from` to paths written in the file `to` (their
    /// folders; `to`'s folder must exist).
    pub fn between_files(from: &Path, to: &Path) -> std::io::Result<PathRebase> {
        let folder = |p: &Path| match p.parent() {
            Some(dir) if !dir.as_os_str().is_empty() => dir.to_owned(),
            _ => PathBuf::from("."),
        };
        PathRebase::new(&folder(from), &folder(to))
    }

    /// The same file as `relative` (relative to the first folder), relative to the second,
    /// with `/` separators.
    pub(crate) fn rebase(&self, relative: &str) -> String {
        let Some((from, to)) = &self.folders else {
            return relative.to_owned();
        };
        let absolute = normalize(&from.join(relative));
        let rebased = pathdiff::diff_paths(&absolute, to).unwrap_or(absolute);
        rebased.to_string_lossy().replace('\\', "/")
    }
}

/// Removes `.` and `name/..` from a path without touching the file system (the file need not
/// exist).
pub(crate) fn normalize(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    for component in path.components() {
        match component {
            Component::CurDir => {}
            Component::ParentDir
                if matches!(out.components().next_back(), Some(Component::Normal(_))) =>
            {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// `regions[0].points[3].zone`.
fn path_text(path: &[Step]) -> String {
    let mut text = String::new();
    for step in path {
        match step {
            Step::Field(name) => {
                if !text.is_empty() {
                    text.push('.');
                }
                text.push_str(name);
            }
            Step::Index(i) => text.push_str(&format!("[{i}]")),
        }
    }
    text
}

/// The first line of every config [`to_ron`] writes.
pub(crate) const CONFIG_HEADER: &str =
    "// Xface-rs face config, schema v1. Paths are relative to this file.";

/// A config value as one line of RON with its struct names, e.g.
/// `FeaturePoint(point: "2.1", part: "skin", vertex: 5)`: what a command prints for a user to
/// paste into a config.
pub fn to_ron_line<T: serde::Serialize>(value: &T) -> String {
    let line = ron::ser::PrettyConfig::new()
        .struct_names(true)
        .compact_structs(true)
        .compact_arrays(true)
        .compact_maps(true);
    // Serializing plain data into a String cannot fail.
    ron::ser::to_string_pretty(value, line).unwrap_or_default()
}

/// A config as RON: struct names spelled out, one field per line, short lists on one line.
pub fn to_ron(config: &FaceConfig) -> String {
    let pretty = ron::ser::PrettyConfig::new()
        .struct_names(true)
        .depth_limit(6)
        .indentor("    ".to_owned())
        .separate_tuple_members(false);
    let mut text = format!("{CONFIG_HEADER}\n");
    // Serializing plain data into a String cannot fail.
    text.push_str(&ron::ser::to_string_pretty(config, pretty).unwrap_or_default());
    text.push('\n');
    text
}

#[cfg(test)]
mod line_tests {
    use super::*;

    #[test]
    fn a_value_is_one_line_with_its_struct_names() {
        let point = FeaturePointConfig {
            point: "2.1".into(),
            part: "skin".into(),
            vertex: 5,
        };
        assert_eq!(
            to_ron_line(&point),
            r#"FeaturePoint(point: "2.1", part: "skin", vertex: 5)"#
        );
        let pivots = Pivots {
            head: Some([0.0, 1.5, -2.0]),
            ..Pivots::default()
        };
        assert_eq!(
            to_ron_line(&pivots),
            "Pivots(left_eye: None, right_eye: None, jaw: None, head: Some((0.0, 1.5, -2.0)))"
        );
    }
}
