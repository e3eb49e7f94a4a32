//! `xface play`: the face animated in a window, in real time, with the audio
//! ([`xface_host::render::window::play`] has the keys and the clock).

use std::process::ExitCode;

use anyhow::Context;
use xface_host::plugins::Registry;
use xface_host::render::window::{self, PlayOptions, ScreenLook, WindowError};

use super::DeformerOverride;
use super::args::{AnimationArgs, ViewArgs};

#[derive(clap::Args, Debug)]
pub struct PlayArgs {
    #[command(flatten)]
    pub animation: AnimationArgs,
    #[command(flatten)]
    pub view: ViewArgs,
    #[command(flatten)]
    pub deformer: DeformerOverride,
    /// Start again from the beginning at the end.
    #[arg(long = "loop")]
    pub repeat: bool,
    /// Quit after this many seconds (for scripts and tests); prints what was drawn.
    #[arg(long, value_name = "SECONDS")]
    pub exit_after: Option<f64>,
}

pub fn run(args: PlayArgs, registry: &Registry) -> anyhow::Result<ExitCode> {
    if !window::has_display() {
        anyhow::bail!(
            "no display (neither DISPLAY nor WAYLAND_DISPLAY is set): `xface play` needs a window; render to a file instead with `xface render … -o out.mp4` (or run under `xvfb-run`)"
        );
    }
    let scratch = tempfile::tempdir().context("a temporary folder for the speech")?;
    let (playback, config) = args.animation.playback(
        &scratch.path().join("speech"),
        registry,
        &args.deformer.options()?,
    )?;
    let view = args.view.view(&config);
    let options = PlayOptions {
        look: ScreenLook {
            size: args.view.size,
            samples: view.samples,
            camera: view.camera,
            background: view.background,
        },
        repeat: args.repeat,
        exit_after: args.exit_after,
    };
    let report = window::play(playback, config, registry, &options, &mut |notice| {
        eprintln!("notice: {notice}");
    })
    .map_err(|e| match e {
        WindowError::Display(reason) => anyhow::anyhow!(
            "cannot open the display ({reason}); render to a file with `xface render` instead"
        ),
        other => other.into(),
    })?;
    outln!(
        "played {} frames in {:.2} s ({:.1} fps), up to {:.3} s of the animation",
        report.frames_drawn,
        report.seconds,
        f64::from(report.frames_drawn) / report.seconds.max(1e-9),
        report.reached
    );
    Ok(ExitCode::SUCCESS)
}
