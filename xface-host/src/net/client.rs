//! A client of Xface's TCP/XML protocol: what `xface client` runs, for an `xface serve` or an
//! original XfacePlayer.
//!
//! - [`Connection`]: one socket; [`Connection::run`] sends a task and follows its
//!   notifications to its end.
//! - [`Session`]: tasks sent as they come (e.g. typed), notifications followed on a thread of
//!   their own.
//! - [`Pipeline`]: external tools and the tasks that carry what they write, from a RON file.
//!
//! Tasks are numbered as Xface's client numbers them: `count + 1000000 × owner`.

use std::collections::HashSet;
use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use serde::Deserialize;

use super::protocol::{Frame, Framer, MessageError, Notification, Status, Task, TaskName};

/// The longest notification accepted from a player.
const MAX_NOTIFICATION: usize = 16 * 1024 * 1024;

/// Why talking to a player failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClientError {
    /// No connection could be made.
    #[error("cannot connect to {address} (is `xface serve` running there?): {reason}")]
    Connect {
        /// `host:port`.
        address: String,
        /// Why.
        reason: String,
    },
    /// The player greeted with something else than `CONNECTION_OK`.
    #[error("the player refused the connection ({0})")]
    Refused(Notification),
    /// The player closed the connection.
    #[error("the player closed the connection{0}")]
    Closed(&'static str),
    /// Nothing came within the timeout.
    #[error("no notification within the timeout")]
    Timeout,
    /// Reading from or writing to the socket failed.
    #[error("talking to the player: {0}")]
    Io(String),
    /// The player sent something that is not a notification.
    #[error("the player sent `{text}`: {source}")]
    BadNotification {
        /// What it sent.
        text: String,
        /// Why it is not a notification.
        source: MessageError,
    },
    /// The player sent a message over the limit.
    #[error("the player sent a message of {0} bytes")]
    TooLong(usize),
    /// A file to send could not be read.
    #[error("cannot read {}: {reason}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A task name that is not in the protocol.
    #[error("unknown task `{0}`; the tasks are {tasks}", tasks = all_tasks())]
    UnknownTask(String),
    /// A pipeline file does not parse.
    #[error("{file}:{line}:{column}: {message}")]
    PipelineSyntax {
        /// The file.
        file: String,
        /// Line, from 1.
        line: usize,
        /// Column, from 1.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A pipeline step failed.
    #[error("{at}: {reason}")]
    Step {
        /// The file and step.
        at: String,
        /// Why.
        reason: String,
    },
}

fn all_tasks() -> String {
    TaskName::all()
        .map(TaskName::as_str)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The task of a protocol name, e.g. `RESUME_PLAYBACK`.
pub fn task_name(name: &str) -> Result<TaskName, ClientError> {
    TaskName::parse(name).ok_or_else(|| ClientError::UnknownTask(name.to_owned()))
}

/// A task to send: its name, params and, for `UPLOAD_WAV`, the raw bytes that follow it.
#[derive(Clone, Debug, PartialEq)]
pub struct Outgoing {
    /// The task.
    pub name: TaskName,
    /// Its params, in order.
    pub params: Vec<String>,
    /// Bytes sent right after the task (`UPLOAD_WAV`'s WAV).
    pub payload: Option<Vec<u8>>,
}

impl Outgoing {
    /// A task with params only.
    pub fn plain(name: TaskName, params: Vec<String>) -> Outgoing {
        Outgoing {
            name,
            params,
            payload: None,
        }
    }

    /// An upload of a file: `UPLOAD_WAV` sends `[name, size]` (the name is `extra`'s first, or
    /// the file's) and the bytes after the task; the other uploads send the file's text first,
    /// then `extra`.
    pub fn upload(name: TaskName, file: &Path, extra: &[String]) -> Result<Outgoing, ClientError> {
        let read_error = |reason: String| ClientError::Read {
            path: file.to_owned(),
            reason,
        };
        let bytes = crate::files::read_input(file).map_err(|e| read_error(e.to_string()))?;
        if name == TaskName::UploadWav {
            let save_as = extra.first().cloned().unwrap_or_else(|| file_name(file));
            return Ok(Outgoing {
                name,
                params: vec![save_as, bytes.len().to_string()],
                payload: Some(bytes),
            });
        }
        let text = String::from_utf8(bytes).map_err(|_| read_error("not UTF-8 text".into()))?;
        let mut params = vec![text];
        params.extend_from_slice(extra);
        Ok(Outgoing::plain(name, params))
    }
}

/// A file's name, as an upload is saved by default.
pub fn file_name(file: &Path) -> String {
    file.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

/// A connection to a player: its socket, the id it gave us, the tasks sent.
pub struct Connection {
    stream: TcpStream,
    framer: Framer,
    owner: u64,
    sent: u64,
}

impl Connection {
    /// Connects and reads the greeting (`CONNECTION_OK` with our owner id), which it returns.
    /// `timeout`: how long to wait for any notification (`None`: for ever).
    pub fn open(
        host: &str,
        port: u16,
        timeout: Option<Duration>,
    ) -> Result<(Connection, Notification), ClientError> {
        let connect_error = |e: std::io::Error| ClientError::Connect {
            address: format!("{host}:{port}"),
            reason: e.to_string(),
        };
        let stream = TcpStream::connect((host, port)).map_err(connect_error)?;
        stream.set_read_timeout(timeout).map_err(connect_error)?;
        // Tasks are small messages each awaited: unbatched, they go at once.
        stream.set_nodelay(true).map_err(connect_error)?;
        let mut connection = Connection {
            stream,
            framer: Framer::new(MAX_NOTIFICATION),
            owner: 0,
            sent: 0,
        };
        let greeting = connection.next_notification()?;
        if greeting.name != "CONNECTION_OK" {
            return Err(ClientError::Refused(greeting));
        }
        connection.owner = greeting.owner;
        Ok((connection, greeting))
    }

    /// The owner id the player gave us.
    pub fn owner(&self) -> u64 {
        self.owner
    }

    /// Sends a task (and its payload); returns it as sent.
    pub fn send(&mut self, outgoing: &Outgoing) -> Result<Task, ClientError> {
        self.sent += 1;
        let task = Task::new(
            outgoing.name,
            self.owner,
            self.sent + 1_000_000 * self.owner,
            outgoing.params.clone(),
        );
        self.stream
            .write_all(&task.to_wire())
            .map_err(|_| ClientError::Closed(""))?;
        if let Some(payload) = &outgoing.payload {
            // Xface's client waits 100 ms before the bytes; the reader here needs no pause.
            self.stream
                .write_all(payload)
                .map_err(|_| ClientError::Closed(" during the upload"))?;
        }
        Ok(task)
    }

    /// The next notification, waiting for it.
    pub fn next_notification(&mut self) -> Result<Notification, ClientError> {
        let mut buffer = [0u8; 4096];
        loop {
            match self.framer.next_frame() {
                Some(Frame::Message(text)) => {
                    return Notification::parse(&text)
                        .map_err(|source| ClientError::BadNotification { text, source });
                }
                Some(Frame::TooLong(n)) => return Err(ClientError::TooLong(n)),
                None => {}
            }
            match self.stream.read(&mut buffer) {
                Ok(0) => return Err(ClientError::Closed("")),
                Ok(n) => self.framer.push(&buffer[..n]),
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    return Err(ClientError::Timeout);
                }
                Err(e) => return Err(ClientError::Io(e.to_string())),
            }
        }
    }

    /// Sends a task and follows its notifications (each given to `seen`) until its last;
    /// returns whether it finished (not `Error`, not refused).
    pub fn run(
        &mut self,
        outgoing: &Outgoing,
        seen: &mut dyn FnMut(&Notification),
    ) -> Result<bool, ClientError> {
        let task = self.send(outgoing)?;
        loop {
            let notification = self.next_notification()?;
            seen(&notification);
            let ours = notification.task == task.id;
            let rejected = notification.name == "ERROR" && notification.task == 0;
            if rejected || (ours && notification.status.is_final()) {
                return Ok(ours && notification.status == Status::Finished);
            }
        }
    }
}

/// Tasks sent as they come, their notifications followed on a thread of their own.
pub struct Session {
    connection: Connection,
    open: Arc<Mutex<HashSet<u64>>>,
    failed: Arc<AtomicBool>,
    follower: JoinHandle<()>,
}

impl Session {
    /// Starts following `connection`'s notifications, each given to `seen` (on the
    /// follower's thread).
    pub fn start(
        mut connection: Connection,
        mut seen: impl FnMut(&Notification) + Send + 'static,
    ) -> Result<Session, ClientError> {
        let open: Arc<Mutex<HashSet<u64>>> = Arc::default();
        let failed = Arc::new(AtomicBool::new(false));
        let mut reader = Connection {
            stream: connection
                .stream
                .try_clone()
                .map_err(|e| ClientError::Io(e.to_string()))?,
            framer: std::mem::replace(&mut connection.framer, Framer::new(0)),
            owner: connection.owner,
            sent: 0,
        };
        let follower = {
            let (open, failed) = (open.clone(), failed.clone());
            std::thread::spawn(move || {
                while let Ok(n) = reader.next_notification() {
                    seen(&n);
                    if n.status == Status::Error {
                        failed.store(true, Ordering::SeqCst);
                    }
                    if n.status.is_final() {
                        open.lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .remove(&n.task);
                    }
                }
            })
        };
        Ok(Session {
            connection,
            open,
            failed,
            follower,
        })
    }

    /// Sends a task.
    pub fn send(&mut self, outgoing: &Outgoing) -> Result<Task, ClientError> {
        let task = self.connection.send(outgoing)?;
        self.open
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .insert(task.id);
        Ok(task)
    }

    /// Waits for every task sent to end (or the player to close); returns whether none
    /// failed.
    pub fn finish(self) -> bool {
        let waiting = || {
            !self
                .open
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .is_empty()
        };
        while waiting() && !self.follower.is_finished() {
            std::thread::sleep(Duration::from_millis(50));
        }
        !self.failed.load(Ordering::SeqCst)
    }
}

/// Splits a line into words; `"…"` keeps spaces.
pub fn split_words(line: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut word = String::new();
    let mut quoted = false;
    let mut any = false;
    for c in line.chars() {
        match c {
            '"' => {
                quoted = !quoted;
                any = true;
            }
            c if c.is_whitespace() && !quoted => {
                if any {
                    words.push(std::mem::take(&mut word));
                    any = false;
                }
            }
            c => {
                word.push(c);
                any = true;
            }
        }
    }
    if any {
        words.push(word);
    }
    words
}

/// A pipeline file: external tools and the tasks that carry what they write to the player,
/// as XfaceClient chained them "without any hard coding".
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct Pipeline {
    /// What it does, said before it runs.
    #[serde(default)]
    pub description: String,
    /// Its steps, in order.
    pub steps: Vec<Step>,
}

/// One step of a pipeline. Strings may hold `{text}` (the text given), `{work}` (a scratch
/// folder for the run) and `{xface}` (the `xface` program).
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub enum Step {
    /// Runs a program (no shell); `stdin` is written to its standard input.
    Run {
        /// The program.
        program: String,
        /// Its arguments.
        #[serde(default)]
        args: Vec<String>,
        /// What it reads on standard input.
        #[serde(default)]
        stdin: Option<String>,
    },
    /// Sends a file by an `UPLOAD_*` task (`UPLOAD_WAV` sends its bytes; the others its text,
    /// then `params`).
    Upload {
        /// The task.
        task: String,
        /// The file.
        file: String,
        /// More params.
        #[serde(default)]
        params: Vec<String>,
    },
    /// Sends a task with these params.
    Task {
        /// The task.
        name: String,
        /// Its params.
        #[serde(default)]
        params: Vec<String>,
    },
}

/// What a running pipeline tells its caller.
#[derive(Clone, Debug, PartialEq)]
pub enum PipelineEvent {
    /// The pipeline's description, before it starts.
    Description(String),
    /// A program is about to run, with its arguments.
    Running(String),
    /// A notification from the player.
    Notified(Notification),
    /// The player answered `Error` at this step; the pipeline stops.
    Stopped(String),
}

impl Pipeline {
    /// Reads a pipeline file.
    pub fn read(path: &Path) -> Result<Pipeline, ClientError> {
        let source = crate::files::read_input_text(path).map_err(|e| ClientError::Read {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
        Pipeline::parse(&source, &path.display().to_string())
    }

    /// Parses a pipeline's text (`file` names it in messages).
    pub fn parse(source: &str, file: &str) -> Result<Pipeline, ClientError> {
        ron::from_str(source).map_err(|e| ClientError::PipelineSyntax {
            file: file.to_owned(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })
    }

    /// Runs the steps over `connection`, with `{text}` as `text` and `{xface}` as `xface`;
    /// `file` names the pipeline in messages. Returns whether every task finished.
    pub fn run(
        &self,
        connection: &mut Connection,
        file: &str,
        text: &str,
        xface: &Path,
        report: &mut dyn FnMut(PipelineEvent),
    ) -> Result<bool, ClientError> {
        let work = tempfile::Builder::new()
            .prefix("xface-pipeline-")
            .tempdir()
            .map_err(|e| ClientError::Io(format!("a scratch folder: {e}")))?;
        let fill = |s: &str| {
            s.replace("{text}", text)
                .replace("{work}", &work.path().display().to_string())
                .replace("{xface}", &xface.display().to_string())
        };
        if !self.description.is_empty() {
            report(PipelineEvent::Description(self.description.clone()));
        }
        for (index, step) in self.steps.iter().enumerate() {
            let at = format!("{file} step {}", index + 1);
            let failed = |e: ClientError| ClientError::Step {
                at: at.clone(),
                reason: e.to_string(),
            };
            let outgoing = match step {
                Step::Run {
                    program,
                    args,
                    stdin,
                } => {
                    let args: Vec<String> = args.iter().map(|a| fill(a)).collect();
                    let program = fill(program);
                    report(PipelineEvent::Running(
                        [program.as_str(), &args.join(" ")].join(" "),
                    ));
                    run_tool(&program, &args, stdin.as_deref().map(fill)).map_err(|reason| {
                        ClientError::Step {
                            at: at.clone(),
                            reason,
                        }
                    })?;
                    continue;
                }
                Step::Upload { task, file, params } => {
                    let name = task_name(task).map_err(failed)?;
                    let params: Vec<String> = params.iter().map(|p| fill(p)).collect();
                    Outgoing::upload(name, Path::new(&fill(file)), &params).map_err(failed)?
                }
                Step::Task { name, params } => Outgoing::plain(
                    task_name(name).map_err(failed)?,
                    params.iter().map(|p| fill(p)).collect(),
                ),
            };
            let finished = connection.run(&outgoing, &mut |n| {
                report(PipelineEvent::Notified(n.clone()));
            })?;
            if !finished {
                report(PipelineEvent::Stopped(at));
                return Ok(false);
            }
        }
        Ok(true)
    }
}

/// Runs a program to its end; the error says why it did not succeed.
fn run_tool(program: &str, args: &[String], stdin: Option<String>) -> Result<(), String> {
    let mut child = std::process::Command::new(program)
        .args(args)
        .stdin(if stdin.is_some() {
            std::process::Stdio::piped()
        } else {
            std::process::Stdio::null()
        })
        .spawn()
        .map_err(|e| format!("cannot run `{program}`: {e}"))?;
    if let (Some(text), Some(mut input)) = (stdin, child.stdin.take()) {
        input
            .write_all(text.as_bytes())
            .map_err(|e| format!("`{program}` did not read its input: {e}"))?;
    }
    let status = child
        .wait()
        .map_err(|e| format!("`{program}` did not finish: {e}"))?;
    if !status.success() {
        return Err(format!("`{program}` failed ({status})"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_split_on_spaces_but_not_in_quotes() {
        assert_eq!(
            split_words(r#"say "Hello there."  now"#),
            ["say", "Hello there.", "now"]
        );
        assert_eq!(split_words(r#"task X """#), ["task", "X", ""]);
        assert!(split_words("   ").is_empty());
    }

    #[test]
    fn an_unknown_task_lists_the_known_ones() {
        let err = task_name("DANCE").unwrap_err().to_string();
        assert!(
            err.starts_with("unknown task `DANCE`; the tasks are RESUME_PLAYBACK, "),
            "{err}"
        );
    }

    #[test]
    fn a_wav_upload_carries_its_bytes_after_the_task() {
        let dir = tempfile::tempdir().unwrap();
        let wav = dir.path().join("speech.wav");
        std::fs::write(&wav, b"RIFF....").unwrap();
        let upload = Outgoing::upload(TaskName::UploadWav, &wav, &[]).unwrap();
        assert_eq!(upload.params, ["speech.wav", "8"]);
        assert_eq!(upload.payload.as_deref(), Some(&b"RIFF...."[..]));
        let fap = dir.path().join("joy.fap");
        std::fs::write(&fap, "2.1 joy 25 1\n").unwrap();
        let upload = Outgoing::upload(TaskName::UploadFap, &fap, &["x".into()]).unwrap();
        assert_eq!(upload.params, ["2.1 joy 25 1\n", "x"]);
        assert_eq!(upload.payload, None);
    }
}
