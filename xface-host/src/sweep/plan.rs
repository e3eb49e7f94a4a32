//! The plan of a study: the sweep expanded into numbered tasks, `STUDY/plan.json`.

use crate::builtin::{HEAD_CONFIG, HEAD_CONFIG_NAME};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::SweepError;
use super::file::{RunOutputs, SweepFile, SweepInput};
use crate::compare::Contender;
use crate::compare::report::InputFile;
use crate::config::DeformerChoice;
use crate::formats::phonemes::PhonemeFormat;

/// The plan's file name in a study folder.
pub const PLAN_FILE: &str = "plan.json";

/// A sweep expanded: everything a task needs, with absolute paths, so that any machine of a
/// cluster can run any task from the plan alone.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
pub struct Plan {
    /// The tool and its version.
    pub tool: String,
    /// The sweep file and its hash.
    pub sweep: InputFile,
    /// The deformer settings every task runs, in order.
    pub settings: Vec<PlannedSetting>,
    /// The setting the others are measured against, an index into `settings`.
    pub reference: usize,
    /// Regions switched (all when empty).
    pub regions: Vec<String>,
    /// The format of the phoneme inputs, when named.
    #[serde(default)]
    pub pho_format: Option<PhonemeFormat>,
    /// Frames per second asked for.
    pub fps: Option<f64>,
    /// Length in seconds asked for.
    pub duration: Option<f64>,
    /// Plugin libraries, absolute.
    pub plugins: Vec<PathBuf>,
    /// What each run writes besides its metrics.
    pub outputs: RunOutputs,
    /// The tasks, numbered from 0.
    pub tasks: Vec<PlannedTask>,
}

/// A deformer setting.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize, Serialize)]
pub struct PlannedSetting {
    /// Its label, e.g. `rbf (support: 1.5)`.
    pub label: String,
    /// The deformer's registry name.
    pub name: String,
    /// Its params (RON), when given.
    pub params: Option<String>,
}

/// One (face, input) pair, run under every setting.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
pub struct PlannedTask {
    /// Its number.
    pub id: u32,
    /// The face config, absolute; `None` for the built-in head.
    pub face: Option<PathBuf>,
    /// The face config's SHA-256.
    pub face_sha256: String,
    /// The animation: one file (absolute) or the text to speak.
    pub input: SweepInput,
    /// The input's SHA-256 (of the file, or of the text).
    pub input_sha256: String,
}

impl PlannedTask {
    /// The face's name in reports: its config's file name without `.face.ron`, or `builtin`.
    pub fn face_name(&self) -> String {
        self.face.as_deref().map_or_else(
            || super::file::BUILTIN_FACE.to_owned(),
            |path| stem_of(path, &[".face.ron", ".ron"]),
        )
    }

    /// The input's name in reports: its file name without extension, or the text spoken.
    pub fn input_name(&self) -> String {
        match &self.input {
            SweepInput::Say(text) => format!("say: {text}"),
            input => stem_of(Path::new(input.pattern().unwrap_or("")), &[]),
        }
    }
}

fn stem_of(path: &Path, suffixes: &[&str]) -> String {
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    for suffix in suffixes {
        if let Some(stem) = name.strip_suffix(suffix) {
            return stem.to_owned();
        }
    }
    path.file_stem()
        .map_or(name.clone(), |s| s.to_string_lossy().into_owned())
}

impl PlannedSetting {
    /// The setting as a contender of a comparison.
    pub(crate) fn contender(&self) -> Result<Contender, SweepError> {
        let choice = DeformerChoice::new(&self.name, self.params.as_deref())
            .map_err(|e| SweepError::Invalid(format!("setting `{}`: {e}", self.label)))?;
        Ok(Contender {
            label: self.label.clone(),
            choice,
        })
    }
}

impl Plan {
    /// Reads `STUDY/plan.json`.
    pub fn read(study: &Path) -> Result<Plan, SweepError> {
        let path = study.join(PLAN_FILE);
        if !path.exists() {
            return Err(SweepError::NoPlan(study.to_owned()));
        }
        let text = crate::files::read_input_text(&path).map_err(|e| SweepError::io(&path, &e))?;
        Plan::parse(&text, &path)
    }

    /// Reads a plan's text; `path` names it in messages.
    pub fn parse(text: &str, path: &Path) -> Result<Plan, SweepError> {
        let plan: Plan = serde_json::from_str(text).map_err(|e| SweepError::io(path, &e))?;
        // Task `i` runs into folder `i`: an edited plan with ids repeated or swapped would run
        // two tasks into one folder.
        if let Some((index, task)) =
            (plan.tasks.iter().enumerate()).find(|(i, t)| t.id as usize != *i)
        {
            return Err(SweepError::Invalid(format!(
                "{}: task {index} has id {}; ids must be 0, 1, 2, … in order (plan the study again with `xface sweep plan`)",
                path.display(),
                task.id
            )));
        }
        Ok(plan)
    }

    /// Task `id`.
    pub(crate) fn task(&self, id: u32) -> Result<&PlannedTask, SweepError> {
        self.tasks.get(id as usize).ok_or(SweepError::NoTask {
            task: id,
            count: self.tasks.len(),
        })
    }

    /// The settings as contenders.
    pub(crate) fn contenders(&self) -> Result<Vec<Contender>, SweepError> {
        self.settings
            .iter()
            .map(PlannedSetting::contender)
            .collect()
    }

    fn to_json(&self) -> String {
        // Plain data with string keys: serialising cannot fail.
        let mut text = serde_json::to_string_pretty(self).unwrap_or_default();
        text.push('\n');
        text
    }
}

/// What planning did.
#[derive(Clone, Debug, PartialEq)]
pub struct Planned {
    /// The plan.
    pub plan: Plan,
    /// Whether `plan.json` was there already, the same.
    pub unchanged: bool,
}

/// Expands the sweep file at `sweep` into `STUDY/plan.json`. A plan that is there already is
/// kept when it is the same; another is refused unless `force`, which replaces it and removes
/// the results of its tasks.
pub fn plan(sweep: &Path, study: &Path, force: bool) -> Result<Planned, SweepError> {
    let file = SweepFile::read(sweep)?;
    let folder = sweep
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let folder = folder
        .canonicalize()
        .map_err(|e| SweepError::io(folder, &e))?;
    let settings = file.settings()?;
    let reference = file.reference(&settings)?;
    let faces = file.face_paths(&folder)?;
    let inputs = file.input_files(&folder)?;
    let mut tasks = Vec::with_capacity(faces.len() * inputs.len());
    for face in &faces {
        let face_sha256 = face_hash(face.as_deref())?;
        for (input, path) in &inputs {
            let (input, input_sha256) = match path {
                Some(path) => (with_path(input, path), hash(path)?),
                None => (input.clone(), text_hash(input)),
            };
            tasks.push(PlannedTask {
                id: tasks.len() as u32,
                face: face.clone(),
                face_sha256: face_sha256.clone(),
                input,
                input_sha256,
            });
        }
    }
    let sweep_path = sweep
        .canonicalize()
        .map_err(|e| SweepError::io(sweep, &e))?;
    let plan = Plan {
        tool: format!("xface {}", env!("CARGO_PKG_VERSION")),
        sweep: InputFile::of("sweep", &sweep_path).map_err(|e| SweepError::io(sweep, &e))?,
        settings: settings
            .iter()
            .map(|s| PlannedSetting {
                label: s.label.clone(),
                name: s.choice.name.clone(),
                params: s.choice.params_text().map(str::to_owned),
            })
            .collect(),
        reference,
        regions: file.regions.clone(),
        pho_format: file.pho_format,
        fps: file.fps,
        duration: file.duration,
        plugins: file
            .plugins
            .iter()
            .map(|p| crate::config::normalize(&folder.join(p)))
            .collect(),
        outputs: file.outputs.clone(),
        tasks,
    };
    let unchanged = write_plan(&plan, study, force)?;
    Ok(Planned { plan, unchanged })
}

fn write_plan(plan: &Plan, study: &Path, force: bool) -> Result<bool, SweepError> {
    let path = study.join(PLAN_FILE);
    let text = plan.to_json();
    if path.exists() {
        let there = std::fs::read_to_string(&path).map_err(|e| SweepError::io(&path, &e))?;
        if there == text {
            return Ok(true);
        }
        if !force {
            return Err(SweepError::PlanExists(study.to_owned()));
        }
        let tasks = study.join(super::run::TASKS_FOLDER);
        if tasks.exists() {
            std::fs::remove_dir_all(&tasks).map_err(|e| SweepError::io(&tasks, &e))?;
        }
    }
    std::fs::create_dir_all(study).map_err(|e| SweepError::io(study, &e))?;
    crate::files::write_atomic(&path, text.as_bytes(), true)
        .map_err(|e| SweepError::io(&path, &e))?;
    Ok(false)
}

/// The input with its pattern replaced by one file it matched.
fn with_path(input: &SweepInput, path: &Path) -> SweepInput {
    let path = path.display().to_string();
    match input {
        SweepInput::Fap(_) => SweepInput::Fap(path),
        SweepInput::Anim(_) => SweepInput::Anim(path),
        SweepInput::Pho(_) => SweepInput::Pho(path),
        SweepInput::Arkit(_) => SweepInput::Arkit(path),
        SweepInput::Smil(_) => SweepInput::Smil(path),
        SweepInput::Video(_) => SweepInput::Video(path),
        SweepInput::Say(text) => SweepInput::Say(text.clone()),
        SweepInput::Truth(_) => SweepInput::Truth(path),
    }
}

/// A file's hash, or a folder's: of its OBJ files' names and hashes, in order.
fn hash(path: &Path) -> Result<String, SweepError> {
    if path.is_dir() {
        let files = crate::fit::sequence::obj_files(path)
            .map_err(|e| SweepError::Invalid(e.to_string()))?;
        let mut listing = String::new();
        for file in &files {
            let name = file.file_name().map(|n| n.to_string_lossy().into_owned());
            listing.push_str(&format!(
                "{} {}\n",
                file_hash(file)?,
                name.unwrap_or_default()
            ));
        }
        return Ok(
            InputFile::of_bytes("truth", &path.display().to_string(), listing.as_bytes()).sha256,
        );
    }
    file_hash(path)
}

fn file_hash(path: &Path) -> Result<String, SweepError> {
    InputFile::of("input", path)
        .map(|f| f.sha256)
        .map_err(|e| SweepError::io(path, &e))
}

fn text_hash(input: &SweepInput) -> String {
    let text = match input {
        SweepInput::Say(text) => text.as_str(),
        other => other.pattern().unwrap_or(""),
    };
    InputFile::of_bytes("say", text, text.as_bytes()).sha256
}

/// The hash of a face config (a built-in face's is of the config the library carries).
pub(crate) fn face_hash(face: Option<&Path>) -> Result<String, SweepError> {
    match (face, crate::builtin::carried(face)) {
        (Some(path), None) => hash(path),
        (_, carried) => {
            let carried = carried.unwrap_or(Ok((HEAD_CONFIG_NAME, HEAD_CONFIG)));
            let (name, text) = carried.map_err(|e| SweepError::Invalid(e.to_string()))?;
            Ok(InputFile::of_bytes("face", name, text.as_bytes()).sha256)
        }
    }
}

/// The hash an input has now: its file's, or its text's.
pub(crate) fn input_hash(input: &SweepInput) -> Result<String, SweepError> {
    match input.pattern() {
        Some(path) => hash(Path::new(path)),
        None => Ok(text_hash(input)),
    }
}
