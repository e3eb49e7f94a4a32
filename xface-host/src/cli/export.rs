//! `xface export`: the face, its morph targets and its animation as glTF 2.0.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use xface_host::animation::sampling::Progress;
use xface_host::gltf::{self, Gltf, GltfOptions, GltfSummary};
use xface_host::plugins::Registry;

use super::args::AnimationArgs;
use super::render::speech_stem;
use super::{Bar, DeformerOverride, open, print_bytes};

#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    #[command(flatten)]
    animation: AnimationArgs,
    #[command(flatten)]
    deformer: DeformerOverride,
    /// Fail instead of baking what morph targets cannot play exactly (regions whose deformer
    /// has no linear weights) as per-frame morph targets.
    #[arg(long)]
    no_bake: bool,
    /// What to write: OUT.glb (one file) or OUT.gltf (JSON, with OUT.bin beside it). glTF has
    /// no audio: --wav or the speech's WAV is copied beside it.
    #[arg(short, long)]
    output: PathBuf,
    /// Replace existing files.
    #[arg(long)]
    force: bool,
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
    let stem = speech_stem(&output);
    args.animation.refuse_outputs(Some(&output), &stem, force)?;
    let (document, audio) = if args.animation.animated() {
        export_animation(&args, &output, options, registry)?
    } else {
        let load = args.deformer.options()?;
        let loaded = open(args.animation.face.as_deref(), registry, &load)?;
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
    args: &ExportArgs,
    output: &Path,
    options: GltfOptions,
    registry: &Registry,
) -> anyhow::Result<(Gltf, Option<PathBuf>)> {
    let force = args.force;
    let stem = speech_stem(output);
    let load = args.deformer.options()?;
    let (mut playback, _) = args.animation.playback(&stem, registry, &load)?;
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
