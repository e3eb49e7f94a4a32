//! The sweep file: what a study runs over, as RON.
//!
//! ```ron
//! Sweep(
//!     faces: ["builtin", "faces/*.face.ron"],
//!     inputs: [Fap("faps/*.fap"), Say("Hello there."), Arkit("takes/*.csv"), Video("takes/*.mp4")],
//!     deformers: [
//!         Deformer(name: "raised-cosine"),
//!         Deformer(name: "rbf", grid: {"support": [1.0, 1.5, 2.0]}),
//!         Deformer(name: "ffd", params: [(lattice: (4, 4, 4)), (lattice: (6, 6, 6))]),
//!     ],
//!     reference: Some("raised-cosine"),
//! )
//! ```
//!
//! Paths and globs are relative to the sweep file; `builtin` is the built-in head. A deformer
//! is one setting with its defaults, one per `params` entry, or one per point of its `grid`
//! (the cartesian product of the values of each param, params in name order).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::SweepError;
use super::run::slug;
use crate::compare::Contender;
use crate::config::DeformerChoice;
use crate::formats::phonemes::PhonemeFormat;
use crate::limits::{MAX_GLOB_ENTRIES, MAX_SWEEP_SETTINGS};

/// The name a sweep file gives the built-in head.
pub(crate) const BUILTIN_FACE: &str = "builtin";

/// A sweep: faces × inputs, each run under every deformer setting.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(rename = "Sweep")]
pub struct SweepFile {
    /// Face configs (paths or globs), or `builtin`.
    pub faces: Vec<String>,
    /// The animations (files or globs, or text to speak).
    pub inputs: Vec<SweepInput>,
    /// The deformers and their settings.
    pub deformers: Vec<DeformerSweep>,
    /// The setting the others are measured against: a label (`rbf (support: 1.5)`) or a
    /// deformer name with a single setting; the first setting when `None`.
    #[serde(default)]
    pub reference: Option<String>,
    /// Switch only these regions (the others keep each face's own deformer); all when empty.
    #[serde(default)]
    pub regions: Vec<String>,
    /// The format of the `Pho` inputs (`"seconds"`, …); told from each file's contents when
    /// `None`, and a file that fits two formats is refused.
    #[serde(default)]
    pub pho_format: Option<PhonemeFormat>,
    /// Frames per second (each animation's own when `None`).
    #[serde(default)]
    pub fps: Option<f64>,
    /// Length in seconds (each animation's own when `None`).
    #[serde(default)]
    pub duration: Option<f64>,
    /// Plugin libraries the deformers come from, besides the built-ins.
    #[serde(default)]
    pub plugins: Vec<String>,
    /// What each run writes besides its metrics.
    #[serde(default)]
    pub outputs: RunOutputs,
}

/// One kind of animation input, with its file pattern (or its text).
#[derive(Clone, Debug, PartialEq, Eq, Deserialize, Serialize)]
pub enum SweepInput {
    /// FAP files.
    Fap(String),
    /// Xface `.anim` scripts.
    Anim(String),
    /// Phoneme timings (any format of [`crate::formats::phonemes`]), lip-synced.
    Pho(String),
    /// ARKit blendshape takes (CSV).
    Arkit(String),
    /// SMIL-Agent scripts, spoken by Festival.
    Smil(String),
    /// Text spoken by Festival.
    Say(String),
    /// Videos of a face, tracked into FAPs (MediaPipe, as `xface track`).
    Video(String),
    /// A folder of target shapes (OBJs with the topology of a mesh of the face), every
    /// setting scored against each as `xface compare --truth` does.
    Truth(String),
}

impl SweepInput {
    /// Its kind, as plans and reports name it.
    pub(crate) fn kind(&self) -> &'static str {
        match self {
            SweepInput::Fap(_) => "fap",
            SweepInput::Anim(_) => "anim",
            SweepInput::Pho(_) => "pho",
            SweepInput::Arkit(_) => "arkit",
            SweepInput::Smil(_) => "smil",
            SweepInput::Say(_) => "say",
            SweepInput::Video(_) => "video",
            SweepInput::Truth(_) => "truth",
        }
    }

    /// The file pattern, for the kinds that name files.
    pub fn pattern(&self) -> Option<&str> {
        match self {
            SweepInput::Fap(p)
            | SweepInput::Anim(p)
            | SweepInput::Pho(p)
            | SweepInput::Arkit(p)
            | SweepInput::Smil(p)
            | SweepInput::Video(p)
            | SweepInput::Truth(p) => Some(p),
            SweepInput::Say(_) => None,
        }
    }
}

/// A deformer and the settings it is run with.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(rename = "Deformer")]
pub struct DeformerSweep {
    /// Its registry name.
    pub name: String,
    /// Values of each param; every combination is a setting.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub grid: BTreeMap<String, Vec<Box<ron::value::RawValue>>>,
    /// Params, each a setting.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub params: Vec<Box<ron::value::RawValue>>,
}

/// What a run writes besides its metrics.
#[derive(Clone, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename = "Outputs")]
pub struct RunOutputs {
    /// Every frame of every setting as OBJ (`obj/<setting>/`).
    #[serde(default)]
    pub obj_frames: bool,
    /// Every setting rendered: `mp4`, `gif` or `png` (PNG frames), one file or folder each.
    #[serde(default)]
    pub video: Option<String>,
}

impl SweepFile {
    /// Reads a sweep file; errors name the file, line and column.
    pub(crate) fn read(path: &Path) -> Result<SweepFile, SweepError> {
        let text = crate::files::read_input_text(path).map_err(|e| SweepError::Io {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
        SweepFile::parse(&text, path)
    }

    /// Parses sweep text; `path` names it in messages.
    pub fn parse(text: &str, path: &Path) -> Result<SweepFile, SweepError> {
        let sweep: SweepFile =
            crate::config::located_ron::from_text(text, path).map_err(SweepError::Invalid)?;
        sweep.check(path)?;
        Ok(sweep)
    }

    fn check(&self, path: &Path) -> Result<(), SweepError> {
        let problem =
            |message: String| SweepError::Invalid(format!("{}: {message}", path.display()));
        if self.faces.is_empty() {
            return Err(problem("`faces` is empty: give at least one face".into()));
        }
        if self.inputs.is_empty() {
            return Err(problem(
                "`inputs` is empty: give at least one animation".into(),
            ));
        }
        if self.deformers.is_empty() {
            return Err(problem("`deformers` is empty: give at least one".into()));
        }
        if let Some(video) = &self.outputs.video
            && !["mp4", "gif", "png"].contains(&video.as_str())
        {
            return Err(problem(format!(
                "`outputs.video` must be \"mp4\", \"gif\" or \"png\", found \"{video}\""
            )));
        }
        Ok(())
    }

    /// Every deformer setting, in file order: each deformer's `params`, or its grid's points,
    /// or its defaults.
    pub fn settings(&self) -> Result<Vec<Contender>, SweepError> {
        let mut settings: Vec<Contender> = Vec::new();
        // Settings by the folder their results go to: labels that differ only in spacing or
        // punctuation would share one.
        let mut folders: HashMap<String, String> = HashMap::new();
        for deformer in &self.deformers {
            for params in deformer.param_sets()? {
                if settings.len() >= MAX_SWEEP_SETTINGS {
                    return Err(SweepError::Invalid(format!(
                        "over {MAX_SWEEP_SETTINGS} deformer settings (limits::MAX_SWEEP_SETTINGS)"
                    )));
                }
                let choice =
                    DeformerChoice::new(&deformer.name, params.as_deref()).map_err(|e| {
                        SweepError::Invalid(format!("deformer `{}`: {e}", deformer.name))
                    })?;
                let label = choice.label();
                if let Some(first) = folders.insert(slug(&label), label.clone()) {
                    let why = if first == label {
                        format!("setting `{label}` is given twice")
                    } else {
                        format!(
                            "settings `{first}` and `{label}` would write into one folder (`{}`); make them differ in more than spacing",
                            slug(&label)
                        )
                    };
                    return Err(SweepError::Invalid(why));
                }
                settings.push(Contender { label, choice });
            }
        }
        Ok(settings)
    }

    /// The reference setting's index in `settings`.
    pub fn reference(&self, settings: &[Contender]) -> Result<usize, SweepError> {
        let Some(wanted) = &self.reference else {
            return Ok(0);
        };
        if let Some(i) = settings.iter().position(|s| &s.label == wanted) {
            return Ok(i);
        }
        let named: Vec<usize> = (0..settings.len())
            .filter(|&i| &settings[i].choice.name == wanted)
            .collect();
        match named.as_slice() {
            [one] => Ok(*one),
            [] => Err(SweepError::Invalid(format!(
                "the reference `{wanted}` is none of the settings ({})",
                labels(settings)
            ))),
            _ => Err(SweepError::Invalid(format!(
                "the reference `{wanted}` has several settings; name one by its label ({})",
                labels(settings)
            ))),
        }
    }

    /// The faces: config paths, sorted within each pattern, or `None` for the built-in head.
    pub(crate) fn face_paths(&self, folder: &Path) -> Result<Vec<Option<PathBuf>>, SweepError> {
        let mut faces = Vec::new();
        for pattern in &self.faces {
            if pattern == BUILTIN_FACE {
                faces.push(None);
            } else {
                faces.extend(expand(folder, pattern, "faces")?.into_iter().map(Some));
            }
        }
        Ok(faces)
    }

    /// The inputs, each file of each pattern, sorted within it.
    pub(crate) fn input_files(
        &self,
        folder: &Path,
    ) -> Result<Vec<(SweepInput, Option<PathBuf>)>, SweepError> {
        let mut inputs = Vec::new();
        for input in &self.inputs {
            match (input, input.pattern()) {
                (SweepInput::Truth(name), _) => {
                    let path = crate::config::normalize(&folder.join(name));
                    if !path.is_dir() {
                        return Err(SweepError::Invalid(format!(
                            "truth: `{name}` is no folder (looked in {})",
                            folder.display()
                        )));
                    }
                    inputs.push((input.clone(), Some(path)));
                }
                (_, Some(pattern)) => {
                    for path in expand(folder, pattern, input.kind())? {
                        inputs.push((input.clone(), Some(path)));
                    }
                }
                (_, None) => inputs.push((input.clone(), None)),
            }
        }
        Ok(inputs)
    }
}

impl DeformerSweep {
    /// The params of each setting (`None`: the defaults).
    fn param_sets(&self) -> Result<Vec<Option<String>>, SweepError> {
        match (self.grid.is_empty(), self.params.is_empty()) {
            (true, true) => Ok(vec![None]),
            (true, false) => Ok(self
                .params
                .iter()
                .map(|p| Some(p.get_ron().trim().to_owned()))
                .collect()),
            (false, true) => {
                let count = self
                    .grid
                    .values()
                    .try_fold(1usize, |n, values| n.checked_mul(values.len()))
                    .filter(|&n| n <= MAX_SWEEP_SETTINGS);
                if count.is_none() {
                    let sizes: Vec<String> =
                        self.grid.values().map(|v| v.len().to_string()).collect();
                    return Err(SweepError::Invalid(format!(
                        "deformer `{}`: its grid has {} points, over {MAX_SWEEP_SETTINGS} settings (limits::MAX_SWEEP_SETTINGS)",
                        self.name,
                        sizes.join(" × ")
                    )));
                }
                let mut points: Vec<Vec<String>> = vec![Vec::new()];
                for (param, values) in &self.grid {
                    if values.is_empty() {
                        return Err(SweepError::Invalid(format!(
                            "deformer `{}`: grid param `{param}` has no values",
                            self.name
                        )));
                    }
                    points = points
                        .iter()
                        .flat_map(|point| {
                            values.iter().map(move |value| {
                                let mut next = point.clone();
                                next.push(format!("{param}: {}", value.get_ron().trim()));
                                next
                            })
                        })
                        .collect();
                }
                Ok(points
                    .into_iter()
                    .map(|p| Some(format!("({})", p.join(", "))))
                    .collect())
            }
            (false, false) => Err(SweepError::Invalid(format!(
                "deformer `{}`: give `grid` or `params`, not both",
                self.name
            ))),
        }
    }
}

fn labels(settings: &[Contender]) -> String {
    settings
        .iter()
        .map(|s| format!("`{}`", s.label))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The files a pattern relative to `folder` names, sorted; none is an error naming it.
fn expand(folder: &Path, pattern: &str, what: &str) -> Result<Vec<PathBuf>, SweepError> {
    let full = folder.join(pattern);
    let text = full.to_string_lossy();
    let invalid = |why: String| SweepError::Invalid(format!("{what}: `{pattern}` {why}"));
    let matcher =
        glob::Pattern::new(&text).map_err(|e| invalid(format!("is not a valid pattern: {e}")))?;
    let root = literal_prefix(&full);
    if ["/proc", "/sys", "/dev"]
        .iter()
        .any(|system| root.starts_with(system))
    {
        return Err(invalid(format!(
            "walks {}, a system folder, not a corpus",
            root.display()
        )));
    }
    // Links are not followed (a link loop cannot make the walk endless), and the walk is
    // bounded; a file named through a link in the pattern's fixed part is still found.
    let mut files = Vec::new();
    let depth = full.components().count() - root.components().count();
    let mut walk = walkdir::WalkDir::new(&root).follow_links(false);
    if !text.contains("**") {
        walk = walk.max_depth(depth);
    }
    let options = glob::MatchOptions {
        require_literal_separator: true,
        ..glob::MatchOptions::new()
    };
    for (seen, entry) in walk.into_iter().filter_map(Result::ok).enumerate() {
        if seen >= MAX_GLOB_ENTRIES {
            return Err(invalid(format!(
                "walks over {MAX_GLOB_ENTRIES} entries under {} (limits::MAX_GLOB_ENTRIES)",
                root.display()
            )));
        }
        let path = entry.path();
        if matcher.matches_path_with(path, options) && path.is_file() {
            files.push(crate::config::normalize(path));
        }
    }
    files.sort();
    if files.is_empty() {
        return Err(SweepError::Invalid(format!(
            "{what}: `{pattern}` names no file (looked in {})",
            folder.display()
        )));
    }
    Ok(files)
}

/// The part of a pattern before its first wildcard: the folder the walk starts in.
fn literal_prefix(pattern: &Path) -> PathBuf {
    let mut root = PathBuf::new();
    for part in pattern.components() {
        let text = part.as_os_str().to_string_lossy();
        if text.contains(['*', '?', '[']) {
            break;
        }
        root.push(part);
    }
    root
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<SweepFile, SweepError> {
        SweepFile::parse(text, Path::new("s.sweep.ron"))
    }

    #[test]
    fn grids_expand_to_every_combination_in_param_order() {
        let sweep = parse(
            r#"Sweep(faces: ["builtin"], inputs: [Say("hi")], deformers: [
                Deformer(name: "raised-cosine"),
                Deformer(name: "rbf", grid: {"support": [1.0, 1.5], "kernel": [A, B]}),
                Deformer(name: "ffd", params: [(lattice: (4, 4, 4)), (lattice: (6, 6, 6))]),
            ], reference: Some("raised-cosine"))"#,
        )
        .unwrap();
        let labels: Vec<String> = sweep
            .settings()
            .unwrap()
            .into_iter()
            .map(|s| s.label)
            .collect();
        assert_eq!(
            labels,
            [
                "raised-cosine",
                "rbf (kernel: A, support: 1.0)",
                "rbf (kernel: A, support: 1.5)",
                "rbf (kernel: B, support: 1.0)",
                "rbf (kernel: B, support: 1.5)",
                "ffd (lattice: (4, 4, 4))",
                "ffd (lattice: (6, 6, 6))",
            ]
        );
        let settings = sweep.settings().unwrap();
        assert_eq!(sweep.reference(&settings).unwrap(), 0);
    }

    #[test]
    fn the_phoneme_inputs_format_is_named_by_its_name() {
        let text = |format: &str| {
            format!(
                r#"Sweep(faces: ["builtin"], inputs: [Pho("*.pho")], pho_format: Some("{format}"),
                deformers: [Deformer(name: "rbf")])"#
            )
        };
        let sweep = parse(&text("seconds")).unwrap();
        assert_eq!(sweep.pho_format, Some(PhonemeFormat::Seconds));
        let err = parse(&text("secs")).unwrap_err().to_string();
        assert!(
            err.contains(
                "expected a phoneme format (xface, mbrola, seconds, maryxml, furhat, festival), found `secs`"
            ),
            "{err}"
        );
    }

    #[test]
    fn a_grid_too_large_is_refused_before_it_is_built() {
        let values = (0..1000)
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(", ");
        let text = format!(
            r#"Sweep(faces: ["builtin"], inputs: [Say("hi")], deformers: [
                Deformer(name: "rbf", grid: {{"a": [{values}], "b": [{values}], "c": [{values}], "d": [{values}]}})])"#
        );
        let err = parse(&text).unwrap().settings().unwrap_err().to_string();
        assert_eq!(
            err,
            "deformer `rbf`: its grid has 1000 × 1000 × 1000 × 1000 points, over 10000 settings (limits::MAX_SWEEP_SETTINGS)"
        );
    }

    #[test]
    fn settings_that_would_share_a_folder_are_refused() {
        let sweep = parse(
            r#"Sweep(faces: ["builtin"], inputs: [Say("hi")], deformers: [
                Deformer(name: "rbf", params: [(support: 1.5), (support:1.5)])])"#,
        )
        .unwrap();
        let err = sweep.settings().unwrap_err().to_string();
        assert!(
            err.contains("would write into one folder (`rbf-support-1.5`)"),
            "{err}"
        );
        assert_eq!(slug(".."), "setting");
        assert_eq!(slug("my (x: ../..)"), "my-x");
        assert_eq!(slug("a (x: ..) b"), "a-x-..-b");
    }

    #[test]
    fn patterns_do_not_follow_link_loops_nor_walk_system_folders() {
        let dir = tempfile::tempdir().unwrap();
        let faps = dir.path().join("faps/deep");
        std::fs::create_dir_all(&faps).unwrap();
        std::fs::write(faps.join("a.fap"), "").unwrap();
        std::fs::write(dir.path().join("faps/b.fap"), "").unwrap();
        #[cfg(unix)]
        std::os::unix::fs::symlink("..", faps.join("loop")).unwrap();
        let found = expand(dir.path(), "faps/**/*.fap", "fap").unwrap();
        let names: Vec<String> = found
            .iter()
            .map(|p| {
                p.strip_prefix(dir.path().canonicalize().unwrap())
                    .unwrap_or(p)
                    .display()
                    .to_string()
            })
            .collect();
        assert_eq!(names, ["faps/b.fap", "faps/deep/a.fap"]);
        let one_level = expand(dir.path(), "faps/*.fap", "fap").unwrap();
        assert_eq!(one_level.len(), 1, "`*` stays within one folder");
        let err = expand(dir.path(), "/proc/**/*.fap", "fap")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("walks /proc, a system folder, not a corpus"),
            "{err}"
        );
    }

    #[test]
    fn mistakes_are_named_with_their_place() {
        let err = parse(r#"Sweep(faces: ["builtin"], inputs: [Say("hi")], deformer: [])"#)
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "s.sweep.ron:1:48: unknown field `deformer`; did you mean `deformers`?"
        );
        let sweep = parse(
            r#"Sweep(faces: ["builtin"], inputs: [Say("hi")], deformers: [
                Deformer(name: "rbf", grid: {"support": [1.0, 2.0]})], reference: Some("rbf"))"#,
        )
        .unwrap();
        let settings = sweep.settings().unwrap();
        assert_eq!(
            sweep.reference(&settings).unwrap_err().to_string(),
            "the reference `rbf` has several settings; name one by its label (`rbf (support: 1.0)`, `rbf (support: 2.0)`)"
        );
        let err = parse(r#"Sweep(faces: [], inputs: [Say("hi")], deformers: [])"#)
            .unwrap_err()
            .to_string();
        assert_eq!(err, "s.sweep.ron: `faces` is empty: give at least one face");
        let sweep = parse(r#"Sweep(faces: ["none/*.face.ron"], inputs: [Say("hi")], deformers: [Deformer(name: "rbf")])"#)
            .unwrap();
        let err = sweep
            .face_paths(Path::new("/nonexistent"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "faces: `none/*.face.ron` names no file (looked in /nonexistent)"
        );
    }
}
