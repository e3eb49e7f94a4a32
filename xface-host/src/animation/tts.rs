//! Text to speech: a WAV and the phoneme end times, from Festival or any command.
//!
//! Festival runs as a subprocess (`festival --batch script.scm`), synthesising the text and
//! saving the wave and the segments (`utt.save.segs`). Another engine plugs in as a shell
//! command with placeholders: `{text}` (a file holding the text), `{wav}` and `{phonemes}`
//! (the files it must write; phonemes in any format [`read_phonemes`] knows).

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::formats::phonemes::{
    PhonemeFormat, PhonemeTimeline, Reading, detect_format, read_phonemes,
};

/// The most characters one synthesis speaks (some twenty minutes of speech).
pub(crate) const MAX_TEXT_CHARS: usize = 20_000;

/// Which synthesiser.
#[derive(Clone, PartialEq, Eq, Debug, Default)]
pub enum TtsEngine {
    /// Festival (`festival` on PATH).
    #[default]
    Festival,
    /// A shell command with `{text}`, `{wav}`, `{phonemes}` placeholders.
    Command(String),
}

/// Why speech could not be made.
#[derive(Debug, thiserror::Error)]
pub enum TtsError {
    /// Nothing to say.
    #[error("nothing to say: the text is empty")]
    EmptyText,
    /// Too much to say at once.
    #[error(
        "{0} characters to say; at most {MAX_TEXT_CHARS} at once (animation::tts::MAX_TEXT_CHARS)"
    )]
    TooLong(usize),
    /// Festival is not installed.
    #[error(
        "Festival is not installed (no `festival` on PATH): install it with `sudo apt-get install festival` (Debian/Ubuntu), or give another engine with --tts-command"
    )]
    NoFestival,
    /// The engine ran and failed.
    #[error("the TTS command `{command}` failed ({status}): {stderr}")]
    Failed {
        /// The command line.
        command: String,
        /// Its exit status.
        status: String,
        /// The end of what it printed on stderr.
        stderr: String,
    },
    /// The engine ran but did not write a file it should have.
    #[error("the TTS command `{command}` did not write {file}")]
    Missing {
        /// The command line.
        command: String,
        /// The file.
        file: PathBuf,
    },
    /// A file could not be read or written.
    #[error("{0}")]
    Io(String),
    /// The phoneme file is malformed.
    #[error("the TTS engine's phonemes: {0}")]
    Phonemes(String),
}

/// What a synthesis produced.
#[derive(Clone, Debug)]
pub struct Speech {
    /// The WAV file.
    pub wav: PathBuf,
    /// The phoneme file.
    pub phonemes_file: PathBuf,
    /// The phonemes.
    pub phonemes: PhonemeTimeline,
    /// Their format.
    pub format: PhonemeFormat,
    /// Length of the audio in seconds.
    pub audio_seconds: f64,
}

impl TtsEngine {
    /// The files a synthesis to `stem` writes: the WAV and the phonemes.
    pub fn outputs(&self, stem: &Path) -> [PathBuf; 2] {
        let phonemes = match self {
            TtsEngine::Festival => "segs",
            TtsEngine::Command(_) => "pho",
        };
        [stem.with_extension("wav"), stem.with_extension(phonemes)]
    }
}

/// Synthesises `text` into `<stem>.wav` and `<stem>.segs` (or `<stem>.pho` for a command);
/// the script and text files it needs go to a temporary folder.
pub(crate) fn synthesise(text: &str, engine: &TtsEngine, stem: &Path) -> Result<Speech, TtsError> {
    let text = text.trim();
    if text.is_empty() {
        return Err(TtsError::EmptyText);
    }
    let length = text.chars().count();
    if length > MAX_TEXT_CHARS {
        return Err(TtsError::TooLong(length));
    }
    let scratch =
        tempfile::tempdir().map_err(|e| TtsError::Io(format!("a temporary folder: {e}")))?;
    let [wav, phonemes_file] = engine.outputs(stem);
    let command = match engine {
        TtsEngine::Festival => {
            let segs = &phonemes_file;
            let script = scratch.path().join("say.scm");
            let scheme = format!(
                "(set! utt (Utterance Text \"{}\"))\n(utt.synth utt)\n(utt.save.wave utt \"{}\" 'riff)\n(utt.save.segs utt \"{}\")\n",
                scheme_string(text),
                scheme_string(&wav.display().to_string()),
                scheme_string(&segs.display().to_string())
            );
            write(&script, &scheme)?;
            let mut command = Command::new("festival");
            command.arg("--batch").arg(&script);
            run(command, "festival --batch", true)?;
            "festival --batch".to_owned()
        }
        TtsEngine::Command(template) => {
            let text_file = scratch.path().join("say.txt");
            write(&text_file, text)?;
            let line = template
                .replace("{text}", &shell_quote(&text_file))
                .replace("{wav}", &shell_quote(&wav))
                .replace("{phonemes}", &shell_quote(&phonemes_file));
            let mut command = Command::new("sh");
            command.arg("-c").arg(&line);
            run(command, &line, false)?;
            line
        }
    };
    for file in [&wav, &phonemes_file] {
        if !file.exists() {
            return Err(TtsError::Missing {
                command: command.clone(),
                file: file.clone(),
            });
        }
    }
    let listing = std::fs::read_to_string(&phonemes_file)
        .map_err(|e| TtsError::Io(format!("{}: {e}", phonemes_file.display())))?;
    let audio_seconds = wav_seconds(&wav)?;
    // Where the listing fits several readings, the audio says which: the one it lasts as long as.
    let format = detect_format(Some(&phonemes_file), &listing).unwrap_or_else(|ambiguous| {
        let off = |r: &Reading| (r.duration - audio_seconds).abs();
        let nearest = ambiguous
            .readings
            .iter()
            .min_by(|a, b| off(a).total_cmp(&off(b)));
        nearest.map_or(PhonemeFormat::Xface, |r| r.format)
    });
    let phonemes = read_phonemes(&listing, &phonemes_file.display().to_string(), format)
        .map_err(|e| TtsError::Phonemes(e.to_string()))?;
    Ok(Speech {
        wav,
        phonemes_file,
        phonemes,
        format,
        audio_seconds,
    })
}

/// Length of a WAV file in seconds.
pub fn wav_seconds(path: &Path) -> Result<f64, TtsError> {
    let reader = hound::WavReader::open(path)
        .map_err(|e| TtsError::Io(format!("{}: {e}", path.display())))?;
    let spec = reader.spec();
    Ok(f64::from(reader.duration()) / f64::from(spec.sample_rate))
}

fn write(path: &Path, contents: &str) -> Result<(), TtsError> {
    std::fs::write(path, contents).map_err(|e| TtsError::Io(format!("{}: {e}", path.display())))
}

fn run(mut command: Command, line: &str, festival: bool) -> Result<(), TtsError> {
    let output = match command.output() {
        Ok(output) => output,
        Err(e) if festival && e.kind() == std::io::ErrorKind::NotFound => {
            return Err(TtsError::NoFestival);
        }
        Err(e) => return Err(TtsError::Io(format!("cannot run `{line}`: {e}"))),
    };
    if output.status.success() {
        return Ok(());
    }
    let stderr = String::from_utf8_lossy(&output.stderr);
    let tail: Vec<&str> = stderr.lines().rev().take(5).collect();
    let tail = if tail.is_empty() {
        vec!["it printed nothing on stderr"]
    } else {
        tail
    };
    Err(TtsError::Failed {
        command: line.to_owned(),
        status: output.status.to_string(),
        stderr: tail.into_iter().rev().collect::<Vec<_>>().join(" | "),
    })
}

/// Text inside a Scheme string literal.
fn scheme_string(text: &str) -> String {
    text.replace('\\', "\\\\").replace('"', "\\\"")
}

/// A path as one word for `sh`.
fn shell_quote(path: &Path) -> String {
    format!("'{}'", path.display().to_string().replace('\'', "'\\''"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_text_and_failing_commands_are_clear_errors() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("x");
        let err = synthesise("  ", &TtsEngine::Festival, &stem).unwrap_err();
        assert_eq!(err.to_string(), "nothing to say: the text is empty");
        let engine = TtsEngine::Command("echo broken >&2; exit 3".into());
        let err = synthesise("hi", &engine, &stem).unwrap_err();
        assert_eq!(
            err.to_string(),
            "the TTS command `echo broken >&2; exit 3` failed (exit status: 3): broken"
        );
        let engine = TtsEngine::Command("true".into());
        let err = synthesise("hi", &engine, &stem).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "the TTS command `true` did not write {}",
                stem.with_extension("wav").display()
            )
        );
    }

    #[test]
    fn text_is_escaped_for_scheme() {
        assert_eq!(scheme_string(r#"say "hi" \ bye"#), r#"say \"hi\" \\ bye"#);
    }
}
