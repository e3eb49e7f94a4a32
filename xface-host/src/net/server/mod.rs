//! The player remote-controlled over Xface's TCP/XML protocol, embeddable: what `xface serve`
//! runs.
//!
//! One thread accepts; each client has a reader thread (framing, parsing, the `Queued` echo,
//! `UPLOAD_WAV`'s raw bytes) and a writer thread (its notifications, in order). One player
//! thread owns the face and runs the tasks: each client's tasks in its own queue, in the order
//! sent, the queues served in turn. A client that misbehaves gets `ERROR` or a closed socket;
//! the others carry on.
//!
//! **API boundary:** [`ServerConfig`] in (plain data), a [`ServerHandle`] out: its address,
//! its [`ServerEvent`]s, and [`ServerHandle::shutdown`]. `KILL_APP` (when allowed) is an event
//! asking the handle's owner to stop; the server never exits the process.
//!
//! ```no_run
//! use xface_host::net::server::{Server, ServerConfig, ServerEvent};
//! use xface_host::plugins::Registry;
//!
//! let config = ServerConfig {
//!     address: "127.0.0.1:0".parse().unwrap(),
//!     ..ServerConfig::default()
//! };
//! let server = Server::spawn(config, Registry::with_builtins()).unwrap();
//! println!("listening on {}", server.local_addr());
//! for event in server.events() {
//!     println!("{event}");
//!     if matches!(event, ServerEvent::KillRequested { .. }) {
//!         break;
//!     }
//! }
//! server.shutdown();
//! ```

mod connection;
mod player;

use std::fmt;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use super::confine::{Confinement, upload_path};
use super::protocol::{DEFAULT_PORT, TaskName};
use crate::face::{FaceLoadError, LoadOptions};
use crate::plugins::Registry;
use crate::render::stage::Stage;
use player::Request;

/// How a server runs: plain data.
#[derive(Clone, Debug)]
pub struct ServerConfig {
    /// Where to listen; port 0 picks a free one ([`ServerHandle::local_addr`] says which). By
    /// default 127.0.0.1:50011, loopback: another address lets other machines drive it.
    pub address: SocketAddr,
    /// The face config; the built-in head when `None`.
    pub face: Option<PathBuf>,
    /// Deformer choices beyond the config (e.g. one deformer for every region).
    pub load: LoadOptions,
    /// Render what plays into this folder: each playback's PNG frames (and its WAV) in a folder
    /// `playback-N`, `RENDER_FRAME`'s PNGs, `SAVE_AVI`'s videos. Without it playback deforms the
    /// face in real time and draws nothing.
    pub output: Option<PathBuf>,
    /// Publish every pose to a [`Stage`] ([`ServerHandle::stage`]) for a window to draw, and
    /// play the audio along.
    pub show: bool,
    /// The folders clients may `LOAD_*` files from; the current folder when empty. The upload
    /// folder is always allowed.
    pub allow: Vec<PathBuf>,
    /// Where uploads are saved; a temporary folder, removed at shutdown, when `None`.
    pub upload_dir: Option<PathBuf>,
    /// Play as fast as the machine can instead of in real time.
    pub fast: bool,
    /// Image size of renders, width × height.
    pub size: (u32, u32),
    /// The longest message accepted, in bytes (a longer one gets `ERROR` and the socket
    /// closed).
    pub max_message: usize,
    /// The largest `UPLOAD_WAV` accepted, in bytes.
    pub max_upload: u64,
    /// A client's socket closes after this long without a byte from it while none of its
    /// tasks is waiting or running.
    pub idle_timeout: Duration,
    /// The most clients connected at once; more are refused with `ERROR`.
    pub max_clients: usize,
    /// Obey `KILL_APP` (as a [`ServerEvent::KillRequested`]); by default it gets `ERROR`, so
    /// one client cannot stop the player for all.
    pub allow_kill: bool,
    /// The most tasks of one client waiting or running; more get `Error`.
    pub max_queued_tasks: usize,
    /// The bytes one client's uploads may take in all.
    pub upload_quota: u64,
    /// The most files one client may upload.
    pub max_upload_files: usize,
    /// How long a message may take to arrive once its first byte has: a client that trickles
    /// bytes is closed after it.
    pub message_deadline: Duration,
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            address: SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), DEFAULT_PORT),
            face: None,
            load: LoadOptions::default(),
            output: None,
            show: false,
            allow: Vec::new(),
            upload_dir: None,
            fast: false,
            size: (640, 640),
            max_message: 4096 * 1024,
            max_upload: 64 * 1024 * 1024,
            idle_timeout: Duration::from_secs(300),
            max_clients: 64,
            allow_kill: false,
            max_queued_tasks: 256,
            upload_quota: 256 * 1024 * 1024,
            max_upload_files: 256,
            message_deadline: Duration::from_secs(30),
        }
    }
}

/// What a server tells its owner.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ServerEvent {
    /// A client connected and was given this id.
    Connected {
        /// Its id (the `ownerId` of its tasks).
        client: u64,
        /// Its address.
        peer: String,
    },
    /// A client was refused: too many are connected.
    Refused {
        /// Its address.
        peer: String,
        /// The limit.
        max_clients: usize,
    },
    /// A client's connection ended: it left, or was closed (`reason`: idle too long, a message
    /// over the limit, …).
    Disconnected {
        /// The client.
        client: u64,
        /// Why the server closed it, when it did.
        reason: Option<String>,
    },
    /// A message that is not a task got `ERROR`.
    BadMessage {
        /// The client.
        client: u64,
        /// What is wrong, and the message's start.
        reason: String,
    },
    /// A task started.
    TaskStarted {
        /// The client.
        client: u64,
        /// The task.
        task: TaskName,
    },
    /// A task finished.
    TaskFinished {
        /// The client.
        client: u64,
        /// The task.
        task: TaskName,
    },
    /// A task failed (its client got `Error`).
    TaskFailed {
        /// The client.
        client: u64,
        /// The task.
        task: TaskName,
        /// Why.
        error: String,
    },
    /// A playback's frames were written.
    PlaybackWritten {
        /// The client that asked.
        client: u64,
        /// What played.
        what: String,
        /// The folder of its frames.
        folder: PathBuf,
    },
    /// `RENDER_FRAME` wrote a PNG.
    FrameWritten {
        /// The file.
        path: PathBuf,
    },
    /// `SAVE_AVI` wrote a video.
    VideoWritten {
        /// What was written, in one line.
        summary: String,
    },
    /// A client sent `KILL_APP` and the server allows it: the owner should stop the server.
    KillRequested {
        /// The client.
        client: u64,
    },
    /// Something worth a look that is no task's failure (an accept error, a face warning).
    Notice(String),
}

impl fmt::Display for ServerEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ServerEvent::Connected { client, peer } => {
                write!(f, "client {client} ({peer}) connected")
            }
            ServerEvent::Refused { peer, max_clients } => {
                write!(f, "refused {peer}: {max_clients} clients connected already")
            }
            ServerEvent::Disconnected {
                client,
                reason: None,
            } => write!(f, "client {client} left"),
            ServerEvent::Disconnected {
                client,
                reason: Some(reason),
            } => write!(f, "client {client}: {reason}"),
            ServerEvent::BadMessage { client, reason } => write!(f, "client {client}: {reason}"),
            ServerEvent::TaskStarted { client, task } => {
                write!(f, "client {client}: {task} started")
            }
            ServerEvent::TaskFinished { client, task } => {
                write!(f, "client {client}: {task} finished")
            }
            ServerEvent::TaskFailed {
                client,
                task,
                error,
            } => write!(f, "client {client}: {task}: {error}"),
            ServerEvent::PlaybackWritten {
                client,
                what,
                folder,
            } => write!(
                f,
                "client {client}: played {what} into {}",
                folder.display()
            ),
            ServerEvent::FrameWritten { path } => {
                write!(f, "RENDER_FRAME wrote {}", path.display())
            }
            ServerEvent::VideoWritten { summary } => write!(f, "SAVE_AVI {summary}"),
            ServerEvent::KillRequested { client } => {
                write!(f, "client {client}: KILL_APP: exiting")
            }
            ServerEvent::Notice(message) => f.write_str(message),
        }
    }
}

impl ServerEvent {
    /// Whether this is an everyday event (a connection, a task starting or finishing) rather
    /// than one worth logging (failures, files written, refusals).
    pub fn is_routine(&self) -> bool {
        matches!(
            self,
            ServerEvent::Connected { .. }
                | ServerEvent::Disconnected { reason: None, .. }
                | ServerEvent::TaskStarted { .. }
                | ServerEvent::TaskFinished { .. }
        )
    }
}

/// Why a server could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ServerError {
    /// The face did not load.
    #[error(transparent)]
    Face(#[from] FaceLoadError),
    /// A folder could not be created or an allowed folder does not exist.
    #[error("{what} {}: {reason}", .path.display())]
    Folder {
        /// Which folder.
        what: &'static str,
        /// The folder.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The address could not be listened on.
    #[error("cannot listen on {address}: {reason}")]
    Listen {
        /// The address.
        address: SocketAddr,
        /// Why.
        reason: String,
    },
    /// A thread could not be started.
    #[error("cannot start a thread: {0}")]
    Thread(String),
}

/// Events waiting for the owner; past this a slow owner loses events, the server never waits.
const EVENT_BUFFER: usize = 4096;

/// Where threads report events.
#[derive(Clone)]
struct Events(SyncSender<ServerEvent>);

impl Events {
    fn send(&self, event: ServerEvent) {
        match self.0.try_send(event) {
            Ok(()) | Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {}
        }
    }
}

/// What every thread reads: the limits and the folders.
struct Settings {
    config: ServerConfig,
    uploads: PathBuf,
    confinement: Confinement,
    events: Events,
    /// Set when the server is shutting down.
    stopping: AtomicBool,
    /// Clients connected now.
    connected: AtomicUsize,
    /// The last client id given.
    last_client: AtomicU64,
}

impl Settings {
    /// Ids clients are given, from 1.
    fn next_client(&self) -> u64 {
        self.last_client.fetch_add(1, Ordering::Relaxed) + 1
    }

    /// The folder of client `client`'s uploads; it goes when the client leaves.
    fn client_folder(&self, client: u64) -> PathBuf {
        self.uploads.join(format!("client-{client}"))
    }

    /// Where client `client`'s upload `name` of `size` bytes goes: a folder of the client's
    /// own in the uploads (so no client replaces another's file), within its quota.
    fn client_upload(&self, client: u64, name: &str, size: u64) -> Result<PathBuf, String> {
        let folder = self.client_folder(client);
        let path = upload_path(&folder, name).map_err(|e| e.to_string())?;
        std::fs::create_dir_all(&folder)
            .map_err(|e| format!("cannot create {}: {e}", folder.display()))?;
        let others: Vec<u64> = std::fs::read_dir(&folder)
            .map_err(|e| format!("cannot read {}: {e}", folder.display()))?
            .filter_map(|entry| entry.ok())
            .filter(|entry| entry.path() != path)
            .filter_map(|entry| entry.metadata().ok().map(|m| m.len()))
            .collect();
        self.check_quota(
            others.iter().sum::<u64>().saturating_add(size),
            others.len(),
        )?;
        Ok(path)
    }

    /// Whether client `client`'s folder is within its quota (after a task wrote into it).
    fn client_within_quota(&self, client: u64) -> Result<(), String> {
        let folder = self.client_folder(client);
        let Ok(entries) = std::fs::read_dir(&folder) else {
            return Ok(());
        };
        let sizes: Vec<u64> = entries
            .filter_map(|entry| entry.ok()?.metadata().ok().map(|m| m.len()))
            .collect();
        let files = sizes.len().saturating_sub(1);
        self.check_quota(sizes.iter().sum(), files)
    }

    /// A client's uploads of `used` bytes beside `files` other files.
    fn check_quota(&self, used: u64, others: usize) -> Result<(), String> {
        let (quota, files) = (self.config.upload_quota, self.config.max_upload_files);
        if used > quota {
            return Err(format!(
                "the client's uploads would take {used} bytes; its quota is {quota} (--upload-quota-mib)"
            ));
        }
        if others >= files {
            return Err(format!(
                "the client has {others} uploads already; at most {files}"
            ));
        }
        Ok(())
    }
}

/// Starts servers.
pub struct Server;

impl Server {
    /// Loads the face, listens, and starts the server's threads.
    pub fn spawn(config: ServerConfig, registry: Registry) -> Result<ServerHandle, ServerError> {
        let temporary = match &config.upload_dir {
            Some(_) => None,
            None => Some(
                tempfile::Builder::new()
                    .prefix("xface-uploads-")
                    .tempdir()
                    .map_err(|e| folder_error("a temporary upload folder", Path::new(""), &e))?,
            ),
        };
        let uploads = match (&config.upload_dir, &temporary) {
            // Canonical, as the paths a client loads are once confined: a client's uploads
            // are then known by their prefix.
            (Some(dir), _) => std::fs::create_dir_all(dir)
                .and_then(|()| dir.canonicalize())
                .map_err(|e| folder_error("the upload folder", dir, &e))?,
            (_, Some(temp)) => temp.path().to_owned(),
            (None, None) => unreachable!("a temporary folder exists when none is given"),
        };
        if let Some(output) = &config.output {
            std::fs::create_dir_all(output)
                .map_err(|e| folder_error("the output folder", output, &e))?;
        }
        let confinement = confinement(&config, &uploads)?;
        let (events, receiver) = mpsc::sync_channel(EVENT_BUFFER);
        let stage = config.show.then(Stage::new);
        let settings = Arc::new(Settings {
            uploads,
            confinement,
            events: Events(events),
            stopping: AtomicBool::new(false),
            connected: AtomicUsize::new(0),
            last_client: AtomicU64::new(0),
            config,
        });
        let player = player::Player::new(registry, settings.clone(), stage.clone())?;
        let address = settings.config.address;
        let listener = TcpListener::bind(address).map_err(|e| ServerError::Listen {
            address,
            reason: e.to_string(),
        })?;
        let local_addr = listener.local_addr().map_err(|e| ServerError::Listen {
            address,
            reason: e.to_string(),
        })?;
        let (to_player, inbox) = mpsc::channel();
        let player = spawn("player", move || player.run(&inbox))?;
        let accept = {
            let (settings, to_player) = (settings.clone(), to_player.clone());
            spawn("accept", move || {
                accept_loop(&listener, &settings, &to_player)
            })?
        };
        Ok(ServerHandle {
            local_addr,
            events: receiver,
            settings,
            to_player,
            threads: Mutex::new(vec![accept, player]),
            stage,
            _temporary: temporary,
        })
    }
}

fn folder_error(what: &'static str, path: &Path, error: &std::io::Error) -> ServerError {
    ServerError::Folder {
        what,
        path: path.to_owned(),
        reason: error.to_string(),
    }
}

/// The folders `LOAD_*` may read: those allowed (the current one when none is) and uploads.
fn confinement(config: &ServerConfig, uploads: &Path) -> Result<Confinement, ServerError> {
    let current = std::env::current_dir()
        .map_err(|e| folder_error("the current folder", Path::new("."), &e))?;
    let mut folders: Vec<&Path> = config.allow.iter().map(PathBuf::as_path).collect();
    if folders.is_empty() {
        folders.push(&current);
    }
    folders.push(uploads);
    Confinement::new(&folders).map_err(|e| ServerError::Folder {
        what: "an allowed folder",
        path: folders
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
            .into(),
        reason: e.to_string(),
    })
}

fn spawn(name: &str, f: impl FnOnce() + Send + 'static) -> Result<JoinHandle<()>, ServerError> {
    std::thread::Builder::new()
        .name(format!("xface-{name}"))
        .spawn(f)
        .map_err(|e| ServerError::Thread(e.to_string()))
}

fn accept_loop(listener: &TcpListener, settings: &Arc<Settings>, to_player: &Sender<Request>) {
    for stream in listener.incoming() {
        if settings.stopping.load(Ordering::SeqCst) {
            return;
        }
        match stream {
            Ok(stream) => connection::accept(stream, settings.clone(), to_player.clone()),
            Err(e) => settings
                .events
                .send(ServerEvent::Notice(format!("accept failed: {e}"))),
        }
    }
}

/// A running server: its address, its events, and the way to stop it. Dropping it stops the
/// server too.
pub struct ServerHandle {
    local_addr: SocketAddr,
    events: Receiver<ServerEvent>,
    settings: Arc<Settings>,
    to_player: Sender<Request>,
    threads: Mutex<Vec<JoinHandle<()>>>,
    stage: Option<Stage>,
    _temporary: Option<tempfile::TempDir>,
}

impl ServerHandle {
    /// The address it listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// Its events, in order. Iterating blocks until the next one; the iteration ends when the
    /// server has shut down.
    pub fn events(&self) -> &Receiver<ServerEvent> {
        &self.events
    }

    /// What it shows, with [`ServerConfig::show`].
    pub fn stage(&self) -> Option<&Stage> {
        self.stage.as_ref()
    }

    /// The folders `LOAD_*` may read (the uploads among them).
    pub fn allowed(&self) -> &[PathBuf] {
        self.settings.confinement.folders()
    }

    /// Where uploads are saved.
    pub fn uploads(&self) -> &Path {
        &self.settings.uploads
    }

    /// Stops accepting, closes every client once what was sent to it is written, waits for the
    /// task running to end, and removes a temporary upload folder. Calling it again does
    /// nothing.
    pub fn shutdown(&self) {
        if self.settings.stopping.swap(true, Ordering::SeqCst) {
            return;
        }
        let _ = self.to_player.send(Request::Shutdown);
        // The accept loop wakes for a connection; make one.
        let _ = TcpStream::connect_timeout(&wake_address(self.local_addr), Duration::from_secs(1));
        let threads = std::mem::take(&mut *self.threads.lock().unwrap_or_else(|p| p.into_inner()));
        for thread in threads {
            let _ = thread.join();
        }
    }
}

impl Drop for ServerHandle {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// An address that reaches a listener bound to `address` (loopback for an unspecified one).
fn wake_address(address: SocketAddr) -> SocketAddr {
    let ip = match address.ip() {
        IpAddr::V4(ip) if ip.is_unspecified() => IpAddr::V4(Ipv4Addr::LOCALHOST),
        IpAddr::V6(ip) if ip.is_unspecified() => IpAddr::V6(Ipv6Addr::LOCALHOST),
        ip => ip,
    };
    SocketAddr::new(ip, address.port())
}
