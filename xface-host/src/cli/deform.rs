//! `xface deform`: a face deformed by one frame (or every frame) of a FAP file, as OBJ.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use xface_host::face::{Face, Pose};
use xface_host::formats::fap::FapSequence;
use xface_host::mesh::with_positions;
use xface_host::plugins::Registry;

use super::{DeformerOverride, load, write_file};

#[derive(clap::Args, Debug)]
pub struct DeformArgs {
    /// The face config (.face.ron).
    #[arg(long)]
    face: PathBuf,
    /// The FAP file to play.
    #[arg(long)]
    fap: PathBuf,
    /// The frame to deform (from 0).
    #[arg(
        long,
        required_unless_present = "all_frames",
        conflicts_with = "all_frames"
    )]
    frame: Option<u32>,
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
    let face = load(&args.face, registry, &args.deformer.options()?)?;
    let sequence = FapSequence::read_file(&args.fap)?;
    let originals: Vec<String> = (0..face.meshes.len())
        .map(|m| {
            face.rest_obj(m)
                .with_context(|| format!("cannot read mesh {m} of {}", args.face.display()))
        })
        .collect::<Result<_, _>>()?;
    let mut pose = face.rest_pose();
    match (args.frame, &args.all_frames, &args.output) {
        (Some(frame), _, Some(output)) => {
            let count = sequence.frames.len();
            let Some(fap_frame) = sequence.frames.get(frame as usize) else {
                bail!(
                    "frame {frame} is not in {}: it has frames 0 to {}",
                    args.fap.display(),
                    count.saturating_sub(1)
                );
            };
            face.deform(fap_frame, &mut pose);
            report_failures(&pose, frame)?;
            let written = write_meshes(&face, &pose, &originals, output, args.force)?;
            let (distance, vertex) = largest_displacement(&face, &pose);
            println!(
                "wrote {}: frame {frame} of {}, largest displacement {distance:.4} at face vertex {vertex}",
                written
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                args.fap.display()
            );
        }
        (_, Some(folder), _) => {
            std::fs::create_dir_all(folder)
                .with_context(|| format!("cannot create {}", folder.display()))?;
            let stem = args
                .fap
                .file_stem()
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
                "wrote {} frames of {} into {}",
                sequence.frames.len(),
                args.fap.display(),
                folder.display()
            );
        }
        _ => bail!("give --frame N with -o OUT.obj, or --all-frames DIR"),
    }
    Ok(ExitCode::SUCCESS)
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
