//! One client's socket: its reader and writer threads.

use std::io::{ErrorKind, Read, Write};
use std::net::{Shutdown, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{self, Sender, SyncSender};
use std::time::{Duration, Instant};

use super::player::Request;
use super::{ServerEvent, Settings};
use crate::files::write_atomic;
use crate::limits::{MAX_NULS_BEFORE_PAYLOAD, MIN_UPLOAD_BYTES_PER_SECOND};
use crate::net::confine::upload_path;
use crate::net::protocol::{Frame, Framer, Notification, Status, Task, TaskName};

/// How long a read waits before the idle clock ticks.
const TICK: Duration = Duration::from_secs(1);
/// How long a write to a client may block before the client is dropped.
const WRITE_TIMEOUT: Duration = Duration::from_secs(10);

/// Where a client's notifications go: its writer thread.
pub(crate) type Outbox = SyncSender<Vec<u8>>;

/// Notifications waiting for a client; one that reads none of them gets no more.
const OUTBOX_CAPACITY: usize = 1024;

/// Sends a notification; a client gone already, or that reads nothing, is not an error.
pub(crate) fn notify(outbox: &Outbox, notification: &Notification) {
    let _ = outbox.try_send(notification.to_wire());
}

/// Takes a new connection: refuses it when too many clients are connected, else greets it
/// and starts its threads.
pub(crate) fn accept(stream: TcpStream, settings: Arc<Settings>, to_player: Sender<Request>) {
    let peer = stream
        .peer_addr()
        .map_or_else(|_| "?".into(), |a| a.to_string());
    let max_clients = settings.config.max_clients.max(1);
    if settings.connected.fetch_add(1, Ordering::SeqCst) >= max_clients {
        settings.connected.fetch_sub(1, Ordering::SeqCst);
        settings
            .events
            .send(ServerEvent::Refused { peer, max_clients });
        let mut stream = stream;
        let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
        let _ = stream.write_all(&Notification::invalid_message().to_wire());
        let _ = stream.shutdown(Shutdown::Both);
        return;
    }
    // Notifications are small and a client waits on each: Nagle's algorithm would hold one
    // back until the client's delayed ACK, 40 ms on Linux, for every task.
    let _ = stream.set_nodelay(true);
    let client = settings.next_client();
    let events = settings.events.clone();
    settings.events.send(ServerEvent::Connected {
        client,
        peer: peer.clone(),
    });
    let spawned = std::thread::Builder::new()
        .name(format!("client-{client}"))
        .spawn(move || {
            let reason = serve(stream, client, &settings, &to_player)
                .err()
                .map(|e| format!("({peer}): {e}"));
            let _ = to_player.send(Request::Gone { client });
            settings.connected.fetch_sub(1, Ordering::SeqCst);
            settings
                .events
                .send(ServerEvent::Disconnected { client, reason });
        });
    if let Err(e) = spawned {
        events.send(ServerEvent::Notice(format!(
            "cannot start a thread for client {client}: {e}"
        )));
    }
}

/// Closes the socket once what was sent before has been written.
pub(crate) fn close(outbox: &Outbox) {
    let _ = outbox.try_send(Vec::new());
}

/// Starts the writer thread of a socket; an empty message closes it.
fn writer(mut stream: TcpStream) -> Outbox {
    let (outbox, messages) = mpsc::sync_channel::<Vec<u8>>(OUTBOX_CAPACITY);
    let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
    std::thread::spawn(move || {
        for message in messages {
            if message.is_empty() || stream.write_all(&message).is_err() {
                let _ = stream.shutdown(Shutdown::Both);
                break;
            }
        }
    });
    outbox
}

/// A client's reader: runs until the client leaves, idles too long or breaks the protocol.
fn serve(
    mut stream: TcpStream,
    client: u64,
    settings: &Settings,
    to_player: &Sender<Request>,
) -> std::io::Result<()> {
    let outbox = writer(stream.try_clone()?);
    let pending = Arc::new(AtomicUsize::new(0));
    notify(&outbox, &Notification::connection_ok(client));
    let _ = to_player.send(Request::Connect {
        client,
        outbox: outbox.clone(),
        pending: pending.clone(),
    });
    stream.set_read_timeout(Some(TICK))?;
    let max_message = settings.config.max_message.max(1);
    let idle_timeout = settings.config.idle_timeout.max(TICK);
    let deadline = settings.config.message_deadline.max(TICK);
    let mut framer = Framer::new(max_message);
    let mut buffer = vec![0u8; 64 * 1024];
    let mut idle_since = Instant::now();
    // When the message being received began: it must end within the deadline, so a client
    // that trickles bytes cannot hold its slot.
    let mut message_since: Option<Instant> = None;
    loop {
        if message_since.is_some_and(|since| since.elapsed() > deadline) {
            notify(&outbox, &Notification::invalid_message());
            close(&outbox);
            return Err(std::io::Error::other(format!(
                "a message not finished within {} s; closed",
                deadline.as_secs()
            )));
        }
        match stream.read(&mut buffer) {
            Ok(0) => return Ok(()),
            Ok(n) => {
                framer.push(&buffer[..n]);
                idle_since = Instant::now();
            }
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                if settings.stopping.load(Ordering::SeqCst) {
                    close(&outbox);
                    return Ok(());
                }
                if pending.load(Ordering::SeqCst) > 0 {
                    idle_since = Instant::now();
                } else if idle_since.elapsed() >= idle_timeout {
                    let _ = stream.shutdown(Shutdown::Both);
                    return Err(std::io::Error::other("idle too long; closed"));
                }
                continue;
            }
            Err(e) => return Err(e),
        }
        let reader = Reader {
            client,
            settings,
            to_player,
            outbox: &outbox,
            pending: &pending,
        };
        while let Some(frame) = framer.next_frame() {
            match frame {
                Frame::Message(text) => reader.message(&text, &mut framer, &mut stream)?,
                Frame::TooLong(length) => {
                    notify(&outbox, &Notification::invalid_message());
                    close(&outbox);
                    return Err(std::io::Error::other(format!(
                        "a message of over {length} bytes (the limit is {max_message}); closed"
                    )));
                }
            }
        }
        message_since = match (framer.buffered(), message_since) {
            (0, _) => None,
            (_, None) => Some(Instant::now()),
            (_, since) => since,
        };
    }
}

struct Reader<'a> {
    client: u64,
    settings: &'a Settings,
    to_player: &'a Sender<Request>,
    outbox: &'a Outbox,
    pending: &'a Arc<AtomicUsize>,
}

impl Reader<'_> {
    fn message(
        &self,
        text: &str,
        framer: &mut Framer,
        stream: &mut TcpStream,
    ) -> std::io::Result<()> {
        let task = match Task::parse(text) {
            Ok(task) => task,
            Err(e) => {
                self.settings.events.send(ServerEvent::BadMessage {
                    client: self.client,
                    reason: format!("{e} in `{}`", preview(text)),
                });
                notify(self.outbox, &Notification::invalid_message());
                return Ok(());
            }
        };
        let queued = self.pending.load(Ordering::SeqCst);
        let limit = self.settings.config.max_queued_tasks.max(1);
        if queued >= limit {
            self.refuse(
                &task,
                format!("{queued} tasks wait already (the limit is {limit})"),
            );
            return Ok(());
        }
        notify(self.outbox, &Notification::of(&task, Status::Queued));
        if task.name == TaskName::UploadWav {
            return self.upload_wav(&task, framer, stream);
        }
        self.pending.fetch_add(1, Ordering::SeqCst);
        let request = Request::Task {
            client: self.client,
            task,
        };
        if let Err(mpsc::SendError(Request::Task { task, .. })) = self.to_player.send(request) {
            self.pending.fetch_sub(1, Ordering::SeqCst);
            self.refuse(&task, "the player has stopped".to_owned());
        }
        Ok(())
    }

    /// Answers a task `Error` without running it.
    fn refuse(&self, task: &Task, why: String) {
        notify(self.outbox, &Notification::of(task, Status::Error));
        self.settings.events.send(ServerEvent::TaskFailed {
            client: self.client,
            task: task.name,
            error: why,
        });
    }

    /// `UPLOAD_WAV name size`: exactly `size` raw bytes follow the task. They are checked to
    /// be a WAV and saved in the upload folder, then `Finished` and the WAV is loaded.
    fn upload_wav(
        &self,
        task: &Task,
        framer: &mut Framer,
        stream: &mut TcpStream,
    ) -> std::io::Result<()> {
        let fail = |why: String| {
            self.settings.events.send(ServerEvent::TaskFailed {
                client: self.client,
                task: TaskName::UploadWav,
                error: why,
            });
            notify(self.outbox, &Notification::of(task, Status::Error));
        };
        let max_upload = self.settings.config.max_upload;
        if let Err(e) = upload_path(&self.settings.uploads, task.param(0).trim()) {
            fail(e.to_string());
            return Ok(());
        }
        let size = match task.param(1).trim().parse::<u64>() {
            Ok(size) if size <= max_upload => size as usize,
            Ok(size) => {
                fail(format!("{size} bytes is over the limit of {max_upload}"));
                close(self.outbox);
                return Err(std::io::Error::other("an upload over the limit; closed"));
            }
            Err(_) => {
                fail(format!(
                    "the size must be a whole number of bytes, found `{}`",
                    task.param(1)
                ));
                return Ok(());
            }
        };
        let path = match self
            .settings
            .client_upload(self.client, task.param(0).trim(), size as u64)
        {
            Ok(path) => path,
            Err(why) => {
                fail(why);
                close(self.outbox);
                return Err(std::io::Error::other("an upload over the quota; closed"));
            }
        };
        let patience = self.settings.config.idle_timeout.max(TICK);
        let deadline =
            payload_deadline(Instant::now(), self.settings.config.message_deadline, size);
        let bytes = match read_payload(framer, stream, size, patience, deadline) {
            Ok(bytes) => bytes,
            Err(e) => {
                fail(format!("got fewer than the {size} bytes announced ({e})"));
                close(self.outbox);
                return Err(std::io::Error::other("a truncated upload; closed"));
            }
        };
        if let Err(e) = hound::WavReader::new(std::io::Cursor::new(&bytes)) {
            fail(format!("the {size} bytes are not a WAV file: {e}"));
            return Ok(());
        }
        if let Err(e) = write_atomic(&path, &bytes, true) {
            fail(e.to_string());
            return Ok(());
        }
        if task.owner != 0 {
            notify(self.outbox, &Notification::of(task, Status::Finished));
        }
        self.pending.fetch_add(1, Ordering::SeqCst);
        let _ = self.to_player.send(Request::UploadedWav {
            client: self.client,
            path,
        });
        Ok(())
    }
}

/// Reads `size` payload bytes: those buffered after the task first (up to
/// [`MAX_NULS_BEFORE_PAYLOAD`] NULs a client put between the task and a WAV's `RIFF` are
/// skipped), then from the socket; fails when the client closes, sends nothing for `patience`,
/// or has not sent it all by `deadline`.
fn read_payload(
    framer: &mut Framer,
    stream: &mut TcpStream,
    size: usize,
    patience: Duration,
    deadline: Instant,
) -> std::io::Result<Vec<u8>> {
    let mut bytes = Vec::with_capacity(size.min(1 << 20));
    let mut chunk = vec![0u8; 64 * 1024];
    let mut last_byte = Instant::now();
    let mut nuls = 0;
    while bytes.len() < size {
        if Instant::now() >= deadline {
            return Err(std::io::Error::new(
                ErrorKind::TimedOut,
                format!("{} of {size} bytes came before the deadline", bytes.len()),
            ));
        }
        let mut got = framer.take_raw(size - bytes.len());
        if got.is_empty() {
            match stream.read(&mut chunk[..(size - bytes.len()).min(64 * 1024)]) {
                Ok(0) => return Err(ErrorKind::UnexpectedEof.into()),
                Ok(n) => got = chunk[..n].to_vec(),
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    if last_byte.elapsed() >= patience {
                        return Err(ErrorKind::TimedOut.into());
                    }
                    continue;
                }
                Err(e) => return Err(e),
            }
        }
        last_byte = Instant::now();
        if bytes.is_empty() {
            let start = got.iter().position(|&b| b != 0).unwrap_or(got.len());
            nuls += start;
            if nuls > MAX_NULS_BEFORE_PAYLOAD {
                return Err(std::io::Error::new(
                    ErrorKind::InvalidData,
                    format!("over {MAX_NULS_BEFORE_PAYLOAD} NULs before the payload"),
                ));
            }
            got.drain(..start);
        }
        bytes.extend_from_slice(&got);
    }
    Ok(bytes)
}

/// When a payload of `size` bytes must be whole: the message deadline plus a second per
/// [`MIN_UPLOAD_BYTES_PER_SECOND`].
fn payload_deadline(start: Instant, message_deadline: Duration, size: usize) -> Instant {
    let seconds = size as u64 / MIN_UPLOAD_BYTES_PER_SECOND;
    start + message_deadline + Duration::from_secs(seconds)
}

/// The start of a message, for the log.
fn preview(text: &str) -> String {
    let line: String = text
        .chars()
        .take(80)
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    if text.chars().count() > 80 {
        format!("{line}…")
    } else {
        line
    }
}
