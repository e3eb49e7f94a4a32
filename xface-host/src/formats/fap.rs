//! MPEG-4 FAP files (`.fap`) as Xface reads and writes them.
//!
//! ```text
//! 2.1 C:\Users\balci\Work\FACE\exml2fap\files\TempFile 25 108     version name fps frame-count
//! 0 0 1 1 1 1 …                                                     mask: 68 entries, 0 or 1
//! 0 0 10 10 0 …                                                     frame index, then one value
//! …                                                                 per FAP set in the mask
//! ```
//!
//! What this reader accepts, and where it is stricter or kinder than Xface:
//! - Whitespace is free within a line (spaces, tabs, CRLF line ends); blank lines are skipped.
//! - A token starting with `#` starts a comment that runs to the end of its line, anywhere in
//!   the file (Xface only allows comment lines at the very top).
//! - The header is one line of four fields; the name is one token. The fps is kept exactly
//!   (Xface truncates 29.97 to 29).
//! - Each mask is one line of exactly 68 entries, each 0 or 1; each data line is the frame
//!   index followed by exactly the values the mask asks for: FAP 1 takes four integers
//!   (`viseme_select1 viseme_select2 viseme_blend viseme_def`), FAP 2 six (`expression_select1
//!   expression_intensity1 expression_select2 expression_intensity2 init_face expression_def`),
//!   every other FAP one number. Xface reads tokens regardless of lines, so it cannot tell a
//!   short mask or a cut data line from the next record; we report them where they are.
//! - Frame indices must be below the header's frame count and strictly increasing: a stream
//!   is played in order, so a frame that goes back in time is rejected (Xface would silently
//!   overwrite). Frames the file skips, and frames missing at its end when it has fewer
//!   records than the header announces, are *missing*: [`FapSummary::missing`] lists them and
//!   a player treats them as frames with no FAP present.
//! - Values must be numbers (Xface's `atof` turns garbage into 0) and finite.
//!
//! The reader is a streaming iterator: it holds one line and one frame at a time, so it can
//! read from a socket. The writer writes FAP 1 and FAP 2 back as the reader reads them, so
//! files round-trip (Xface's writer writes a single `1` for them).

use std::io::{self, BufRead, Read, Write};

use xface_plugin_api::{Expression, FAP_COUNT, FapFrame, FapId, Viseme};

use crate::diag::{Location, SyntaxError, quoted, words};
use crate::limits::{MAX_FAP_FRAMES, MAX_FPS, MAX_LINE_BYTES, MIN_FPS};
use crate::mpeg4::fap_info;

/// The header line of a FAP file.
#[derive(Clone, PartialEq, Debug)]
pub struct FapHeader {
    /// Format version as written, e.g. `2.1`.
    pub version: String,
    /// A one-token name (Xface writes `Xface::FapFile` or a path).
    pub name: String,
    /// Frames per second, exactly as written.
    pub fps: f64,
    /// Number of frames the file announces.
    pub frame_count: u32,
}

impl FapHeader {
    /// Length of the sequence in seconds: `frame_count / fps`.
    pub fn duration(&self) -> f64 {
        f64::from(self.frame_count) / self.fps
    }
}

/// One frame as stored in the file: its index and its FAPs.
#[derive(Clone, PartialEq, Debug)]
pub struct FapRecord {
    /// Frame index, from 0.
    pub index: u32,
    /// The FAPs the mask set, with their raw values (not scaled by FAPU).
    pub frame: FapFrame,
}

/// Why a FAP file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum FapError {
    /// The file says something the format does not allow, at a place.
    #[error(transparent)]
    Syntax(#[from] SyntaxError),
    /// The file could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: io::Error,
    },
}

/// A byte range of the current line and the column it starts at.
#[derive(Clone, Copy, Debug)]
struct Token {
    start: usize,
    end: usize,
    column: usize,
}

/// Streaming reader of a FAP file: the header on creation, then one [`FapRecord`] per
/// iteration.
pub struct FapReader<R> {
    input: R,
    file: String,
    header: FapHeader,
    line: String,
    line_number: usize,
    tokens: Vec<Token>,
    next_index: u32,
    /// Where the input ends (line, column), known once a read returns nothing.
    end: (usize, usize),
    done: bool,
}

impl<R: BufRead> FapReader<R> {
    /// Reads the header. `file` names the input in messages (a path, or e.g. `<stdin>`).
    pub fn new(input: R, file: impl Into<String>) -> Result<Self, FapError> {
        let mut reader = FapReader {
            input,
            file: file.into(),
            header: FapHeader {
                version: String::new(),
                name: String::new(),
                fps: 0.0,
                frame_count: 0,
            },
            line: String::new(),
            line_number: 0,
            tokens: Vec::new(),
            next_index: 0,
            end: (1, 1),
            done: false,
        };
        reader.header = reader.read_header()?;
        Ok(reader)
    }

    /// The header.
    pub fn header(&self) -> &FapHeader {
        &self.header
    }

    /// Reads the next line that has tokens; `false` at the end of the input.
    fn next_content_line(&mut self) -> Result<bool, FapError> {
        loop {
            self.end = if self.line.is_empty() || self.line.ends_with('\n') {
                (self.line_number + 1, 1)
            } else {
                (self.line_number, self.line.chars().count() + 1)
            };
            self.line.clear();
            self.tokens.clear();
            let limit = MAX_LINE_BYTES as u64 + 1;
            let read = (&mut self.input)
                .take(limit)
                .read_line(&mut self.line)
                .map_err(|source| FapError::Io {
                    file: self.file.clone(),
                    source,
                })?;
            if read == 0 {
                return Ok(false);
            }
            self.line_number += 1;
            if read > MAX_LINE_BYTES {
                return Err(SyntaxError::new(
                    self.location(1),
                    format!("a line of at most {MAX_LINE_BYTES} bytes (limits::MAX_LINE_BYTES)"),
                    "a longer line",
                )
                .into());
            }
            tokenize(&self.line, &mut self.tokens);
            if !self.tokens.is_empty() {
                return Ok(true);
            }
        }
    }

    fn text(&self, token: Token) -> &str {
        &self.line[token.start..token.end]
    }

    fn location(&self, column: usize) -> Location {
        Location::new(self.file.clone(), self.line_number, column)
    }

    fn error_at(&self, token: Token, expected: impl Into<String>) -> FapError {
        SyntaxError::new(
            self.location(token.column),
            expected,
            quoted(self.text(token)),
        )
        .into()
    }

    /// Column just after the last token of the current line, where a missing token would be.
    fn end_column(&self) -> usize {
        self.tokens
            .last()
            .map_or(1, |t| t.column + self.text(*t).chars().count())
    }

    fn end_of_file_error(&self, expected: impl Into<String>) -> FapError {
        let (line, column) = self.end;
        SyntaxError::new(
            Location::new(self.file.clone(), line, column),
            expected,
            "end of file",
        )
        .into()
    }

    fn read_header(&mut self) -> Result<FapHeader, FapError> {
        const EXPECTED: &str = "a header `version name fps frame-count`";
        if !self.next_content_line()? {
            return Err(self.end_of_file_error(EXPECTED));
        }
        if self.tokens.len() != 4 {
            let column = self.tokens.get(4).map_or(self.end_column(), |t| t.column);
            let found = format!(
                "{} fields (the name must be a single token)",
                self.tokens.len()
            );
            return Err(SyntaxError::new(self.location(column), EXPECTED, found).into());
        }
        let [version, name, fps, count] = [
            self.tokens[0],
            self.tokens[1],
            self.tokens[2],
            self.tokens[3],
        ];
        if self.text(version).parse::<f64>().is_err() {
            return Err(self.error_at(version, "a version number such as `2.1`"));
        }
        let fps_value = match self.text(fps).parse::<f64>() {
            Ok(v) if (MIN_FPS..=MAX_FPS).contains(&v) => v,
            _ => {
                return Err(self.error_at(
                    fps,
                    format!("a frame rate from {MIN_FPS} to {MAX_FPS} frames per second"),
                ));
            }
        };
        let frame_count = self
            .text(count)
            .parse::<u32>()
            .ok()
            .filter(|&n| n <= MAX_FAP_FRAMES)
            .ok_or_else(|| {
                self.error_at(
                    count,
                    format!("a frame count from 0 to {MAX_FAP_FRAMES} (limits::MAX_FAP_FRAMES)"),
                )
            })?;
        Ok(FapHeader {
            version: self.text(version).to_owned(),
            name: self.text(name).to_owned(),
            fps: fps_value,
            frame_count,
        })
    }

    fn read_mask(&self) -> Result<[bool; FAP_COUNT], FapError> {
        let mut mask = [false; FAP_COUNT];
        for (i, &token) in self.tokens.iter().enumerate() {
            if i == FAP_COUNT {
                return Err(self.error_at(token, "end of the mask line after 68 entries"));
            }
            mask[i] = match self.text(token) {
                "0" => false,
                "1" => true,
                _ => return Err(self.error_at(token, "a mask entry 0 or 1")),
            };
        }
        if self.tokens.len() < FAP_COUNT {
            let found = format!("{} entries", self.tokens.len());
            let location = self.location(self.end_column());
            return Err(SyntaxError::new(location, "a mask of 68 entries (0 or 1)", found).into());
        }
        Ok(mask)
    }

    fn read_record(&mut self, mask: &[bool; FAP_COUNT]) -> Result<FapRecord, FapError> {
        let first = self.tokens[0];
        let count = self.header.frame_count;
        let index = match self.text(first).parse::<u32>() {
            Ok(i) if i >= count => {
                let expected = format!("a frame index below {count} (the header's frame count)");
                return Err(self.error_at(first, expected));
            }
            Ok(i) if i < self.next_index => {
                let expected = format!(
                    "a frame index of at least {} (frames must be in order)",
                    self.next_index
                );
                return Err(self.error_at(first, expected));
            }
            Ok(i) => i,
            Err(_) => return Err(self.error_at(first, "a frame index (a whole number, 0 or more)")),
        };

        let needed: usize = FapId::all()
            .filter(|f| mask[f.index()])
            .map(|f| match f {
                FapId::VISEME => 4,
                FapId::EXPRESSION => 6,
                _ => 1,
            })
            .sum();
        let values = &self.tokens[1..];
        if values.len() < needed {
            let expected = format!("{needed} values for frame {index} (as its mask asks)");
            let found = format!("{} at the end of the line", values.len());
            return Err(SyntaxError::new(self.location(self.end_column()), expected, found).into());
        }
        if let Some(&extra) = values.get(needed) {
            return Err(self.error_at(extra, format!("the end of the line after {needed} values")));
        }

        let mut frame = FapFrame::new();
        let mut next = values.iter().copied();
        for fap in FapId::all().filter(|f| mask[f.index()]) {
            match fap {
                FapId::VISEME => frame.set_viseme(Some(self.read_viseme(&mut next)?)),
                FapId::EXPRESSION => frame.set_expression(Some(self.read_expression(&mut next)?)),
                _ => {
                    let token = next.next().expect("value count checked above");
                    frame.set(fap, self.read_value(token, fap)?);
                }
            }
        }
        self.next_index = index + 1;
        Ok(FapRecord { index, frame })
    }

    fn read_value(&self, token: Token, fap: FapId) -> Result<f32, FapError> {
        match self.text(token).parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => {
                let name = fap_info(fap).name;
                Err(self.error_at(token, format!("a finite number for {fap} ({name})")))
            }
        }
    }

    fn read_small(&self, token: Token, what: &str, max: u8) -> Result<u8, FapError> {
        match self.text(token).parse::<u8>() {
            Ok(v) if v <= max => Ok(v),
            _ => Err(self.error_at(token, format!("{what} (0 to {max})"))),
        }
    }

    fn read_flag(&self, token: Token, what: &str) -> Result<bool, FapError> {
        Ok(self.read_small(token, what, 1)? == 1)
    }

    fn read_viseme(&self, tokens: &mut impl Iterator<Item = Token>) -> Result<Viseme, FapError> {
        let mut take = || tokens.next().expect("value count checked");
        Ok(Viseme {
            select1: self.read_small(take(), "FAP 1 viseme_select1", 14)?,
            select2: self.read_small(take(), "FAP 1 viseme_select2", 14)?,
            blend: self.read_small(take(), "FAP 1 viseme_blend", 63)?,
            define: self.read_flag(take(), "FAP 1 viseme_def")?,
        })
    }

    fn read_expression(
        &self,
        tokens: &mut impl Iterator<Item = Token>,
    ) -> Result<Expression, FapError> {
        let mut take = || tokens.next().expect("value count checked");
        Ok(Expression {
            select1: self.read_small(take(), "FAP 2 expression_select1", 6)?,
            intensity1: self.read_small(take(), "FAP 2 expression_intensity1", 63)?,
            select2: self.read_small(take(), "FAP 2 expression_select2", 6)?,
            intensity2: self.read_small(take(), "FAP 2 expression_intensity2", 63)?,
            init_face: self.read_flag(take(), "FAP 2 init_face")?,
            define: self.read_flag(take(), "FAP 2 expression_def")?,
        })
    }

    fn next_record(&mut self) -> Result<Option<FapRecord>, FapError> {
        if !self.next_content_line()? {
            return Ok(None);
        }
        let mask = self.read_mask()?;
        let mask_line = self.line_number;
        if !self.next_content_line()? {
            let expected = format!("the data line of the mask on line {mask_line}");
            return Err(self.end_of_file_error(expected));
        }
        self.read_record(&mask).map(Some)
    }
}

impl<R: BufRead> Iterator for FapReader<R> {
    type Item = Result<FapRecord, FapError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let result = self.next_record().transpose();
        if !matches!(result, Some(Ok(_))) {
            self.done = true;
        }
        result
    }
}

/// Splits a line into tokens, dropping a `#` comment and everything after it.
fn tokenize(line: &str, tokens: &mut Vec<Token>) {
    tokens.clear();
    let words = words(line).take_while(|w| !w.text.starts_with('#'));
    tokens.extend(words.map(|w| Token {
        start: w.offset,
        end: w.offset + w.text.len(),
        column: w.column,
    }));
}

/// A whole FAP file in memory: one frame per index below the header's count, missing frames
/// empty (no FAP present).
#[derive(Clone, PartialEq, Debug)]
pub struct FapSequence {
    /// The header.
    pub header: FapHeader,
    /// Frame `i` of the file.
    pub frames: Vec<FapFrame>,
}

impl FapSequence {
    /// Reads every frame.
    pub fn read<R: BufRead>(reader: FapReader<R>) -> Result<FapSequence, FapError> {
        let header = reader.header().clone();
        // The header's count is checked against MAX_FAP_FRAMES when it is read.
        let mut frames = vec![FapFrame::new(); header.frame_count as usize];
        for record in reader {
            let record = record?;
            frames[record.index as usize] = record.frame;
        }
        Ok(FapSequence { header, frames })
    }

    /// Reads a FAP file.
    pub fn read_file(path: &std::path::Path) -> Result<FapSequence, FapError> {
        let file = path.display().to_string();
        let input = crate::files::open_input(path).map_err(|source| FapError::Io {
            file: file.clone(),
            source,
        })?;
        FapSequence::read(FapReader::new(io::BufReader::new(input), file)?)
    }
}

/// What a whole FAP file holds, for `xface fap info`.
#[derive(Clone, PartialEq, Debug)]
pub struct FapSummary {
    /// The header.
    pub header: FapHeader,
    /// Number of frame records in the file.
    pub records: u32,
    /// Frame indices below the header's count that no record gives, as ranges `(first, last)`.
    pub missing: Vec<(u32, u32)>,
    /// Every low-level FAP that is non-zero in some frame, with its minimum and maximum.
    pub nonzero: Vec<FapRange>,
    /// Number of frames that use FAP 1 (viseme).
    pub viseme_frames: u32,
    /// Number of frames that use FAP 2 (expression).
    pub expression_frames: u32,
}

/// The range of one FAP over a file.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct FapRange {
    /// The FAP.
    pub fap: FapId,
    /// Smallest value.
    pub min: f32,
    /// Largest value.
    pub max: f32,
}

impl FapSummary {
    /// Reads the whole file.
    pub fn read<R: BufRead>(reader: FapReader<R>) -> Result<FapSummary, FapError> {
        let header = reader.header().clone();
        let mut ranges: [Option<(f32, f32)>; FAP_COUNT] = [None; FAP_COUNT];
        let (mut records, mut viseme_frames, mut expression_frames) = (0, 0, 0);
        let mut missing = Vec::new();
        let mut expected_next = 0;
        for record in reader {
            let record = record?;
            if record.index > expected_next {
                missing.push((expected_next, record.index - 1));
            }
            expected_next = record.index + 1;
            records += 1;
            viseme_frames += u32::from(record.frame.viseme().is_some());
            expression_frames += u32::from(record.frame.expression().is_some());
            for (fap, value) in record.frame.low_level().filter(|(_, v)| *v != 0.0) {
                let range = ranges[fap.index()].get_or_insert((value, value));
                *range = (range.0.min(value), range.1.max(value));
            }
        }
        if expected_next < header.frame_count {
            missing.push((expected_next, header.frame_count - 1));
        }
        let nonzero = FapId::all()
            .filter_map(|fap| ranges[fap.index()].map(|(min, max)| FapRange { fap, min, max }))
            .collect();
        Ok(FapSummary {
            header,
            records,
            missing,
            nonzero,
            viseme_frames,
            expression_frames,
        })
    }
}

/// Why a FAP file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum FapWriteError {
    /// The header's name is empty, has whitespace or starts with `#`.
    #[error("a FAP file name must be one token without spaces, not starting with `#`; got {0:?}")]
    BadName(String),
    /// The header's version is not a number.
    #[error("a FAP file version must be a number such as 2.1; got {0:?}")]
    BadVersion(String),
    /// The frame rate is not a positive number.
    #[error("a FAP file frame rate must be above 0; got {0}")]
    BadFps(f64),
    /// A frame index is out of order or beyond the header's count.
    #[error("frame {index} cannot follow frame {previous:?} in a file of {count} frames")]
    BadIndex {
        /// The frame being written.
        index: u32,
        /// The last frame written.
        previous: Option<u32>,
        /// The header's frame count.
        count: u32,
    },
    /// A value is NaN or infinite.
    #[error("frame {index}: {fap} is {value}, which a FAP file cannot hold")]
    BadValue {
        /// The frame.
        index: u32,
        /// The FAP.
        fap: FapId,
        /// The value.
        value: f32,
    },
    /// The output failed.
    #[error(transparent)]
    Io(#[from] io::Error),
}

/// Writes a FAP file that [`FapReader`] (and Xface, for files without FAP 1/2) reads back.
pub struct FapWriter<W> {
    output: W,
    frame_count: u32,
    previous: Option<u32>,
}

impl<W: Write> FapWriter<W> {
    /// Writes the header.
    pub fn new(mut output: W, header: &FapHeader) -> Result<Self, FapWriteError> {
        let name_ok = !header.name.is_empty()
            && !header.name.starts_with('#')
            && !header.name.chars().any(char::is_whitespace);
        if !name_ok {
            return Err(FapWriteError::BadName(header.name.clone()));
        }
        if header.version.parse::<f64>().is_err() || header.version.starts_with('#') {
            return Err(FapWriteError::BadVersion(header.version.clone()));
        }
        if !(header.fps.is_finite() && header.fps > 0.0) {
            return Err(FapWriteError::BadFps(header.fps));
        }
        writeln!(
            output,
            "{} {} {} {}",
            header.version, header.name, header.fps, header.frame_count
        )?;
        Ok(FapWriter {
            output,
            frame_count: header.frame_count,
            previous: None,
        })
    }

    /// Writes one frame: its mask line and its data line.
    pub fn write(&mut self, record: &FapRecord) -> Result<(), FapWriteError> {
        let index = record.index;
        let in_order = self.previous.is_none_or(|p| index > p);
        if !in_order || index >= self.frame_count {
            return Err(FapWriteError::BadIndex {
                index,
                previous: self.previous,
                count: self.frame_count,
            });
        }
        let frame = &record.frame;
        let mut mask = String::with_capacity(2 * FAP_COUNT);
        let mut data = format!("{index}");
        for fap in FapId::all() {
            let present = frame.is_present(fap);
            mask.push_str(if present { "1 " } else { "0 " });
            if !present {
                continue;
            }
            match fap {
                FapId::VISEME => {
                    let v = frame.viseme().unwrap_or_default();
                    let fields = [v.select1, v.select2, v.blend, u8::from(v.define)];
                    fields.iter().for_each(|f| data.push_str(&format!(" {f}")));
                }
                FapId::EXPRESSION => {
                    let e = frame.expression().unwrap_or_default();
                    let fields = [
                        e.select1,
                        e.intensity1,
                        e.select2,
                        e.intensity2,
                        u8::from(e.init_face),
                        u8::from(e.define),
                    ];
                    fields.iter().for_each(|f| data.push_str(&format!(" {f}")));
                }
                _ => {
                    let value = frame.value_or_zero(fap);
                    if !value.is_finite() {
                        return Err(FapWriteError::BadValue { index, fap, value });
                    }
                    // `+ 0.0` turns -0 into 0, so no "-0" reaches the file.
                    data.push_str(&format!(" {}", value + 0.0));
                }
            }
        }
        writeln!(self.output, "{}", mask.trim_end())?;
        writeln!(self.output, "{data}")?;
        self.previous = Some(index);
        Ok(())
    }

    /// Flushes and returns the output.
    pub fn finish(mut self) -> Result<W, FapWriteError> {
        self.output.flush()?;
        Ok(self.output)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MASK_3_AND_48: &str = "0 0 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0";

    fn mask_with(faps: &[usize]) -> String {
        (1..=FAP_COUNT)
            .map(|n| if faps.contains(&n) { "1" } else { "0" })
            .collect::<Vec<_>>()
            .join(" ")
    }

    fn read_all(text: &str) -> Result<Vec<FapRecord>, FapError> {
        FapReader::new(text.as_bytes(), "t.fap")?.collect()
    }

    fn error(text: &str) -> String {
        match FapReader::new(text.as_bytes(), "t.fap") {
            Err(e) => e.to_string(),
            Ok(reader) => reader
                .collect::<Result<Vec<_>, _>>()
                .expect_err("the text should be rejected")
                .to_string(),
        }
    }

    #[test]
    fn reads_header_and_frames_with_crlf_and_comments() {
        let text = format!(
            "# made by hand\r\n2.1 test 29.97 3\r\n{MASK_3_AND_48}\r\n0 315 -8500\r\n\r\n# a comment in the middle\r\n{MASK_3_AND_48}\r\n2 10 20 # trailing note\r\n"
        );
        let reader = FapReader::new(text.as_bytes(), "t.fap").unwrap();
        assert_eq!(reader.header().fps, 29.97);
        assert_eq!(reader.header().name, "test");
        let records: Vec<_> = reader.collect::<Result<_, _>>().unwrap();
        assert_eq!(records.len(), 2);
        let open_jaw = FapId::new(3).unwrap();
        let head_pitch = FapId::new(48).unwrap();
        assert_eq!(records[0].frame.get(open_jaw), Some(315.0));
        assert_eq!(records[0].frame.get(head_pitch), Some(-8500.0));
        assert_eq!(records[1].index, 2);
        assert_eq!(records[1].frame.get(head_pitch), Some(20.0));
        assert_eq!(records[1].frame.present_count(), 2);
    }

    #[test]
    fn reads_fap1_and_fap2_tokens() {
        let text = format!(
            "2.1 x 25 1\n{}\n0 1 10 32 0 3 40 0 0 1 0 -7\n",
            mask_with(&[1, 2, 3])
        );
        let records = read_all(&text).unwrap();
        let frame = &records[0].frame;
        assert_eq!(
            frame.viseme(),
            Some(Viseme {
                select1: 1,
                select2: 10,
                blend: 32,
                define: false
            })
        );
        assert_eq!(
            frame.expression(),
            Some(Expression {
                select1: 3,
                intensity1: 40,
                select2: 0,
                intensity2: 0,
                init_face: true,
                define: false
            })
        );
        assert_eq!(frame.get(FapId::new(3).unwrap()), Some(-7.0));
    }

    #[test]
    fn round_trips_fap1_fap2_and_fractions() {
        let text = format!(
            "2.1 x 29.97 3\n{m}\n0 1 10 32 1 3 40 6 63 0 1 -7.25\n{m}\n2 14 0 63 0 0 0 0 0 1 0 1024\n",
            m = mask_with(&[1, 2, 3])
        );
        let reader = FapReader::new(text.as_bytes(), "t.fap").unwrap();
        let header = reader.header().clone();
        let records: Vec<_> = reader.collect::<Result<_, _>>().unwrap();
        let mut writer = FapWriter::new(Vec::new(), &header).unwrap();
        records.iter().for_each(|r| writer.write(r).unwrap());
        let written = String::from_utf8(writer.finish().unwrap()).unwrap();
        assert_eq!(written, text);
    }

    #[test]
    fn rejects_short_and_long_masks() {
        let short = "2.1 x 25 1\n0 1 0\n0 5\n";
        assert_eq!(
            error(short),
            "t.fap:2:6: expected a mask of 68 entries (0 or 1), found 3 entries"
        );
        let long = format!("2.1 x 25 1\n{} 0\n0\n", mask_with(&[]));
        assert_eq!(
            error(&long),
            "t.fap:2:137: expected end of the mask line after 68 entries, found `0`"
        );
        let bad = format!("2.1 x 25 1\n2{}\n0\n", &mask_with(&[])[1..]);
        assert_eq!(
            error(&bad),
            "t.fap:2:1: expected a mask entry 0 or 1, found `2`"
        );
    }

    #[test]
    fn rejects_a_data_line_cut_short() {
        let text = format!("2.1 x 25 1\n{MASK_3_AND_48}\n0 315");
        assert_eq!(
            error(&text),
            "t.fap:3:6: expected 2 values for frame 0 (as its mask asks), found 1 at the end of the line"
        );
        let text = format!("2.1 x 25 1\n{MASK_3_AND_48}\n0 315 10 12\n");
        assert_eq!(
            error(&text),
            "t.fap:3:10: expected the end of the line after 2 values, found `12`"
        );
        let text = format!("2.1 x 25 1\n{MASK_3_AND_48}\n");
        assert_eq!(
            error(&text),
            "t.fap:3:1: expected the data line of the mask on line 2, found end of file"
        );
    }

    #[test]
    fn rejects_non_numbers_with_the_fap_name() {
        let text = format!("2.1 x 25 1\n{MASK_3_AND_48}\n0 3l5 10\n");
        assert_eq!(
            error(&text),
            "t.fap:3:3: expected a finite number for FAP 3 (open_jaw), found `3l5`"
        );
        let text = format!("2.1 x 25 1\n{MASK_3_AND_48}\n0 315 inf\n");
        assert_eq!(
            error(&text),
            "t.fap:3:7: expected a finite number for FAP 48 (head_pitch), found `inf`"
        );
        let text = format!("2.1 x 25 1\n{}\n0 15 0 0 0\n", mask_with(&[1]));
        assert_eq!(
            error(&text),
            "t.fap:3:3: expected FAP 1 viseme_select1 (0 to 14), found `15`"
        );
    }

    #[test]
    fn frame_indices_must_increase_and_stay_below_the_header_count() {
        let m = MASK_3_AND_48;
        let back = format!("2.1 x 25 3\n{m}\n1 0 0\n{m}\n0 0 0\n");
        assert_eq!(
            error(&back),
            "t.fap:5:1: expected a frame index of at least 2 (frames must be in order), found `0`"
        );
        let beyond = format!("2.1 x 25 2\n{m}\n0 0 0\n{m}\n2 0 0\n");
        assert_eq!(
            error(&beyond),
            "t.fap:5:1: expected a frame index below 2 (the header's frame count), found `2`"
        );
        let negative = format!("2.1 x 25 2\n{m}\n-1 0 0\n");
        assert_eq!(
            error(&negative),
            "t.fap:3:1: expected a frame index (a whole number, 0 or more), found `-1`"
        );
    }

    #[test]
    fn missing_frames_are_reported_not_invented() {
        let m = MASK_3_AND_48;
        let text = format!("2.1 x 25 6\n{m}\n0 1 1\n{m}\n3 1 1\n");
        let summary = FapSummary::read(FapReader::new(text.as_bytes(), "t.fap").unwrap()).unwrap();
        assert_eq!(summary.records, 2);
        assert_eq!(summary.missing, [(1, 2), (4, 5)]);
    }

    #[test]
    fn rejects_bad_headers() {
        assert_eq!(
            error(""),
            "t.fap:1:1: expected a header `version name fps frame-count`, found end of file"
        );
        assert_eq!(
            error("2.1 my name 25 3\n"),
            "t.fap:1:16: expected a header `version name fps frame-count`, found 5 fields (the name must be a single token)"
        );
        assert_eq!(
            error("2.1 x 0 3\n"),
            "t.fap:1:7: expected a frame rate from 0.01 to 1000 frames per second, found `0`"
        );
        assert_eq!(
            error("2.1 x 25 3.5\n"),
            "t.fap:1:10: expected a frame count from 0 to 1000000 (limits::MAX_FAP_FRAMES), found `3.5`"
        );
        assert_eq!(
            error("v2 x 25 3\n"),
            "t.fap:1:1: expected a version number such as `2.1`, found `v2`"
        );
    }

    #[test]
    fn writer_refuses_what_it_cannot_write() {
        let header = FapHeader {
            version: "2.1".into(),
            name: "two words".into(),
            fps: 25.0,
            frame_count: 1,
        };
        assert!(matches!(
            FapWriter::new(Vec::new(), &header),
            Err(FapWriteError::BadName(_))
        ));
        let header = FapHeader {
            name: "ok".into(),
            ..header
        };
        let mut writer = FapWriter::new(Vec::new(), &header).unwrap();
        let record = FapRecord {
            index: 1,
            frame: FapFrame::new(),
        };
        assert!(matches!(
            writer.write(&record),
            Err(FapWriteError::BadIndex { index: 1, .. })
        ));
    }
}
