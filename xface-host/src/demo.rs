//! The project's main job, `xface demo`: the built-in head speaking a sentence with a smile,
//! two blinks and a glance — or, without Festival, playing the project's own FAP sequence.

use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use xface_plugin_api::{AnimationSource, SourceContext, SourceError};

use crate::animation::fap_stream::{FapFileSource, Sampling};
use crate::animation::keyframes::{Channel, Shape, Timeline};
use crate::animation::lipsync::{LipSync, LipSyncOptions};
use crate::animation::speech::lipsync;
use crate::animation::tts::{TtsEngine, TtsError, synthesise};
use crate::formats::fap::{FapReader, FapSequence};

/// What the head says in the demo.
pub const SENTENCE: &str = "Hello! I am the Xface-rs talking head. I can smile, blink, and speak.";
/// The project's own FAP sequence (a smile, a blink, an "ah", a glance), for machines without
/// Festival.
pub(crate) const HELLO_FAP: &str = include_str!("../../configs/examples/hello.fap");

/// The demo's animation.
pub struct Performance {
    /// What moves the face.
    pub source: Box<dyn AnimationSource>,
    /// The speech, when there is some.
    pub wav: Option<PathBuf>,
    /// What it is, for a message.
    pub what: String,
    /// Why there is no speech, when there is none.
    pub no_speech: Option<TtsError>,
}

/// The demo's animation on a face offering `context`: [`SENTENCE`] spoken by Festival into
/// `stem.wav`/`.segs`, with a smile, blinks and a glance; without Festival, the project's `hello.fap`.
pub fn performance(context: &SourceContext, stem: &Path) -> Result<Performance, SourceError> {
    match synthesise(SENTENCE, &TtsEngine::Festival, stem) {
        Ok(speech) => {
            let lips = lipsync(
                &speech.phonemes,
                speech.format,
                "english",
                context,
                LipSyncOptions::default(),
                &mut Vec::new(),
            )?;
            Ok(Performance {
                source: Box::new(speaking(lips)),
                wav: Some(speech.wav),
                what: format!("saying {SENTENCE:?} (Festival) with a smile and blinks"),
                no_speech: None,
            })
        }
        Err(e) => {
            let input = |e: crate::formats::fap::FapError| SourceError::Input(e.to_string());
            let reader =
                FapReader::new(BufReader::new(HELLO_FAP.as_bytes()), "hello.fap").map_err(input)?;
            let sequence = FapSequence::read(reader).map_err(input)?;
            Ok(Performance {
                source: Box::new(FapFileSource::new(sequence, Sampling::Linear)),
                wav: None,
                what: "playing configs/examples/hello.fap (a smile, a blink, an \"ah\", a glance)"
                    .to_owned(),
                no_speech: Some(e),
            })
        }
    }
}

/// The speech with a smile that comes and goes, two blinks and a glance.
fn speaking(lips: LipSync) -> Timeline {
    let end = lips.duration();
    let mut smile = Channel::new("smile");
    smile
        .key(0.0, Shape::rest())
        .key(0.8, Shape::target("joy", 0.55))
        .key(end - 0.8, Shape::target("joy", 0.55))
        .key(end, Shape::target("joy", 0.25));
    let mut blinks = Channel::new("blinks");
    for at in [1.3, end * 0.62] {
        blinks
            .key(at, Shape::rest())
            .key(at + 0.05, Shape::target("blink", 1.0))
            .key(at + 0.2, Shape::rest());
    }
    let mut glance = Channel::new("glance");
    glance
        .key(end * 0.4, Shape::rest())
        .key(end * 0.4 + 0.15, Shape::target("look_left", 0.6))
        .key(end * 0.5, Shape::target("look_left", 0.6))
        .key(end * 0.5 + 0.15, Shape::rest());
    Timeline {
        channels: vec![smile, blinks, glance],
        speech: vec![(0.0, lips)],
        ..Timeline::default()
    }
}

/// Installs lavapipe, ffmpeg and Festival with apt-get when they are missing and this runs
/// as root on a system with apt-get; says so to `report`, and goes on when it cannot.
pub fn install_missing(report: &mut dyn FnMut(&str)) {
    let lavapipe = Path::new("/usr/share/vulkan/icd.d")
        .read_dir()
        .is_ok_and(|d| {
            d.filter_map(Result::ok)
                .any(|e| e.file_name().to_string_lossy().starts_with("lvp_icd"))
        });
    let wanted: Vec<&str> = [
        ("mesa-vulkan-drivers", lavapipe),
        ("ffmpeg", found("ffmpeg")),
        ("festival", found("festival")),
    ]
    .into_iter()
    .filter(|(_, present)| !present)
    .map(|(package, _)| package)
    .collect();
    if wanted.is_empty() || !found("apt-get") || !is_root() {
        return;
    }
    report(&format!(
        "installing {} with apt-get (pass --no-install to skip)",
        wanted.join(", ")
    ));
    let apt = |args: &[&str]| {
        Command::new("apt-get")
            .args(args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .stdout(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    };
    let installed =
        apt(&["update", "-qq"]) && apt(&[&["install", "-y", "-qq"], wanted.as_slice()].concat());
    if !installed {
        report(&format!(
            "notice: apt-get could not install {}; going on without",
            wanted.join(", ")
        ));
    }
}

fn found(program: &str) -> bool {
    Command::new("sh")
        .arg("-c")
        .arg(format!("command -v {program}"))
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}
