//! Deformers scored against real target shapes (`xface compare --truth DIR`).
//!
//! Each target (an OBJ with the topology of one of the face's meshes) is fitted once, on the
//! face as its config gives it ([`crate::fit`]): every deformer then plays the same FAP values,
//! so it is scored on how it spreads the same feature-point motion over the skin. The score is
//! the **dense** error against the whole target in the head's frame (the fitted rigid motion
//! undone): RMS and max over the skin and over each region's vertices, in mm (when the config
//! gives `millimetres_per_unit`) and in MNS0, with the worst vertex named.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use xface_plugin_api::{FapFrame, Vec3};

use super::report::InputFile;
use super::sheet::{BACKGROUND, Margins, heat, paste_picture};
use super::study::{face_input, io_error};
use super::{CompareError, Contender, load_contenders};
use crate::config::{ConfigFile, PartRole};
use crate::face::{Face, LoadOptions, Pose, load_checked};
use crate::fit::sequence::obj_files;
use crate::fit::{Fit, FitOptions, Fitter, TargetShape};
use crate::limits::MAX_TRUTH_TARGETS;
use crate::plugins::Registry;
use crate::render::gpu::check_image_size;
use crate::render::{Offscreen, RenderError, View};

/// A ground-truth comparison to run: plain data.
#[derive(Clone, Debug, Default)]
pub struct TruthStudy {
    /// The face config; the built-in head when `None`.
    pub face: Option<PathBuf>,
    /// The folder of target OBJs.
    pub truth: PathBuf,
    /// The deformers compared, at least one.
    pub contenders: Vec<Contender>,
    /// Switch only these regions (the others keep the config's own deformer); all when empty.
    pub regions: Vec<String>,
    /// How targets are fitted.
    pub fit: FitOptions,
    /// Size of each picture of the contact sheet, in pixels; 0 draws none.
    pub sheet_size: u32,
    /// The report folder.
    pub output: PathBuf,
    /// Replace a report that is there.
    pub force: bool,
    /// The command line, recorded in the summary.
    pub command: Vec<String>,
}

/// An error over a set of vertices: RMS and max, in mesh units, mm and MNS0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct DenseError {
    /// Vertices measured.
    pub vertices: usize,
    /// Root mean square distance, mesh units.
    pub rms: f64,
    /// Largest distance, mesh units.
    pub max: f64,
    /// `rms` in mm, when the face's unit is known.
    pub rms_mm: Option<f64>,
    /// `max` in mm, when the face's unit is known.
    pub max_mm: Option<f64>,
    /// `rms` over MNS0.
    pub rms_mns0: f64,
    /// `max` over MNS0.
    pub max_mns0: f64,
}

/// A target fitted: the FAP values every deformer plays for it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FittedTarget {
    /// The target's name (its file stem).
    pub name: String,
    /// Its file, hashed.
    pub file: InputFile,
    /// The FAP values fitted (FAP number → value; 48–50 the head's turn).
    pub faps: BTreeMap<u32, f32>,
    /// RMS of the feature points' residuals after the fit, mesh units.
    pub fp_rms: f64,
    /// How far the target is from rest over the skin (in the head's frame): what a deformer
    /// that moved nothing would score.
    pub displacement: DenseError,
    /// The fitted rigid motion, `target ≈ rotation·rest + translation` (rows).
    pub rotation: [[f64; 3]; 3],
    /// Its translation, mesh units.
    pub translation: [f64; 3],
}

/// One deformer on one target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// The deformer's label.
    pub deformer: String,
    /// The target's name.
    pub target: String,
    /// Over the skin (the target's mesh's skin parts, or the whole mesh).
    pub skin: DenseError,
    /// Over each region's vertices within the target's mesh.
    pub regions: BTreeMap<String, DenseError>,
    /// The skin vertex furthest from the target (a face vertex).
    pub worst_vertex: u32,
    /// The region that vertex is in, or `(no region)`.
    pub worst_region: String,
}

/// One deformer over every target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeformerTotal {
    /// The deformer's label.
    pub deformer: String,
    /// The mean over targets of the skin RMS, mesh units.
    pub mean_rms: f64,
    /// The largest skin RMS of any target, and which.
    pub worst_rms: (f64, String),
    /// The mean over targets of the skin max, mesh units.
    pub mean_max: f64,
    /// The largest skin max of any target, and which.
    pub worst_max: (f64, String),
}

/// `summary.json` of a ground-truth comparison.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthSummary {
    /// The tool and its version.
    pub tool: String,
    /// The command line.
    pub command: Vec<String>,
    /// The face config, hashed.
    pub face: InputFile,
    /// Millimetres per mesh unit, when the config says.
    pub millimetres_per_unit: Option<f64>,
    /// The face's MNS0, mesh units.
    pub mns0: f64,
    /// The Tikhonov weight of the fits.
    pub tikhonov: f64,
    /// Each target, fitted.
    pub targets: Vec<FittedTarget>,
    /// Each deformer on each target, deformer by deformer.
    pub scores: Vec<Score>,
    /// Each deformer over the targets.
    pub totals: Vec<DeformerTotal>,
}

/// What a ground-truth comparison wrote.
#[derive(Clone, Debug)]
pub struct TruthReport {
    /// Its summary.
    pub summary: TruthSummary,
    /// The deformer × target table, as text.
    pub table: String,
    /// Why there is no contact sheet, or `None` when it was drawn.
    pub no_sheet: Option<String>,
}

/// A target read and fitted.
struct Target {
    name: String,
    file: InputFile,
    /// The target's vertices (face vertices `first..`) in the head's frame.
    first: u32,
    in_head_frame: Vec<Vec3>,
    fit: Fit,
}

impl TruthStudy {
    /// Fits every target, plays it on every contender, and writes `summary.json`,
    /// `truth.csv` and `truth-sheet.png` into the output folder.
    pub fn run(
        &self,
        registry: &Registry,
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> Result<TruthReport, CompareError> {
        let out = &self.output;
        if out.join("summary.json").exists() && !self.force {
            return Err(CompareError::ReportExists(out.clone()));
        }
        std::fs::create_dir_all(out).map_err(|e| io_error(out, &e))?;
        let file = ConfigFile::read_or_builtin(self.face.as_deref())?;
        let (reference, _) = load_checked(
            &file,
            self.face.as_deref(),
            registry,
            &LoadOptions::default(),
        )
        .map_err(|e| CompareError::Load {
            label: "(the config's own deformers)".to_owned(),
            problems: e.to_string(),
        })?;
        let targets = self.fit_targets(&reference)?;
        let regions = (!self.regions.is_empty()).then_some(self.regions.as_slice());
        let loaded = load_contenders(&file, registry, &self.contenders, regions)?;
        let total = (targets.len() * loaded.len()) as u64;
        let mut scores = Vec::new();
        let mut poses: Vec<Vec<Pose>> = Vec::new();
        for (c, (contender, face, _)) in loaded.iter().enumerate() {
            let mut face_poses = Vec::new();
            for (t, target) in targets.iter().enumerate() {
                let mut pose = face.rest_pose();
                face.deform(&target.fit.faps, &mut pose);
                scores.push(score(face, &contender.label, target, &pose));
                // Held only for the contact sheet: one pose per target and contender.
                if self.sheet_size > 0 {
                    face_poses.push(pose);
                }
                progress((c * targets.len() + t + 1) as u64, total);
            }
            poses.push(face_poses);
        }
        let summary = TruthSummary {
            tool: format!("xface {}", env!("CARGO_PKG_VERSION")),
            command: self.command.clone(),
            face: face_input(self.face.as_deref())?,
            millimetres_per_unit: reference.millimetres_per_unit,
            mns0: f64::from(reference.fapu.mns0),
            tikhonov: self.fit.tikhonov,
            totals: totals(&loaded, &scores),
            targets: targets
                .iter()
                .map(|t| fitted_target(&reference, t))
                .collect(),
            scores,
        };
        let json = serde_json::to_string_pretty(&summary)
            .map_err(|e| io_error(&out.join("summary.json"), &e))?;
        write(&out.join("summary.json"), json.as_bytes())?;
        let table_path = out.join("truth.csv");
        let bytes = csv(&summary).map_err(|e| io_error(&table_path, &e))?;
        write(&table_path, &bytes)?;
        let no_sheet = if self.sheet_size == 0 {
            Some("left out".to_owned())
        } else {
            let faces: Vec<(&str, &Face)> = loaded
                .iter()
                .map(|(c, f, _)| (c.label.as_str(), f))
                .collect();
            truth_sheet(
                &reference,
                &faces,
                &targets,
                &poses,
                self.sheet_size,
                &out.join(SHEET_FILE),
            )
            .err()
            .map(|e| e.to_string())
        };
        Ok(TruthReport {
            table: table(&summary),
            summary,
            no_sheet,
        })
    }

    fn fit_targets(&self, face: &Face) -> Result<Vec<Target>, CompareError> {
        let fitter = Fitter::new(face, self.fit.clone()).map_err(|e| io_error(&self.truth, &e))?;
        let files = obj_files(&self.truth).map_err(|e| io_error(&self.truth, &e))?;
        if files.len() > MAX_TRUTH_TARGETS {
            return Err(CompareError::TooManyTargets {
                folder: self.truth.clone(),
                found: files.len(),
            });
        }
        files
            .iter()
            .map(|path| {
                let shape = TargetShape::read(path, face).map_err(|e| io_error(path, &e))?;
                let fit = fitter.fit(&shape).map_err(|e| io_error(path, &e))?;
                let TargetShape::Vertices { first, positions } = shape else {
                    unreachable!("an OBJ target is a mesh's vertices")
                };
                Ok(Target {
                    name: path
                        .file_stem()
                        .map_or(String::new(), |s| s.to_string_lossy().into_owned()),
                    file: InputFile::of("target", path).map_err(|e| io_error(path, &e))?,
                    first,
                    in_head_frame: positions.iter().map(|&p| fit.in_head_frame(p)).collect(),
                    fit,
                })
            })
            .collect()
    }
}

/// The contact sheet's file in the report folder.
pub const SHEET_FILE: &str = "truth-sheet.png";

fn write(path: &Path, bytes: &[u8]) -> Result<(), CompareError> {
    crate::files::write_atomic(path, bytes, true).map_err(|e| io_error(path, &e))
}

fn fitted_target(face: &Face, target: &Target) -> FittedTarget {
    let (rotation, translation) = target.fit.rigid_motion();
    FittedTarget {
        name: target.name.clone(),
        file: target.file.clone(),
        faps: frame_values(&target.fit.faps),
        fp_rms: target.fit.rms_residual(),
        displacement: score(face, "", target, &face.rest_pose()).skin,
        rotation,
        translation,
    }
}

fn frame_values(frame: &FapFrame) -> BTreeMap<u32, f32> {
    frame
        .low_level()
        .map(|(f, v)| (u32::from(f.number()), v))
        .collect()
}

/// The skin vertices of the face within `range`: those of its skin parts, or all of `range`
/// when no part is the skin.
pub(crate) fn skin_vertices(face: &Face, range: std::ops::Range<usize>) -> Vec<u32> {
    let mut skin: Vec<u32> = face
        .parts
        .iter()
        .filter(|p| p.role == PartRole::Skin)
        .filter_map(|p| {
            let offset = face.mesh_range(p.mesh).start as u32;
            Some(
                face.meshes[p.mesh]
                    .part(&p.name)?
                    .vertices
                    .iter()
                    .map(move |&v| offset + v),
            )
        })
        .flatten()
        .filter(|&v| range.contains(&(v as usize)))
        .collect();
    skin.sort_unstable();
    skin.dedup();
    if skin.is_empty() {
        skin = range.map(|v| v as u32).collect();
    }
    skin
}

fn dense_error(face: &Face, distances: impl Iterator<Item = f64>) -> DenseError {
    let (mut sum, mut max, mut count) = (0.0f64, 0.0f64, 0usize);
    for d in distances {
        sum += d * d;
        max = max.max(d);
        count += 1;
    }
    let rms = if count == 0 {
        0.0
    } else {
        (sum / count as f64).sqrt()
    };
    let mns0 = f64::from(face.fapu.mns0);
    let mm = face.millimetres_per_unit;
    DenseError {
        vertices: count,
        rms,
        max,
        rms_mm: mm.map(|mm| rms * mm),
        max_mm: mm.map(|mm| max * mm),
        rms_mns0: rms / mns0,
        max_mns0: max / mns0,
    }
}

/// How far each vertex of `pose` is from the target (in the head's frame), by face vertex.
fn score(face: &Face, deformer: &str, target: &Target, pose: &Pose) -> Score {
    let first = target.first as usize;
    let range = first..first + target.in_head_frame.len();
    let distance = |v: u32| {
        let (p, q) = (
            pose.positions[v as usize],
            target.in_head_frame[v as usize - first],
        );
        (0..3)
            .map(|k| f64::from(p[k] - q[k]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let skin = skin_vertices(face, range.clone());
    let worst_vertex = skin
        .iter()
        .copied()
        .max_by(|&a, &b| distance(a).total_cmp(&distance(b)))
        .unwrap_or(target.first);
    let regions = face
        .regions
        .iter()
        .map(|r| {
            let inside = r
                .vertices
                .iter()
                .copied()
                .filter(|&v| range.contains(&(v as usize)));
            (r.name.clone(), dense_error(face, inside.map(distance)))
        })
        .collect();
    let worst_region = face
        .regions
        .iter()
        .find(|r| r.vertices.binary_search(&worst_vertex).is_ok())
        .map_or("(no region)".to_owned(), |r| r.name.clone());
    Score {
        deformer: deformer.to_owned(),
        target: target.name.clone(),
        skin: dense_error(face, skin.iter().map(|&v| distance(v))),
        regions,
        worst_vertex,
        worst_region,
    }
}

fn totals(loaded: &[super::Loaded], scores: &[Score]) -> Vec<DeformerTotal> {
    loaded
        .iter()
        .map(|(contender, _, _)| {
            let own: Vec<&Score> = scores
                .iter()
                .filter(|s| s.deformer == contender.label)
                .collect();
            let n = own.len().max(1) as f64;
            let worst = |value: fn(&Score) -> f64| {
                own.iter()
                    .map(|s| (value(s), s.target.clone()))
                    .max_by(|a, b| a.0.total_cmp(&b.0))
                    .unwrap_or_default()
            };
            DeformerTotal {
                deformer: contender.label.clone(),
                mean_rms: own.iter().map(|s| s.skin.rms).sum::<f64>() / n,
                worst_rms: worst(|s| s.skin.rms),
                mean_max: own.iter().map(|s| s.skin.max).sum::<f64>() / n,
                worst_max: worst(|s| s.skin.max),
            }
        })
        .collect()
}

/// A length in mm when the unit is known (else mesh units), and in MNS0.
fn lengths(summary: &TruthSummary, value: f64) -> String {
    match summary.millimetres_per_unit {
        Some(mm) => format!("{:.2} mm / {:.3}", value * mm, value / summary.mns0),
        None => format!("{value:.4} / {:.3}", value / summary.mns0),
    }
}

/// The deformer × target table of skin RMS errors, then each deformer's mean and worst.
fn table(summary: &TruthSummary) -> String {
    let unit = if summary.millimetres_per_unit.is_some() {
        "mm"
    } else {
        "units"
    };
    let deformers: Vec<&str> = summary.totals.iter().map(|t| t.deformer.as_str()).collect();
    let mut text = format!(
        "skin RMS error ({unit}) per target and deformer; moved: the target's own RMS displacement\n{:<24} {:>10}",
        "target", "moved"
    );
    for d in &deformers {
        text.push_str(&format!(" {d:>14}"));
    }
    text.push('\n');
    let scale = summary.millimetres_per_unit.unwrap_or(1.0);
    for target in &summary.targets {
        text.push_str(&format!(
            "{:<24} {:>10.3}",
            target.name,
            target.displacement.rms * scale
        ));
        for d in &deformers {
            let rms = summary
                .scores
                .iter()
                .find(|s| s.deformer == *d && s.target == target.name)
                .map_or(f64::NAN, |s| s.skin.rms * scale);
            text.push_str(&format!(" {rms:>14.3}"));
        }
        text.push('\n');
    }
    text.push_str(&format!(
        "\nover {} targets ({unit} / MNS0):\n",
        summary.targets.len()
    ));
    let mut rows = vec![[
        "deformer".to_owned(),
        "mean RMS".to_owned(),
        "worst RMS".to_owned(),
        "mean max".to_owned(),
        "worst max".to_owned(),
    ]];
    for t in &summary.totals {
        rows.push([
            t.deformer.clone(),
            lengths(summary, t.mean_rms),
            format!("{} ({})", lengths(summary, t.worst_rms.0), t.worst_rms.1),
            lengths(summary, t.mean_max),
            format!("{} ({})", lengths(summary, t.worst_max.0), t.worst_max.1),
        ]);
    }
    let moved = |value: fn(&FittedTarget) -> f64| {
        summary
            .targets
            .iter()
            .map(|t| (value(t), t.name.clone()))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap_or_default()
    };
    let n = summary.targets.len().max(1) as f64;
    let (worst_rms, worst_max) = (moved(|t| t.displacement.rms), moved(|t| t.displacement.max));
    rows.push([
        "(moving nothing)".to_owned(),
        lengths(
            summary,
            summary
                .targets
                .iter()
                .map(|t| t.displacement.rms)
                .sum::<f64>()
                / n,
        ),
        format!("{} ({})", lengths(summary, worst_rms.0), worst_rms.1),
        lengths(
            summary,
            summary
                .targets
                .iter()
                .map(|t| t.displacement.max)
                .sum::<f64>()
                / n,
        ),
        format!("{} ({})", lengths(summary, worst_max.0), worst_max.1),
    ]);
    let widths: Vec<usize> = (0..5)
        .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0))
        .collect();
    for row in &rows {
        let cells: Vec<String> = row
            .iter()
            .zip(&widths)
            .map(|(cell, &w)| format!("{cell:<w$}"))
            .collect();
        text.push_str(cells.join("  ").trim_end());
        text.push('\n');
    }
    text
}

/// The columns of `truth.csv`.
pub(crate) const CSV_HEADER: [&str; 12] = [
    "deformer",
    "target",
    "vertices_of",
    "vertices",
    "rms",
    "max",
    "rms_mm",
    "max_mm",
    "rms_mns0",
    "max_mns0",
    "worst_vertex",
    "worst_region",
];

/// The rows of `truth.csv`: one per deformer, target and set of vertices (`skin`, then each
/// region), as [`CSV_HEADER`] names them.
pub(crate) fn csv_rows(summary: &TruthSummary) -> Vec<Vec<String>> {
    let mm = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    let mut rows = Vec::new();
    for s in &summary.scores {
        let sets = std::iter::once(("skin", &s.skin))
            .chain(s.regions.iter().map(|(n, e)| (n.as_str(), e)));
        for (name, e) in sets {
            let (worst, region) = if name == "skin" {
                (s.worst_vertex.to_string(), s.worst_region.clone())
            } else {
                (String::new(), String::new())
            };
            rows.push(vec![
                s.deformer.clone(),
                s.target.clone(),
                name.to_owned(),
                e.vertices.to_string(),
                e.rms.to_string(),
                e.max.to_string(),
                mm(e.rms_mm),
                mm(e.max_mm),
                e.rms_mns0.to_string(),
                e.max_mns0.to_string(),
                worst,
                region,
            ]);
        }
    }
    rows
}

/// `truth.csv`, quoted where a label needs it.
fn csv(summary: &TruthSummary) -> Result<Vec<u8>, csv::Error> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record(CSV_HEADER)?;
    for row in csv_rows(summary) {
        writer.write_record(&row)?;
    }
    writer.into_inner().map_err(|e| e.into_error().into())
}

/// One row per target: the target, each deformer's shape, then each deformer's error as a heat
/// map (scaled to the row's largest error, named in the row's label).
fn truth_sheet(
    reference: &Face,
    faces: &[(&str, &Face)],
    targets: &[Target],
    poses: &[Vec<Pose>],
    size: u32,
    path: &Path,
) -> Result<(), RenderError> {
    let view = View {
        width: size,
        height: size,
        ..View::default()
    };
    let mut offscreen = Offscreen::new(reference, view)?;
    let columns = 1 + 2 * faces.len();
    let margin = Margins::for_cell(size);
    let width = u64::from(margin.left) + u64::from(size) * columns as u64;
    let height = u64::from(margin.top) + u64::from(size) * targets.len() as u64;
    check_image_size("the ground-truth contact sheet", width, height)?;
    let mut sheet = image::RgbaImage::from_pixel(
        width as u32,
        height as u32,
        image::Rgba([BACKGROUND[0], BACKGROUND[1], BACKGROUND[2], 255]),
    );
    let titles = std::iter::once("target".to_owned())
        .chain(faces.iter().map(|(l, _)| (*l).to_owned()))
        .chain(faces.iter().map(|(l, _)| format!("{l} error")));
    for (column, title) in titles.enumerate() {
        let x = margin.left + column as u32 * size + 6;
        margin.text(
            &mut sheet,
            &title,
            x,
            margin.top / 2,
            size.saturating_sub(12),
        );
    }
    let unit = reference.millimetres_per_unit;
    for (row, target) in targets.iter().enumerate() {
        let y = margin.top + row as u32 * size;
        let mut shown = reference.rest_pose();
        let first = target.first as usize;
        shown.positions[first..first + target.in_head_frame.len()]
            .copy_from_slice(&target.in_head_frame);
        reference.update_normals(&mut shown);
        paste_picture(
            &mut sheet,
            (margin.left, y),
            size,
            offscreen.render(&shown)?,
        );
        let errors: Vec<Vec<f32>> = poses
            .iter()
            .map(|face_poses| {
                let pose = &face_poses[row];
                pose.positions
                    .iter()
                    .zip(&shown.positions)
                    .map(|(p, q)| crate::mesh::distance(*p, *q))
                    .collect()
            })
            .collect();
        let largest = errors
            .iter()
            .flatten()
            .fold(0.0f32, |a, &b| a.max(b))
            .max(1e-9);
        let scale = match unit {
            Some(mm) => format!("error ≤ {:.1} mm", f64::from(largest) * mm),
            None => format!("error ≤ {largest:.3}"),
        };
        let (room, line) = (margin.left.saturating_sub(8), margin.top / 2);
        margin.text(&mut sheet, &target.name, 6, y + size / 2 - line, room);
        margin.text(&mut sheet, &scale, 6, y + size / 2 + line, room);
        for (c, face_poses) in poses.iter().enumerate() {
            let x = margin.left + (1 + c) as u32 * size;
            paste_picture(
                &mut sheet,
                (x, y),
                size,
                offscreen.render(&face_poses[row])?,
            );
            let colors: Vec<[f32; 3]> = errors[c].iter().map(|&e| heat(e / largest)).collect();
            offscreen.set_colors(Some(&colors));
            let x = margin.left + (1 + faces.len() + c) as u32 * size;
            paste_picture(
                &mut sheet,
                (x, y),
                size,
                offscreen.render(&face_poses[row])?,
            );
            offscreen.set_colors(None);
        }
    }
    let size = (sheet.width(), sheet.height());
    crate::render::video::save_png(path, size, sheet.as_raw())
        .map_err(|e| RenderError::Write(e.to_string()))
}
