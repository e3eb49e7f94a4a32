//! `xface export`: the face, its morph targets and its animation as glTF 2.0.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use xface_host::animation::sampling::Progress;
use xface_host::files::refuse_existing;
use xface_host::gltf::{self, Gltf, GltfOptions, GltfSummary};
use xface_host::plugins::Registry;

use super::animate::SourceArgs;
use super::render::{AnimationArgs, speech_stem};
use super::{Bar, DeformerOverride, open, print_bytes};

#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// The face config (.face.ron); the built-in head when left out.
    #[arg(long)]
    face: Option<PathBuf>,
    #[command(flatten)]
    sources: SourceArgs,
    /// Speak this text with Festival (or --tts-command) and export the speech's animation.
    #[arg(long)]
    say: Option<String>,
    /// Export an SMIL-Agent script's performance.
    #[arg(long, conflicts_with = "say")]
    smil: Option<PathBuf>,
    /// A TTS command for --say and --smil (see `xface say --help`).
    #[arg(long)]
    tts_command: Option<String>,
    /// Audio that goes with the animation, copied beside the output (glTF has no audio).
    #[arg(long)]
    wav: Option<PathBuf>,
    /// Frames per second of the weight animation (default: the animation's own rate, else 25).
    #[arg(long)]
    fps: Option<f64>,
    /// Length in seconds, for animations that do not end.
    #[arg(long)]
    duration: Option<f64>,
    /// Fail instead of baking what morph targets cannot play exactly (regions whose deformer
    /// has no linear weights) as per-frame morph targets.
    #[arg(long)]
    no_bake: bool,
    /// What to write: OUT.glb (one file) or OUT.gltf (JSON, with OUT.bin beside it).
    #[arg(short, long)]
    output: PathBuf,
    /// Replace existing files.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    deformer: DeformerOverride,
}

impl ExportArgs {
    fn animated(&self) -> bool {
        let inputs = self.sources.inputs();
        !inputs.describe().is_empty() || self.say.is_some() || self.smil.is_some()
    }

    fn into_animation(self) -> AnimationArgs {
        AnimationArgs {
            face: self.face,
            sources: self.sources,
            say: self.say,
            smil: self.smil,
            tts_command: self.tts_command,
            wav: self.wav,
            fps: self.fps,
            duration: self.duration,
            deformer: self.deformer,
            ..AnimationArgs::default()
        }
    }
}

pub fn run(args: ExportArgs, registry: &Registry) -> anyhow::Result<ExitCode> {
    let started = Instant::now();
    let output = args.output.clone();
    let (force, options) = (
        args.force,
        GltfOptions {
            bake: !args.no_bake,
        },
    );
    args.sources.refuse_as_output(&output)?;
    refuse_existing(&output, force)?;
    let (document, audio) = if args.animated() {
        export_animation(args, &output, options, registry)?
    } else {
        let loaded = open(args.face.as_deref(), registry, &args.deformer.options()?)?;
        let document = gltf::build(&loaded.face, None, options, &mut Bar::frames())?;
        (document, None)
    };
    let written = document.write(&output, force)?;
    let mut report = String::new();
    for path in &written {
        let bytes = std::fs::metadata(path).map_or(0, |m| m.len());
        report += &format!("wrote {} ({})\n", path.display(), size(bytes));
    }
    report += &summary(&document.summary);
    if let Some(wav) = audio {
        report += &format!(
            "audio: {} (glTF has no audio; play it with the animation)\n",
            wav.display()
        );
    }
    report += &format!("in {:.2} s\n", started.elapsed().as_secs_f64());
    print_bytes(report.as_bytes())
}

/// The animation sampled and exported; its audio, copied beside `output` when it is elsewhere.
fn export_animation(
    args: ExportArgs,
    output: &Path,
    options: GltfOptions,
    registry: &Registry,
) -> anyhow::Result<(Gltf, Option<PathBuf>)> {
    let force = args.force;
    let animation = args.into_animation();
    let stem = speech_stem(output);
    for path in animation.spec().speech_outputs(&stem) {
        refuse_existing(&path, force)?;
    }
    let (mut playback, _) = animation.playback(&stem, registry)?;
    let mut bar = Bar::frames();
    let document = gltf::export_playback(&mut playback, options, &mut bar)?;
    bar.finish();
    let audio = match playback.audio() {
        Some(wav) if wav.parent() != output.parent() => {
            let beside = output.with_extension("wav");
            let bytes = xface_host::files::read_input(wav)
                .with_context(|| format!("reading {}", wav.display()))?;
            xface_host::files::write_atomic(&beside, &bytes, force)?;
            Some(beside)
        }
        other => other.map(Path::to_owned),
    };
    Ok((document, audio))
}

/// What the file holds, a line each.
fn summary(summary: &GltfSummary) -> String {
    let mut out = format!(
        "{} vertices; {} morph targets of FAPs (fap@region), {} of the mesh (mesh:NAME)\n",
        summary.vertices, summary.fap_targets, summary.mesh_targets
    );
    if summary.frames > 0 {
        out += &format!(
            "animation: {} frames at {} fps (morph weights, eye and head rotations)\n",
            summary.frames, summary.fps
        );
    } else {
        out += "no animation: the face and its morph targets, to animate in your own tool\n";
    }
    if summary.largest_weight > 10.0 {
        out += &format!(
            "note: FAP weights reach {:.1} (a FAP value of {:.0}); Blender clamps shape keys at ±10\n",
            summary.largest_weight,
            summary.largest_weight * gltf::FAP_TARGET_UNITS
        );
    }
    match &summary.baked {
        Some(baked) => {
            out += &format!(
                "baked: {} frames as morph targets of their own (baked@frame_K, {} vertices): {} do not move as a sum of morph targets\n",
                baked.frames, baked.vertices, baked.what
            )
        }
        None if summary.frames > 0 => {
            out += "exact: every frame is the rest mesh plus its weighted morph targets\n"
        }
        None => {}
    }
    out
}

fn size(bytes: u64) -> String {
    match bytes {
        0..1024 => format!("{bytes} B"),
        1024..1_048_576 => format!("{:.1} KiB", bytes as f64 / 1024.0),
        _ => format!("{:.1} MiB", bytes as f64 / 1_048_576.0),
    }
}
