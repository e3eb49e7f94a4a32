//! Phoneme timings from speech synthesisers, in one model with exact times in seconds.
//!
//! Three formats are read:
//! - **Xface `.pho`**: `symbol end` per line, `end` the cumulative end time in seconds
//!   (SAPI writes viseme ids as symbols, e.g. `21 0.125`). Phonemes of zero length are dropped,
//!   as Xface does; times are kept exactly (Xface truncates to whole milliseconds, and the
//!   total to whole seconds).
//! - **MBROLA `.pho`**: `phoneme duration_ms [position% pitch_hz]…`, `;` starts a comment, a
//!   line `#` (flush) is skipped.
//! - **Festival segments** (`utt.save.segs`, EST label files): header lines up to a line `#`,
//!   then `end_time field phoneme` per line.

use std::fmt;
use std::path::Path;

use crate::diag::{Location, SyntaxError, Word, quoted, words};

/// A pitch target inside a phoneme (MBROLA).
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct PitchPoint {
    /// Position within the phoneme, in percent of its duration.
    pub position_percent: f64,
    /// Pitch in hertz.
    pub hz: f64,
}

/// One phoneme with its time span.
#[derive(Clone, PartialEq, Debug)]
pub struct Phoneme {
    /// The symbol as the synthesiser wrote it (`pau`, `a1`, a SAPI viseme id, …).
    pub symbol: String,
    /// Start time in seconds.
    pub start: f64,
    /// End time in seconds.
    pub end: f64,
    /// Pitch targets, when the format has them.
    pub pitch: Vec<PitchPoint>,
}

impl Phoneme {
    /// Length in seconds.
    pub fn duration(&self) -> f64 {
        self.end - self.start
    }
}

/// Phonemes in time order, each starting where the previous one ends.
#[derive(Clone, PartialEq, Debug, Default)]
pub struct PhonemeTimeline {
    /// The phonemes.
    pub phonemes: Vec<Phoneme>,
}

impl PhonemeTimeline {
    /// End of the last phoneme, in seconds (0 when empty).
    pub fn duration(&self) -> f64 {
        self.phonemes.last().map_or(0.0, |p| p.end)
    }
}

/// The file formats of [`read_phonemes`].
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum PhonemeFormat {
    /// Xface `.pho`: symbol and cumulative end time in seconds.
    Xface,
    /// MBROLA `.pho`: phoneme, duration in milliseconds, pitch points.
    Mbrola,
    /// Festival segment file (EST labels).
    Festival,
}

impl fmt::Display for PhonemeFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            PhonemeFormat::Xface => "Xface .pho",
            PhonemeFormat::Mbrola => "MBROLA .pho",
            PhonemeFormat::Festival => "Festival segments",
        })
    }
}

/// The lines of a file with their numbers, comments removed, blank lines skipped.
fn content_lines<'a>(text: &'a str, comment: char) -> impl Iterator<Item = (usize, Vec<Word<'a>>)> {
    text.lines().enumerate().filter_map(move |(i, line)| {
        let line = line.split(comment).next().unwrap_or("");
        let words: Vec<Word> = words(line).collect();
        (!words.is_empty()).then_some((i + 1, words))
    })
}

/// Guesses the format: a `.segs`/`.lab` extension or a `#` line followed by three fields is
/// Festival; `;` comments or pitch points are MBROLA; two fields whose second column never
/// decreases are Xface (cumulative seconds), otherwise MBROLA (durations).
pub fn detect_format(path: Option<&Path>, text: &str) -> PhonemeFormat {
    let extension = path
        .and_then(|p| p.extension())
        .and_then(|e| e.to_str())
        .unwrap_or("");
    if matches!(extension, "segs" | "lab") {
        return PhonemeFormat::Festival;
    }
    let lines: Vec<Vec<Word>> = content_lines(text, '\u{0}').map(|(_, w)| w).collect();
    if let Some(hash) = lines.iter().position(|w| w.len() == 1 && w[0].text == "#")
        && lines[hash + 1..].iter().all(|w| w.len() == 3)
        && hash + 1 < lines.len()
    {
        return PhonemeFormat::Festival;
    }
    if text.contains(';') || lines.iter().any(|w| w.len() > 2) {
        return PhonemeFormat::Mbrola;
    }
    let seconds: Vec<f64> = lines
        .iter()
        .filter_map(|w| w.get(1)?.text.parse().ok())
        .collect();
    let cumulative = seconds.windows(2).all(|p| p[1] >= p[0]);
    let fractional = seconds.iter().any(|s| s.fract() != 0.0);
    if cumulative && (fractional || seconds.last().is_some_and(|&s| s < 60.0)) {
        PhonemeFormat::Xface
    } else {
        PhonemeFormat::Mbrola
    }
}

/// Reads phoneme timings in `format`; `file` names the input in messages.
pub fn read_phonemes(
    text: &str,
    file: &str,
    format: PhonemeFormat,
) -> Result<PhonemeTimeline, SyntaxError> {
    let mut reader = TimelineReader {
        file,
        timeline: PhonemeTimeline::default(),
    };
    match format {
        PhonemeFormat::Xface => reader.read_xface(text)?,
        PhonemeFormat::Mbrola => reader.read_mbrola(text)?,
        PhonemeFormat::Festival => reader.read_festival(text)?,
    }
    Ok(reader.timeline)
}

struct TimelineReader<'f> {
    file: &'f str,
    timeline: PhonemeTimeline,
}

impl TimelineReader<'_> {
    fn at(&self, line: usize, column: usize) -> Location {
        Location::new(self.file, line, column)
    }

    fn number(&self, line: usize, word: &Word, what: &str) -> Result<f64, SyntaxError> {
        match word.text.parse::<f64>() {
            Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
            _ => Err(SyntaxError::new(
                self.at(line, word.column),
                what,
                quoted(word.text),
            )),
        }
    }

    /// Checks the number of fields on a line.
    fn fields(
        &self,
        line: usize,
        words: &[Word],
        expected: &str,
        min: usize,
        max: usize,
    ) -> Result<(), SyntaxError> {
        if (min..=max).contains(&words.len()) {
            return Ok(());
        }
        let column = words
            .get(max)
            .map_or_else(|| words[words.len() - 1].end_column(), |w| w.column);
        let found = format!(
            "{} field{}",
            words.len(),
            if words.len() == 1 { "" } else { "s" }
        );
        Err(SyntaxError::new(self.at(line, column), expected, found))
    }

    /// An end time that must not go back in time.
    fn end_time(&self, line: usize, word: &Word) -> Result<f64, SyntaxError> {
        let end = self.number(line, word, "an end time in seconds")?;
        let previous = self.timeline.duration();
        if end < previous {
            let expected =
                format!("an end time of at least {previous} s (end times are cumulative)");
            return Err(SyntaxError::new(
                self.at(line, word.column),
                expected,
                quoted(word.text),
            ));
        }
        Ok(end)
    }

    /// Appends a phoneme ending at `end`; phonemes of zero length are dropped.
    fn push(&mut self, symbol: &str, end: f64, pitch: Vec<PitchPoint>) {
        let start = self.timeline.duration();
        if end > start {
            self.timeline.phonemes.push(Phoneme {
                symbol: symbol.to_owned(),
                start,
                end,
                pitch,
            });
        }
    }

    fn read_xface(&mut self, text: &str) -> Result<(), SyntaxError> {
        for (line, words) in content_lines(text, '\u{0}') {
            self.fields(line, &words, "`symbol end-time-in-seconds`", 2, 2)?;
            let end = self.end_time(line, &words[1])?;
            self.push(words[0].text, end, Vec::new());
        }
        Ok(())
    }

    fn read_mbrola(&mut self, text: &str) -> Result<(), SyntaxError> {
        for (line, words) in content_lines(text, ';') {
            if words.len() == 1 && words[0].text == "#" {
                continue;
            }
            self.fields(
                line,
                &words,
                "`phoneme duration-ms [position% pitch-hz]…`",
                2,
                usize::MAX,
            )?;
            let duration_ms = self.number(line, &words[1], "a duration in milliseconds")?;
            let pairs = &words[2..];
            if pairs.len() % 2 == 1 {
                let last = pairs[pairs.len() - 1];
                let location = self.at(line, last.end_column());
                return Err(SyntaxError::new(
                    location,
                    "a pitch in Hz after the position",
                    "end of line",
                ));
            }
            let mut pitch = Vec::with_capacity(pairs.len() / 2);
            for pair in pairs.chunks(2) {
                let position_percent =
                    self.number(line, &pair[0], "a position in percent (0 to 100)")?;
                if position_percent > 100.0 {
                    let location = self.at(line, pair[0].column);
                    return Err(SyntaxError::new(
                        location,
                        "a position in percent (0 to 100)",
                        quoted(pair[0].text),
                    ));
                }
                let hz = self.number(line, &pair[1], "a pitch in Hz")?;
                pitch.push(PitchPoint {
                    position_percent,
                    hz,
                });
            }
            let end = self.timeline.duration() + duration_ms / 1000.0;
            self.push(words[0].text, end, pitch);
        }
        Ok(())
    }

    fn read_festival(&mut self, text: &str) -> Result<(), SyntaxError> {
        let mut lines = content_lines(text, '\u{0}');
        let header_end = lines
            .by_ref()
            .find(|(_, w)| w.len() == 1 && w[0].text == "#");
        if header_end.is_none() {
            let lines = text.lines().count().max(1);
            return Err(SyntaxError::new(
                self.at(lines, 1),
                "a line `#` ending the label header",
                "none",
            ));
        }
        for (line, words) in lines {
            self.fields(line, &words, "`end-time field phoneme`", 3, 3)?;
            let end = self.end_time(line, &words[0])?;
            self.push(words[2].text, end, Vec::new());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn symbols_and_ends(timeline: &PhonemeTimeline) -> Vec<(&str, f64)> {
        timeline
            .phonemes
            .iter()
            .map(|p| (p.symbol.as_str(), p.end))
            .collect()
    }

    #[test]
    fn xface_pho_keeps_exact_times_and_drops_empty_phonemes() {
        let text = "21 0.125\r\n0 0.125\n4 0.3333\n0 1.9999\n";
        assert_eq!(detect_format(None, text), PhonemeFormat::Xface);
        let timeline = read_phonemes(text, "t.pho", PhonemeFormat::Xface).unwrap();
        assert_eq!(
            symbols_and_ends(&timeline),
            [("21", 0.125), ("4", 0.3333), ("0", 1.9999)]
        );
        assert_eq!(timeline.phonemes[1].start, 0.125);
        // Xface would report 1 second (it truncates to whole seconds).
        assert_eq!(timeline.duration(), 1.9999);
    }

    #[test]
    fn mbrola_pho_with_comments_and_pitch() {
        let text = "; hello\n_ 51 25 114\nh 62\nE 75.5 0 120 80 125\n#\nl 60 ; lateral\n";
        assert_eq!(detect_format(None, text), PhonemeFormat::Mbrola);
        let timeline = read_phonemes(text, "t.pho", PhonemeFormat::Mbrola).unwrap();
        let ends: Vec<f64> = timeline.phonemes.iter().map(|p| p.end).collect();
        let expected = [0.051, 0.113, 0.1885, 0.2485];
        for (got, want) in ends.iter().zip(expected) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        assert_eq!(
            timeline.phonemes[0].pitch,
            [PitchPoint {
                position_percent: 25.0,
                hz: 114.0
            }]
        );
        assert_eq!(timeline.phonemes[2].pitch.len(), 2);
    }

    #[test]
    fn festival_segments() {
        let text = "separator ;\nnfields 1\n#\n0.2 100 pau\n0.2825 100 hh\n0.35 100 ax\n";
        assert_eq!(detect_format(None, text), PhonemeFormat::Festival);
        let timeline = read_phonemes(text, "t.segs", PhonemeFormat::Festival).unwrap();
        assert_eq!(
            symbols_and_ends(&timeline),
            [("pau", 0.2), ("hh", 0.2825), ("ax", 0.35)]
        );
    }

    #[test]
    fn errors_name_the_place() {
        let err = read_phonemes("a 0.5\nb 0.25\n", "t.pho", PhonemeFormat::Xface).unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.pho:2:3: expected an end time of at least 0.5 s (end times are cumulative), found `0.25`"
        );
        let err = read_phonemes("a 0.5 x\n", "t.pho", PhonemeFormat::Xface).unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.pho:1:7: expected `symbol end-time-in-seconds`, found 3 fields"
        );
        let err = read_phonemes("a 50 20\n", "t.pho", PhonemeFormat::Mbrola).unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.pho:1:8: expected a pitch in Hz after the position, found end of line"
        );
        let err = read_phonemes("a fifty\n", "t.pho", PhonemeFormat::Mbrola).unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.pho:1:3: expected a duration in milliseconds, found `fifty`"
        );
        let err = read_phonemes("0.2 100 pau\n", "t.segs", PhonemeFormat::Festival).unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.segs:1:1: expected a line `#` ending the label header, found none"
        );
    }
}
