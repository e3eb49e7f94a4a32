//! `xface render`: the face animated headless, to a PNG, a PNG sequence, an MP4 (with the
//! audio, through ffmpeg) or a GIF.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;

use xface_host::animation::sampling::Still;
use xface_host::plugins::Registry;
use xface_host::render::video::{self, VideoOptions, VideoOutput};

use super::args::{AnimationArgs, ViewArgs, still_flag};
use super::{Bar, DeformerOverride, print_notices};

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub animation: AnimationArgs,
    #[command(flatten)]
    pub view: ViewArgs,
    #[command(flatten)]
    pub deformer: DeformerOverride,
    /// The frame for a .png output (from 0).
    #[arg(long, conflicts_with = "time")]
    pub frame: Option<u32>,
    /// The time for a .png output, in seconds.
    #[arg(long)]
    pub time: Option<f64>,
    /// What to write: OUT.mp4 (video, with the audio), OUT.png (one frame), OUT.gif (a quick
    /// look, no audio), or a folder (PNG frames and the WAV).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Replace existing files.
    #[arg(long)]
    pub force: bool,
    /// With --video: the video on the left of the face, in step with it, its audio the
    /// output's (an .mp4 output).
    #[arg(long)]
    pub side_by_side: bool,
    /// Print where the time went: pose, upload, GPU (draw, resolve, copy), read-back, encoder.
    #[arg(long)]
    pub timings: bool,
}

pub fn run(args: RenderArgs, registry: &Registry) -> anyhow::Result<ExitCode> {
    let started = Instant::now();
    let stem = speech_stem(&args.output);
    let animation = &args.animation;
    let output = VideoOutput::of(&args.output);
    animation.refuse_outputs(output.file(), &stem, args.force)?;
    let (mut playback, config) = animation.playback(&stem, registry, &args.deformer.options()?)?;
    let timing = playback.timing();
    let time = match Still::of(args.frame, args.time) {
        Some(still) => timing.still_time(still, false).context(still_flag(still))?,
        None => 0.0,
    };
    let beside = match (args.side_by_side, animation.sources.inputs().video) {
        (true, Some(video)) => Some(video),
        (true, None) => {
            anyhow::bail!("--side-by-side shows the --video beside the face: give --video")
        }
        (false, _) => None,
    };
    let options = VideoOptions {
        force: args.force,
        time,
        beside,
    };
    let view = args.view.view(&config);
    let written = video::write(&mut playback, view, &output, options, &mut Bar::frames())?;
    print_notices(playback.notices());
    let elapsed = started.elapsed();
    outln!("{written} in {:.2} s", elapsed.as_secs_f64());
    if args.timings {
        print_timings(&written.timings, elapsed)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The stages of a render, per frame and as a share of the whole command's time.
fn print_timings(
    timings: &video::RenderTimings,
    elapsed: std::time::Duration,
) -> anyhow::Result<()> {
    let frames = timings.draw.frames.max(1);
    outln!("stage                                  ms/frame   total s   share");
    for (stage, time) in timings.stages() {
        outln!(
            "{stage:<38} {:>8.2} {:>9.2} {:>6.1}%",
            time.as_secs_f64() * 1e3 / f64::from(frames),
            time.as_secs_f64(),
            100.0 * time.as_secs_f64() / elapsed.as_secs_f64().max(1e-9)
        );
    }
    let staged: std::time::Duration = timings.stages().iter().map(|(_, t)| *t).sum();
    outln!(
        "{:<38} {:>8} {:>9.2} {:>6.1}%",
        "the rest (loading, speech, set-up)",
        "",
        elapsed.saturating_sub(staged).as_secs_f64(),
        100.0 * elapsed.saturating_sub(staged).as_secs_f64() / elapsed.as_secs_f64().max(1e-9)
    );
    Ok(())
}

/// Where `--say` puts its speech: beside the output, `<name>-speech.wav` and `.segs`.
pub fn speech_stem(output: &Path) -> PathBuf {
    let stem = output
        .file_stem()
        .map_or("speech".into(), |s| s.to_string_lossy().into_owned());
    output.with_file_name(format!("{stem}-speech"))
}
