//! The player thread: owns the face and what is loaded, and runs the clients' tasks.
//!
//! Notifications follow the original (reference §6): `Queued` from the reader, then
//! `Started`/`Finished` for loads, uploads and playback, `Finished` alone for stop, rewind and
//! frame steps, `Error` when a task fails — here also when a file does not parse, where Xface
//! said `Finished`. As in Xface, tasks whose `ownerId` is 0 get no notifications after
//! `Queued`.

use std::collections::{HashMap, VecDeque};
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use xface_plugin_api::{SourceContext, SourceError};

use super::connection::{Outbox, close, notify};
use super::{ServerError, ServerEvent, Settings};
use crate::animation::AnimationSource;
use crate::animation::context_of;
use crate::animation::fap_stream::{FapFileSource, Sampling};
use crate::animation::layers::Layered;
use crate::animation::lipsync::LipSyncOptions;
use crate::animation::sampling::{DEFAULT_FPS, Sampler, Timing, TimingError};
use crate::animation::smil::{self, SmilError};
use crate::animation::speech::{
    FormatChoice, anim_timeline, anim_timeline_confined, phoneme_file_timeline,
};
use crate::animation::tts::{TtsEngine, TtsError, synthesise};
use crate::config::{ConfigError, ConfigFile, DeformerChoice, ParamsSyntaxError};
use crate::face::{FaceLoadError, LoadOptions, load_checked};
use crate::files::{WriteError, write_atomic};
use crate::formats::fap::{FapError, FapReader, FapSequence};
use crate::net::confine::{PathError, upload_path};
use crate::net::protocol::{Notification, Status, Task, TaskName};
use crate::play::clock::{Clock, Soundtrack};
use crate::play::playback::{FrameError, Frames, Playback};
use crate::plugins::Registry;
use crate::render::stage::Stage;
use crate::render::video::{self, VideoError, VideoOptions, VideoOutput};
use crate::render::{Camera, DEFAULT_BACKGROUND, Offscreen, RenderError, View, config_camera};

/// The name, in the upload folder, of the WAV the player keeps from a client that left.
const KEPT_SOUNDTRACK: &str = "soundtrack.wav";

/// What the readers (and the handle) send the player.
pub(crate) enum Request {
    Connect {
        client: u64,
        outbox: Outbox,
        pending: Arc<AtomicUsize>,
    },
    Task {
        client: u64,
        task: Task,
    },
    /// A WAV saved by `UPLOAD_WAV`, to load (Xface's internal `LOAD_WAV`, without
    /// notifications).
    UploadedWav {
        client: u64,
        path: PathBuf,
    },
    Gone {
        client: u64,
    },
    /// The server is shutting down.
    Shutdown,
}

/// Why a task failed (its client gets `Error`; the owner an event saying this).
#[derive(Debug, thiserror::Error)]
enum TaskError {
    #[error("{0}")]
    Refused(String),
    #[error(transparent)]
    Path(#[from] PathError),
    #[error(transparent)]
    Fap(#[from] FapError),
    #[error(transparent)]
    Source(#[from] SourceError),
    #[error(transparent)]
    Timing(#[from] TimingError),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Face(#[from] FaceLoadError),
    #[error(transparent)]
    Params(#[from] ParamsSyntaxError),
    #[error(transparent)]
    Write(#[from] WriteError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Video(#[from] VideoError),
    #[error(transparent)]
    Frame(#[from] FrameError),
    #[error(transparent)]
    Speech(#[from] TtsError),
    #[error(transparent)]
    Script(#[from] SmilError),
    #[error("{}: {reason}", .path.display())]
    Io { path: PathBuf, reason: String },
}

type TaskResult = Result<(), TaskError>;

/// Work waiting in a client's queue.
enum Queued {
    Task(Task),
    UploadedWav(PathBuf),
}

struct Client {
    outbox: Outbox,
    pending: Arc<AtomicUsize>,
    queue: VecDeque<Queued>,
}

/// How a playback ended.
enum Ending {
    End,
    Stopped,
    Paused,
    OwnerGone,
    Shutdown,
}

pub(crate) struct Player {
    settings: Arc<Settings>,
    registry: Registry,
    config: ConfigFile,
    config_path: Option<PathBuf>,
    options: LoadOptions,
    context: SourceContext,
    camera: Option<Camera>,
    /// The face, what is loaded (an empty layer stack until something is) and the WAV.
    playback: Playback,
    /// What is loaded, for messages; `None` until a FAP, phonemes or script is.
    loaded: Option<String>,
    frame: u32,
    offscreen: Option<Offscreen>,
    clients: HashMap<u64, Client>,
    /// Clients in the order their queues are served.
    turns: VecDeque<u64>,
    /// Numbers given to uploads and renders, so none overwrites another.
    counter: u64,
    /// What a window shows, with `show`.
    stage: Option<Stage>,
    /// The soundtrack, played along when shown.
    audio: Option<Soundtrack>,
    /// Set on shutdown: the loop ends.
    stopping: bool,
}

impl Player {
    pub(crate) fn new(
        registry: Registry,
        settings: Arc<Settings>,
        stage: Option<Stage>,
    ) -> Result<Player, ServerError> {
        let config_path = settings.config.face.clone();
        let options = settings.config.load.clone();
        let config =
            ConfigFile::read_or_builtin(config_path.as_deref()).map_err(FaceLoadError::from)?;
        let (face, warnings) = load_checked(&config, config_path.as_deref(), &registry, &options)?;
        for warning in warnings {
            settings
                .events
                .send(ServerEvent::Notice(format!("warning: {warning}")));
        }
        let nothing = Sampler::new(Box::new(Layered::new()), Timing::STILL);
        let player = Player {
            context: context_of(&config.config),
            camera: config_camera(&config.config),
            playback: Playback::new(face, nothing),
            config,
            config_path,
            options,
            registry,
            settings,
            loaded: None,
            frame: 0,
            offscreen: None,
            clients: HashMap::new(),
            turns: VecDeque::new(),
            counter: 0,
            stage,
            audio: None,
            stopping: false,
        };
        if let Some(stage) = &player.stage {
            stage.set_face(player.config_path.clone());
        }
        player.publish("waiting for a task");
        Ok(player)
    }

    /// Publishes the pose and a title to the stage, if there is one.
    fn publish(&self, status: &str) {
        let Some(stage) = &self.stage else {
            return;
        };
        let timing = self.playback.timing();
        let title = format!(
            "xface serve — {:.2} / {:.2} s · frame {} · {} · {} client(s) · {status}",
            timing.time_of(self.frame),
            timing.duration(),
            self.frame,
            self.loaded.as_deref().unwrap_or("nothing loaded"),
            self.clients.len()
        );
        stage.publish(self.playback.pose(), title);
    }

    /// The player's loop: until shutdown, or until every sender is gone.
    pub(crate) fn run(mut self, inbox: &Receiver<Request>) {
        while !self.stopping {
            if self.turns.iter().all(|c| self.queue_len(*c) == 0) {
                match inbox.recv() {
                    Ok(request) => self.take(request),
                    Err(_) => break,
                }
            }
            while let Ok(request) = inbox.try_recv() {
                self.take(request);
            }
            if self.stopping {
                break;
            }
            if let Some((client, work)) = self.next_work() {
                self.execute_guarded(client, work, inbox);
                self.task_done(client);
            }
        }
        for client in self.clients.values() {
            close(&client.outbox);
        }
        if let Some(stage) = &self.stage {
            stage.quit();
        }
    }

    /// Counts one of the client's tasks as ended (its idle clock may run again).
    fn task_done(&self, client: u64) {
        if let Some(c) = self.clients.get(&client) {
            let _ = c
                .pending
                .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |p| p.checked_sub(1));
        }
    }

    fn queue_len(&self, client: u64) -> usize {
        self.clients.get(&client).map_or(0, |c| c.queue.len())
    }

    /// Files a request: new clients, tasks into their client's queue, departures.
    fn take(&mut self, request: Request) {
        match request {
            Request::Connect {
                client,
                outbox,
                pending,
            } => {
                self.clients.insert(
                    client,
                    Client {
                        outbox,
                        pending,
                        queue: VecDeque::new(),
                    },
                );
                self.turns.push_back(client);
            }
            Request::Task { client, task } => self.enqueue(client, Queued::Task(task)),
            Request::UploadedWav { client, path } => {
                self.enqueue(client, Queued::UploadedWav(path));
            }
            Request::Gone { client } => {
                // A WAV upload was answered Finished when it arrived: it takes effect even when
                // its client leaves before the upload's turn.
                let queue = self.clients.remove(&client).map(|c| c.queue);
                for work in queue.into_iter().flatten() {
                    if let Queued::UploadedWav(path) = work {
                        self.load_uploaded_wav(client, &path);
                    }
                }
                self.turns.retain(|c| *c != client);
                self.remove_uploads(client);
            }
            Request::Shutdown => self.stopping = true,
        }
    }

    /// A client that leaves takes its uploads with it, but for the WAV the player holds (what
    /// a client loads, the next one plays): that becomes the player's own soundtrack file, one
    /// at a time.
    fn remove_uploads(&mut self, client: u64) {
        let folder = self.settings.client_folder(client);
        if !folder.exists() {
            return;
        }
        let held = self.playback.audio().filter(|wav| wav.starts_with(&folder));
        if let Some(wav) = held.map(Path::to_owned) {
            let kept = self.settings.uploads.join(KEPT_SOUNDTRACK);
            if let Err(e) = std::fs::rename(&wav, &kept) {
                let error = format!("cannot keep {} as {}: {e}", wav.display(), kept.display());
                self.event(ServerEvent::Notice(error));
                return;
            }
            self.playback.set_audio(Some(kept));
        }
        if let Err(e) = std::fs::remove_dir_all(&folder) {
            let error = format!("cannot remove {}: {e}", folder.display());
            self.event(ServerEvent::Notice(error));
        }
    }

    fn enqueue(&mut self, client: u64, work: Queued) {
        if let Some(c) = self.clients.get_mut(&client) {
            c.queue.push_back(work);
        }
    }

    /// The next task, taking the clients' queues in turn.
    fn next_work(&mut self) -> Option<(u64, Queued)> {
        for _ in 0..self.turns.len() {
            let client = self.turns.pop_front()?;
            self.turns.push_back(client);
            if let Some(work) = self
                .clients
                .get_mut(&client)
                .and_then(|c| c.queue.pop_front())
            {
                return Some((client, work));
            }
        }
        None
    }

    fn send(&self, client: u64, task: &Task, status: Status) {
        if task.owner == 0 {
            return;
        }
        if let Some(c) = self.clients.get(&client) {
            notify(&c.outbox, &Notification::of(task, status));
        }
    }

    fn event(&self, event: ServerEvent) {
        self.settings.events.send(event);
    }

    /// Runs one piece of work; a panic in it is the task's failure, and the player goes on
    /// with the next (its face and what is loaded as the task left them).
    fn execute_guarded(&mut self, client: u64, work: Queued, inbox: &Receiver<Request>) {
        let task = match &work {
            Queued::Task(task) => Some(task.clone()),
            Queued::UploadedWav(_) => None,
        };
        let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            self.execute(client, work, inbox);
        }));
        if let Err(panic) = run {
            let reason = panic
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "an unknown cause".to_owned());
            let name = task.as_ref().map_or(TaskName::UploadWav, |t| t.name);
            if let Some(task) = &task {
                self.send(client, task, Status::Error);
            }
            self.audio = None;
            self.event(ServerEvent::TaskFailed {
                client,
                task: name,
                error: format!("the player failed ({reason}); it goes on with the next task"),
            });
        }
    }

    /// Makes an uploaded WAV the soundtrack (its client was answered when it arrived, so a
    /// failure is only an event).
    fn load_uploaded_wav(&mut self, client: u64, path: &Path) {
        if let Err(e) = self.load_wav(path) {
            self.event(ServerEvent::TaskFailed {
                client,
                task: TaskName::UploadWav,
                error: format!("the uploaded WAV: {e}"),
            });
        }
    }

    /// Runs one piece of work.
    fn execute(&mut self, client: u64, work: Queued, inbox: &Receiver<Request>) {
        let task = match work {
            Queued::UploadedWav(path) => {
                self.load_uploaded_wav(client, &path);
                return;
            }
            Queued::Task(task) => task,
        };
        if task.name == TaskName::KillApp {
            self.kill(client, &task);
            return;
        }
        if sends_started(task.name) {
            self.send(client, &task, Status::Started);
            self.event(ServerEvent::TaskStarted {
                client,
                task: task.name,
            });
        }
        let result = match task.name {
            TaskName::ResumePlayback => self.play(client, inbox),
            _ => self.command(&task, client),
        };
        match result {
            Ok(()) => {
                self.send(client, &task, Status::Finished);
                self.event(ServerEvent::TaskFinished {
                    client,
                    task: task.name,
                });
            }
            Err(e) => {
                self.send(client, &task, Status::Error);
                self.event(ServerEvent::TaskFailed {
                    client,
                    task: task.name,
                    error: e.to_string(),
                });
            }
        }
    }

    /// `KILL_APP`: obeyed (as a request to the handle's owner) only when allowed.
    fn kill(&mut self, client: u64, task: &Task) {
        if !self.settings.config.allow_kill {
            self.send(client, task, Status::Error);
            self.event(ServerEvent::TaskFailed {
                client,
                task: task.name,
                error: "KILL_APP refused (start the server with --allow-kill to obey it)"
                    .to_owned(),
            });
            return;
        }
        self.send(client, task, Status::Finished);
        self.event(ServerEvent::KillRequested { client });
        if let Some(stage) = &self.stage {
            stage.quit();
        }
    }

    /// Every task but playback and KILL_APP.
    fn command(&mut self, task: &Task, client: u64) -> TaskResult {
        match task.name {
            TaskName::StopPlayback | TaskName::RewindPlayback => self.hold_first_frame("stopped"),
            TaskName::PausePlayback => Ok(()),
            TaskName::AdvanceFrame => {
                let last = self.playback.timing().frame_count().saturating_sub(1);
                self.frame = (self.frame + 1).min(last);
                Ok(())
            }
            TaskName::RenderFrame => self.render_frame(),
            TaskName::LoadFap => {
                let path = self.confined(task.param(0))?;
                let sequence = FapSequence::read_file(&path)?;
                self.set_fap(sequence, &path.display().to_string())
            }
            TaskName::UploadFap => {
                let name = format!("UPLOAD_FAP from client {client}");
                let reader = FapReader::new(Cursor::new(task.param(0).as_bytes()), &*name)?;
                let sequence = FapSequence::read(reader)?;
                self.set_fap(sequence, &name)
            }
            TaskName::LoadPho => {
                let path = self.confined(task.param(0))?;
                self.set_phonemes(&path, FormatChoice::DetectedOrXface, task.param(1))
            }
            TaskName::UploadPho => {
                let name = match task.param(2).trim() {
                    "" => format!("upload-{}.pho", self.next_number()),
                    name => name.to_owned(),
                };
                let path = self.upload(client, &name, task.param(0))?;
                self.set_phonemes(&path, FormatChoice::DetectedOrXface, task.param(1))
            }
            TaskName::LoadAnim => {
                let path = self.confined(task.param(0))?;
                self.set_anim(&path)
            }
            TaskName::UploadAnim => {
                let name = format!("upload-{}.anim", self.next_number());
                let path = self.upload(client, &name, task.param(0))?;
                self.set_anim(&path)
            }
            TaskName::LoadWav => {
                let path = self.confined(task.param(0))?;
                self.load_wav(&path)
            }
            TaskName::LoadFdp => self.load_face(task.param(0), task.param(1)),
            TaskName::SetDeformer => self.set_deformer(task.param(0), task.param(1)),
            TaskName::Say => self.say(client, task.param(0)),
            TaskName::UploadScript => self.script(client, task.param(0), task.param(1)),
            TaskName::SaveAvi => self.save_video(task.param(0)),
            TaskName::ResumePlayback | TaskName::KillApp | TaskName::UploadWav => Err(
                TaskError::Refused(format!("{} is handled elsewhere", task.name)),
            ),
        }
    }

    fn next_number(&mut self) -> u64 {
        self.counter += 1;
        self.counter
    }

    fn confined(&self, path: &str) -> Result<PathBuf, TaskError> {
        Ok(self.settings.confinement.resolve(path.trim())?)
    }

    /// Saves uploaded text as `name` in the client's upload folder (replacing its own upload
    /// of that name), within its quota.
    fn upload(&self, client: u64, name: &str, text: &str) -> Result<PathBuf, TaskError> {
        let path = self
            .settings
            .client_upload(client, name, text.len() as u64)
            .map_err(TaskError::Refused)?;
        write_atomic(&path, text.as_bytes(), true)?;
        Ok(path)
    }

    /// Plays `source` from now on, at its own rate (25 fps when it has none) and length (none
    /// for a stream).
    fn set_source(&mut self, source: Box<dyn AnimationSource>, what: String) -> TaskResult {
        let timing = source.timing();
        let timing = Timing::new(
            timing.frame_rate.unwrap_or(DEFAULT_FPS),
            timing.duration.unwrap_or(0.0),
        )?;
        self.playback.set_sampler(Sampler::new(source, timing));
        for notice in self.playback.notices() {
            self.event(ServerEvent::Notice(format!("{what}: {notice}")));
        }
        self.loaded = Some(what);
        self.frame = 0;
        Ok(())
    }

    /// Plays a FAP sequence from now on, and holds its first frame at once: clients that set
    /// poses as one-frame uploads (HMI's `XfaceInterface`) never ask for playback. With an
    /// output folder, a one-frame upload is drawn there as `pose-N.png`.
    fn set_fap(&mut self, sequence: FapSequence, what: &str) -> TaskResult {
        let one_frame = sequence.frames.len() == 1;
        let source = FapFileSource::new(sequence, Sampling::Hold);
        self.set_source(Box::new(source), what.to_owned())?;
        self.hold_first_frame("FAPs loaded")?;
        if one_frame && self.settings.config.output.is_some() {
            let path = self.fresh_output("pose", ".png")?;
            self.render_pose(&path)?;
            self.event(ServerEvent::FrameWritten { path });
        }
        Ok(())
    }

    /// Goes to the first frame, makes its pose and shows it.
    fn hold_first_frame(&mut self, status: &str) -> TaskResult {
        self.frame = 0;
        // Shown as it is: a deformer's failure is the error of the task that plays it.
        let start = self.playback.timing().time_of(0);
        self.playback.pose_at(start)?;
        self.publish(status);
        Ok(())
    }

    /// Lip sync from a phoneme file; a file that fits several formats is read as Xface's (a
    /// task cannot name one), with a notice.
    fn set_phonemes(&mut self, path: &Path, choice: FormatChoice, language: &str) -> TaskResult {
        let language = match language.trim() {
            "" => "english",
            language => language,
        };
        let timeline = phoneme_file_timeline(
            path,
            choice,
            language,
            &self.context,
            LipSyncOptions::default(),
        )?;
        self.set_source(Box::new(timeline), path.display().to_string())
    }

    /// An `.anim` script; the phoneme files it names must be inside the allowed folders too.
    fn set_anim(&mut self, path: &Path) -> TaskResult {
        let confinement = &self.settings.confinement;
        let confined = |file: &Path| {
            confinement
                .resolve(&file.display().to_string())
                .map_err(|e| e.to_string())
        };
        let timeline =
            anim_timeline_confined(path, &self.context, LipSyncOptions::default(), &confined)?;
        self.set_source(Box::new(timeline), path.display().to_string())
    }

    fn load_wav(&mut self, path: &Path) -> TaskResult {
        hound::WavReader::open(path).map_err(|e| TaskError::Io {
            path: path.to_owned(),
            reason: format!("not a readable WAV: {e}"),
        })?;
        self.playback.set_audio(Some(path.to_owned()));
        Ok(())
    }

    /// `LOAD_FDP file folder`: Xface joined the two; here the file is a face config.
    fn load_face(&mut self, file: &str, folder: &str) -> TaskResult {
        let joined = [folder.trim(), file.trim()].concat();
        let path = self.confined(&joined)?;
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("fdp"))
        {
            return Err(TaskError::Refused(format!(
                "{} is an Xface .fdp, which names no mesh this player can read: convert it with `xface fdp import` and load the .face.ron",
                path.display()
            )));
        }
        let config = ConfigFile::read(&path)?;
        let (face, _) = load_checked(&config, Some(&path), &self.registry, &self.options)?;
        self.context = context_of(&config.config);
        self.camera = config_camera(&config.config);
        self.config = config;
        self.config_path = Some(path);
        self.playback.set_face(face);
        self.offscreen = None;
        if let Some(stage) = &self.stage {
            stage.set_face(self.config_path.clone());
        }
        self.publish("face loaded");
        Ok(())
    }

    /// `SET_DEFORMER name [params]` (an extension): the deformer for every region, or the
    /// config's own for `config`.
    fn set_deformer(&mut self, name: &str, params: &str) -> TaskResult {
        let name = name.trim();
        let mut options = LoadOptions::default();
        if !name.is_empty() && name != "config" {
            options.deformer = Some(DeformerChoice::new(name, Some(params))?);
        }
        let (face, _) = load_checked(
            &self.config,
            self.config_path.as_deref(),
            &self.registry,
            &options,
        )?;
        self.playback.set_face(face);
        self.offscreen = None;
        self.options = options;
        Ok(())
    }

    /// `SAY text` (an extension): Festival speaks it on the server; the speech and its lip
    /// sync are loaded.
    fn say(&mut self, client: u64, text: &str) -> TaskResult {
        let number = self.next_number();
        let stem = self.work_stem(client, &format!("say-{number}"))?;
        let speech = synthesise(text, &TtsEngine::Festival, &stem);
        self.within_quota(client, &stem)?;
        let speech = speech?;
        self.set_phonemes(
            &speech.phonemes_file,
            FormatChoice::Named(speech.format),
            "english",
        )?;
        self.playback.set_audio(Some(speech.wav));
        Ok(())
    }

    /// `UPLOAD_SCRIPT script processor`: an SMIL-Agent script, spoken and timed on the
    /// server.
    fn script(&mut self, client: u64, script: &str, processor: &str) -> TaskResult {
        let processor = processor.trim();
        if !processor.is_empty() && !processor.eq_ignore_ascii_case("SMIL-Agent") {
            return Err(TaskError::Refused(format!(
                "unknown script processor `{processor}`; this player has SMIL-Agent"
            )));
        }
        let number = self.next_number();
        let stem = self.work_stem(client, &format!("script-{number}"))?;
        let name = format!("UPLOAD_SCRIPT {number}");
        let confinement = self.settings.confinement.clone();
        let resolve = move |file: &str| confinement.resolve(file).map_err(|e| e.to_string());
        let built = smil::speak(script, &name, &stem, &TtsEngine::Festival, &resolve);
        self.within_quota(client, &stem)?;
        let built = built?;
        for notice in &built.notices {
            self.event(ServerEvent::Notice(format!("{name}: {notice}")));
        }
        let timeline = anim_timeline(&built.anim, &self.context, LipSyncOptions::default())?;
        self.set_source(Box::new(timeline), name)?;
        self.playback.set_audio(built.wav);
        Ok(())
    }

    /// Where the files a client's `SAY` or script makes go: its own upload folder (removed when
    /// it leaves), refused when that folder is at its quota already.
    fn work_stem(&self, client: u64, stem: &str) -> Result<PathBuf, TaskError> {
        let path = self
            .settings
            .client_upload(client, stem, 0)
            .map_err(TaskError::Refused)?;
        Ok(path)
    }

    /// Refuses, and removes, the files of `stem` when they took a client's folder over its
    /// quota; the client's other uploads stay.
    fn within_quota(&self, client: u64, stem: &Path) -> TaskResult {
        let Err(why) = self.settings.client_within_quota(client) else {
            return Ok(());
        };
        let (Some(folder), Some(prefix)) = (stem.parent(), stem.file_name()) else {
            return Err(TaskError::Refused(why));
        };
        let prefix = prefix.to_string_lossy();
        let made = std::fs::read_dir(folder)
            .into_iter()
            .flatten()
            .filter_map(Result::ok)
            .filter(|entry| entry.file_name().to_string_lossy().starts_with(&*prefix));
        for entry in made {
            if let Err(e) = std::fs::remove_file(entry.path()) {
                let path = entry.path();
                self.event(ServerEvent::Notice(format!(
                    "cannot remove {}: {e}",
                    path.display()
                )));
            }
        }
        Err(TaskError::Refused(why))
    }

    /// The folder renders go to, or an error naming the option.
    fn output(&self) -> Result<&Path, TaskError> {
        self.settings.config.output.as_deref().ok_or_else(|| {
            TaskError::Refused("this server renders nothing: start it with -o DIR".to_owned())
        })
    }

    /// A name in the output folder not taken yet: `stem-N.ext`.
    fn fresh_output(&mut self, stem: &str, extension: &str) -> Result<PathBuf, TaskError> {
        let folder = self.output()?.to_owned();
        loop {
            let n = self.next_number();
            let path = folder.join(format!("{stem}-{n}{extension}"));
            if !path.exists() {
                return Ok(path);
            }
        }
    }

    /// How the server's renders look.
    fn view(&self) -> View {
        let (width, height) = self.settings.config.size;
        View {
            width,
            height,
            background: DEFAULT_BACKGROUND,
            samples: 4,
            camera: self.camera,
        }
    }

    /// Draws the pose made last into `path`.
    fn render_pose(&mut self, path: &Path) -> TaskResult {
        if self.offscreen.is_none() {
            self.offscreen = Some(Offscreen::new(self.playback.face(), self.view())?);
        }
        let Some(offscreen) = self.offscreen.as_mut() else {
            return Ok(());
        };
        let size = offscreen.size();
        let pixels = offscreen.render(self.playback.pose())?;
        video::save_png(path, size, pixels)?;
        Ok(())
    }

    /// `RENDER_FRAME`: the current frame, written as a PNG when the server renders.
    fn render_frame(&mut self) -> TaskResult {
        self.playback.frame(self.frame)?;
        self.publish("frame rendered");
        if self.settings.config.output.is_some() {
            let path = self.fresh_output("frame", ".png")?;
            self.render_pose(&path)?;
            self.event(ServerEvent::FrameWritten { path });
        }
        Ok(())
    }

    /// `SAVE_AVI name`: the loaded animation rendered to a video in the output folder (the
    /// container from the name's extension; `.avi` when it has none). Nothing is overwritten.
    fn save_video(&mut self, name: &str) -> TaskResult {
        if self.loaded.is_none() {
            return Err(TaskError::Refused("nothing is loaded to save".to_owned()));
        }
        let name = match name.trim() {
            "" => "xface.avi".to_owned(),
            n if Path::new(n).extension().is_none() => format!("{n}.avi"),
            n => n.to_owned(),
        };
        let path = upload_path(self.output()?, &name)?;
        if path.exists() {
            return Err(TaskError::Refused(format!(
                "{} exists; SAVE_AVI never replaces a file: give another name",
                path.display()
            )));
        }
        let view = self.view();
        let written = video::write(
            &mut self.playback,
            view,
            &VideoOutput::of(&path),
            VideoOptions::default(),
            &mut (),
        )?;
        self.event(ServerEvent::VideoWritten {
            summary: written.to_string(),
        });
        Ok(())
    }

    /// `RESUME_PLAYBACK`: plays from the current frame to the end, in real time unless the
    /// server is `fast`, rendering every frame when it has an output folder. STOP and PAUSE
    /// from any client take effect at once; other tasks wait for the end.
    fn play(&mut self, client: u64, inbox: &Receiver<Request>) -> TaskResult {
        if self.loaded.is_none() {
            return Err(TaskError::Refused(
                "nothing to play: load or upload a FAP file, phonemes or a script first".to_owned(),
            ));
        }
        let timing = self.playback.timing();
        let frames = timing.frame_count();
        let folder = match self.settings.config.output {
            Some(_) => Some(self.playback_folder()?),
            None => None,
        };
        let first = self.frame.min(frames.saturating_sub(1));
        if self.stage.is_some() {
            let mut audio = Soundtrack::new(self.playback.audio().map(Path::to_owned));
            audio.start(timing.time_of(first));
            self.audio = Some(audio);
        }
        // The frames keep to the clock real-time players share (the window's too).
        let mut clock = Clock::default();
        clock.start_at(timing.time_of(first));
        let mut ending = Ending::End;
        let mut to_play = Frames::of(timing, first..frames);
        while let Some(played) = to_play.next(&mut self.playback) {
            let frame = played?.index;
            self.frame = frame;
            self.publish("playing");
            if let Some(folder) = &folder {
                self.render_pose(&folder.join(video::frame_file(frame)))?;
            }
            let now = Instant::now();
            let wait = clock.until(timing.time_of(frame + 1)).unwrap_or_default();
            let due = now.checked_add(wait).unwrap_or(now);
            if let Some(end) = self.during_playback(client, inbox, due) {
                ending = end;
                break;
            }
        }
        self.audio = None;
        match ending {
            Ending::End | Ending::Stopped | Ending::OwnerGone | Ending::Shutdown => self.frame = 0,
            Ending::Paused => self.frame += 1,
        }
        self.publish(match ending {
            Ending::Paused => "paused",
            _ => "stopped",
        });
        if let Some(folder) = folder {
            if let Some(wav) = self.playback.audio() {
                video::copy_audio(wav, &folder, true)?;
            }
            self.event(ServerEvent::PlaybackWritten {
                client,
                what: self.loaded.clone().unwrap_or_default(),
                folder,
            });
        }
        Ok(())
    }

    fn playback_folder(&mut self) -> Result<PathBuf, TaskError> {
        let folder = self.fresh_output("playback", "")?;
        std::fs::create_dir_all(&folder).map_err(|e| TaskError::Io {
            path: folder.clone(),
            reason: e.to_string(),
        })?;
        Ok(folder)
    }

    /// Between frames: files requests until `due` (at once when `fast`); STOP and PAUSE end
    /// the playback, and so do its owner leaving and the server shutting down.
    fn during_playback(
        &mut self,
        owner: u64,
        inbox: &Receiver<Request>,
        due: Instant,
    ) -> Option<Ending> {
        loop {
            let wait = if self.settings.config.fast {
                Duration::ZERO
            } else {
                due.saturating_duration_since(Instant::now())
            };
            let request = match inbox.recv_timeout(wait) {
                Ok(request) => request,
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => return None,
            };
            match request {
                Request::Task { client, task }
                    if matches!(task.name, TaskName::StopPlayback | TaskName::PausePlayback) =>
                {
                    self.send(client, &task, Status::Finished);
                    self.task_done(client);
                    return Some(if task.name == TaskName::StopPlayback {
                        Ending::Stopped
                    } else {
                        Ending::Paused
                    });
                }
                Request::Gone { client } if client == owner => {
                    self.take(Request::Gone { client });
                    return Some(Ending::OwnerGone);
                }
                Request::Shutdown => {
                    self.stopping = true;
                    return Some(Ending::Shutdown);
                }
                other => self.take(other),
            }
        }
    }
}

/// Tasks that report `Started` before they run (the others report only their end).
fn sends_started(name: TaskName) -> bool {
    !matches!(
        name,
        TaskName::StopPlayback
            | TaskName::RewindPlayback
            | TaskName::PausePlayback
            | TaskName::AdvanceFrame
            | TaskName::RenderFrame
            | TaskName::KillApp
    )
}
