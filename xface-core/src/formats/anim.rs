//! Xface `.anim` scripts (what XfaceClient's SMIL-Agent writes for the keyframe player).
//!
//! One command per line, times in milliseconds, `#` starts a comment:
//!
//! ```text
//! Viseme hello.pho 2320 english        phonemes (file relative to the script), speech length, language
//! Expression joy 0 2000 0.8            alias begin end intensity
//! Eyes look 500 900 1 look_left        action begin end intensity alias
//! Head pointing 0 1000 1 10 0 0        begin end weight x y z (degrees)
//! BlinkEyes 5000                       a blink every period ms, from 1500 ms on
//! ```
//!
//! Xface reads whitespace tokens and skips any it does not know, one at a time, so a typo
//! silently shifts everything after it; here each line is one command, and an unknown keyword
//! or a malformed field is an error at its line and column. An intensity outside `0..=1` is
//! clamped (Xface replaced it with 1), with a notice.

use std::path::{Path, PathBuf};

use crate::diag::nearest;
use crate::diag::{Location, SyntaxError, Word, quoted, words};
use crate::limits::MAX_SCRIPT_SECONDS;

/// One command of a script.
#[derive(Clone, PartialEq, Debug)]
pub enum AnimCommand {
    /// `Expression alias begin end intensity`.
    Expression {
        /// Morph target alias.
        alias: String,
        /// Span in ms.
        begin: f64,
        /// End in ms.
        end: f64,
        /// Weight, `0..=1`.
        intensity: f32,
    },
    /// `Eyes action begin end intensity alias`.
    Eyes {
        /// What SMIL called it (kept for messages).
        action: String,
        /// Begin in ms.
        begin: f64,
        /// End in ms.
        end: f64,
        /// Weight, `0..=1`.
        intensity: f32,
        /// Morph target alias.
        alias: String,
    },
    /// `Viseme file.pho end language`.
    Viseme {
        /// The phoneme file, resolved against the script's folder.
        file: PathBuf,
        /// Speech length in ms, as the script states it.
        end: f64,
        /// Language of the phoneme table.
        language: String,
    },
    /// `Head pointing begin end weight x y z`.
    HeadPointing {
        /// Begin in ms.
        begin: f64,
        /// End in ms.
        end: f64,
        /// Scale of the angles.
        weight: f32,
        /// Degrees about the vertical axis (Xface's first quaternion angle): yaw.
        x: f32,
        /// Degrees about the front-back axis: roll.
        y: f32,
        /// Degrees about the left-right axis: pitch.
        z: f32,
    },
    /// `BlinkEyes period`.
    BlinkEyes {
        /// Time between blinks in ms.
        period: f64,
    },
}

/// The command as a script line (file names as written, relative to the script).
impl std::fmt::Display for AnimCommand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AnimCommand::Expression {
                alias,
                begin,
                end,
                intensity,
            } => write!(f, "Expression {alias} {begin} {end} {intensity}"),
            AnimCommand::Eyes {
                action,
                begin,
                end,
                intensity,
                alias,
            } => write!(f, "Eyes {action} {begin} {end} {intensity} {alias}"),
            AnimCommand::Viseme {
                file,
                end,
                language,
            } => write!(f, "Viseme {} {end} {language}", file.display()),
            AnimCommand::HeadPointing {
                begin,
                end,
                weight,
                x,
                y,
                z,
            } => write!(f, "Head pointing {begin} {end} {weight} {x} {y} {z}"),
            AnimCommand::BlinkEyes { period } => write!(f, "BlinkEyes {period}"),
        }
    }
}

/// A script: its commands with their line numbers, and the notices from reading it.
#[derive(Clone, PartialEq, Debug, Default)]
pub struct AnimScript {
    /// The commands in file order, with their lines.
    pub commands: Vec<(usize, AnimCommand)>,
    /// Fallbacks taken while reading.
    pub notices: Vec<String>,
}

const KEYWORDS: [&str; 5] = ["Expression", "Eyes", "Viseme", "Head", "BlinkEyes"];

/// Reads a script; `file` names it in messages and anchors relative phoneme files.
pub fn read_anim(text: &str, file: &Path) -> Result<AnimScript, SyntaxError> {
    let name = file.display().to_string();
    let folder = file.parent().unwrap_or(Path::new("")).to_path_buf();
    let mut script = AnimScript::default();
    for (index, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("");
        let fields: Vec<Word> = words(line).collect();
        if fields.is_empty() {
            continue;
        }
        let mut reader = LineReader {
            file: &name,
            line: index + 1,
            fields: &fields,
            end_column: line.chars().count() + 1,
            notices: &mut script.notices,
        };
        let command = reader.command(&folder)?;
        script.commands.push((index + 1, command));
    }
    Ok(script)
}

struct LineReader<'a> {
    file: &'a str,
    line: usize,
    fields: &'a [Word<'a>],
    end_column: usize,
    notices: &'a mut Vec<String>,
}

impl LineReader<'_> {
    fn at(&self, column: usize) -> Location {
        Location::new(self.file, self.line, column)
    }

    fn field(&self, i: usize, what: &str) -> Result<&Word<'_>, SyntaxError> {
        self.fields
            .get(i)
            .ok_or_else(|| SyntaxError::new(self.at(self.end_column), what, "the end of the line"))
    }

    fn number(&self, i: usize, what: &str) -> Result<f64, SyntaxError> {
        let word = self.field(i, what)?;
        match word.text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(SyntaxError::new(
                self.at(word.column),
                what,
                quoted(word.text),
            )),
        }
    }

    /// A time in ms, from 0 to the longest a script may run.
    fn time(&self, i: usize, what: &str) -> Result<f64, SyntaxError> {
        let word = self.field(i, what)?;
        let longest = MAX_SCRIPT_SECONDS * 1000.0;
        match word.text.parse::<f64>() {
            Ok(v) if v.is_finite() && (0.0..=longest).contains(&v) => Ok(v),
            _ => Err(SyntaxError::new(
                self.at(word.column),
                format!("{what}, from 0 to {longest} (limits::MAX_SCRIPT_SECONDS)"),
                quoted(word.text),
            )),
        }
    }

    fn span(&self, i: usize) -> Result<(f64, f64), SyntaxError> {
        let begin = self.time(i, "a begin time in ms")?;
        let end = self.time(i + 1, "an end time in ms")?;
        if end < begin {
            let column = self.fields[i + 1].column;
            return Err(SyntaxError::new(
                self.at(column),
                format!("an end time at or after the begin time {begin}"),
                quoted(self.fields[i + 1].text),
            ));
        }
        Ok((begin, end))
    }

    fn intensity(&mut self, i: usize) -> Result<f32, SyntaxError> {
        let value = self.number(i, "an intensity from 0 to 1")?;
        let clamped = value.clamp(0.0, 1.0);
        if clamped != value {
            self.notices.push(format!(
                "{}: intensity {value} is outside 0..1; using {clamped}",
                self.at(self.fields[i].column)
            ));
        }
        Ok(clamped as f32)
    }

    fn text(&self, i: usize, what: &str) -> Result<String, SyntaxError> {
        Ok(self.field(i, what)?.text.to_owned())
    }

    fn no_more(&self, count: usize) -> Result<(), SyntaxError> {
        match self.fields.get(count) {
            Some(extra) => Err(SyntaxError::new(
                self.at(extra.column),
                "the end of the line",
                quoted(extra.text),
            )),
            None => Ok(()),
        }
    }

    fn command(&mut self, folder: &Path) -> Result<AnimCommand, SyntaxError> {
        let keyword = self.fields[0];
        let (command, count) = match keyword.text {
            "Expression" => {
                let alias = self.text(1, "an expression alias")?;
                let (begin, end) = self.span(2)?;
                let intensity = self.intensity(4)?;
                let command = AnimCommand::Expression {
                    alias,
                    begin,
                    end,
                    intensity,
                };
                (command, 5)
            }
            "Eyes" => {
                let action = self.text(1, "an eye action")?;
                let (begin, end) = self.span(2)?;
                let intensity = self.intensity(4)?;
                let alias = self.text(5, "an eye morph target alias")?;
                let command = AnimCommand::Eyes {
                    action,
                    begin,
                    end,
                    intensity,
                    alias,
                };
                (command, 6)
            }
            "Viseme" => {
                let file = folder.join(self.text(1, "a phoneme file")?);
                let end = self.time(2, "the speech length in ms")?;
                let language = self.text(3, "a language, e.g. english")?;
                let command = AnimCommand::Viseme {
                    file,
                    end,
                    language,
                };
                (command, 4)
            }
            "Head" => {
                let action = self.field(1, "`pointing`")?;
                if action.text != "pointing" {
                    return Err(SyntaxError::new(
                        self.at(action.column),
                        "`pointing` (the only head action Xface plays)",
                        quoted(action.text),
                    ));
                }
                let (begin, end) = self.span(2)?;
                let [weight, x, y, z] = [4, 5, 6, 7].map(|i| self.number(i, "a number"));
                let command = AnimCommand::HeadPointing {
                    begin,
                    end,
                    weight: weight? as f32,
                    x: x? as f32,
                    y: y? as f32,
                    z: z? as f32,
                };
                (command, 8)
            }
            "BlinkEyes" => {
                let period = self.time(1, "a blink period in ms")?;
                (AnimCommand::BlinkEyes { period }, 2)
            }
            other => {
                let hint = nearest(other, &KEYWORDS)
                    .map(|n| format!(" (did you mean `{n}`?)"))
                    .unwrap_or_default();
                return Err(SyntaxError::new(
                    self.at(keyword.column),
                    format!("one of {}", KEYWORDS.join(", ")),
                    format!("{}{hint}", quoted(other)),
                ));
            }
        };
        self.no_more(count)?;
        Ok(command)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<AnimScript, String> {
        read_anim(text, Path::new("dir/x.anim")).map_err(|e| e.to_string())
    }

    #[test]
    fn every_command_reads() {
        let script = read(
            "# made by hand\nViseme hello.pho 2320 english\nExpression joy 0 2000 0.8\n\
             Eyes look 500 900 1 look_left\nHead pointing 0 1000 1 10 0 0\nBlinkEyes 5000\n",
        )
        .unwrap();
        assert_eq!(script.commands.len(), 5);
        assert_eq!(
            script.commands[0],
            (
                2,
                AnimCommand::Viseme {
                    file: PathBuf::from("dir/hello.pho"),
                    end: 2320.0,
                    language: "english".into()
                }
            )
        );
        assert_eq!(
            script.commands[4].1,
            AnimCommand::BlinkEyes { period: 5000.0 }
        );
    }

    #[test]
    fn malformed_lines_are_located_errors() {
        assert_eq!(
            read("Expresion joy 0 10 1").unwrap_err(),
            "dir/x.anim:1:1: expected one of Expression, Eyes, Viseme, Head, BlinkEyes, found `Expresion` (did you mean `Expression`?)"
        );
        assert_eq!(
            read("\nExpression joy 0 ten 1").unwrap_err(),
            "dir/x.anim:2:18: expected an end time in ms, from 0 to 3600000 (limits::MAX_SCRIPT_SECONDS), found `ten`"
        );
        assert_eq!(
            read("Expression joy 500 100 1").unwrap_err(),
            "dir/x.anim:1:20: expected an end time at or after the begin time 500, found `100`"
        );
        assert_eq!(
            read("Eyes look 0 10 1").unwrap_err(),
            "dir/x.anim:1:17: expected an eye morph target alias, found the end of the line"
        );
        assert_eq!(
            read("BlinkEyes 5000 extra").unwrap_err(),
            "dir/x.anim:1:16: expected the end of the line, found `extra`"
        );
        assert_eq!(
            read("Head nod 0 10 1 0 0 0").unwrap_err(),
            "dir/x.anim:1:6: expected `pointing` (the only head action Xface plays), found `nod`"
        );
        let clamped = read("Expression joy 0 10 1.5").unwrap();
        assert_eq!(
            clamped.notices,
            ["dir/x.anim:1:21: intensity 1.5 is outside 0..1; using 1"]
        );
    }
}
