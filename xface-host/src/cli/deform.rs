//! `xface deform`: a face deformed by one frame (or every frame) of a FAP file, as OBJ.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use xface_host::config::{ConfigFile, MorphSource};
use xface_host::face::{Face, Pose};
use xface_host::formats::fap::{FapHeader, FapSequence};
use xface_host::mesh::with_positions;
use xface_host::plugins::Registry;
use xface_plugin_api::{FapFrame, FapId};

use super::{DeformerOverride, config_name, load_file, read_config, write_file};

#[derive(clap::Args, Debug)]
pub struct DeformArgs {
    /// The face config (.face.ron); the built-in head when left out.
    #[arg(long)]
    face: Option<PathBuf>,
    /// The FAP file to play.
    #[arg(long, required_unless_present = "target")]
    fap: Option<PathBuf>,
    /// The frame to deform (from 0).
    #[arg(
        long,
        required_unless_present_any = ["all_frames", "target"],
        conflicts_with = "all_frames"
    )]
    frame: Option<u32>,
    /// Deform by one of the config's morph targets given as FAPs (a viseme, an expression,
    /// `blink`, …) instead of a FAP file.
    #[arg(long, conflicts_with_all = ["fap", "frame", "all_frames"])]
    target: Option<String>,
    /// Write one OBJ per frame into this folder instead.
    #[arg(long, value_name = "DIR")]
    all_frames: Option<PathBuf>,
    /// The OBJ to write (with --frame). A face of several meshes writes one file per mesh,
    /// `NAME.<mesh>.obj`.
    #[arg(short, long, required_unless_present = "all_frames")]
    output: Option<PathBuf>,
    /// Replace existing files.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    deformer: DeformerOverride,
}

pub fn run(args: DeformArgs, registry: &Registry) -> anyhow::Result<ExitCode> {
    let file = read_config(args.face.as_deref())?;
    let face = load_file(
        &file,
        args.face.as_deref(),
        registry,
        &args.deformer.options()?,
    )?;
    let (sequence, source) = match (&args.target, &args.fap) {
        (Some(target), _) => (
            target_frame(&file, target)?,
            format!("morph target `{target}`"),
        ),
        (None, Some(fap)) => (FapSequence::read_file(fap)?, fap.display().to_string()),
        (None, None) => bail!("give --fap FILE or --target NAME"),
    };
    let frame = if args.target.is_some() {
        Some(0)
    } else {
        args.frame
    };
    let originals: Vec<String> = (0..face.meshes.len())
        .map(|m| {
            face.rest_obj(m).with_context(|| {
                format!(
                    "cannot read mesh {m} of {}",
                    config_name(args.face.as_deref())
                )
            })
        })
        .collect::<Result<_, _>>()?;
    let mut pose = face.rest_pose();
    match (frame, &args.all_frames, &args.output) {
        (Some(frame), _, Some(output)) => {
            let count = sequence.frames.len();
            let Some(fap_frame) = sequence.frames.get(frame as usize) else {
                bail!(
                    "frame {frame} is not in {source}: it has frames 0 to {}",
                    count.saturating_sub(1)
                );
            };
            face.deform(fap_frame, &mut pose);
            report_failures(&pose, frame)?;
            let written = write_meshes(&face, &pose, &originals, output, args.force)?;
            let (distance, vertex) = largest_displacement(&face, &pose);
            println!(
                "wrote {}: frame {frame} of {source}, largest displacement {distance:.4} at face vertex {vertex}",
                written
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
            );
        }
        (_, Some(folder), _) => {
            std::fs::create_dir_all(folder)
                .with_context(|| format!("cannot create {}", folder.display()))?;
            let stem = args
                .fap
                .as_deref()
                .and_then(Path::file_stem)
                .map_or("frame".into(), |s| s.to_string_lossy().into_owned());
            let progress = ProgressBar::new(sequence.frames.len() as u64).with_style(
                ProgressStyle::with_template("{bar:40} {pos}/{len} frames {eta}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            for (index, fap_frame) in sequence.frames.iter().enumerate() {
                face.deform(fap_frame, &mut pose);
                report_failures(&pose, index as u32)?;
                write_meshes(
                    &face,
                    &pose,
                    &originals,
                    &folder.join(format!("{stem}_{index:05}.obj")),
                    args.force,
                )?;
                progress.inc(1);
            }
            progress.finish_and_clear();
            println!(
                "wrote {} frames of {source} into {}",
                sequence.frames.len(),
                folder.display()
            );
        }
        _ => bail!("give --frame N with -o OUT.obj, or --all-frames DIR"),
    }
    Ok(ExitCode::SUCCESS)
}

/// A one-frame sequence of the config's morph target `name`, which must be given as FAPs.
fn target_frame(file: &ConfigFile, name: &str) -> anyhow::Result<FapSequence> {
    let targets = &file.config.morph_targets;
    let Some(target) = targets.iter().find(|t| t.name == name) else {
        let names: Vec<&str> = targets.iter().map(|t| t.name.as_str()).collect();
        bail!(
            "the config has no morph target `{name}`; its targets are: {}",
            if names.is_empty() {
                "none".to_owned()
            } else {
                names.join(", ")
            }
        );
    };
    let MorphSource::Faps(faps) = &target.source else {
        bail!(
            "morph target `{name}` is given as meshes, not FAPs: its meshes are its shape already"
        );
    };
    let mut frame = FapFrame::new();
    for (&fap, &value) in faps {
        let id = FapId::new(fap)
            .with_context(|| format!("morph target `{name}`: there is no FAP {fap}"))?;
        frame.set(id, value);
    }
    Ok(FapSequence {
        header: FapHeader {
            version: "2.1".to_owned(),
            name: name.to_owned(),
            fps: 25.0,
            frame_count: 1,
        },
        frames: vec![frame],
    })
}

fn report_failures(pose: &Pose, frame: u32) -> anyhow::Result<()> {
    if let Some((region, error)) = pose.failures.first() {
        bail!("frame {frame}: region `{region}` could not be deformed: {error}");
    }
    Ok(())
}

/// Writes each mesh of the face; returns the files written.
fn write_meshes(
    face: &Face,
    pose: &Pose,
    originals: &[String],
    output: &Path,
    force: bool,
) -> anyhow::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let world = face.world_positions(pose);
    for (m, original) in originals.iter().enumerate() {
        let path = if originals.len() == 1 {
            output.to_owned()
        } else {
            let mesh = face.mesh_files[m]
                .as_ref()
                .and_then(|p| p.file_stem())
                .map_or(format!("{m}"), |s| s.to_string_lossy().into_owned());
            output.with_extension(format!("{mesh}.obj"))
        };
        write_file(
            &path,
            &with_positions(original, &world[face.mesh_range(m)]),
            force,
        )?;
        written.push(path);
    }
    Ok(written)
}

/// The largest distance any vertex moved from rest, and which vertex.
fn largest_displacement(face: &Face, pose: &Pose) -> (f32, usize) {
    let rest = face.meshes.iter().flat_map(|m| m.positions.iter());
    rest.zip(&face.world_positions(pose))
        .map(|(a, b)| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        })
        .enumerate()
        .fold(
            (0.0, 0),
            |best, (v, d)| if d > best.0 { (d, v) } else { best },
        )
}
