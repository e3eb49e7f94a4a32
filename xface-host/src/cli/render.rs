//! `xface render`: the face animated headless, to a PNG, a PNG sequence, an MP4 (with the
//! audio, through ffmpeg) or a GIF.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;

use xface_host::animation::context_of;
use xface_host::animation::inputs::{AnimationSpec, Spoken};
use xface_host::config::ConfigFile;
use xface_host::files::refuse_existing;
use xface_host::play::playback::Playback;
use xface_host::plugins::Registry;
use xface_host::render::video::{self, VideoOptions, VideoOutput};
use xface_host::render::{View, config_camera};

use super::animate::{SourceArgs, tts_engine};
use super::{Bar, DeformerOverride, open, print_notices};

/// What to animate and how it looks: shared by `render`, `play` and `demo`.
#[derive(clap::Args, Debug, Default)]
pub struct AnimationArgs {
    /// The face config (.face.ron); the built-in head when left out.
    #[arg(long)]
    pub face: Option<PathBuf>,
    #[command(flatten)]
    pub sources: SourceArgs,
    /// Speak this text with Festival (or --tts-command) and animate the speech.
    #[arg(long)]
    pub say: Option<String>,
    /// Play an SMIL-Agent script: its speeches spoken by Festival (or --tts-command), its
    /// affects, gaze and head actions timed against them.
    #[arg(long, conflicts_with = "say")]
    pub smil: Option<PathBuf>,
    /// A TTS command for --say and --smil (see `xface say --help`).
    #[arg(long)]
    pub tts_command: Option<String>,
    /// Audio to play with the animation (with --say, the speech's WAV).
    #[arg(long)]
    pub wav: Option<PathBuf>,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x640", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Frames per second (default: the animation's own rate, else 25).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Length in seconds, for animations that do not end.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Background colour, as #rrggbb.
    #[arg(long, default_value = DEFAULT_BACKGROUND, value_parser = parse_colour)]
    pub background: [f32; 3],
    /// Samples per pixel: 4 (multisampled edges) or 1 (about twice as fast on the CPU).
    #[arg(long, default_value_t = 4, value_parser = parse_msaa)]
    pub msaa: u32,
    #[command(flatten)]
    pub deformer: DeformerOverride,
}

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub animation: AnimationArgs,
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
    /// Print where the time went: pose, upload, GPU (draw, resolve, copy), read-back, encoder.
    #[arg(long)]
    pub timings: bool,
}

fn parse_msaa(text: &str) -> Result<u32, String> {
    match text {
        "1" => Ok(1),
        "4" => Ok(4),
        _ => Err(format!("expected 1 or 4, found `{text}`")),
    }
}

pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, e.g. 640x640, found `{text}`"))?;
    let parse = |s: &str| {
        s.parse::<u32>()
            .ok()
            .filter(|&v| (16..=8192).contains(&v))
            .ok_or_else(|| format!("expected sizes from 16 to 8192, found `{text}`"))
    };
    Ok((parse(w)?, parse(h)?))
}

const DEFAULT_BACKGROUND: &str = "#26282e";

fn parse_colour(text: &str) -> Result<[f32; 3], String> {
    let hex = text.strip_prefix('#').unwrap_or(text);
    let bad = || format!("expected a colour #rrggbb, found `{text}`");
    if hex.len() != 6 {
        return Err(bad());
    }
    let channel = |i: usize| {
        u8::from_str_radix(&hex[i..i + 2], 16)
            .map(|v| f32::from(v) / 255.0)
            .map_err(|_| bad())
    };
    Ok([channel(0)?, channel(2)?, channel(4)?])
}

impl AnimationArgs {
    /// The animation these arguments name.
    pub fn spec(&self) -> AnimationSpec {
        AnimationSpec {
            inputs: self.sources.inputs(),
            spoken: match (&self.say, &self.smil) {
                (Some(text), _) => Spoken::Say(text.clone()),
                (None, Some(script)) => Spoken::Smil(script.clone()),
                (None, None) => Spoken::Nothing,
            },
            tts: tts_engine(self.tts_command.as_ref()),
            wav: self.wav.clone(),
            fps: self.fps,
            duration: self.duration,
        }
    }

    /// How frames look, with the config's camera.
    pub fn view(&self, config: &ConfigFile) -> View {
        let (width, height) = self.size;
        View {
            width,
            height,
            background: self.background,
            samples: self.msaa,
            camera: config_camera(&config.config),
        }
    }

    /// Loads the face and makes the animation; speech is written at `speech_stem`.
    pub fn playback(
        &self,
        speech_stem: &Path,
        registry: &Registry,
    ) -> anyhow::Result<(Playback, ConfigFile)> {
        let loaded = open(self.face.as_deref(), registry, &self.deformer.options()?)?;
        let spec = self.spec();
        let opened = spec.open(&context_of(&loaded.file.config), registry, speech_stem)?;
        print_notices(opened.notices);
        let playback = Playback::new(loaded.face, opened.sampler).with_audio(opened.audio);
        Ok((playback, loaded.file))
    }
}

pub fn run(args: RenderArgs, registry: &Registry) -> anyhow::Result<ExitCode> {
    let started = Instant::now();
    let stem = speech_stem(&args.output);
    let animation = &args.animation;
    for path in animation.spec().speech_outputs(&stem) {
        refuse_existing(&path, args.force)?;
    }
    let output = VideoOutput::of(&args.output);
    if let Some(path) = output.file() {
        animation.sources.refuse_as_output(path)?;
        refuse_existing(path, args.force)?;
    }
    let (mut playback, config) = animation.playback(&stem, registry)?;
    let timing = playback.timing();
    let time = match (args.frame, args.time) {
        (Some(frame), _) => timing.frame_time(frame).context("--frame")?,
        (None, Some(time)) => timing.check_time(time).context("--time")?,
        (None, None) => 0.0,
    };
    let options = VideoOptions {
        force: args.force,
        time,
    };
    let view = animation.view(&config);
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
