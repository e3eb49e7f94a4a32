//! Phoneme timings from speech synthesisers, in one model with exact times in seconds.
//!
//! Six formats are read:
//! - **Xface `.pho`**: `symbol end` per line, `end` the cumulative end time in seconds
//!   (SAPI writes viseme ids as symbols, e.g. `21 0.125`). Phonemes of zero length are dropped,
//!   as Xface does; times are kept exactly (Xface truncates to whole milliseconds, and the
//!   total to whole seconds).
//! - **MBROLA `.pho`**: `phoneme duration_ms [position% pitch_hz]…`, `;` starts a comment, a
//!   line `#` (flush) is skipped.
//! - **Greta/MARY `.pho`**: `phoneme duration` per line, the duration in **seconds**
//!   (`pau 0.2000`), as Greta's C++ player and MARY's phoneme output write them.
//! - **MaryXML**: `<ph p="h" d="62"/>` elements, `d` in milliseconds (`end`, the cumulative
//!   end in seconds, is used when present), and `<boundary duration="200"/>` pauses (ms), read
//!   as `_`; the document's other markup (words, phrases) is skipped.
//! - **Furhat JSON**: `{"phones": [{"name": "h", "start": 0.0, "end": 0.06}, …]}` in
//!   seconds; a gap between phones becomes a pause `_`.
//! - **Festival segments** (`utt.save.segs`, EST label files): header lines up to a line `#`,
//!   then `end_time field phoneme` per line.

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use thiserror::Error;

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

/// The file formats of [`read_phonemes`]. In config files a format is its name
/// ([`PhonemeFormat::NAMES`]) as a string.
#[derive(Clone, Copy, PartialEq, Eq, Debug, Deserialize, Serialize)]
#[serde(try_from = "String", into = "String")]
pub enum PhonemeFormat {
    /// Xface `.pho`: symbol and cumulative end time in seconds.
    Xface,
    /// MBROLA `.pho`: phoneme, duration in milliseconds, pitch points.
    Mbrola,
    /// Greta (C++) and MARY `.pho`: phoneme and duration in seconds.
    Seconds,
    /// A MaryXML document: `<ph p=… d=…>` with durations in milliseconds.
    MaryXml,
    /// Furhat JSON: `{"phones": [{"name", "start", "end"}, …]}`, times in seconds.
    Furhat,
    /// Festival segment file (EST labels).
    Festival,
}

impl PhonemeFormat {
    /// Every format, in the order of [`PhonemeFormat::NAMES`].
    pub const ALL: [PhonemeFormat; 6] = [
        PhonemeFormat::Xface,
        PhonemeFormat::Mbrola,
        PhonemeFormat::Seconds,
        PhonemeFormat::MaryXml,
        PhonemeFormat::Furhat,
        PhonemeFormat::Festival,
    ];

    /// The names a user gives a format by (`--pho-format`).
    pub const NAMES: [&'static str; 6] = [
        "xface", "mbrola", "seconds", "maryxml", "furhat", "festival",
    ];

    /// The format's short name, one of [`PhonemeFormat::NAMES`].
    pub fn name(self) -> &'static str {
        let index = PhonemeFormat::ALL.iter().position(|&f| f == self);
        index.map_or("xface", |i| PhonemeFormat::NAMES[i])
    }
}

impl fmt::Display for PhonemeFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            PhonemeFormat::Xface => "Xface .pho (cumulative end times in seconds)",
            PhonemeFormat::Mbrola => "MBROLA .pho (durations in milliseconds)",
            PhonemeFormat::Seconds => "Greta/MARY .pho (durations in seconds)",
            PhonemeFormat::MaryXml => "MaryXML",
            PhonemeFormat::Furhat => "Furhat JSON",
            PhonemeFormat::Festival => "Festival segments",
        })
    }
}

/// A format name that is none of [`PhonemeFormat::NAMES`].
#[derive(Debug, Error, Clone, PartialEq)]
#[error("expected a phoneme format ({}), found `{}`", PhonemeFormat::NAMES.join(", "), .0)]
pub struct UnknownFormat(pub String);

impl FromStr for PhonemeFormat {
    type Err = UnknownFormat;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        let index = PhonemeFormat::NAMES.iter().position(|&n| n == name);
        index
            .map(|i| PhonemeFormat::ALL[i])
            .ok_or_else(|| UnknownFormat(name.to_owned()))
    }
}

impl TryFrom<String> for PhonemeFormat {
    type Error = UnknownFormat;

    fn try_from(name: String) -> Result<Self, Self::Error> {
        name.parse()
    }
}

impl From<PhonemeFormat> for String {
    fn from(format: PhonemeFormat) -> String {
        format.name().to_owned()
    }
}

/// One way to read a file, with the length it gives the speech.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct Reading {
    /// The format.
    pub format: PhonemeFormat,
    /// The speech's length read so, in seconds.
    pub duration: f64,
}

/// A file whose times fit more than one format, read differently by each: its format must be
/// named, since a guess would play it at the wrong speed.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{file}: the times fit {}; name the format (--pho-format {})", readings_text(.readings), format_names(.readings))]
pub struct AmbiguousFormat {
    /// The file as named in messages.
    pub file: String,
    /// The readings it fits.
    pub readings: Vec<Reading>,
}

fn readings_text(readings: &[Reading]) -> String {
    let each: Vec<String> = readings
        .iter()
        .map(|r| format!("{} ({:.3} s of speech)", r.format, r.duration))
        .collect();
    each.join(" and ")
}

fn format_names(readings: &[Reading]) -> String {
    let names: Vec<&str> = readings.iter().map(|r| r.format.name()).collect();
    names.join(" or ")
}

/// The longest a phoneme inside speech plausibly lasts; a reading that makes a phoneme between
/// the first and the last longer than this is not taken as a candidate.
const LONGEST_PHONEME_S: f64 = 3.0;

/// The lines of a file with their numbers, comments removed, blank lines skipped.
fn content_lines<'a>(text: &'a str, comment: char) -> impl Iterator<Item = (usize, Vec<Word<'a>>)> {
    text.lines().enumerate().filter_map(move |(i, line)| {
        let line = line.split(comment).next().unwrap_or("");
        let words: Vec<Word> = words(line).collect();
        (!words.is_empty()).then_some((i + 1, words))
    })
}

/// Tells the format from the extension and contents, never guessing units silently:
/// - a document starting with `<` is MaryXML, one starting with `{` Furhat JSON;
/// - a `.segs`/`.lab` extension or a `#` line followed by three fields is Festival;
/// - `;` comments or pitch points are MBROLA;
/// - two fields per line: times that fall and rise are durations (seconds when fractional
///   and small, else milliseconds); times that never fall are Xface's cumulative ends, unless
///   they also read as plausible durations giving another length, when the file is refused
///   with both readings.
pub fn detect_format(path: Option<&Path>, text: &str) -> Result<PhonemeFormat, AmbiguousFormat> {
    let extension = path
        .and_then(|p| p.extension())
        .and_then(|e| e.to_str())
        .unwrap_or("");
    let start = text.trim_start_matches('\u{feff}').trim_start();
    if start.starts_with('<') {
        return Ok(PhonemeFormat::MaryXml);
    }
    if start.starts_with('{') {
        return Ok(PhonemeFormat::Furhat);
    }
    if matches!(extension, "segs" | "lab") {
        return Ok(PhonemeFormat::Festival);
    }
    let lines: Vec<Vec<Word>> = content_lines(text, '\u{0}').map(|(_, w)| w).collect();
    if let Some(hash) = lines.iter().position(|w| w.len() == 1 && w[0].text == "#")
        && lines[hash + 1..].iter().all(|w| w.len() == 3)
        && hash + 1 < lines.len()
    {
        return Ok(PhonemeFormat::Festival);
    }
    if text.contains(';') || lines.iter().any(|w| w.len() > 2) {
        return Ok(PhonemeFormat::Mbrola);
    }
    let times: Vec<f64> = lines
        .iter()
        .filter_map(|w| w.get(1)?.text.parse().ok())
        .collect();
    let durations = durations_format(&times);
    if times.windows(2).any(|p| p[1] < p[0]) {
        return Ok(durations);
    }
    let seconds_per_unit = if durations == PhonemeFormat::Mbrola {
        0.001
    } else {
        1.0
    };
    let as_durations: Vec<f64> = times.iter().map(|t| t * seconds_per_unit).collect();
    let as_ends: Vec<f64> = std::iter::once(0.0)
        .chain(times.iter().copied())
        .collect::<Vec<f64>>()
        .windows(2)
        .map(|p| p[1] - p[0])
        .collect();
    let cumulative = Reading {
        format: PhonemeFormat::Xface,
        duration: times.last().copied().unwrap_or(0.0),
    };
    let summed = Reading {
        format: durations,
        duration: as_durations.iter().sum(),
    };
    match (plausible(&as_ends), plausible(&as_durations)) {
        (false, true) => Ok(durations),
        (true, true) if (cumulative.duration - summed.duration).abs() > 1e-9 => {
            Err(AmbiguousFormat {
                file: path.map_or_else(|| "input".to_owned(), |p| p.display().to_string()),
                readings: vec![cumulative, summed],
            })
        }
        _ => Ok(PhonemeFormat::Xface),
    }
}

/// The format of a column of durations: seconds when some are fractional and all are small,
/// else milliseconds (MBROLA).
fn durations_format(times: &[f64]) -> PhonemeFormat {
    let fractional = times.iter().any(|t| t.fract() != 0.0);
    let small = times.iter().all(|&t| t < 10.0);
    if fractional && small {
        PhonemeFormat::Seconds
    } else {
        PhonemeFormat::Mbrola
    }
}

/// No phoneme between the first and the last lasts longer than [`LONGEST_PHONEME_S`].
fn plausible(durations: &[f64]) -> bool {
    let inner = durations
        .get(1..durations.len().saturating_sub(1))
        .unwrap_or(&[]);
    inner.iter().all(|&d| d <= LONGEST_PHONEME_S)
}

/// [`detect_format`] where no format can be named (a server task, a SMIL script): a file that
/// fits several readings is read as Xface's, and the returned notice says so.
pub fn detect_format_or_xface(path: Option<&Path>, text: &str) -> (PhonemeFormat, Option<String>) {
    match detect_format(path, text) {
        Ok(format) => (format, None),
        Err(ambiguous) => {
            let notice = format!(
                "{}: the times fit {}; read as {}",
                ambiguous.file,
                readings_text(&ambiguous.readings),
                PhonemeFormat::Xface
            );
            (PhonemeFormat::Xface, Some(notice))
        }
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
        text,
        timeline: PhonemeTimeline::default(),
    };
    match format {
        PhonemeFormat::Xface => reader.read_xface(text)?,
        PhonemeFormat::Mbrola => reader.read_mbrola(text)?,
        PhonemeFormat::Seconds => reader.read_seconds(text)?,
        PhonemeFormat::MaryXml => reader.read_maryxml(text)?,
        PhonemeFormat::Furhat => reader.read_furhat(text)?,
        PhonemeFormat::Festival => reader.read_festival(text)?,
    }
    Ok(reader.timeline)
}

struct TimelineReader<'f> {
    file: &'f str,
    text: &'f str,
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

    fn read_seconds(&mut self, text: &str) -> Result<(), SyntaxError> {
        for (line, words) in content_lines(text, '\u{0}') {
            self.fields(line, &words, "`phoneme duration-in-seconds`", 2, 2)?;
            let duration = self.number(line, &words[1], "a duration in seconds")?;
            let end = self.timeline.duration() + duration;
            self.push(words[0].text, end, Vec::new());
        }
        Ok(())
    }

    fn read_maryxml(&mut self, text: &str) -> Result<(), SyntaxError> {
        let document = roxmltree::Document::parse(text).map_err(|e| {
            let at = e.pos();
            SyntaxError::new(
                self.at(at.row as usize, at.col as usize),
                "a MaryXML document",
                e.to_string(),
            )
        })?;
        for node in document.descendants().filter(|n| n.is_element()) {
            let name = node.tag_name().name();
            if name != "ph" && name != "boundary" {
                continue;
            }
            let at = document.text_pos_at(node.range().start);
            let at = self.at(at.row as usize, at.col as usize);
            let attribute = |key: &str, what: &str| -> Result<Option<f64>, SyntaxError> {
                let Some(value) = node.attribute(key) else {
                    return Ok(None);
                };
                match value.trim().parse::<f64>() {
                    Ok(v) if v.is_finite() && v >= 0.0 => Ok(Some(v)),
                    _ => Err(SyntaxError::new(
                        at.clone(),
                        format!("`{key}` {what}"),
                        quoted(value),
                    )),
                }
            };
            if name == "boundary" {
                let pause_ms = attribute("duration", "in milliseconds")?.unwrap_or(0.0);
                let end = self.timeline.duration() + pause_ms / 1000.0;
                self.push("_", end, Vec::new());
                continue;
            }
            let Some(symbol) = node.attribute("p") else {
                return Err(SyntaxError::new(at, "a `p` attribute on `<ph>`", "none"));
            };
            let end = match (
                attribute("end", "in seconds")?,
                attribute("d", "in milliseconds")?,
            ) {
                (Some(end), _) => end,
                (None, Some(ms)) => self.timeline.duration() + ms / 1000.0,
                (None, None) => {
                    return Err(SyntaxError::new(
                        at,
                        "a `d` (ms) or `end` (s) attribute on `<ph>`",
                        "neither",
                    ));
                }
            };
            if end < self.timeline.duration() {
                let expected = format!(
                    "an `end` of at least {} s (end times are cumulative)",
                    self.timeline.duration()
                );
                return Err(SyntaxError::new(at, expected, format!("{end}")));
            }
            self.push(symbol, end, Vec::new());
        }
        Ok(())
    }

    fn read_furhat(&mut self, text: &str) -> Result<(), SyntaxError> {
        #[derive(Deserialize)]
        struct Transcription {
            phones: Vec<Phone>,
        }
        #[derive(Deserialize)]
        struct Phone {
            name: String,
            start: f64,
            end: f64,
        }
        let transcription: Transcription = serde_json::from_str(text).map_err(|e| {
            SyntaxError::new(
                self.at(e.line(), e.column()),
                "a Furhat transcription (`{\"phones\": [{\"name\", \"start\", \"end\"}, …]}`)",
                e.to_string(),
            )
        })?;
        for (index, phone) in transcription.phones.iter().enumerate() {
            let previous = self.timeline.duration();
            let valid = |t: f64| t.is_finite() && t >= 0.0;
            if !valid(phone.start) || !valid(phone.end) || phone.end < phone.start {
                return Err(self.phone_error(
                    index,
                    "a start and an end in seconds, end ≥ start",
                    phone.start,
                    phone.end,
                ));
            }
            if phone.start < previous - 1e-9 {
                let expected = format!(
                    "a start of at least {previous} s (where phone {index} ends)",
                    index = index.saturating_sub(1)
                );
                return Err(self.phone_error(index, &expected, phone.start, phone.end));
            }
            self.push("_", phone.start, Vec::new());
            self.push(&phone.name, phone.end, Vec::new());
        }
        Ok(())
    }

    /// A Furhat phone's times that cannot be used, placed at the phone's `"start"` key.
    fn phone_error(&self, index: usize, expected: &str, start: f64, end: f64) -> SyntaxError {
        let offset = self
            .text
            .match_indices("\"start\"")
            .nth(index)
            .map_or(0, |(at, _)| at);
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        SyntaxError::new(
            self.at(line, column),
            format!("phone {index}: {expected}"),
            format!("start {start}, end {end}"),
        )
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
        let text = "21 0.125\r\n0 0.125\n4 0.3333\n0 1.9999\n9 3.25\n0 3.5\n";
        // As durations, a phoneme would last 3.25 s: only the cumulative reading fits.
        assert_eq!(detect_format(None, text), Ok(PhonemeFormat::Xface));
        let timeline = read_phonemes(text, "t.pho", PhonemeFormat::Xface).unwrap();
        assert_eq!(
            symbols_and_ends(&timeline),
            [
                ("21", 0.125),
                ("4", 0.3333),
                ("0", 1.9999),
                ("9", 3.25),
                ("0", 3.5)
            ]
        );
        assert_eq!(timeline.phonemes[1].start, 0.125);
        // Xface would report 3 seconds (it truncates to whole seconds).
        assert_eq!(timeline.duration(), 3.5);
    }

    #[test]
    fn mbrola_pho_with_comments_and_pitch() {
        let text = "; hello\n_ 51 25 114\nh 62\nE 75.5 0 120 80 125\n#\nl 60 ; lateral\n";
        assert_eq!(detect_format(None, text), Ok(PhonemeFormat::Mbrola));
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
        assert_eq!(detect_format(None, text), Ok(PhonemeFormat::Festival));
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

    #[test]
    fn durations_in_seconds_are_told_from_cumulative_ends_and_milliseconds() {
        let text = "pau 0.2000\nh 0.0600\nE 0.0850\nl 0.0500\n@U 0.1900\npau 0.2000\n";
        assert_eq!(detect_format(None, text), Ok(PhonemeFormat::Seconds));
        let timeline = read_phonemes(text, "t.pho", PhonemeFormat::Seconds).unwrap();
        assert_eq!(timeline.phonemes.len(), 6);
        assert!((timeline.duration() - 0.785).abs() < 1e-12);
        assert!((timeline.phonemes[2].start - 0.26).abs() < 1e-12);
        let whole = "_ 200\nh 60\nE 85\n";
        assert_eq!(detect_format(None, whole), Ok(PhonemeFormat::Mbrola));
        // A single phoneme reads the same every way.
        assert_eq!(detect_format(None, "pau 0.2\n"), Ok(PhonemeFormat::Xface));
    }

    #[test]
    fn times_that_fit_two_readings_are_refused_with_both() {
        let err = detect_format(Some(Path::new("t.pho")), "a 0.1\nb 0.2\nc 0.3\n").unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.pho: the times fit Xface .pho (cumulative end times in seconds) (0.300 s of speech) \
             and Greta/MARY .pho (durations in seconds) (0.600 s of speech); \
             name the format (--pho-format xface or seconds)"
        );
        let (format, notice) = detect_format_or_xface(Some(Path::new("t.pho")), "a 1\nb 2\n");
        assert_eq!(format, PhonemeFormat::Xface);
        assert_eq!(
            notice.as_deref(),
            Some(
                "t.pho: the times fit Xface .pho (cumulative end times in seconds) (2.000 s of speech) \
                 and MBROLA .pho (durations in milliseconds) (0.003 s of speech); \
                 read as Xface .pho (cumulative end times in seconds)"
            )
        );
    }

    #[test]
    fn maryxml_phones_and_boundaries() {
        let text = r#"<?xml version="1.0" encoding="UTF-8"?>
<maryxml xmlns="http://mary.dfki.de/2002/MaryXML" version="0.5" xml:lang="en-US">
<p><s><phrase>
<t ph="h @ - ' l @U">hello
<syllable ph="h @"><ph d="62" p="h"/><ph d="45" end="0.107" p="@"/></syllable>
<syllable accent="H*" ph="l @U" stress="1"><ph d="50" p="l"/><ph d="190" p="@U"/></syllable>
</t>
<boundary breakindex="5" duration="200"/>
</phrase></s></p>
</maryxml>"#;
        assert_eq!(detect_format(None, text), Ok(PhonemeFormat::MaryXml));
        let timeline = read_phonemes(text, "t.xml", PhonemeFormat::MaryXml).unwrap();
        let got = symbols_and_ends(&timeline);
        let want = [
            ("h", 0.062),
            ("@", 0.107),
            ("l", 0.157),
            ("@U", 0.347),
            ("_", 0.547),
        ];
        assert_eq!(got.len(), want.len());
        for ((gs, ge), (ws, we)) in got.iter().zip(want) {
            assert_eq!(*gs, ws);
            assert!((ge - we).abs() < 1e-12, "{gs}: {ge} vs {we}");
        }
        let err = read_phonemes(
            "<maryxml>\n  <ph d=\"5\"/></maryxml>",
            "t.xml",
            PhonemeFormat::MaryXml,
        )
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.xml:2:3: expected a `p` attribute on `<ph>`, found none"
        );
        let err = read_phonemes(
            "<maryxml><ph p=\"a\" d=\"x\"/></maryxml>",
            "t.xml",
            PhonemeFormat::MaryXml,
        )
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.xml:1:10: expected `d` in milliseconds, found `x`"
        );
    }

    #[test]
    fn furhat_phones_with_a_gap() {
        let text = r#"{"phones": [
  {"name": "h", "start": 0.0, "end": 0.06, "prominent": false, "word": "hello"},
  {"name": "@", "start": 0.06, "end": 0.11, "prominent": false},
  {"name": "l", "start": 0.25, "end": 0.3, "prominent": true}
]}"#;
        assert_eq!(detect_format(None, text), Ok(PhonemeFormat::Furhat));
        let timeline = read_phonemes(text, "t.json", PhonemeFormat::Furhat).unwrap();
        assert_eq!(
            symbols_and_ends(&timeline),
            [("h", 0.06), ("@", 0.11), ("_", 0.25), ("l", 0.3)]
        );
        let overlapping = "{\"phones\": [\n{\"name\": \"a\", \"start\": 0, \"end\": 0.2},\n\
                           {\"name\": \"b\", \"start\": 0.1, \"end\": 0.3}]}";
        let err = read_phonemes(overlapping, "t.json", PhonemeFormat::Furhat).unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.json:3:15: expected phone 1: a start of at least 0.2 s (where phone 0 ends), found start 0.1, end 0.3"
        );
        let err = read_phonemes("{\"phones\": 3}", "t.json", PhonemeFormat::Furhat).unwrap_err();
        assert!(err.to_string().starts_with("t.json:1:"), "{err}");
    }

    #[test]
    fn format_names_round_trip() {
        for format in PhonemeFormat::ALL {
            assert_eq!(format.name().parse::<PhonemeFormat>(), Ok(format));
        }
        assert_eq!(
            "mary".parse::<PhonemeFormat>().unwrap_err().to_string(),
            "expected a phoneme format (xface, mbrola, seconds, maryxml, furhat, festival), found `mary`"
        );
    }
}
