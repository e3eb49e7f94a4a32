//! Xface's TCP/XML messages (reference §6): tasks from clients, notifications from the player.
//!
//! Every message is XML ended by NUL. Clients end a task with one NUL; the original player
//! ends a notification with two, and so does this one. Some clients send no NUL at all (HMI's
//! `XfaceInterface` writes `<task …>…</task><task …/>` back to back; XfacePlayer took a short
//! read as the end of a message), so a message also ends where its top-level element ends.
//! Readers here skip empty or blank frames, so one or two NULs or none, several messages in
//! one read, a message split across reads and CRLF line ends are all accepted.

use std::fmt;

use thiserror::Error;

/// The port XfacePlayer listened on.
pub const DEFAULT_PORT: u16 = 50011;

/// The status of a notification, numbered as in Xface's `Notification.h`.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Status {
    /// 0: used by `CONNECTION_OK`.
    Unknown = 0,
    /// 1: the task was received and waits its turn.
    Queued = 1,
    /// 2: the task began.
    Started = 2,
    /// 3: the task ended well.
    Finished = 3,
    /// 4: the task was dropped unrun.
    Discarded = 4,
    /// 5: the task runs.
    InProgress = 5,
    /// 6: the task is in the queue.
    InQueue = 6,
    /// 7: the task or message failed.
    Error = 7,
}

impl Status {
    /// The status of its number.
    pub(crate) fn from_number(number: u32) -> Option<Status> {
        [
            Status::Unknown,
            Status::Queued,
            Status::Started,
            Status::Finished,
            Status::Discarded,
            Status::InProgress,
            Status::InQueue,
            Status::Error,
        ]
        .get(number as usize)
        .copied()
    }

    /// Whether no more notifications follow for the task.
    pub(crate) fn is_final(self) -> bool {
        matches!(self, Status::Finished | Status::Discarded | Status::Error)
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

/// The tasks a player knows: Xface's dictionary (`Task.cpp`), wxFacePlayer's `SAVE_AVI`, and
/// this project's extensions (`PAUSE_PLAYBACK`, which Xface documented but never registered,
/// `SET_DEFORMER` and `SAY`).
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub enum TaskName {
    /// Play from the current frame (Xface: `RESUME_PLAYBACK`).
    ResumePlayback,
    /// Stop and go back to the start.
    StopPlayback,
    /// Go back to the start.
    RewindPlayback,
    /// Draw the current frame.
    RenderFrame,
    /// Step one frame on.
    AdvanceFrame,
    /// Exit the player.
    KillApp,
    /// Load a FAP file: `[path]`.
    LoadFap,
    /// Load phoneme timings: `[path, language]`.
    LoadPho,
    /// Load a WAV: `[path]`.
    LoadWav,
    /// Load an `.anim` script: `[path]`.
    LoadAnim,
    /// Load a face: `[file, folder]`.
    LoadFdp,
    /// A FAP file sent as text: `[contents]`.
    UploadFap,
    /// A WAV sent as raw bytes after the task: `[file name, byte count]`.
    UploadWav,
    /// Phoneme timings sent as text: `[contents, language, file name]`.
    UploadPho,
    /// An `.anim` script sent as text: `[contents]`.
    UploadAnim,
    /// A script for a processor: `[script, processor]` (`SMIL-Agent`).
    UploadScript,
    /// Render what is loaded to a video: `[file name]` (wxFacePlayer).
    SaveAvi,
    /// Pause where playback is (an extension: Xface documented it only).
    PausePlayback,
    /// The deformer for every region: `[name, params as RON]` (an extension).
    SetDeformer,
    /// Speak text with the player's TTS and load it: `[text]` (an extension).
    Say,
}

const TASK_NAMES: [(TaskName, &str); 20] = [
    (TaskName::ResumePlayback, "RESUME_PLAYBACK"),
    (TaskName::StopPlayback, "STOP_PLAYBACK"),
    (TaskName::RewindPlayback, "REWIND_PLAYBACK"),
    (TaskName::RenderFrame, "RENDER_FRAME"),
    (TaskName::AdvanceFrame, "ADVANCE_FRAME"),
    (TaskName::KillApp, "KILL_APP"),
    (TaskName::LoadFap, "LOAD_FAP"),
    (TaskName::LoadPho, "LOAD_PHO"),
    (TaskName::LoadWav, "LOAD_WAV"),
    (TaskName::LoadAnim, "LOAD_ANIM"),
    (TaskName::LoadFdp, "LOAD_FDP"),
    (TaskName::UploadFap, "UPLOAD_FAP"),
    (TaskName::UploadWav, "UPLOAD_WAV"),
    (TaskName::UploadPho, "UPLOAD_PHO"),
    (TaskName::UploadAnim, "UPLOAD_ANIM"),
    (TaskName::UploadScript, "UPLOAD_SCRIPT"),
    (TaskName::SaveAvi, "SAVE_AVI"),
    (TaskName::PausePlayback, "PAUSE_PLAYBACK"),
    (TaskName::SetDeformer, "SET_DEFORMER"),
    (TaskName::Say, "SAY"),
];

impl TaskName {
    /// The name on the wire, e.g. `RESUME_PLAYBACK`.
    pub(crate) fn as_str(self) -> &'static str {
        TASK_NAMES
            .iter()
            .find(|(name, _)| *name == self)
            .map_or("", |(_, text)| text)
    }

    /// The task of a wire name (exact, as Xface's dictionary).
    pub(crate) fn parse(text: &str) -> Option<TaskName> {
        TASK_NAMES
            .iter()
            .find(|(_, t)| *t == text)
            .map(|(name, _)| *name)
    }

    /// Every task name, in dictionary order.
    pub(crate) fn all() -> impl Iterator<Item = TaskName> {
        TASK_NAMES.iter().map(|(name, _)| *name)
    }
}

impl fmt::Display for TaskName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A task message.
#[derive(Clone, PartialEq, Debug)]
pub struct Task {
    /// What to do.
    pub name: TaskName,
    /// The client's id (`ownerId`), as the client sent it.
    pub owner: u64,
    /// The client's number for the task (`taskId`).
    pub id: u64,
    /// The parameters in order: text, or the markup inside a `<param>` (an SMIL script).
    pub params: Vec<String>,
}

/// What is wrong with a message.
#[derive(Debug, Error, PartialEq)]
pub enum MessageError {
    /// The text is not well-formed XML.
    #[error("not XML: {0}")]
    Xml(String),
    /// The root element is another one.
    #[error("expected <{expected}>, found <{found}>")]
    Element {
        /// The element wanted.
        expected: &'static str,
        /// The element found.
        found: String,
    },
    /// A task name not in the dictionary.
    #[error("unknown task `{0}`")]
    UnknownTask(String),
    /// An id that is not a whole number.
    #[error("attribute {attribute}: expected a whole number, found `{found}`")]
    Number {
        /// The attribute.
        attribute: &'static str,
        /// Its text.
        found: String,
    },
    /// A status outside 0-7.
    #[error("attribute {attribute}: {found} is not a status (0-7)")]
    Status {
        /// The attribute.
        attribute: &'static str,
        /// Its text.
        found: String,
    },
}

impl Task {
    /// A task with these parts.
    pub(crate) fn new(name: TaskName, owner: u64, id: u64, params: Vec<String>) -> Task {
        Task {
            name,
            owner,
            id,
            params,
        }
    }

    /// Parameter `index` (from 0), or `""` when missing, as Xface reads it.
    pub fn param(&self, index: usize) -> &str {
        self.params.get(index).map_or("", String::as_str)
    }

    /// Reads a task message (without its NUL).
    pub fn parse(text: &str) -> Result<Task, MessageError> {
        let document = message_document(text)?;
        let root = root_named(&document, "task")?;
        let name_text = root.attribute("name").unwrap_or("");
        let name = TaskName::parse(name_text)
            .ok_or_else(|| MessageError::UnknownTask(name_text.to_owned()))?;
        let params = root
            .children()
            .filter(|n| n.is_element() && n.tag_name().name() == "param")
            .map(|param| param_value(text.trim(), param))
            .collect();
        Ok(Task {
            name,
            owner: number(&root, "ownerId")?,
            id: number(&root, "taskId")?,
            params,
        })
    }

    /// The task as Xface's client writes it, with one NUL. Text parameters are escaped; a
    /// parameter that is XML markup (starts with `<` and parses) is carried as markup, as
    /// Xface carries SMIL scripts.
    pub fn to_wire(&self) -> Vec<u8> {
        let mut text = format!(
            "<task name=\"{}\" ownerId=\"{}\" taskId=\"{}\">\n",
            self.name, self.owner, self.id
        );
        for param in &self.params {
            text.push_str("<param>");
            if is_markup(param) {
                text.push_str(strip_declaration(param.trim_start()));
            } else {
                text.push_str(&escape(param));
            }
            text.push_str("</param>\n");
        }
        text.push_str("</task>");
        let mut bytes = text.into_bytes();
        bytes.push(0);
        bytes
    }
}

fn is_markup(param: &str) -> bool {
    let trimmed = param.trim_start();
    trimmed.starts_with('<')
        && roxmltree::Document::parse(&format!("<param>{}</param>", strip_declaration(trimmed)))
            .is_ok()
}

/// Strips `<?xml …?>` so a script can sit inside a `<param>`.
fn strip_declaration(text: &str) -> &str {
    match text.strip_prefix("<?xml") {
        Some(rest) => rest.split_once("?>").map_or(text, |(_, after)| after),
        None => text,
    }
}

/// A `<param>`'s value: its text, or the markup of its content when it has elements.
fn param_value(source: &str, param: roxmltree::Node) -> String {
    if param.children().any(|c| c.is_element()) {
        let (Some(first), Some(last)) = (param.first_child(), param.last_child()) else {
            return String::new();
        };
        source[first.range().start..last.range().end].replace("\r\n", "\n")
    } else {
        param
            .children()
            .filter_map(|c| c.text())
            .collect::<String>()
    }
}

/// Parses a message's XML.
fn message_document(text: &str) -> Result<roxmltree::Document<'_>, MessageError> {
    roxmltree::Document::parse(text.trim()).map_err(|e| MessageError::Xml(e.to_string()))
}

/// The root element, which must be `<expected>`.
fn root_named<'a, 'input>(
    document: &'a roxmltree::Document<'input>,
    expected: &'static str,
) -> Result<roxmltree::Node<'a, 'input>, MessageError> {
    let root = document.root_element();
    if root.tag_name().name() == expected {
        Ok(root)
    } else {
        Err(MessageError::Element {
            expected,
            found: root.tag_name().name().to_owned(),
        })
    }
}

fn number(node: &roxmltree::Node, attribute: &'static str) -> Result<u64, MessageError> {
    let text = node.attribute(attribute).unwrap_or("0").trim();
    text.parse().map_err(|_| MessageError::Number {
        attribute,
        found: text.to_owned(),
    })
}

/// Escapes text for XML content and attributes.
pub(crate) fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

/// A notification message.
#[derive(Clone, PartialEq, Debug)]
pub struct Notification {
    /// The task's name (`CONNECTION_OK` and `ERROR` are notifications of their own).
    pub name: String,
    /// The task's owner id (the client's id for `CONNECTION_OK`).
    pub owner: u64,
    /// The task's id.
    pub task: u64,
    /// What happened.
    pub status: Status,
}

impl Notification {
    /// The notification of `task` with `status`.
    pub fn of(task: &Task, status: Status) -> Notification {
        Notification {
            name: task.name.as_str().to_owned(),
            owner: task.owner,
            task: task.id,
            status,
        }
    }

    /// `CONNECTION_OK`, giving a new client its id.
    pub fn connection_ok(client: u64) -> Notification {
        Notification {
            name: "CONNECTION_OK".into(),
            owner: client,
            task: 0,
            status: Status::Unknown,
        }
    }

    /// Xface's answer to a message it cannot read: `ERROR`, owner 0, task 0.
    pub fn invalid_message() -> Notification {
        Notification {
            name: "ERROR".into(),
            owner: 0,
            task: 0,
            status: Status::Error,
        }
    }

    /// The notification as Xface's player writes it, with two NULs.
    pub fn to_wire(&self) -> Vec<u8> {
        let mut bytes = format!(
            "<notify name=\"{}\" ownerId=\"{}\" taskId=\"{}\" status=\"{}\"/>",
            escape(&self.name),
            self.owner,
            self.task,
            self.status as u8
        )
        .into_bytes();
        bytes.extend_from_slice(&[0, 0]);
        bytes
    }

    /// Reads a notification message (without its NULs).
    pub fn parse(text: &str) -> Result<Notification, MessageError> {
        let document = message_document(text)?;
        let root = root_named(&document, "notify")?;
        let status_text = root.attribute("status").unwrap_or("0").trim();
        let status = status_text
            .parse()
            .ok()
            .and_then(Status::from_number)
            .ok_or_else(|| MessageError::Status {
                attribute: "status",
                found: status_text.to_owned(),
            })?;
        Ok(Notification {
            name: root.attribute("name").unwrap_or("").to_owned(),
            owner: number(&root, "ownerId")?,
            task: number(&root, "taskId")?,
            status,
        })
    }
}

impl fmt::Display for Notification {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} task {} (owner {}): {}",
            self.name, self.task, self.owner, self.status
        )
    }
}

/// A frame read from a byte stream.
#[derive(Debug, PartialEq)]
pub enum Frame {
    /// A message's text (lossily decoded UTF-8).
    Message(String),
    /// A message longer than the limit, dropped up to its NUL.
    TooLong(usize),
}

/// Splits a byte stream into messages, each ended by a NUL or by the end of its top-level
/// element, with a size limit. Linear in the bytes pushed, however they are split: each byte
/// is scanned once.
#[derive(Debug)]
pub struct Framer {
    buffer: Vec<u8>,
    /// Where the bytes not yet taken begin.
    start: usize,
    /// Bytes before this (from `start`) were scanned and end no message.
    scanned: usize,
    /// Where the scan stands in the current message's markup.
    markup: MarkupScan,
    limit: usize,
    /// Bytes of an over-long message are being dropped up to its end.
    skipping: bool,
}

impl Framer {
    /// A framer refusing messages over `limit` bytes.
    pub fn new(limit: usize) -> Framer {
        Framer {
            buffer: Vec::new(),
            start: 0,
            scanned: 0,
            markup: MarkupScan::default(),
            limit,
            skipping: false,
        }
    }

    /// Adds bytes read from the stream.
    pub fn push(&mut self, bytes: &[u8]) {
        // Taken bytes are dropped once they are half the buffer: amortised linear.
        if self.start > 0 && self.start * 2 >= self.buffer.len() {
            self.buffer.drain(..self.start);
            self.scanned -= self.start;
            self.start = 0;
        }
        self.buffer.extend_from_slice(bytes);
    }

    /// The next complete message, skipping empty and blank frames.
    pub fn next_frame(&mut self) -> Option<Frame> {
        loop {
            let Some((end, next)) = self.find_end() else {
                let pending = self.buffer.len() - self.start;
                if pending > self.limit {
                    self.buffer.clear();
                    (self.start, self.scanned) = (0, 0);
                    let first = !self.skipping;
                    self.skipping = true;
                    return first.then_some(Frame::TooLong(pending));
                }
                return None;
            };
            let body = self.start..end;
            (self.start, self.scanned) = (next, next);
            self.markup = MarkupScan::default();
            if std::mem::take(&mut self.skipping) {
                continue;
            }
            if body.len() > self.limit {
                return Some(Frame::TooLong(body.len()));
            }
            let text = String::from_utf8_lossy(&self.buffer[body]);
            if !text.trim().is_empty() {
                return Some(Frame::Message(text.into_owned()));
            }
        }
    }

    /// Where the current message ends (exclusive) and the next begins, scanning only bytes not
    /// scanned before.
    fn find_end(&mut self) -> Option<(usize, usize)> {
        for at in self.scanned..self.buffer.len() {
            let byte = self.buffer[at];
            if byte == 0 {
                return Some((at, at + 1));
            }
            if self.markup.feed(byte) {
                // A NUL right after the element ends the same message.
                let next = if self.buffer.get(at + 1) == Some(&0) {
                    at + 2
                } else {
                    at + 1
                };
                return Some((at + 1, next));
            }
        }
        self.scanned = self.buffer.len();
        None
    }

    /// Takes up to `count` raw bytes already buffered (an upload's payload).
    pub fn take_raw(&mut self, count: usize) -> Vec<u8> {
        let count = count.min(self.buffered());
        let taken = self.buffer[self.start..self.start + count].to_vec();
        self.start += count;
        self.scanned = self.scanned.max(self.start);
        taken
    }

    /// Bytes buffered and not yet taken.
    pub(crate) fn buffered(&self) -> usize {
        self.buffer.len() - self.start
    }
}

/// An incremental scan of XML markup that tells where the top-level element ends: tags with
/// quoted attributes (a `>` in quotes ends nothing), self-closing tags, end tags, comments,
/// CDATA sections, processing instructions and declarations. Not a validator: the message's
/// parser says what is wrong with it.
#[derive(Clone, Copy, Debug, Default)]
struct MarkupScan {
    /// Elements open.
    depth: usize,
    state: ScanState,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
enum ScanState {
    /// Between tags.
    #[default]
    Text,
    /// Just after `<`.
    Open,
    /// In a start tag; `last` is the byte before, to tell `/>`.
    StartTag { quote: Option<u8>, last: u8 },
    /// In an end tag.
    EndTag,
    /// Just after `<!`.
    Bang,
    /// After `<!-`.
    BangDash,
    /// In a comment, with the count of `-` just seen.
    Comment { dashes: u8 },
    /// In a CDATA section, with the count of `]` just seen.
    CData { brackets: u8 },
    /// In a processing instruction; `question` when `?` was just seen.
    Instruction { question: bool },
    /// In a declaration (`<!DOCTYPE …>`).
    Declaration { quote: Option<u8> },
}

impl MarkupScan {
    /// Scans one byte; true when it ends the top-level element.
    fn feed(&mut self, byte: u8) -> bool {
        use ScanState::*;
        self.state = match (self.state, byte) {
            (Text, b'<') => Open,
            (Text, _) => Text,
            (Open, b'/') => EndTag,
            (Open, b'!') => Bang,
            (Open, b'?') => Instruction { question: false },
            (Open, _) => {
                self.state = StartTag {
                    quote: None,
                    last: b'<',
                };
                return self.feed(byte);
            }
            (StartTag { quote: None, last }, b'>') => {
                self.state = Text;
                if last != b'/' {
                    self.depth += 1;
                    return false;
                }
                return self.depth == 0;
            }
            (StartTag { quote: None, .. }, b'"' | b'\'') => StartTag {
                quote: Some(byte),
                last: byte,
            },
            (StartTag { quote: Some(q), .. }, _) if q == byte => StartTag {
                quote: None,
                last: byte,
            },
            (StartTag { quote, .. }, _) => StartTag { quote, last: byte },
            (EndTag, b'>') => {
                self.state = Text;
                self.depth = self.depth.saturating_sub(1);
                return self.depth == 0;
            }
            (EndTag, _) => EndTag,
            (Bang, b'-') => BangDash,
            (BangDash, b'-') => Comment { dashes: 0 },
            (Bang, b'[') => CData { brackets: 0 },
            (Bang | BangDash, b'>') => Text,
            (Bang | BangDash, _) => Declaration { quote: None },
            (Comment { dashes }, b'>') if dashes >= 2 => Text,
            (Comment { dashes }, b'-') => Comment {
                dashes: dashes.saturating_add(1),
            },
            (Comment { .. }, _) => Comment { dashes: 0 },
            (CData { brackets }, b'>') if brackets >= 2 => Text,
            (CData { brackets }, b']') => CData {
                brackets: brackets.saturating_add(1),
            },
            (CData { .. }, _) => CData { brackets: 0 },
            (Instruction { question: true }, b'>') => Text,
            (Instruction { .. }, _) => Instruction {
                question: byte == b'?',
            },
            (Declaration { quote: None }, b'>') => Text,
            (Declaration { quote: None }, b'"' | b'\'') => Declaration { quote: Some(byte) },
            (Declaration { quote: Some(q) }, _) if q == byte => Declaration { quote: None },
            (Declaration { quote }, _) => Declaration { quote },
        };
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_task_round_trips_through_its_wire_form() {
        let task = Task::new(
            TaskName::UploadWav,
            1,
            1_000_002,
            vec!["speech.wav".into(), "137364".into()],
        );
        let wire = task.to_wire();
        assert_eq!(
            wire,
            b"<task name=\"UPLOAD_WAV\" ownerId=\"1\" taskId=\"1000002\">\n<param>speech.wav</param>\n<param>137364</param>\n</task>\0"
        );
        let text = std::str::from_utf8(&wire[..wire.len() - 1]).unwrap();
        assert_eq!(Task::parse(text).unwrap(), task);
    }

    #[test]
    fn text_params_are_escaped_and_markup_is_carried_as_markup() {
        let script =
            "<par system-language=\"english\"><speech id=\"a\">Hi &amp; bye</speech></par>";
        let task = Task::new(
            TaskName::UploadScript,
            2,
            7,
            vec![script.into(), "SMIL-Agent".into(), "a < b & c".into()],
        );
        let wire = task.to_wire();
        let text = String::from_utf8(wire[..wire.len() - 1].to_vec()).unwrap();
        assert!(text.contains("<param>a &lt; b &amp; c</param>"), "{text}");
        let back = Task::parse(&text).unwrap();
        assert_eq!(back.params, task.params);
    }

    #[test]
    fn notifications_end_in_two_nuls_and_parse_back() {
        let n = Notification::connection_ok(3);
        assert_eq!(
            n.to_wire(),
            b"<notify name=\"CONNECTION_OK\" ownerId=\"3\" taskId=\"0\" status=\"0\"/>\0\0"
        );
        let e = Notification::invalid_message().to_wire();
        assert_eq!(
            e,
            b"<notify name=\"ERROR\" ownerId=\"0\" taskId=\"0\" status=\"7\"/>\0\0"
        );
        let text = std::str::from_utf8(&e[..e.len() - 2]).unwrap();
        assert_eq!(
            Notification::parse(text).unwrap(),
            Notification::invalid_message()
        );
    }

    #[test]
    fn bad_messages_say_what_is_wrong() {
        assert_eq!(
            Task::parse("<task name=\"DANCE\" ownerId=\"1\" taskId=\"2\"/>"),
            Err(MessageError::UnknownTask("DANCE".into()))
        );
        assert_eq!(
            Task::parse("<notify name=\"RESUME_PLAYBACK\"/>"),
            Err(MessageError::Element {
                expected: "task",
                found: "notify".into()
            })
        );
        assert_eq!(
            Task::parse("<task name=\"RESUME_PLAYBACK\" ownerId=\"x\" taskId=\"2\"/>"),
            Err(MessageError::Number {
                attribute: "ownerId",
                found: "x".into()
            })
        );
        assert!(matches!(Task::parse("<task"), Err(MessageError::Xml(_))));
        assert_eq!(Task::parse("<task name=\"KILL_APP\"/>").unwrap().owner, 0);
    }

    #[test]
    fn the_framer_splits_joins_and_skips_empty_frames() {
        let mut framer = Framer::new(1000);
        framer.push(b"<a/>\0\0\r\n<b");
        assert_eq!(framer.next_frame(), Some(Frame::Message("<a/>".into())));
        assert_eq!(framer.next_frame(), None);
        framer.push(b"/>\0<c/>\0");
        assert_eq!(framer.next_frame(), Some(Frame::Message("\r\n<b/>".into())));
        assert_eq!(framer.next_frame(), Some(Frame::Message("<c/>".into())));
        assert_eq!(framer.next_frame(), None);
    }

    #[test]
    fn an_over_long_message_is_reported_once_and_dropped_to_its_nul() {
        let mut framer = Framer::new(8);
        framer.push(b"0123456789");
        assert_eq!(framer.next_frame(), Some(Frame::TooLong(10)));
        framer.push(b"more bytes");
        assert_eq!(framer.next_frame(), None);
        framer.push(b"end\0<ok/>\0");
        assert_eq!(framer.next_frame(), Some(Frame::Message("<ok/>".into())));
    }

    #[test]
    fn raw_payload_bytes_come_from_the_buffer_first() {
        let mut framer = Framer::new(100);
        framer.push(b"<t/>\0RIFF1234");
        assert_eq!(framer.next_frame(), Some(Frame::Message("<t/>".into())));
        assert_eq!(framer.take_raw(4), b"RIFF");
        assert_eq!(framer.buffered(), 4);
        assert_eq!(framer.take_raw(10), b"1234");
    }

    #[test]
    fn messages_without_nuls_end_where_their_top_level_element_ends() {
        let mut framer = Framer::new(1000);
        framer.push(b"<task name=\"A\"><param>x</param></task><task name=\"B\" s=\"0\"/>");
        assert_eq!(
            framer.next_frame(),
            Some(Frame::Message(
                "<task name=\"A\"><param>x</param></task>".into()
            ))
        );
        assert_eq!(
            framer.next_frame(),
            Some(Frame::Message("<task name=\"B\" s=\"0\"/>".into()))
        );
        // Split anywhere, with markup, quotes, comments, CDATA and a declaration inside.
        let message: &[u8] = b"<?xml version=\"1.0\"?><!-- a > b --><task a=\"x>y/\" b='/>'>\
            <param><smil><par><x/></par></smil></param><![CDATA[</task>]]></task>";
        for split in 0..message.len() {
            framer.push(&message[..split]);
            assert_eq!(framer.next_frame(), None, "split at {split}");
            framer.push(&message[split..]);
            let expected = String::from_utf8_lossy(message).into_owned();
            assert_eq!(framer.next_frame(), Some(Frame::Message(expected)));
        }
        // A NUL still ends a message wherever it comes, and a stray end tag ends one too.
        framer.push(b"<task><param>cut\0</task>");
        assert_eq!(
            framer.next_frame(),
            Some(Frame::Message("<task><param>cut".into()))
        );
        assert_eq!(framer.next_frame(), Some(Frame::Message("</task>".into())));
    }

    #[test]
    fn an_unterminated_over_long_message_is_dropped_to_its_element_end() {
        let mut framer = Framer::new(16);
        framer.push(b"<task><param>0123456789abcdef");
        assert_eq!(framer.next_frame(), Some(Frame::TooLong(29)));
        framer.push(b"more</param></task><ok/>");
        assert_eq!(framer.next_frame(), Some(Frame::Message("<ok/>".into())));
    }
}
