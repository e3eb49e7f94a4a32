//! The flags several commands share, declared once: what to animate ([`AnimationArgs`]:
//! `render`, `play`, `export`, `compare`) and how frames look ([`ViewArgs`]: `render`, `play`,
//! `demo`). Their defaults are the library's.

use std::path::{Path, PathBuf};

use xface_host::animation::context_of;
use xface_host::animation::inputs::{AnimationSpec, Spoken};
use xface_host::animation::sampling::Still;
use xface_host::config::ConfigFile;
use xface_host::face::LoadOptions;
use xface_host::play::playback::Playback;
use xface_host::plugins::Registry;
use xface_host::render::{View, config_camera};

use super::animate::{SourceArgs, tts_engine};
use super::{open, print_notices};

/// What to animate.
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
    /// Audio that goes with the animation (with --say, the speech's WAV).
    #[arg(long)]
    pub wav: Option<PathBuf>,
    /// Frames per second (default: the animation's own rate, else 25).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Length in seconds, for animations that do not end.
    #[arg(long)]
    pub duration: Option<f64>,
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

    /// Whether anything animates (a face alone is exported still).
    pub fn animated(&self) -> bool {
        !self.sources.inputs().describe().is_empty() || self.say.is_some() || self.smil.is_some()
    }

    /// Refuses an output that is an input or a file the speech would write, and an existing
    /// one unless `force`; the speech goes to `speech_stem`.
    pub fn refuse_outputs(
        &self,
        output: Option<&Path>,
        speech_stem: &Path,
        force: bool,
    ) -> anyhow::Result<()> {
        xface_host::files::refuse_any_existing(self.spec().speech_outputs(speech_stem), force)?;
        if let Some(output) = output {
            self.sources.refuse_as_output(output)?;
            xface_host::files::refuse_existing(output, force)?;
        }
        Ok(())
    }

    /// Loads the face with `load` and makes the animation; speech is written at `speech_stem`.
    pub fn playback(
        &self,
        speech_stem: &Path,
        registry: &Registry,
        load: &LoadOptions,
    ) -> anyhow::Result<(Playback, ConfigFile)> {
        let loaded = open(self.face.as_deref(), registry, load)?;
        let opened = self
            .spec()
            .open(&context_of(&loaded.file.config), registry, speech_stem)?;
        print_notices(opened.notices);
        let playback = Playback::new(loaded.face, opened.sampler).with_audio(opened.audio);
        Ok((playback, loaded.file))
    }
}

/// How frames look; the defaults are [`View::default`]'s.
#[derive(clap::Args, Debug)]
pub struct ViewArgs {
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = default_size(), value_parser = parse_size)]
    pub size: (u32, u32),
    /// Background colour, as #rrggbb.
    #[arg(long, default_value = default_background(), value_parser = parse_colour)]
    pub background: [f32; 3],
    /// Samples per pixel: 4 (multisampled edges) or 1 (about twice as fast on the CPU).
    #[arg(long, default_value_t = View::default().samples, value_parser = parse_msaa)]
    pub msaa: u32,
}

impl ViewArgs {
    /// The view, with the config's camera.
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
}

/// The flag that asked for `still`, to name in an error.
pub fn still_flag(still: Still) -> &'static str {
    match still {
        Still::Frame(_) => "--frame",
        Still::Time(_) => "--time",
    }
}

/// A size as `--size` writes it.
pub fn size_text((width, height): (u32, u32)) -> String {
    format!("{width}x{height}")
}

fn default_size() -> String {
    let view = View::default();
    size_text((view.width, view.height))
}

fn default_background() -> String {
    let channel = |c: f32| (c.clamp(0.0, 1.0) * 255.0).round() as u8;
    let [r, g, b] = View::default().background.map(channel);
    format!("#{r:02x}{g:02x}{b:02x}")
}

fn parse_msaa(text: &str) -> Result<u32, String> {
    match text {
        "1" => Ok(1),
        "4" => Ok(4),
        _ => Err(format!("expected 1 or 4, found `{text}`")),
    }
}

/// `WIDTHxHEIGHT`, each from 16 to 8192.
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

fn parse_colour(text: &str) -> Result<[f32; 3], String> {
    let hex = text.strip_prefix('#').unwrap_or(text);
    let bad = || format!("expected a colour #rrggbb, found `{text}`");
    if hex.len() != 6 || !hex.is_ascii() {
        return Err(bad());
    }
    let channel = |i: usize| {
        u8::from_str_radix(&hex[i..i + 2], 16)
            .map(|v| f32::from(v) / 255.0)
            .map_err(|_| bad())
    };
    Ok([channel(0)?, channel(2)?, channel(4)?])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flags_defaults_are_the_librarys() {
        let view = View::default();
        assert_eq!(parse_size(&default_size()), Ok((view.width, view.height)));
        let background = parse_colour(&default_background()).unwrap();
        for (parsed, library) in background.iter().zip(view.background) {
            assert!((parsed - library).abs() < 0.5 / 255.0, "{background:?}");
        }
        assert_eq!(
            parse_colour("#ééé"),
            Err("expected a colour #rrggbb, found `#ééé`".into())
        );
    }
}
