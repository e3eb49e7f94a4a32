//! `xface track`: a video of a face tracked into a FAP file (MediaPipe, through the Python
//! bridge).

use std::path::PathBuf;
use std::process::ExitCode;

use xface_host::animation::track::{TrackOptions, track_video};

use super::{Bar, write_file};

#[derive(clap::Args, Debug)]
pub struct TrackArgs {
    /// The video (anything ffmpeg-built OpenCV reads: MP4, WebM, AVI, …).
    video: PathBuf,
    /// The FAP file to write.
    #[arg(short, long)]
    output: PathBuf,
    /// When the neutral face is, in seconds from the start (it is averaged over
    /// --neutral-window): the FAPU are measured on it and every FAP is a displacement from it.
    #[arg(long, value_name = "SECONDS", default_value_t = TrackOptions::default().neutral)]
    neutral: f64,
    /// How long the neutral face is averaged over, in seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = TrackOptions::default().neutral_window)]
    neutral_window: f64,
    /// Frames per second of the FAP file (default: the video's).
    #[arg(long)]
    fps: Option<f64>,
    /// The One-Euro filter's cutoff at rest, in Hz (0: no filter).
    #[arg(long, default_value_t = TrackOptions::default().min_cutoff)]
    min_cutoff: f64,
    /// How much the filter's cutoff rises with speed.
    #[arg(long, default_value_t = TrackOptions::default().beta)]
    beta: f64,
    /// Replace the output file if it exists.
    #[arg(long)]
    force: bool,
}

pub fn run(args: TrackArgs) -> anyhow::Result<ExitCode> {
    xface_host::files::refuse_input_as_output(&args.output, [args.video.as_path()])?;
    xface_host::files::refuse_existing(&args.output, args.force)?;
    let options = TrackOptions {
        neutral: args.neutral,
        neutral_window: args.neutral_window,
        min_cutoff: args.min_cutoff,
        beta: args.beta,
    };
    let name = args
        .output
        .file_stem()
        .map_or("xface-rs".into(), |s| s.to_string_lossy().into_owned());
    let tracked = track_video(&args.video, &options, args.fps, &name, &mut Bar::frames())?;
    write_file(&args.output, &tracked.bytes, args.force)?;
    outln!(
        "wrote {}: {} frames at {} fps ({:.2} s), tracked in {:.1} s ({:.1} frames a second)",
        args.output.display(),
        tracked.frames,
        tracked.fps,
        f64::from(tracked.frames) / tracked.fps,
        tracked.seconds,
        tracked.speed()
    );
    Ok(ExitCode::SUCCESS)
}
