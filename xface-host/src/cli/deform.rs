//! `xface deform`: a face deformed by one frame (or every frame) of its animation, as OBJ.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use xface_host::animation::context_of;
use xface_host::animation::keyframes::Timeline;
use xface_host::animation::sampling::{Sampler, Still, TimingError};
use xface_host::play::export::{ObjExport, largest_displacement, write_obj_frames};
use xface_host::play::playback::{Playback, check_failures};
use xface_host::plugins::Registry;

use super::animate::SourceArgs;
use super::args::still_flag;
use super::{Bar, DeformerOverride, open, print_notices};

#[derive(clap::Args, Debug)]
pub struct DeformArgs {
    /// The face config (.face.ron); the built-in head when left out.
    #[arg(long)]
    face: Option<PathBuf>,
    #[command(flatten)]
    sources: SourceArgs,
    /// The frame to deform (from 0), at --fps.
    #[arg(long, conflicts_with_all = ["all_frames", "time"])]
    frame: Option<u32>,
    /// The time to deform, in seconds.
    #[arg(long, conflicts_with = "all_frames")]
    time: Option<f64>,
    /// Frames per second for --frame and --all-frames (default: the animation's own rate,
    /// else 25).
    #[arg(long)]
    fps: Option<f64>,
    /// Deform by one of the config's morph targets (a viseme, an expression, `blink`, an
    /// ARKit blendshape, …) at full weight instead of an animation.
    #[arg(long, conflicts_with_all = ["fap", "anim", "pho", "arkit", "layer", "add_layer", "frame", "all_frames", "time"])]
    target: Option<String>,
    /// Write one OBJ per frame into this folder instead.
    #[arg(long, value_name = "DIR")]
    all_frames: Option<PathBuf>,
    /// The OBJ to write (with --frame or --time). A face of several meshes writes one file
    /// per mesh, `NAME.<mesh>.obj`.
    #[arg(short, long, required_unless_present = "all_frames")]
    output: Option<PathBuf>,
    /// Replace existing files.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    deformer: DeformerOverride,
}

pub fn run(args: DeformArgs, registry: &Registry) -> anyhow::Result<ExitCode> {
    let loaded = open(args.face.as_deref(), registry, &args.deformer.options()?)?;
    let (source, label): (Box<dyn xface_host::animation::AnimationSource>, String) =
        match &args.target {
            Some(target) => (
                Box::new(Timeline::of_target(&loaded.file.config, target)?),
                format!("morph target `{target}`"),
            ),
            None => {
                let context = context_of(&loaded.file.config);
                let source = args.sources.inputs().build(&context, registry, None)?;
                (Box::new(source), args.sources.inputs().describe())
            }
        };
    // A single frame needs no end: an endless animation is sampled where asked.
    let ends = source.timing().duration.is_some();
    let length = (!ends && args.all_frames.is_none()).then_some(0.0);
    let sampler = Sampler::of(source, args.fps, length).map_err(|e| match e {
        TimingError::Endless => {
            anyhow::anyhow!("the animation does not end; deform single frames with --time")
        }
        other => other.into(),
    })?;
    let mut playback = Playback::new(loaded.face, sampler);
    if let Some(folder) = &args.all_frames {
        let stem = args.sources.inputs().stem();
        let frames =
            write_obj_frames(&mut playback, folder, &stem, args.force, &mut Bar::frames())?;
        outln!("wrote {frames} frames of {label} into {}", folder.display());
        print_notices(playback.notices());
        return Ok(ExitCode::SUCCESS);
    }
    let Some(output) = &args.output else {
        bail!("give --frame N or --time T with -o OUT.obj, or --all-frames DIR");
    };
    args.sources.refuse_as_output(output)?;
    let timing = playback.timing();
    let (time, what) = match (Still::of(args.frame, args.time), &args.target) {
        (_, Some(_)) => (0.0, String::new()),
        (Some(still), None) => {
            let time = timing.still_time(still, !ends).context(still_flag(still))?;
            let what = match still {
                Still::Frame(frame) => format!("frame {frame} of "),
                Still::Time(time) => format!("{time} s of "),
            };
            (time, what)
        }
        (None, None) => bail!("give --frame N or --time T (or --all-frames DIR)"),
    };
    let export = ObjExport::new(playback.face())?;
    let pose = playback.pose_at(time)?;
    check_failures(pose, args.frame.unwrap_or(0))?;
    let written = export.write(playback.face(), playback.pose(), output, args.force)?;
    let (distance, vertex) = largest_displacement(playback.face(), playback.pose());
    outln!(
        "wrote {}: {what}{label}, largest displacement {distance:.4} at face vertex {vertex}",
        written
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
    );
    print_notices(playback.notices());
    Ok(ExitCode::SUCCESS)
}
