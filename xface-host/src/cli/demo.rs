//! `xface demo`: the project's main job — the built-in head performing a short sequence,
//! rendered to a video — on a machine with nothing but the Rust toolchain.
//!
//! Run as root on Debian or Ubuntu, it first installs what it lacks (Mesa's lavapipe for
//! rendering without a GPU, ffmpeg for the video, Festival for speech) with apt-get, saying
//! so; `--no-install` skips that. With Festival the head speaks a sentence with a smile and
//! blinks; without it, it plays the project's own FAP sequence (`configs/examples/hello.fap`:
//! a smile, a blink, an "ah", a glance). Without ffmpeg the frames are written as PNGs.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use xface_host::animation::context_of;
use xface_host::animation::sampling::Sampler;
use xface_host::demo::{SENTENCE, install_missing, performance};
use xface_host::files::{refuse_any_existing, refuse_existing};
use xface_host::play::playback::Playback;
use xface_host::plugins::Registry;
use xface_host::render::video::{self, VideoOptions, VideoOutput};

use super::args::ViewArgs;
use super::{Bar, open};

#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// The video to write (a folder of PNG frames instead when ffmpeg is missing).
    #[arg(short, long, default_value = "demo.mp4")]
    output: PathBuf,
    #[command(flatten)]
    view: ViewArgs,
    /// Do not install missing system packages, even as root.
    #[arg(long)]
    no_install: bool,
    /// Replace an existing output.
    #[arg(long)]
    force: bool,
}

/// The demo's frame rate, and its length when the animation has none.
const FPS: f64 = 25.0;
const FALLBACK_SECONDS: f64 = 4.0;

pub fn run(args: DemoArgs, registry: &Registry) -> anyhow::Result<ExitCode> {
    let started = Instant::now();
    if !args.no_install {
        install_missing(&mut |message| eprintln!("{message}"));
    }
    let loaded = open(None, registry, &Default::default())?;
    let context = context_of(&loaded.file.config);
    let stem = super::render::speech_stem(&args.output);
    let festival = xface_host::animation::tts::TtsEngine::Festival;
    refuse_any_existing(festival.outputs(&stem), args.force)?;
    if args.output.extension().is_some() {
        refuse_existing(&args.output, args.force)?;
    }
    let performance = performance(&context, &stem)?;
    if let Some(reason) = &performance.no_speech {
        eprintln!("notice: no speech ({reason}); playing configs/examples/hello.fap instead");
    }
    let length = performance
        .source
        .timing()
        .duration
        .unwrap_or(FALLBACK_SECONDS);
    let sampler = Sampler::of(performance.source, Some(FPS), Some(length))?;
    let mut playback = Playback::new(loaded.face, sampler).with_audio(performance.wav);
    let view = args.view.view(&loaded.file);
    let options = VideoOptions {
        force: args.force,
        ..VideoOptions::default()
    };
    let output = VideoOutput::of(&args.output);
    let written = video::write(&mut playback, view, &output, options, &mut Bar::frames())?;
    outln!("the default face {}:", performance.what);
    outln!("{written} in {:.1} s", started.elapsed().as_secs_f64());
    outln!(
        "watch it: ffplay {0} (or any video player); live in a window: xface play --say {SENTENCE:?}",
        args.output.display()
    );
    Ok(ExitCode::SUCCESS)
}
