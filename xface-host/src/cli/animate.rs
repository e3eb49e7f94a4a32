//! `xface bake` and `xface say`: animation sources sampled into a FAP file a player or
//! renderer plays (and, for `say`, the speech WAV beside it).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use xface_host::animation::context_of;
use xface_host::animation::fap_stream::Sampling;
use xface_host::animation::inputs::{Inputs, Layer};
use xface_host::animation::layers::LayerMode;
use xface_host::animation::lipsync::LipSyncOptions;
use xface_host::animation::retarget::Retarget;
use xface_host::animation::sampling::Sampler;
use xface_host::animation::track::TrackOptions;
use xface_host::animation::tts::TtsEngine;
use xface_host::formats::phonemes::PhonemeFormat;
use xface_host::play::bake::{SayOptions, bake_fap, say as speak};
use xface_host::plugins::Registry;

use super::{DeformerOverride, open, print_notices, write_file};

/// The animation inputs a command can take, layered bottom to top in this order: `--fap`,
/// `--anim`, `--pho`, `--arkit`, `--video`, then each `--layer`/`--add-layer` in turn.
#[derive(clap::Args, Debug, Default)]
pub struct SourceArgs {
    /// A FAP file (`-` reads a FAP stream from standard input).
    #[arg(long)]
    fap: Option<String>,
    /// How to sample a FAP file between its frames.
    #[arg(long, value_enum, default_value = "hold")]
    sampling: SamplingArg,
    /// An Xface .anim script.
    #[arg(long)]
    anim: Option<PathBuf>,
    /// Phoneme timings to lip-sync (.pho of Xface, MBROLA or Greta/MARY, MaryXML, Furhat
    /// JSON, Festival .segs).
    #[arg(long)]
    pho: Option<PathBuf>,
    /// The format of --pho (xface, mbrola, seconds, maryxml, furhat, festival); told from its
    /// contents by default, and a file that fits two is refused.
    #[arg(long, value_name = "FORMAT", value_parser = str::parse::<PhonemeFormat>)]
    pho_format: Option<PhonemeFormat>,
    /// The language of the phoneme map for --pho and speech.
    #[arg(long, default_value = "english")]
    language: String,
    /// Shortest time a viseme is held, in seconds.
    #[arg(long, default_value_t = LipSyncOptions::default().min_hold)]
    min_hold: f64,
    /// An ARKit blendshape take (CSV: timecode, then one column per blendshape).
    #[arg(long)]
    arkit: Option<PathBuf>,
    /// How the take's blendshapes reach the face: `auto`, its morph targets of the same names
    /// and the ARKit → FAP table for the rest; `fap`, the table for every blendshape.
    #[arg(long, value_enum, default_value_t, requires = "arkit")]
    retarget: RetargetArg,
    /// A video of a face, tracked into FAPs by MediaPipe (needs the Python bridge and
    /// `pip install mediapipe==0.10.14`; see `xface track`).
    #[arg(long)]
    video: Option<PathBuf>,
    /// With --video: when the neutral face is, in seconds from the start.
    #[arg(long, value_name = "SECONDS", default_value_t = TrackOptions::default().neutral, requires = "video")]
    neutral: f64,
    /// A source on top whose FAPs and weights replace those below: NAME or NAME:PARAMS
    /// (e.g. `idle:(seed: 3)`, from `xface plugins list`). Repeatable.
    #[arg(long, value_name = "SOURCE")]
    layer: Vec<String>,
    /// A source on top whose FAPs and weights add to those below. Repeatable.
    #[arg(long, value_name = "SOURCE")]
    add_layer: Vec<String>,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, Default)]
enum SamplingArg {
    #[default]
    Hold,
    Linear,
}

/// `--retarget`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default)]
enum RetargetArg {
    #[default]
    Auto,
    Fap,
}

impl SourceArgs {
    /// Refuses an output that is one of these inputs (`bake --fap in.fap -o in.fap --force`).
    pub fn refuse_as_output(&self, output: &Path) -> anyhow::Result<()> {
        let inputs = self.inputs();
        let files = inputs.files();
        xface_host::files::refuse_input_as_output(output, files.iter().map(|(_, path)| *path))?;
        Ok(())
    }

    /// The inputs these arguments name.
    pub fn inputs(&self) -> Inputs {
        let layers = self.layer.iter().map(|spec| (spec, LayerMode::Set));
        let added = self.add_layer.iter().map(|spec| (spec, LayerMode::Add));
        Inputs {
            fap: self.fap.clone(),
            sampling: match self.sampling {
                SamplingArg::Hold => Sampling::Hold,
                SamplingArg::Linear => Sampling::Linear,
            },
            anim: self.anim.clone(),
            pho: self.pho.clone(),
            pho_format: self.pho_format,
            language: self.language.clone(),
            lipsync: LipSyncOptions {
                min_hold: self.min_hold,
                ..LipSyncOptions::default()
            },
            arkit: self.arkit.clone(),
            retarget: match self.retarget {
                RetargetArg::Auto => Retarget::Auto,
                RetargetArg::Fap => Retarget::Fap,
            },
            video: self.video.clone(),
            tracking: TrackOptions {
                neutral: self.neutral,
                ..TrackOptions::default()
            },
            layers: layers
                .chain(added)
                .map(|(spec, mode)| Layer {
                    spec: spec.clone(),
                    mode,
                })
                .collect(),
        }
    }
}

#[derive(clap::Args, Debug)]
pub struct BakeArgs {
    /// The face config (.face.ron); the built-in head when left out.
    #[arg(long)]
    face: Option<PathBuf>,
    #[command(flatten)]
    sources: SourceArgs,
    /// Frames per second of the FAP file written (default: the sources' own rate, else 25).
    #[arg(long)]
    fps: Option<f64>,
    /// Length in seconds, for sources that do not end (e.g. only `idle`).
    #[arg(long)]
    duration: Option<f64>,
    /// The FAP file to write.
    #[arg(short, long)]
    output: PathBuf,
    /// Replace an existing output file.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    deformer: DeformerOverride,
}

pub fn bake(args: BakeArgs, registry: &Registry) -> anyhow::Result<ExitCode> {
    args.sources.refuse_as_output(&args.output)?;
    let loaded = open(args.face.as_deref(), registry, &args.deformer.options()?)?;
    let context = context_of(&loaded.file.config);
    let source = args.sources.inputs().build(&context, registry, None)?;
    let mut sampler = Sampler::of(Box::new(source), args.fps, args.duration)?;
    let baked = bake_fap(&loaded.face, &mut sampler, &file_stem(&args.output))?;
    print_notices(baked.notices);
    write_file(&args.output, &baked.bytes, args.force)?;
    let timing = sampler.timing();
    outln!(
        "wrote {}: {} frames at {} fps ({:.3} s) from {:.3} s of animation",
        args.output.display(),
        baked.frames,
        timing.fps(),
        f64::from(baked.frames) / timing.fps(),
        timing.duration()
    );
    Ok(ExitCode::SUCCESS)
}

/// A FAP file's name for its header: the output's stem.
fn file_stem(output: &Path) -> String {
    output
        .file_stem()
        .map_or("xface-rs".into(), |s| s.to_string_lossy().into_owned())
}

#[derive(clap::Args, Debug)]
pub struct SayArgs {
    /// What to say.
    text: String,
    /// The face config (.face.ron); the built-in head when left out.
    #[arg(long)]
    face: Option<PathBuf>,
    /// Where to write: STEM.wav (speech), STEM.segs or .pho (phonemes), STEM.fap (animation).
    #[arg(short, long, default_value = "say")]
    output: PathBuf,
    /// Frames per second of the animation.
    #[arg(long, default_value_t = 25.0)]
    fps: f64,
    /// Use this TTS command instead of Festival: a shell command with `{text}` (a file with
    /// the text), `{wav}` and `{phonemes}` (files it must write).
    #[arg(long)]
    tts_command: Option<String>,
    /// The language of the face's phoneme map.
    #[arg(long, default_value = "english")]
    language: String,
    /// Sources layered on top of the speech (e.g. `idle`), NAME or NAME:PARAMS.
    #[arg(long, value_name = "SOURCE")]
    layer: Vec<String>,
    /// Sources added on top of the speech.
    #[arg(long, value_name = "SOURCE")]
    add_layer: Vec<String>,
    /// Shortest time a viseme is held, in seconds.
    #[arg(long, default_value_t = LipSyncOptions::default().min_hold)]
    min_hold: f64,
    /// Replace existing output files.
    #[arg(long)]
    force: bool,
}

/// Festival, or the TTS command given.
pub fn tts_engine(command: Option<&String>) -> TtsEngine {
    command
        .cloned()
        .map_or(TtsEngine::Festival, TtsEngine::Command)
}

pub fn say(args: SayArgs, registry: &Registry) -> anyhow::Result<ExitCode> {
    let engine = tts_engine(args.tts_command.as_ref());
    let fap_path = args.output.with_extension("fap");
    let [wav, phonemes] = engine.outputs(&args.output);
    xface_host::files::refuse_any_existing([wav, phonemes, fap_path.clone()], args.force)?;
    let loaded = open(args.face.as_deref(), registry, &Default::default())?;
    let context = context_of(&loaded.file.config);
    let sources = SourceArgs {
        language: args.language.clone(),
        min_hold: args.min_hold,
        layer: args.layer.clone(),
        add_layer: args.add_layer.clone(),
        ..SourceArgs::default()
    };
    let options = SayOptions {
        engine,
        fps: args.fps,
        inputs: sources.inputs(),
    };
    let said = speak(
        &args.text,
        &options,
        &args.output,
        &loaded.face,
        &context,
        registry,
    )?;
    print_notices(said.baked.notices.clone());
    write_file(&fap_path, &said.baked.bytes, args.force)?;
    let speech = &said.speech;
    let frames = said.baked.frames;
    let played = f64::from(frames) / args.fps;
    let animation = said.phonemes_end();
    outln!(
        "said {:?}: {} ({:.3} s of audio), {} ({} phonemes, last ends at {animation:.3} s), {} ({frames} frames at {} fps, {played:.3} s)",
        args.text,
        speech.wav.display(),
        speech.audio_seconds,
        speech.phonemes_file.display(),
        speech.phonemes.phonemes.len(),
        fap_path.display(),
        args.fps,
    );
    outln!(
        "text to first frame {:.0} ms; animation vs audio: phonemes end {:+.1} ms, FAP file ends {:+.1} ms from the audio's end",
        said.first_frame.as_secs_f64() * 1000.0,
        (animation - speech.audio_seconds) * 1000.0,
        (played - speech.audio_seconds) * 1000.0,
    );
    outln!(
        "watch it: xface play --fap {fap} --wav {wav}, or xface render --fap {fap} --wav {wav} -o say.mp4",
        fap = fap_path.display(),
        wav = speech.wav.display()
    );
    Ok(ExitCode::SUCCESS)
}
