//! SMIL-Agent scripts made playable, as XSmilAgent did (reference §7): every speech is spoken
//! (by the TTS, piece by piece between its marks, so each mark has an exact time; or from its
//! recorded WAV), `par` and `seq` place everything in time, and the result is written as
//! Xface's outputs — one WAV, one phoneme file and an `.anim` script for the keyframe blender.
//!
//! Placement: a `seq` starts each child where the one before ended, a `par` starts them
//! together and ends with the last; `begin` offsets an element, `dur` (or `end`) fixes its
//! length. An animation with `content-id` spans that speech, or its marks `content-begin` ..
//! `content-end`; one without spans its `dur`, else the rest of its group.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::animation::tts::{Speech, TtsEngine, synthesise};
use crate::diag::SyntaxError;
use crate::formats::anim::AnimCommand;
use crate::formats::phonemes::{Phoneme, PhonemeTimeline};
use crate::formats::smil::{Animation, Element, Piece, SmilScript, Timing, read_smil};
use crate::limits::MAX_SCRIPT_SECONDS;

/// Why a script cannot be played.
#[derive(Debug, Error)]
pub enum SmilError {
    /// The script does not parse.
    #[error(transparent)]
    Syntax(#[from] SyntaxError),
    /// A speech could not be spoken or read.
    #[error("{file}:{line}: speech `{id}`: {reason}")]
    Speech {
        /// The script.
        file: String,
        /// The speech element's line.
        line: usize,
        /// Its id.
        id: String,
        /// What failed.
        reason: String,
    },
    /// An animation names a speech or mark that does not exist.
    #[error("{file}:{line}: {what}")]
    Reference {
        /// The script.
        file: String,
        /// The element's line.
        line: usize,
        /// What is missing, and what there is.
        what: String,
    },
    /// Writing the outputs failed.
    #[error("{0}")]
    Output(String),
    /// The script runs past a limit.
    #[error("{file}:{line}: {what}")]
    TooLong {
        /// The script.
        file: String,
        /// The element's line.
        line: usize,
        /// What is over which limit.
        what: String,
    },
}

/// The most speeches a script may have (each is a synthesis).
pub(crate) const MAX_SCRIPT_SPEECHES: usize = 1000;
/// The highest sample rate of a recorded speech, in Hz.
const MAX_SAMPLE_RATE: u32 = 192_000;
/// The most channels of a recorded speech.
const MAX_CHANNELS: u16 = 8;

/// Speaks `text` in `language` into files at `stem` (`stem.wav` and phonemes).
pub(crate) type Speaker<'a> = dyn FnMut(&str, &str, &Path) -> Result<Speech, String> + 'a;

/// Finds a speech's recorded `file` (relative to the script, or confined by a server).
pub(crate) type FileResolver<'a> = dyn Fn(&str) -> Result<PathBuf, String> + 'a;

/// What [`build`] wrote.
#[derive(Clone, Debug)]
pub struct Built {
    /// The `.anim` script.
    pub anim: PathBuf,
    /// The speech, when the script has any.
    pub wav: Option<PathBuf>,
    /// Its length in seconds.
    pub duration: f64,
    /// The `.anim` lines, for messages and tests.
    pub commands: Vec<AnimCommand>,
    /// Notices (skipped elements, unknown actions).
    pub notices: Vec<String>,
}

/// A speech placed in time.
struct Placed {
    begin: f64,
    end: f64,
    /// Mark id → absolute time.
    marks: HashMap<String, f64>,
}

/// An animation element waiting for its span.
struct Pending<'s> {
    element: &'s Element,
    begin: f64,
    end: Option<f64>,
}

/// One spoken piece of audio placed at `begin`.
struct Clip {
    begin: f64,
    wav: PathBuf,
    phonemes: Vec<Phoneme>,
}

struct Scheduler<'s, 'f> {
    file: &'s str,
    stem: &'s Path,
    speak: &'f mut Speaker<'f>,
    resolve: &'f FileResolver<'f>,
    speeches: HashMap<String, Placed>,
    pending: Vec<Pending<'s>>,
    clips: Vec<Clip>,
    language: Option<String>,
    notices: Vec<String>,
    /// The pieces' own WAVs and phonemes, until they are joined.
    scratch: tempfile::TempDir,
}

/// Speaks and places a script, and writes `stem.wav`, `stem.segs` and `stem.anim`.
pub fn build<'f>(
    script: &SmilScript,
    file: &str,
    stem: &Path,
    speak: &'f mut Speaker<'f>,
    resolve: &'f FileResolver<'f>,
) -> Result<Built, SmilError> {
    let mut scheduler = Scheduler {
        file,
        stem,
        speak,
        resolve,
        speeches: HashMap::new(),
        pending: Vec::new(),
        clips: Vec::new(),
        language: None,
        notices: script.notices.clone(),
        scratch: tempfile::tempdir()
            .map_err(|e| SmilError::Output(format!("a temporary folder: {e}")))?,
    };
    let end = scheduler.place(&script.root, 0.0)?;
    scheduler.close_pending(0, end);
    let mut commands = scheduler.commands()?;
    let mut duration = end;
    for command in &commands {
        if let AnimCommand::Expression { end, .. }
        | AnimCommand::Eyes { end, .. }
        | AnimCommand::HeadPointing { end, .. } = command
        {
            duration = duration.max(end / 1000.0);
        }
    }
    let wav = scheduler.write_speech(duration, &mut commands)?;
    commands.push(AnimCommand::BlinkEyes { period: 5000.0 });
    let anim = stem.with_extension("anim");
    let text: String = commands.iter().map(|c| format!("{c}\n")).collect();
    std::fs::write(&anim, text)
        .map_err(|e| SmilError::Output(format!("{}: {e}", anim.display())))?;
    Ok(Built {
        anim,
        wav,
        duration,
        commands,
        notices: scheduler.notices,
    })
}

/// Where a child placed at `start` begins.
fn begin_of(timing: &Timing, start: f64) -> f64 {
    start + timing.begin.unwrap_or(0.0)
}

/// A fixed end from `dur` or `end`, if any.
fn fixed_end(timing: &Timing, start: f64, begin: f64) -> Option<f64> {
    timing
        .dur
        .map(|d| begin + d)
        .or(timing.end.map(|e| start + e))
}

impl<'s> Scheduler<'s, '_> {
    /// Places an element starting at `start`; returns where it ends.
    fn place(&mut self, element: &'s Element, start: f64) -> Result<f64, SmilError> {
        match element {
            Element::Group {
                sequential,
                timing,
                children,
            } => {
                let begin = begin_of(timing, start);
                let first_pending = self.pending.len();
                let mut natural = begin;
                let mut cursor = begin;
                for child in children {
                    let end = self.place(child, if *sequential { cursor } else { begin })?;
                    cursor = end;
                    natural = natural.max(end);
                }
                let end = fixed_end(timing, start, begin).unwrap_or(natural);
                self.close_pending(first_pending, end);
                Ok(end)
            }
            Element::Speech {
                id,
                pieces,
                file,
                language,
                timing,
                line,
            } => {
                let begin = begin_of(timing, start);
                // Checked before speaking, so a script of many long speeches stops at once.
                self.within_limits(begin, *line)?;
                let end = self.speak_speech(id, pieces, file.as_deref(), language, begin, *line)?;
                self.within_limits(end, *line)?;
                Ok(end)
            }
            Element::Animation {
                content, timing, ..
            } => {
                let begin = begin_of(timing, start);
                let end = fixed_end(timing, start, begin);
                self.pending.push(Pending {
                    element,
                    begin,
                    end,
                });
                // Animations over a speech take no time of their own in a `seq`.
                Ok(if content.is_some() {
                    start
                } else {
                    end.unwrap_or(begin)
                })
            }
        }
    }

    /// Fails when a speech would start or end past [`MAX_SCRIPT_SECONDS`], or when there
    /// are more speeches than [`MAX_SCRIPT_SPEECHES`].
    fn within_limits(&mut self, time: f64, line: usize) -> Result<(), SmilError> {
        if self.clips.len() >= MAX_SCRIPT_SPEECHES {
            return Err(SmilError::TooLong {
                file: self.file.to_owned(),
                line,
                what: format!(
                    "more than {MAX_SCRIPT_SPEECHES} speeches (animation::smil::MAX_SCRIPT_SPEECHES)"
                ),
            });
        }
        if time > MAX_SCRIPT_SECONDS {
            return Err(SmilError::TooLong {
                file: self.file.to_owned(),
                line,
                what: format!(
                    "a speech at {time} s, past {MAX_SCRIPT_SECONDS} s (limits::MAX_SCRIPT_SECONDS)"
                ),
            });
        }
        Ok(())
    }

    /// Gives the animations placed since `first` that have no end the group's end.
    fn close_pending(&mut self, first: usize, end: f64) {
        for pending in &mut self.pending[first..] {
            pending.end.get_or_insert(end.max(pending.begin));
        }
    }

    fn speak_speech(
        &mut self,
        id: &str,
        pieces: &[Piece],
        file: Option<&str>,
        language: &str,
        begin: f64,
        line: usize,
    ) -> Result<f64, SmilError> {
        let fail = |reason: String| SmilError::Speech {
            file: self.file.to_owned(),
            line,
            id: id.to_owned(),
            reason,
        };
        self.language.get_or_insert_with(|| language.to_owned());
        let mut marks = HashMap::new();
        let mut cursor = begin;
        if let Some(file) = file {
            let wav = (self.resolve)(file).map_err(&fail)?;
            let seconds =
                crate::animation::tts::wav_seconds(&wav).map_err(|e| fail(e.to_string()))?;
            self.notices.push(format!(
                "{}:{line}: speech `{id}` plays {} without phonemes: the mouth stays still",
                self.file,
                wav.display()
            ));
            self.clips.push(Clip {
                begin,
                wav,
                phonemes: Vec::new(),
            });
            cursor += seconds;
        } else {
            for piece in pieces {
                match piece {
                    Piece::Mark(mark) => {
                        marks.insert(mark.clone(), cursor);
                    }
                    Piece::Text(text) => {
                        let n = self.clips.len();
                        let stem = self.scratch.path().join(format!("piece{n}"));
                        let speech = (self.speak)(text, language, &stem).map_err(&fail)?;
                        self.clips.push(Clip {
                            begin: cursor,
                            wav: speech.wav.clone(),
                            phonemes: speech.phonemes.phonemes.clone(),
                        });
                        cursor += speech.audio_seconds.max(speech.phonemes.duration());
                    }
                }
            }
        }
        self.speeches.insert(
            id.to_owned(),
            Placed {
                begin,
                end: cursor,
                marks,
            },
        );
        Ok(cursor)
    }

    /// The `.anim` commands of the animations, now that every speech is placed.
    fn commands(&mut self) -> Result<Vec<AnimCommand>, SmilError> {
        let mut commands = Vec::new();
        let pending = std::mem::take(&mut self.pending);
        for p in &pending {
            let Element::Animation {
                what,
                channel,
                content,
                content_begin,
                content_end,
                intensity,
                line,
                ..
            } = p.element
            else {
                continue;
            };
            let (begin, end) = match content {
                Some(id) => self.span_of(id, content_begin, content_end, *line)?,
                None => (p.begin, p.end.unwrap_or(p.begin)),
            };
            if end <= begin {
                continue;
            }
            let (b, e) = (begin * 1000.0, end * 1000.0);
            let intensity = intensity.clamp(0.0, 1.0);
            let command = match what {
                Animation::Affect(None) => None,
                Animation::Affect(Some(affect)) => {
                    let alias = expression_alias(affect);
                    Some(if channel.ends_with("eyes") {
                        AnimCommand::Eyes {
                            action: affect.clone(),
                            begin: b,
                            end: e,
                            intensity,
                            alias,
                        }
                    } else {
                        AnimCommand::Expression {
                            alias,
                            begin: b,
                            end: e,
                            intensity,
                        }
                    })
                }
                Animation::Action { kind, parameters } => {
                    self.action(kind, parameters, (b, e), intensity, *line)?
                }
            };
            commands.extend(command);
        }
        Ok(commands)
    }

    fn action(
        &mut self,
        kind: &str,
        parameters: &[String],
        (begin, end): (f64, f64),
        intensity: f32,
        line: usize,
    ) -> Result<Option<AnimCommand>, SmilError> {
        match kind {
            "turning" => Ok(parameters.first().map(|gaze| AnimCommand::Eyes {
                action: kind.to_owned(),
                begin,
                end,
                intensity,
                alias: gaze_alias(gaze),
            })),
            "pointing" => {
                let angle = |i: usize| -> Result<f32, SmilError> {
                    let text = parameters.get(i).map_or("0", String::as_str);
                    text.parse().map_err(|_| SmilError::Reference {
                        file: self.file.to_owned(),
                        line,
                        what: format!(
                            "head pointing parameter {} must be an angle in degrees, found `{text}`",
                            i + 1
                        ),
                    })
                };
                Ok(Some(AnimCommand::HeadPointing {
                    begin,
                    end,
                    weight: intensity,
                    x: angle(0)?,
                    y: angle(1)?,
                    z: angle(2)?,
                }))
            }
            other => {
                self.notices.push(format!(
                    "{}:{line}: action-type `{other}` is not one of turning, pointing; skipped",
                    self.file
                ));
                Ok(None)
            }
        }
    }

    fn span_of(
        &self,
        id: &str,
        begin: &Option<String>,
        end: &Option<String>,
        line: usize,
    ) -> Result<(f64, f64), SmilError> {
        let missing = |what: String| SmilError::Reference {
            file: self.file.to_owned(),
            line,
            what,
        };
        let speech = self.speeches.get(id).ok_or_else(|| {
            let mut known: Vec<&String> = self.speeches.keys().collect();
            known.sort();
            missing(format!(
                "content-id `{id}` names no speech (the speeches are {known:?})"
            ))
        })?;
        let mark = |name: &Option<String>, default: f64| match name {
            None => Ok(default),
            Some(name) => speech.marks.get(name).copied().ok_or_else(|| {
                let mut known: Vec<&String> = speech.marks.keys().collect();
                known.sort();
                missing(format!(
                    "speech `{id}` has no mark `{name}` (its marks are {known:?})"
                ))
            }),
        };
        Ok((mark(begin, speech.begin)?, mark(end, speech.end)?))
    }

    /// Mixes the clips into `stem.wav`, joins their phonemes into `stem.segs` (pauses in the
    /// gaps) and adds the `Viseme` line.
    fn write_speech(
        &mut self,
        duration: f64,
        commands: &mut Vec<AnimCommand>,
    ) -> Result<Option<PathBuf>, SmilError> {
        if self.clips.is_empty() {
            return Ok(None);
        }
        let out = |e: String| SmilError::Output(e);
        let wav = self.stem.with_extension("wav");
        let mut spec = None;
        let mut samples: Vec<i32> = Vec::new();
        for clip in &self.clips {
            let mut reader = hound::WavReader::open(&clip.wav)
                .map_err(|e| out(format!("{}: {e}", clip.wav.display())))?;
            let clip_spec = reader.spec();
            if clip_spec.sample_rate > MAX_SAMPLE_RATE || clip_spec.channels > MAX_CHANNELS {
                return Err(out(format!(
                    "{}: {} Hz, {} channels; a speech may have at most {MAX_SAMPLE_RATE} Hz and {MAX_CHANNELS} channels",
                    clip.wav.display(),
                    clip_spec.sample_rate,
                    clip_spec.channels
                )));
            }
            let spec = *spec.get_or_insert(clip_spec);
            if clip_spec.sample_rate != spec.sample_rate
                || clip_spec.channels != spec.channels
                || clip_spec.bits_per_sample != 16
            {
                return Err(out(format!(
                    "{}: {} Hz, {} channels, {} bits; the speech is {} Hz, {} channels, 16 bits",
                    clip.wav.display(),
                    clip_spec.sample_rate,
                    clip_spec.channels,
                    clip_spec.bits_per_sample,
                    spec.sample_rate,
                    spec.channels
                )));
            }
            let first = (clip.begin * f64::from(spec.sample_rate)).round() as usize
                * usize::from(spec.channels);
            let longest = (MAX_SCRIPT_SECONDS * f64::from(spec.sample_rate)).ceil() as usize
                * usize::from(spec.channels);
            for (i, sample) in reader.samples::<i16>().enumerate() {
                let sample = sample.map_err(|e| out(format!("{}: {e}", clip.wav.display())))?;
                if first + i >= longest {
                    return Err(out(format!(
                        "{}: the speech runs past {MAX_SCRIPT_SECONDS} s (limits::MAX_SCRIPT_SECONDS)",
                        clip.wav.display()
                    )));
                }
                if samples.len() <= first + i {
                    samples.resize(first + i + 1, 0);
                }
                samples[first + i] += i32::from(sample);
            }
        }
        let Some(spec) = spec else {
            return Ok(None);
        };
        let total =
            (duration * f64::from(spec.sample_rate)).ceil() as usize * usize::from(spec.channels);
        samples.resize(samples.len().max(total), 0);
        let mut writer = hound::WavWriter::create(&wav, spec)
            .map_err(|e| out(format!("{}: {e}", wav.display())))?;
        for sample in samples {
            writer
                .write_sample(sample.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16)
                .map_err(|e| out(format!("{}: {e}", wav.display())))?;
        }
        writer
            .finalize()
            .map_err(|e| out(format!("{}: {e}", wav.display())))?;
        let segs = self.stem.with_extension("segs");
        let timeline = joined_phonemes(&self.clips, duration);
        std::fs::write(&segs, festival_segments(&timeline))
            .map_err(|e| out(format!("{}: {e}", segs.display())))?;
        commands.insert(
            0,
            AnimCommand::Viseme {
                file: PathBuf::from(segs.file_name().unwrap_or_default()),
                end: duration * 1000.0,
                language: self.language.clone().unwrap_or_else(|| "english".into()),
            },
        );
        Ok(Some(wav))
    }
}

/// The clips' phonemes on one clock, pauses in the gaps; a phoneme overlapping the one
/// before (speeches side by side in a `par`) starts where that one ends.
fn joined_phonemes(clips: &[Clip], duration: f64) -> PhonemeTimeline {
    let mut all: Vec<Phoneme> = clips
        .iter()
        .flat_map(|clip| {
            clip.phonemes.iter().map(|p| Phoneme {
                start: p.start + clip.begin,
                end: p.end + clip.begin,
                ..p.clone()
            })
        })
        .collect();
    all.sort_by(|a, b| a.start.total_cmp(&b.start));
    let mut timeline = PhonemeTimeline::default();
    let mut cursor = 0.0;
    let pause = |start: f64, end: f64| Phoneme {
        symbol: "pau".into(),
        start,
        end,
        pitch: Vec::new(),
    };
    for mut phoneme in all {
        if phoneme.start > cursor + 1e-9 {
            timeline.phonemes.push(pause(cursor, phoneme.start));
        }
        phoneme.start = phoneme.start.max(cursor);
        if phoneme.end > phoneme.start + 1e-9 {
            cursor = phoneme.end;
            timeline.phonemes.push(phoneme);
        }
    }
    if duration > cursor + 1e-9 {
        timeline.phonemes.push(pause(cursor, duration));
    }
    timeline
}

/// A timeline as a Festival segment file.
fn festival_segments(timeline: &PhonemeTimeline) -> String {
    let mut text = String::from("separator ;\nnfields 1\n#\n");
    for p in &timeline.phonemes {
        text.push_str(&format!("{:.6} 125 {}\n", p.end, p.symbol));
    }
    text
}

/// Reads, speaks and times an SMIL-Agent script (its text, named `file` in messages): writes
/// `stem.wav`, `stem.segs` and `stem.anim`; recorded WAVs are found by `resolve`. The notices
/// (skipped elements, unknown actions) are in what it returns.
pub(crate) fn speak(
    text: &str,
    file: &str,
    stem: &Path,
    engine: &TtsEngine,
    resolve: &FileResolver,
) -> Result<Built, SmilError> {
    let script = read_smil(text, file)?;
    let mut speaker = tts_speaker(engine);
    build(&script, file, stem, &mut speaker, resolve)
}

/// [`speak`] for a script file; its recorded WAVs are looked for beside it.
pub(crate) fn speak_file(path: &Path, engine: &TtsEngine, stem: &Path) -> Result<Built, SmilError> {
    let text = crate::files::read_input_text(path)
        .map_err(|e| SmilError::Output(format!("cannot read {}: {e}", path.display())))?;
    let folder = path.parent().unwrap_or(Path::new(".")).to_owned();
    let resolve = move |file: &str| -> Result<PathBuf, String> {
        let found = folder.join(file);
        if found.is_file() {
            Ok(found)
        } else {
            Err(format!("{} does not exist", found.display()))
        }
    };
    speak(
        text.as_str(),
        &path.display().to_string(),
        stem,
        engine,
        &resolve,
    )
}

/// A speaker using `engine`. Festival, as installed here, speaks English only.
pub(crate) fn tts_speaker(
    engine: &TtsEngine,
) -> impl FnMut(&str, &str, &Path) -> Result<Speech, String> + '_ {
    move |text, language, stem| {
        if matches!(engine, TtsEngine::Festival) && !language.eq_ignore_ascii_case("english") {
            return Err(format!(
                "system-language `{language}`: Festival here speaks English only; give a TTS command for {language} (--tts-command)"
            ));
        }
        synthesise(text, engine, stem).map_err(|e| e.to_string())
    }
}

/// Xface's affect names (alice's) as the built-in head's expressions; others pass as
/// written (a face may name its targets so).
pub(crate) fn expression_alias(affect: &str) -> String {
    let key: String = affect
        .chars()
        .filter(|c| c.is_alphanumeric())
        .collect::<String>()
        .to_lowercase();
    let alias = match key.as_str() {
        "smileopen" | "smileclosed" | "smile" | "happy" | "happyfor" | "joy" => "joy",
        "sad" | "sadness" | "sorryfor" => "sadness",
        "anger" | "angry" => "anger",
        "fear" | "afraid" => "fear",
        "disgust" | "disgusted" => "disgust",
        "surprise" | "surprised" => "surprise",
        _ => affect,
    };
    alias.to_owned()
}

/// Xface's gaze names (`LookLeft`) as the built-in head's modifiers (`look_left`).
pub(crate) fn gaze_alias(gaze: &str) -> String {
    let key: String = gaze
        .chars()
        .filter(|c| c.is_alphanumeric())
        .collect::<String>()
        .to_lowercase();
    match key.strip_prefix("look") {
        Some(direction @ ("left" | "right" | "up" | "down")) => format!("look_{direction}"),
        _ => gaze.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::phonemes::PhonemeFormat;
    use crate::formats::smil::read_smil;

    /// A speaker that needs no TTS: 50 ms of silence and one phoneme per letter.
    fn fake_speaker(text: &str, _language: &str, stem: &Path) -> Result<Speech, String> {
        let letters: Vec<char> = text.chars().filter(|c| c.is_alphabetic()).collect();
        let seconds = 0.05 * letters.len() as f64;
        let wav = stem.with_extension("wav");
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: 1000,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut writer = hound::WavWriter::create(&wav, spec).map_err(|e| e.to_string())?;
        for _ in 0..(seconds * 1000.0).round() as usize {
            writer.write_sample(100i16).map_err(|e| e.to_string())?;
        }
        writer.finalize().map_err(|e| e.to_string())?;
        let phonemes = letters
            .iter()
            .enumerate()
            .map(|(i, c)| Phoneme {
                symbol: c.to_lowercase().to_string(),
                start: 0.05 * i as f64,
                end: 0.05 * (i + 1) as f64,
                pitch: Vec::new(),
            })
            .collect();
        Ok(Speech {
            wav: wav.clone(),
            phonemes_file: stem.with_extension("segs"),
            phonemes: PhonemeTimeline { phonemes },
            format: PhonemeFormat::Festival,
            audio_seconds: seconds,
        })
    }

    /// Builds a script with the fake speaker; the folder holds the outputs.
    fn built(text: &str) -> (tempfile::TempDir, Built) {
        let dir = tempfile::tempdir().unwrap();
        let script = read_smil(text, "t.smil").unwrap();
        let mut speak = fake_speaker;
        let resolve = |f: &str| -> Result<PathBuf, String> { Err(format!("no file {f}")) };
        let result = build(
            &script,
            "t.smil",
            &dir.path().join("out"),
            &mut speak,
            &resolve,
        )
        .unwrap();
        (dir, result)
    }

    #[test]
    fn marks_split_the_speech_and_animations_span_them() {
        // "abcd" (0.2 s), mark m, "efgh" (0.2 s): the mark is at 0.2 s.
        let (_dir, result) = built(
            r#"<par><speech id="s">abcd <mark id="m"/> efgh</speech>
               <speech-animation affect="SmileOpen" content-id="s" content-end="m"/>
               <action channel="alice-head" action-type="pointing" content-id="s" content-begin="m">
                 <parameter>15</parameter><parameter>0</parameter><parameter>5</parameter></action>
               </par>"#,
        );
        let expression = result.commands.iter().find_map(|c| match c {
            AnimCommand::Expression {
                alias, begin, end, ..
            } => Some((alias.clone(), *begin, *end)),
            _ => None,
        });
        let (alias, begin, end) = expression.unwrap();
        assert_eq!(alias, "joy");
        assert!(
            begin.abs() < 1e-9 && (end - 200.0).abs() < 1e-6,
            "{begin} {end}"
        );
        let head = result.commands.iter().find_map(|c| match c {
            AnimCommand::HeadPointing {
                begin, end, x, z, ..
            } => Some((*begin, *end, *x, *z)),
            _ => None,
        });
        let (begin, end, x, z) = head.unwrap();
        assert!((begin - 200.0).abs() < 1e-6 && (end - 400.0).abs() < 1e-6);
        assert_eq!((x, z), (15.0, 5.0));
        assert!((result.duration - 0.4).abs() < 1e-9);
        assert!(
            matches!(result.commands[0], AnimCommand::Viseme { end, .. } if (end - 400.0).abs() < 1e-6)
        );
        let reader = hound::WavReader::open(result.wav.unwrap()).unwrap();
        assert_eq!(reader.duration(), 400);
    }

    #[test]
    fn seq_places_one_after_another_and_begin_offsets() {
        // "ab" 0.1 s; then, 1 s later, "cd" 0.1 s: ends at 1.2 s, with a pause between.
        let (_dir, result) = built(
            r#"<seq><speech id="a">ab</speech><speech id="b" begin="1s">cd</speech>
               <speech-animation affect="Anger" content-id="b"/></seq>"#,
        );
        let anger = result.commands.iter().find_map(|c| match c {
            AnimCommand::Expression {
                alias, begin, end, ..
            } if alias == "anger" => Some((*begin, *end)),
            _ => None,
        });
        let (begin, end) = anger.unwrap();
        assert!(
            (begin - 1100.0).abs() < 1e-6 && (end - 1200.0).abs() < 1e-6,
            "{begin} {end}"
        );
        let segs = std::fs::read_to_string(result.anim.with_extension("segs")).unwrap();
        assert!(
            segs.contains("0.100000 125 b\n1.100000 125 pau\n"),
            "{segs}"
        );
        assert!(segs.ends_with("1.200000 125 d\n"), "{segs}");
    }

    #[test]
    fn actions_with_dur_follow_each_other_in_a_seq() {
        let (_dir, result) = built(
            r#"<seq><action channel="alice-eyes" action-type="turning" intensity="0.5" dur="2s"><parameter>LookLeft</parameter></action>
               <action channel="alice-eyes" action-type="turning" intensity="0.5" dur="5ms"><parameter>LookRight</parameter></action></seq>"#,
        );
        let eyes: Vec<(String, f64, f64)> = result
            .commands
            .iter()
            .filter_map(|c| match c {
                AnimCommand::Eyes {
                    alias, begin, end, ..
                } => Some((alias.clone(), *begin, *end)),
                _ => None,
            })
            .collect();
        assert_eq!(eyes.len(), 2);
        assert_eq!(eyes[0].0, "look_left");
        assert!((eyes[0].2 - 2000.0).abs() < 1e-6);
        assert_eq!(eyes[1].0, "look_right");
        assert!(
            (eyes[1].1 - 2000.0).abs() < 1e-6 && (eyes[1].2 - 2005.0).abs() < 1e-6,
            "5ms is 5 ms"
        );
        assert!(result.wav.is_none());
    }

    #[test]
    fn a_missing_speech_or_mark_is_named_with_what_exists() {
        let dir = tempfile::tempdir().unwrap();
        let script = read_smil(
            r#"<par><speech id="s">ab <mark id="m"/> cd</speech>
<speech-animation affect="Sad" content-id="s" content-end="nope"/></par>"#,
            "t.smil",
        )
        .unwrap();
        let mut speak = fake_speaker;
        let resolve = |f: &str| -> Result<PathBuf, String> { Err(f.to_owned()) };
        let error = build(
            &script,
            "t.smil",
            &dir.path().join("o"),
            &mut speak,
            &resolve,
        )
        .unwrap_err()
        .to_string();
        assert_eq!(
            error,
            "t.smil:2: speech `s` has no mark `nope` (its marks are [\"m\"])"
        );
    }
}
