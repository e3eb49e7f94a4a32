//! A whole comparison, as `xface compare` runs it: the animation sampled once, every contender
//! loaded and measured, and the report folder written (`metrics.csv`, `summary.json`, plots,
//! `contact-sheet.png`, `side-by-side.mp4`, `index.html`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::report::{
    InputFile, Summary, read_csv, summarise, table, write_csv, write_html, write_plots,
};
use super::sheet::{Pictures, contact_sheet};
use super::side_by_side::side_by_side;
use super::viewer::write_viewer;
use super::{CompareError, Contender, compare, load_contenders};
use crate::animation::context_of;
use crate::animation::inputs::{AnimationSpec, Spoken};
use crate::config::split_choice;
use crate::config::{ConfigFile, DeformerChoice};
use crate::plugins::{Origin, Registry};

/// A comparison to run: plain data.
#[derive(Clone, Debug, Default)]
pub struct Study {
    /// The face config; the built-in head when `None`.
    pub face: Option<PathBuf>,
    /// The animation every contender plays (text in `spoken` is spoken by Festival).
    pub animation: AnimationSpec,
    /// The deformers compared, at least one.
    pub contenders: Vec<Contender>,
    /// Switch only these regions (the others keep the config's own deformer); all when empty.
    pub regions: Vec<String>,
    /// The contender the others are measured against, an index into `contenders`.
    pub reference: usize,
    /// Size of each picture of the contact sheet and the side-by-side video, in pixels.
    pub sheet_size: u32,
    /// Leave out the side-by-side video (the slowest part of a report: every frame drawn once
    /// per deformer).
    pub no_video: bool,
    /// The report folder.
    pub output: PathBuf,
    /// Replace a report that is there.
    pub force: bool,
    /// The command line, recorded in the summary.
    pub command: Vec<String>,
}

/// What a comparison wrote.
#[derive(Clone, Debug)]
pub struct Report {
    /// The summary (also in `summary.json`).
    pub summary: Summary,
    /// The summary as a text table.
    pub table: String,
    /// Rows of `metrics.csv`, as read back.
    pub rows: usize,
    /// Why there are no plots, or `None` when they were drawn.
    pub no_plots: Option<String>,
    /// Why there is no contact sheet, or `None` when it was drawn.
    pub no_sheet: Option<String>,
    /// Why there is no 3D viewer, or `None` when it was written.
    pub no_viewer: Option<String>,
    /// Why there is no side-by-side video, or `None` when it was written.
    pub no_video: Option<String>,
    /// Notices from the animation.
    pub notices: Vec<String>,
}

/// Contenders from deformer names and `NAME:(RON params)` specs for some of them; each name
/// once.
pub fn contenders(names: &[String], params: &[String]) -> Result<Vec<Contender>, CompareError> {
    let mut given = BTreeMap::new();
    for spec in params {
        let (name, text) = split_choice(spec);
        let Some(text) = text else {
            return Err(CompareError::Params {
                spec: spec.clone(),
                reason: "expected NAME:RON, e.g. rbf:(support: 1.5)".to_owned(),
            });
        };
        if !names.iter().any(|d| d == name) {
            return Err(CompareError::Params {
                spec: spec.clone(),
                reason: format!("`{name}` is not one of the deformers compared"),
            });
        }
        let choice = DeformerChoice::new(name, Some(text)).map_err(|e| CompareError::Params {
            spec: spec.clone(),
            reason: e.to_string(),
        })?;
        given.insert(name.to_owned(), choice);
    }
    let mut seen = BTreeSet::new();
    names
        .iter()
        .map(|name| {
            if !seen.insert(name.clone()) {
                return Err(CompareError::Twice(name.clone()));
            }
            let choice = given.remove(name).unwrap_or_else(|| DeformerChoice {
                name: name.clone(),
                params: None,
            });
            Ok(Contender {
                label: choice.label(),
                choice,
            })
        })
        .collect()
}

/// The contender named `name`, as an index.
pub fn reference_index(contenders: &[Contender], name: &str) -> Result<usize, CompareError> {
    contenders
        .iter()
        .position(|c| c.choice.name == name)
        .ok_or_else(|| CompareError::Reference(name.to_owned()))
}

/// A comparison measured, before its report is written.
pub(crate) struct Measured {
    /// One result per contender, in order.
    pub results: Vec<super::Result>,
    /// The states every contender played.
    pub states: Vec<xface_plugin_api::FaceState>,
    /// Their frame rate.
    pub fps: f64,
    /// The soundtrack, when the animation has one.
    pub audio: Option<PathBuf>,
    /// Notices from the animation.
    pub notices: Vec<String>,
}

impl Study {
    /// Samples the animation once and measures every contender on it; speech made for it is
    /// written into the output folder. `progress(done, total)` as in [`Study::run`].
    pub(crate) fn measure(
        &self,
        registry: &Registry,
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> Result<Measured, CompareError> {
        let out = &self.output;
        std::fs::create_dir_all(out).map_err(|e| io_error(out, &e))?;
        let file = ConfigFile::read_or_builtin(self.face.as_deref())?;
        let context = context_of(&file.config);
        let mut opened = self
            .animation
            .open(&context, registry, &out.join("speech"))?;
        let fps = opened.sampler.timing().fps();
        let states = opened.sampler.states()?;
        let mut notices = opened.notices;
        notices.extend(opened.sampler.notices());
        let regions = (!self.regions.is_empty()).then_some(self.regions.as_slice());
        let loaded = load_contenders(&file, registry, &self.contenders, regions)?;
        let total = (states.len() * loaded.len()) as u64;
        let done = AtomicU64::new(0);
        let tick = || {
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            if n.is_multiple_of(16) || n == total {
                progress(n, total);
            }
        };
        let results = compare(loaded, registry, &states, fps, self.reference, &tick)?;
        Ok(Measured {
            results,
            states,
            fps,
            audio: opened.audio,
            notices,
        })
    }

    /// The summary of a measured comparison (what `summary.json` holds).
    pub(crate) fn summarise(
        &self,
        measured: &Measured,
        registry: &Registry,
    ) -> Result<Summary, CompareError> {
        Ok(summarise(
            &measured.results,
            self.inputs(registry)?,
            self.command.clone(),
            measured.fps,
            &self.regions,
            self.reference,
        ))
    }

    /// Runs the comparison and writes its report; `progress(done, total)` is called as frames
    /// are measured (from several threads), then again from 0 as the side-by-side video's
    /// pictures are drawn.
    pub fn run(
        &self,
        registry: &Registry,
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> Result<Report, CompareError> {
        let out = &self.output;
        if out.join("summary.json").exists() && !self.force {
            return Err(CompareError::ReportExists(out.clone()));
        }
        let measured = self.measure(registry, progress)?;
        let summary = self.summarise(&measured, registry)?;
        let Measured {
            results,
            states,
            audio,
            notices,
            ..
        } = measured;
        let text = table(&summary);
        let csv = out.join("metrics.csv");
        write_csv(&csv, &results).map_err(|e| io_error(&csv, &e))?;
        let json = serde_json::to_string_pretty(&summary)
            .map_err(|e| io_error(&out.join("summary.json"), &e))?;
        let summary_path = out.join("summary.json");
        crate::files::write_atomic(&summary_path, json.as_bytes(), true)
            .map_err(|e| io_error(&summary_path, &e))?;
        let no_plots = match write_plots(out, &results) {
            Ok(files) if files.is_empty() => Some("no plot was drawn".to_owned()),
            Ok(_) => None,
            Err(reason) => Some(reason),
        };
        let pictures = Pictures {
            faces: results.iter().map(|r| &r.face).collect(),
            labels: results.iter().map(|r| r.contender.label.as_str()).collect(),
            states: &states,
            fps: summary.fps,
            reference: self.reference,
            size: self.sheet_size,
        };
        let no_sheet = contact_sheet(&pictures, &out.join("contact-sheet.png"))
            .err()
            .map(|e| e.to_string());
        let sheet = no_sheet.is_none().then_some("contact-sheet.png");
        let no_viewer = write_viewer(out, &results, &states, summary.fps, &summary.reference).err();
        let no_video = if self.no_video {
            Some("left out (--no-video)".to_owned())
        } else {
            side_by_side(&pictures, audio.as_deref(), &out.join(VIDEO_FILE), progress)
                .err()
                .map(|e| e.to_string())
        };
        let html = out.join("index.html");
        write_html(
            out,
            &summary,
            &text,
            no_plots.is_none(),
            sheet,
            no_viewer.is_none(),
            no_video.is_none().then_some(VIDEO_FILE),
        )
        .map_err(|e| io_error(&html, &e))?;
        // The CSV is what a paper's figures come from: make sure it reads back whole.
        let rows = read_csv(&csv).map_err(CompareError::Readback)?.len();
        Ok(Report {
            summary,
            table: text,
            rows,
            no_plots,
            no_sheet,
            no_viewer,
            no_video,
            notices,
        })
    }

    /// The files the run reads, hashed: the face, the animation's files, the text spoken, the
    /// plugin libraries of the contenders.
    fn inputs(&self, registry: &Registry) -> Result<Vec<InputFile>, CompareError> {
        let hash =
            |role: &str, path: &Path| InputFile::of(role, path).map_err(|e| io_error(path, &e));
        let mut inputs = vec![face_input(self.face.as_deref())?];
        for (role, path) in self.animation.inputs.files() {
            inputs.push(hash(role, path)?);
        }
        match &self.animation.spoken {
            Spoken::Say(text) => inputs.push(InputFile::of_bytes("say", text, text.as_bytes())),
            Spoken::Smil(path) => inputs.push(hash("smil", path)?),
            Spoken::Nothing => {}
        }
        for contender in &self.contenders {
            if let Ok(entry) = registry.deformer(&contender.choice.name)
                && let Origin::Library(path) = &entry.origin
            {
                inputs.push(hash("plugin", path)?);
            }
        }
        Ok(inputs)
    }
}

/// The side-by-side video in the report folder.
pub(crate) const VIDEO_FILE: &str = "side-by-side.mp4";

/// The face config hashed: its file, or the config the library carries for a built-in face.
pub(super) fn face_input(face: Option<&Path>) -> Result<InputFile, CompareError> {
    match (face, crate::builtin::carried(face)) {
        (_, Some(Ok((name, text)))) => Ok(InputFile::of_bytes(
            "face",
            &format!("built-in ({name})"),
            text.as_bytes(),
        )),
        // A file, or a `builtin:` name that is none (which loading the face refused first).
        (Some(path), _) => InputFile::of("face", path).map_err(|e| io_error(path, &e)),
        (None, _) => unreachable!("with no face the default is carried"),
    }
}

pub(super) fn io_error(path: &Path, error: &dyn std::fmt::Display) -> CompareError {
    CompareError::Io {
        path: path.to_owned(),
        reason: error.to_string(),
    }
}
