//! MPEG-4 FAP files (`.fap`) as Xface, Greta and SEMAINE write them.
//!
//! ```text
//! 2.1 C:\Users\balci\Work\FACE\exml2fap\files\TempFile 25 108     version name fps frame-count
//! 0 0 1 1 1 1 …                                                     mask: 68 entries, 0 or 1
//! 0 0 10 10 0 …                                                     frame index, then one value
//! …                                                                 per FAP set in the mask
//! ```
//!
//! Three dialects are told apart by their text ([`FapDialect`], `xface fap info` names it):
//! - **Xface** (and Greta's C++ player, which writes the same): the header above, masks of 68
//!   entries.
//! - **Greta's Java `FAPFileWriter`** (isir/greta): the header's name is the request id and may
//!   hold spaces (`2.1 AU Interpolation_2.fap 25 1`), so the version is the first field and the
//!   frame rate and count the last two. Its masks have **69** entries: Greta's frames hold 70
//!   parameters (`FAPType.NUMFAPS` = 70, "counting the null_fap") and its writer loops over
//!   slots 1 to 69, where `FAPType` names only 0 (`null_fap`) to 68 (`pull_r_ear`). The extra
//!   entry is therefore the **last** one, a slot after FAP 68 that no FAP names; Greta writes 0
//!   there. FAP 1 and FAP 2 are written as one integer each (Greta keeps a lip-blending
//!   coefficient in FAP 1, not a viseme selection).
//! - **SEMAINE's FAP stream** (the `semaine.data.synthesis.lowlevel.video.FAP` messages that
//!   its Greta player reads): no header; an optional first line of one token (the player keeps
//!   it as the animation's label); then mask and data lines whose frame numbers are
//!   **milliseconds** (`use_at`, 40 apart at 25 fps), with frames skipped where nothing
//!   changes. Frame times count from the first frame; the rate is 1000 over the greatest common
//!   divisor of the spacings; skipped frames are *missing*. Frame numbers 1 apart are frame
//!   indices (SEMAINE's own example streams number frames so) played at 25 fps, the rate Greta
//!   and SEMAINE run at; spacings of 2 to 9 are refused as neither. A headerless stream carries
//!   no length, so it is read to its end (at most [`MAX_FAP_FRAMES`] frames) before it plays.
//!
//! A BAP file (body animation: the same header, masks of 186 or 296 entries) is refused as
//! one. Writing is always Xface's dialect.
//!
//! What this reader accepts, and where it is stricter or kinder than Xface:
//! - Whitespace is free within a line (spaces, tabs, CRLF line ends); blank lines are skipped.
//! - A token starting with `#` starts a comment that runs to the end of its line, anywhere in
//!   the file (Xface only allows comment lines at the very top).
//! - The fps is kept exactly (Xface truncates 29.97 to 29).
//! - Each mask is one line of 0s and 1s; each data line is the frame number followed by exactly
//!   the values the mask asks for: FAP 1 takes four integers (`viseme_select1 viseme_select2
//!   viseme_blend viseme_def`), FAP 2 six (`expression_select1 expression_intensity1
//!   expression_select2 expression_intensity2 init_face expression_def`), every other FAP one
//!   number. FAP 1 or FAP 2 written as a single value (Xface's and Greta's writers do) is read
//!   and not played ([`FapIgnored`]). Xface reads tokens regardless of lines, so it cannot tell
//!   a short mask or a cut data line from the next record; we report them where they are.
//! - Frame indices must be below the header's frame count and strictly increasing: a stream
//!   is played in order, so a frame that goes back in time is rejected (Xface would silently
//!   overwrite). Frames the file skips, and frames missing at its end when it has fewer
//!   records than the header announces, are *missing*: [`FapSummary::missing`] lists them and
//!   a player treats them as frames with no FAP present.
//! - Values must be numbers (Xface's `atof` turns garbage into 0) and finite.
//!
//! The reader of a file with a header is a streaming iterator: it holds one line and one frame
//! at a time, so it can read from a socket. The writer writes FAP 1 and FAP 2 back as the
//! reader reads them, so files round-trip (Xface's writer writes a single `1` for them).

use std::collections::VecDeque;
use std::io::{self, BufRead, Read, Write};

use xface_plugin_api::{Expression, FAP_COUNT, FapFrame, FapId, Viseme};

use crate::diag::{Location, SyntaxError, quoted, words};
use crate::limits::{MAX_FAP_FRAMES, MAX_FPS, MAX_LINE_BYTES, MIN_FPS};
use crate::mpeg4::fap_info;

/// The rate of a stream whose frame numbers count frames and which names no rate: Greta's and
/// SEMAINE's (`Constants.FRAME_PER_SECOND`).
pub const ASSUMED_FPS: f64 = 25.0;

/// Mask entries of Greta's Java writer: the 68 FAPs and a slot after them that no FAP names.
const GRETA_MASK_ENTRIES: usize = FAP_COUNT + 1;

/// Masks at least this long are a BAP file's (186 or 296 body animation parameters).
const BAP_MASK_ENTRIES: usize = 150;

/// The header line of a FAP file.
#[derive(Clone, PartialEq, Debug)]
pub struct FapHeader {
    /// Format version as written, e.g. `2.1`; empty for a headerless SEMAINE stream.
    pub version: String,
    /// The name as written, spaces and all (Xface writes `Xface::FapFile` or a path, Greta the
    /// request id); a SEMAINE stream's label, or empty.
    pub name: String,
    /// Frames per second, exactly as written (or worked out, for a SEMAINE stream).
    pub fps: f64,
    /// Number of frames the file announces (or spans, for a SEMAINE stream).
    pub frame_count: u32,
}

impl FapHeader {
    /// Length of the sequence in seconds: `frame_count / fps`.
    pub fn duration(&self) -> f64 {
        f64::from(self.frame_count) / self.fps
    }
}

/// Which program's way of writing FAP files an input follows.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum FapDialect {
    /// Xface's, and Greta's C++ player's: a header, masks of 68 entries.
    Xface,
    /// Greta's Java `FAPFileWriter`: a header whose name may hold spaces, masks of 69 entries.
    GretaJava,
    /// SEMAINE's FAP stream: no header, an optional label line, frame numbers in milliseconds.
    Semaine,
}

impl FapDialect {
    /// The name `xface fap info` prints: `xface`, `greta-java` or `semaine`.
    pub fn name(self) -> &'static str {
        match self {
            FapDialect::Xface => "xface",
            FapDialect::GretaJava => "greta-java",
            FapDialect::Semaine => "semaine",
        }
    }
}

/// What the frame numbers of a data line count.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum FrameNumbers {
    /// Frames at the header's rate.
    Frames,
    /// Frames of a headerless stream, played at [`ASSUMED_FPS`].
    FramesAtAssumedRate,
    /// SEMAINE's milliseconds, frames `period_ms` apart; frame 0 is the stream's first.
    Milliseconds {
        /// The first frame's number.
        first_ms: u64,
        /// The frame period: the greatest common divisor of the spacings.
        period_ms: u64,
    },
}

/// How an input was written, as told from its text.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub struct FapFormat {
    /// The dialect.
    pub dialect: FapDialect,
    /// Entries of every mask line: 68, or 69 for Greta's Java writer.
    pub mask_entries: usize,
    /// What the frame numbers count.
    pub numbering: FrameNumbers,
}

/// What was read and is not played, counted over the input.
#[derive(Clone, Copy, Default, PartialEq, Eq, Debug)]
pub struct FapIgnored {
    /// Frames whose FAP 1 is one value (Xface's and Greta's writers): not a viseme selection.
    pub single_value_visemes: u32,
    /// Frames whose FAP 2 is one value: not an expression selection.
    pub single_value_expressions: u32,
    /// Frames with a value in the 69th slot of Greta's masks, which names no FAP.
    pub extra_slot_values: u32,
}

impl FapIgnored {
    /// One line for each kind of value ignored, for a player's notices.
    pub fn notices(&self, file: &str) -> Vec<String> {
        let mut notices = Vec::new();
        let mut say = |count: u32, what: &str| {
            if count > 0 {
                notices.push(format!("{file}: {what} in {count} frame(s): ignored"));
            }
        };
        say(
            self.single_value_visemes,
            "FAP 1 written as one value (not a viseme selection)",
        );
        say(
            self.single_value_expressions,
            "FAP 2 written as one value (not an expression selection)",
        );
        say(
            self.extra_slot_values,
            "a value in the 69th mask slot of Greta's files, which no FAP names",
        );
        notices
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

/// A mask line: the FAPs it sets, and whether Greta's extra slot is set.
struct Mask {
    faps: [bool; FAP_COUNT],
    extra_slot: bool,
}

/// Streaming reader of a FAP file: the header on creation, then one [`FapRecord`] per
/// iteration. A headerless SEMAINE stream is read whole on creation (its rate and length are
/// known only at its end).
pub struct FapReader<R> {
    input: R,
    file: String,
    header: FapHeader,
    format: FapFormat,
    ignored: FapIgnored,
    line: String,
    line_number: usize,
    tokens: Vec<Token>,
    /// The current line is yet to be taken by the next read.
    held: bool,
    /// The line of the first mask, named when a later mask has another length.
    first_mask_line: usize,
    next_index: u32,
    /// Records read ahead (a SEMAINE stream's, all of them).
    read_ahead: VecDeque<FapRecord>,
    /// Where the input ends (line, column), known once a read returns nothing.
    end: (usize, usize),
    done: bool,
}

impl<R: BufRead> FapReader<R> {
    /// Reads the header (a SEMAINE stream whole). `file` names the input in messages (a path,
    /// or e.g. `<stdin>`).
    pub fn new(input: R, file: impl Into<String>) -> Result<Self, FapError> {
        let mut reader = FapReader {
            input,
            file: file.into(),
            header: FapHeader {
                version: String::new(),
                name: String::new(),
                fps: ASSUMED_FPS,
                frame_count: 0,
            },
            format: FapFormat {
                dialect: FapDialect::Xface,
                mask_entries: 0,
                numbering: FrameNumbers::Frames,
            },
            ignored: FapIgnored::default(),
            line: String::new(),
            line_number: 0,
            tokens: Vec::new(),
            held: false,
            first_mask_line: 0,
            next_index: 0,
            read_ahead: VecDeque::new(),
            end: (1, 1),
            done: false,
        };
        reader.read_start()?;
        Ok(reader)
    }

    /// The header.
    pub fn header(&self) -> &FapHeader {
        &self.header
    }

    /// The input's name, as given.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// How the input was written.
    pub(crate) fn format(&self) -> FapFormat {
        self.format
    }

    /// What was read and is not played, so far (all of it once the reader has ended).
    pub fn ignored(&self) -> FapIgnored {
        self.ignored
    }

    /// Reads the next line that has tokens; `false` at the end of the input.
    fn next_content_line(&mut self) -> Result<bool, FapError> {
        if std::mem::take(&mut self.held) {
            return Ok(true);
        }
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

    /// Whether the current line is all 0s and 1s, as long as a mask or longer.
    fn looks_like_a_mask(&self) -> bool {
        self.tokens.len() >= FAP_COUNT
            && self
                .tokens
                .iter()
                .all(|&t| matches!(self.text(t), "0" | "1"))
    }

    /// The first line tells the dialect: a header, SEMAINE's label line, or a mask.
    fn read_start(&mut self) -> Result<(), FapError> {
        const EXPECTED: &str = "a header `version name fps frame-count`";
        if !self.next_content_line()? {
            return Err(self.end_of_file_error(EXPECTED));
        }
        if self.looks_like_a_mask() {
            self.held = true;
            return self.read_headerless(String::new());
        }
        match self.tokens.len() {
            1 => {
                let label = self.text(self.tokens[0]).to_owned();
                self.read_headerless(label)
            }
            2 | 3 => {
                let column = self.end_column();
                let found = format!("{} fields", self.tokens.len());
                Err(SyntaxError::new(self.location(column), EXPECTED, found).into())
            }
            _ => {
                self.header = self.read_header()?;
                self.peek_first_mask()
            }
        }
    }

    /// Reads the first mask's length ahead (the line stays to be read), so the dialect is
    /// known as soon as the reader is made.
    fn peek_first_mask(&mut self) -> Result<(), FapError> {
        if !self.next_content_line()? {
            return Ok(());
        }
        self.held = true;
        if self
            .tokens
            .iter()
            .all(|&t| matches!(self.text(t), "0" | "1"))
        {
            self.first_mask(self.tokens.len())?;
        }
        Ok(())
    }

    /// `version name… fps frame-count`: the name is everything between the version and the
    /// last two fields, as written.
    fn read_header(&self) -> Result<FapHeader, FapError> {
        let n = self.tokens.len();
        let (version, fps, count) = (self.tokens[0], self.tokens[n - 2], self.tokens[n - 1]);
        let name = &self.line[self.tokens[1].start..self.tokens[n - 3].end];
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
            name: name.to_owned(),
            fps: fps_value,
            frame_count,
        })
    }

    /// A mask line. The first fixes the length of all the others, and the dialect with it.
    fn read_mask(&mut self) -> Result<Mask, FapError> {
        if let Some(&bad) = self
            .tokens
            .iter()
            .find(|&&t| !matches!(self.text(t), "0" | "1"))
        {
            return Err(self.error_at(bad, "a mask entry 0 or 1"));
        }
        let entries = self.tokens.len();
        if self.format.mask_entries == 0 {
            self.first_mask(entries)?;
        } else if entries != self.format.mask_entries {
            let expected = format!(
                "a mask of {} entries, as the first mask on line {}",
                self.format.mask_entries, self.first_mask_line
            );
            return Err(self.mask_length_error(expected));
        }
        let mut faps = [false; FAP_COUNT];
        for (slot, &token) in faps.iter_mut().zip(&self.tokens) {
            *slot = self.text(token) == "1";
        }
        let extra_slot =
            entries == GRETA_MASK_ENTRIES && self.text(self.tokens[GRETA_MASK_ENTRIES - 1]) == "1";
        Ok(Mask { faps, extra_slot })
    }

    /// The first mask: 68 entries (Xface), 69 (Greta's Java writer), or a BAP file's.
    fn first_mask(&mut self, entries: usize) -> Result<(), FapError> {
        if entries >= BAP_MASK_ENTRIES {
            return Err(SyntaxError::new(
                self.location(1),
                "a FAP file (masks of 68 entries)",
                format!("a BAP file (body animation parameters): its masks have {entries} entries"),
            )
            .into());
        }
        if entries < FAP_COUNT {
            let found = format!("{entries} entries");
            let location = self.location(self.end_column());
            return Err(SyntaxError::new(location, "a mask of 68 entries (0 or 1)", found).into());
        }
        if entries > GRETA_MASK_ENTRIES {
            let extra = self.tokens[GRETA_MASK_ENTRIES];
            return Err(self.error_at(
                extra,
                "the end of the mask line after 68 entries (69 in Greta's files)",
            ));
        }
        self.format.mask_entries = entries;
        self.first_mask_line = self.line_number;
        if entries == GRETA_MASK_ENTRIES && self.format.dialect == FapDialect::Xface {
            self.format.dialect = FapDialect::GretaJava;
        }
        Ok(())
    }

    fn mask_length_error(&self, expected: String) -> FapError {
        let found = format!("{} entries", self.tokens.len());
        SyntaxError::new(self.location(1), expected, found).into()
    }

    /// The values of the data line after its frame number, as the mask asks.
    fn read_values(&mut self, mask: &Mask, number: &str) -> Result<FapFrame, FapError> {
        let viseme = mask.faps[FapId::VISEME.index()];
        let expression = mask.faps[FapId::EXPRESSION.index()];
        let single: usize = FapId::all()
            .filter(|f| mask.faps[f.index()] && !matches!(*f, FapId::VISEME | FapId::EXPRESSION))
            .count()
            + usize::from(mask.extra_slot);
        // FAP 1 and FAP 2 take 4 and 6 values, or one each as Xface's and Greta's writers
        // write them: the four totals differ, so the line's length tells which it is.
        let layouts = [(4, 6), (1, 6), (4, 1), (1, 1)];
        let width = |(v, e): (usize, usize)| {
            single + if viseme { v } else { 0 } + if expression { e } else { 0 }
        };
        let values = &self.tokens[1..];
        let Some(&(viseme_width, expression_width)) =
            layouts.iter().find(|&&l| width(l) == values.len())
        else {
            return Err(self.value_count_error(width(layouts[0]), viseme || expression, number));
        };

        let mut frame = FapFrame::new();
        let mut next = values.iter().copied();
        for fap in FapId::all().filter(|f| mask.faps[f.index()]) {
            match fap {
                FapId::VISEME if viseme_width == 1 => {
                    self.read_value(next.next().expect("value count checked"), fap)?;
                    self.ignored.single_value_visemes += 1;
                }
                FapId::EXPRESSION if expression_width == 1 => {
                    self.read_value(next.next().expect("value count checked"), fap)?;
                    self.ignored.single_value_expressions += 1;
                }
                FapId::VISEME => frame.set_viseme(Some(self.read_viseme(&mut next)?)),
                FapId::EXPRESSION => frame.set_expression(Some(self.read_expression(&mut next)?)),
                _ => {
                    let token = next.next().expect("value count checked above");
                    frame.set(fap, self.read_value(token, fap)?);
                }
            }
        }
        if let Some(token) = next.next() {
            self.read_number(token, "a finite number for the 69th mask slot")?;
            self.ignored.extra_slot_values += 1;
        }
        Ok(frame)
    }

    fn value_count_error(&self, needed: usize, high_level: bool, number: &str) -> FapError {
        let values = &self.tokens[1..];
        if let Some(&extra) = values.get(needed) {
            return self.error_at(extra, format!("the end of the line after {needed} values"));
        }
        let alternatives = if high_level {
            " (FAP 1 and FAP 2 may be one value each)"
        } else {
            ""
        };
        let expected =
            format!("{needed} values for frame {number} (as its mask asks){alternatives}");
        let found = format!("{} at the end of the line", values.len());
        SyntaxError::new(self.location(self.end_column()), expected, found).into()
    }

    fn read_number(&self, token: Token, expected: &str) -> Result<f32, FapError> {
        match self.text(token).parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.error_at(token, expected)),
        }
    }

    fn read_value(&self, token: Token, fap: FapId) -> Result<f32, FapError> {
        let name = fap_info(fap).name;
        self.read_number(token, &format!("a finite number for {fap} ({name})"))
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

    /// A mask line and its data line: the data line's first token and the frame. `false` at
    /// the end of the input.
    fn read_pair(&mut self) -> Result<Option<(Token, FapFrame)>, FapError> {
        if !self.next_content_line()? {
            return Ok(None);
        }
        let mask = self.read_mask()?;
        let mask_line = self.line_number;
        if !self.next_content_line()? {
            let expected = format!("the data line of the mask on line {mask_line}");
            return Err(self.end_of_file_error(expected));
        }
        let number = self.tokens[0];
        let number_text = self.text(number).to_owned();
        let frame = self.read_values(&mask, &number_text)?;
        Ok(Some((number, frame)))
    }

    /// The frame index of a file with a header: below its count, after the last.
    fn frame_index(&self, token: Token) -> Result<u32, FapError> {
        let count = self.header.frame_count;
        match self.text(token).parse::<u32>() {
            Ok(i) if i >= count => {
                let expected = format!("a frame index below {count} (the header's frame count)");
                Err(self.error_at(token, expected))
            }
            Ok(i) if i < self.next_index => {
                let expected = format!(
                    "a frame index of at least {} (frames must be in order)",
                    self.next_index
                );
                Err(self.error_at(token, expected))
            }
            Ok(i) => Ok(i),
            Err(_) => Err(self.error_at(token, "a frame index (a whole number, 0 or more)")),
        }
    }

    fn next_record(&mut self) -> Result<Option<FapRecord>, FapError> {
        if self.format.dialect == FapDialect::Semaine {
            return Ok(self.read_ahead.pop_front());
        }
        let Some((number, frame)) = self.read_pair()? else {
            return Ok(None);
        };
        let index = self.frame_index(number)?;
        self.next_index = index + 1;
        Ok(Some(FapRecord { index, frame }))
    }

    /// A SEMAINE stream, read whole: its frame numbers (milliseconds, or frames 1 apart) give
    /// the frame indices, the rate and the length.
    fn read_headerless(&mut self, label: String) -> Result<(), FapError> {
        self.format.dialect = FapDialect::Semaine;
        self.header.name = label;
        let mut numbered: Vec<(u64, FapFrame)> = Vec::new();
        let mut first_number: Option<Location> = None;
        while let Some((token, frame)) = self.read_pair()? {
            let previous = numbered.last().map(|(n, _)| *n);
            let number = match self.text(token).parse::<u64>() {
                Ok(n) if previous.is_none_or(|p| n > p) => n,
                Ok(_) => {
                    let expected = format!(
                        "a frame number above {} (frames must be in order)",
                        previous.unwrap_or(0)
                    );
                    return Err(self.error_at(token, expected));
                }
                Err(_) => {
                    return Err(self.error_at(token, "a frame number (a whole number, 0 or more)"));
                }
            };
            if numbered.len() >= MAX_FAP_FRAMES as usize {
                let expected = format!("at most {MAX_FAP_FRAMES} frames (limits::MAX_FAP_FRAMES)");
                return Err(self.error_at(token, expected));
            }
            first_number.get_or_insert_with(|| self.location(token.column));
            numbered.push((number, frame));
        }
        let Some(location) = first_number else {
            return Err(self.end_of_file_error("a mask line after SEMAINE's label line"));
        };
        let first = numbered[0].0;
        let period = numbered
            .windows(2)
            .map(|w| w[1].0 - w[0].0)
            .fold(0, greatest_common_divisor);
        let (numbering, fps, step) = match period {
            0 | 1 => (FrameNumbers::FramesAtAssumedRate, ASSUMED_FPS, 1),
            2..10 => {
                return Err(SyntaxError::new(
                    location,
                    "frame numbers 1 apart (frames) or at least 10 apart (SEMAINE's milliseconds, at most 100 fps)",
                    format!("frame numbers spaced by {period}"),
                )
                .into());
            }
            period_ms => (
                FrameNumbers::Milliseconds {
                    first_ms: first,
                    period_ms,
                },
                1000.0 / period_ms as f64,
                period_ms,
            ),
        };
        let last = numbered.last().map_or(first, |(n, _)| *n);
        let span = (last - first) / step + 1;
        if span > u64::from(MAX_FAP_FRAMES) {
            return Err(SyntaxError::new(
                location,
                format!("a stream of at most {MAX_FAP_FRAMES} frames (limits::MAX_FAP_FRAMES)"),
                format!("{span} frames from {first} to {last}"),
            )
            .into());
        }
        self.format.numbering = numbering;
        self.header.fps = fps;
        self.header.frame_count = span as u32;
        self.read_ahead = numbered
            .into_iter()
            .map(|(number, frame)| FapRecord {
                index: ((number - first) / step) as u32,
                frame,
            })
            .collect();
        Ok(())
    }
}

fn greatest_common_divisor(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        greatest_common_divisor(b, a % b)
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
    /// How the file was written.
    pub format: FapFormat,
    /// What it holds that is not played.
    pub ignored: FapIgnored,
    /// Frame `i` of the file.
    pub frames: Vec<FapFrame>,
}

impl FapSequence {
    /// Reads every frame.
    pub fn read<R: BufRead>(mut reader: FapReader<R>) -> Result<FapSequence, FapError> {
        let header = reader.header().clone();
        // The header's count is checked against MAX_FAP_FRAMES when it is read.
        let mut frames = vec![FapFrame::new(); header.frame_count as usize];
        for record in reader.by_ref() {
            let record = record?;
            frames[record.index as usize] = record.frame;
        }
        Ok(FapSequence {
            header,
            format: reader.format(),
            ignored: reader.ignored(),
            frames,
        })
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
    /// How the file was written.
    pub format: FapFormat,
    /// What it holds that is not played.
    pub ignored: FapIgnored,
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
    pub fn read<R: BufRead>(mut reader: FapReader<R>) -> Result<FapSummary, FapError> {
        let header = reader.header().clone();
        let mut ranges: [Option<(f32, f32)>; FAP_COUNT] = [None; FAP_COUNT];
        let (mut records, mut viseme_frames, mut expression_frames) = (0, 0, 0);
        let mut missing = Vec::new();
        let mut expected_next = 0;
        for record in reader.by_ref() {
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
            format: reader.format(),
            ignored: reader.ignored(),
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
                    let fields = frame.viseme().unwrap_or_default().fields();
                    fields.iter().for_each(|f| data.push_str(&format!(" {f}")));
                }
                FapId::EXPRESSION => {
                    let fields = frame.expression().unwrap_or_default().fields();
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
        let long = format!("2.1 x 25 1\n{} 0 0\n0\n", mask_with(&[]));
        assert_eq!(
            error(&long),
            "t.fap:2:139: expected the end of the mask line after 68 entries (69 in Greta's files), found `0`"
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
            error("2.1 25 3\n"),
            "t.fap:1:9: expected a header `version name fps frame-count`, found 3 fields"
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

    fn greta_mask(faps: &[usize]) -> String {
        format!("{} 0", mask_with(faps))
    }

    #[test]
    fn a_greta_header_may_name_with_spaces_and_masks_have_69_entries() {
        let text = format!(
            "2.1 AU Interpolation_2.fap 25 2\n{m} \n0 0 313 66 \n{m} \n1 0 626 133 \n",
            m = greta_mask(&[1, 19, 21])
        );
        let mut reader = FapReader::new(text.as_bytes(), "t.fap").unwrap();
        assert_eq!(reader.header().name, "AU Interpolation_2.fap");
        assert_eq!(
            (reader.header().fps, reader.header().frame_count),
            (25.0, 2)
        );
        assert_eq!(reader.format().dialect, FapDialect::GretaJava);
        assert_eq!(reader.format().mask_entries, 69);
        let records: Vec<_> = reader.by_ref().collect::<Result<_, _>>().unwrap();
        let lid = FapId::new(19).unwrap();
        assert_eq!(records[1].frame.get(lid), Some(626.0));
        assert_eq!(records[1].frame.get(FapId::new(21).unwrap()), Some(133.0));
        assert_eq!(
            records[0].frame.viseme(),
            None,
            "a one-value FAP 1 selects no viseme"
        );
        assert_eq!(
            reader.ignored(),
            FapIgnored {
                single_value_visemes: 2,
                ..FapIgnored::default()
            }
        );
        assert_eq!(
            reader.ignored().notices("t.fap"),
            ["t.fap: FAP 1 written as one value (not a viseme selection) in 2 frame(s): ignored"]
        );
    }

    #[test]
    fn the_69th_slot_is_after_fap_68_and_its_value_is_ignored() {
        let mask = format!("{} 1", mask_with(&[68]));
        let text = format!("2.1 g 25 1\n{mask}\n0 12 99\n");
        let mut reader = FapReader::new(text.as_bytes(), "t.fap").unwrap();
        let record = reader.next().unwrap().unwrap();
        assert_eq!(record.frame.get(FapId::new(68).unwrap()), Some(12.0));
        assert_eq!(record.frame.present_count(), 1);
        assert_eq!(reader.ignored().extra_slot_values, 1);
    }

    #[test]
    fn masks_keep_the_length_of_the_first() {
        let text = format!(
            "2.1 g 25 2\n{}\n0\n{}\n1\n",
            greta_mask(&[]),
            mask_with(&[])
        );
        assert_eq!(
            error(&text),
            "t.fap:4:1: expected a mask of 69 entries, as the first mask on line 2, found 68 entries"
        );
    }

    #[test]
    fn fap1_and_fap2_as_single_values_are_told_from_the_line_length() {
        let m = mask_with(&[1, 2, 3]);
        for (values, visemes, expressions) in [
            ("1 10 32 0 3 40 0 0 1 0 -7", 0, 0),
            ("0 3 40 0 0 1 0 -7", 1, 0),
            ("1 10 32 0 1 -7", 0, 1),
            ("1 1 -7", 1, 1),
        ] {
            let text = format!("2.1 x 25 1\n{m}\n0 {values}\n");
            let mut reader = FapReader::new(text.as_bytes(), "t.fap").unwrap();
            let record = reader.next().unwrap().unwrap();
            assert_eq!(
                record.frame.get(FapId::new(3).unwrap()),
                Some(-7.0),
                "{values}"
            );
            let ignored = reader.ignored();
            assert_eq!(
                (
                    ignored.single_value_visemes,
                    ignored.single_value_expressions
                ),
                (visemes, expressions),
                "{values}"
            );
        }
        let text = format!("2.1 x 25 1\n{m}\n0 1 2\n");
        assert_eq!(
            error(&text),
            "t.fap:3:6: expected 11 values for frame 0 (as its mask asks) (FAP 1 and FAP 2 may be one value each), found 2 at the end of the line"
        );
    }

    #[test]
    fn a_semaine_stream_counts_milliseconds_from_its_first_frame() {
        let m = mask_with(&[3, 48]);
        let text = format!("960\n{m}\n1720 10 -5\n{m}\n1760 20 -6\n{m}\n1840 40 -8\n");
        let mut reader = FapReader::new(text.as_bytes(), "t.fap").unwrap();
        let format = reader.format();
        assert_eq!(format.dialect, FapDialect::Semaine);
        assert_eq!(
            format.numbering,
            FrameNumbers::Milliseconds {
                first_ms: 1720,
                period_ms: 40
            }
        );
        assert_eq!(reader.header().name, "960");
        assert_eq!(
            (reader.header().fps, reader.header().frame_count),
            (25.0, 4)
        );
        let records: Vec<_> = reader.by_ref().collect::<Result<_, _>>().unwrap();
        let indices: Vec<u32> = records.iter().map(|r| r.index).collect();
        assert_eq!(indices, [0, 1, 3]);
        assert_eq!(records[2].frame.get(FapId::new(3).unwrap()), Some(40.0));
        let summary = FapSummary::read(FapReader::new(text.as_bytes(), "t.fap").unwrap()).unwrap();
        assert_eq!(summary.missing, [(2, 2)]);
        assert!((summary.header.duration() - 0.16).abs() < 1e-12);
    }

    #[test]
    fn a_headerless_stream_numbered_by_frames_plays_at_25_fps() {
        let m = mask_with(&[3]);
        let text = format!("{m}\n0 1\n{m}\n1 2\n{m}\n2 3\n");
        let reader = FapReader::new(text.as_bytes(), "t.fap").unwrap();
        assert_eq!(reader.format().numbering, FrameNumbers::FramesAtAssumedRate);
        assert_eq!(reader.header().version, "");
        assert_eq!(
            (reader.header().fps, reader.header().frame_count),
            (25.0, 3)
        );
    }

    #[test]
    fn headerless_streams_refuse_what_they_cannot_time() {
        let m = mask_with(&[3]);
        let spaced = format!("{m}\n100 1\n{m}\n105 2\n");
        assert_eq!(
            error(&spaced),
            "t.fap:2:1: expected frame numbers 1 apart (frames) or at least 10 apart (SEMAINE's milliseconds, at most 100 fps), found frame numbers spaced by 5"
        );
        let back = format!("{m}\n100 1\n{m}\n60 2\n");
        assert_eq!(
            error(&back),
            "t.fap:4:1: expected a frame number above 100 (frames must be in order), found `60`"
        );
        assert_eq!(
            error("label\n"),
            "t.fap:2:1: expected a mask line after SEMAINE's label line, found end of file"
        );
        let far = format!("{m}\n0 1\n{m}\n40 1\n{m}\n40000000040 2\n");
        assert_eq!(
            error(&far),
            "t.fap:2:1: expected a stream of at most 1000000 frames (limits::MAX_FAP_FRAMES), found 1000000002 frames from 0 to 40000000040"
        );
    }

    #[test]
    fn a_bap_file_is_named_as_one() {
        let bap_mask = vec!["0"; 296].join(" ");
        let text = format!("2.1 walk.bap 25 1\n{bap_mask}\n0\n");
        assert_eq!(
            error(&text),
            "t.fap:2:1: expected a FAP file (masks of 68 entries), found a BAP file (body animation parameters): its masks have 296 entries"
        );
    }
}
