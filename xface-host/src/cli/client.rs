//! `xface client`: drives an `xface serve` (or an original XfacePlayer) over Xface's TCP/XML
//! protocol, printing the notifications as they arrive; exits non-zero on ERROR.

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use xface_host::net::client::{
    Connection, Outgoing, Pipeline, PipelineEvent, Session, file_name, split_words, task_name,
};
use xface_host::net::protocol::{DEFAULT_PORT, TaskName};

#[derive(clap::Args, Debug)]
pub struct ClientArgs {
    /// The player's host.
    #[arg(long, default_value = "127.0.0.1")]
    host: String,
    /// The player's port.
    #[arg(long, default_value_t = DEFAULT_PORT)]
    port: u16,
    /// Give up after this many seconds without a notification (0 waits for ever).
    #[arg(long, default_value_t = 0)]
    timeout: u64,
    #[command(subcommand)]
    command: ClientCommand,
}

#[derive(Subcommand, Debug, Clone)]
enum ClientCommand {
    /// LOAD_FAP: the player loads a FAP file from its own folders.
    LoadFap { path: String },
    /// LOAD_PHO: the player loads phoneme timings from its own folders.
    LoadPho {
        path: String,
        #[arg(long, default_value = "english")]
        language: String,
    },
    /// LOAD_WAV: the player loads a WAV from its own folders.
    LoadWav { path: String },
    /// LOAD_ANIM: the player loads an .anim script from its own folders.
    LoadAnim { path: String },
    /// LOAD_FDP: the player loads a face (here a .face.ron) from FOLDER/FILE.
    LoadFdp {
        file: String,
        #[arg(default_value = "")]
        folder: String,
    },
    /// UPLOAD_FAP: sends a FAP file's text.
    UploadFap { file: PathBuf },
    /// UPLOAD_PHO: sends phoneme timings, saved by the player as --save-as.
    UploadPho {
        file: PathBuf,
        #[arg(long, default_value = "english")]
        language: String,
        #[arg(long)]
        save_as: Option<String>,
    },
    /// UPLOAD_ANIM: sends an .anim script.
    UploadAnim { file: PathBuf },
    /// UPLOAD_WAV: sends a WAV's bytes, saved by the player as --save-as.
    UploadWav {
        file: PathBuf,
        #[arg(long)]
        save_as: Option<String>,
    },
    /// UPLOAD_SCRIPT: sends an SMIL-Agent script; the player speaks and plays it.
    Script {
        file: PathBuf,
        #[arg(long, default_value = "SMIL-Agent")]
        processor: String,
    },
    /// RESUME_PLAYBACK: plays (waits for the end).
    Play,
    /// PAUSE_PLAYBACK (an extension): pauses where it is.
    Pause,
    /// STOP_PLAYBACK: stops and rewinds.
    Stop,
    /// REWIND_PLAYBACK: back to the first frame.
    Rewind,
    /// RENDER_FRAME: draws the current frame.
    RenderFrame,
    /// ADVANCE_FRAME: one frame on.
    AdvanceFrame,
    /// SAVE_AVI: the player renders what is loaded to a video of this name.
    SaveAvi { name: String },
    /// SAY (an extension): the player speaks the text with its TTS and loads it.
    Say { text: String },
    /// SET_DEFORMER (an extension): the deformer for every region (`config` for the config's).
    SetDeformer {
        name: String,
        params: Option<String>,
    },
    /// KILL_APP: asks the player to exit.
    Kill,
    /// Any task by its wire name, with its params.
    Task { name: String, params: Vec<String> },
    /// Commands as above, one per line on standard input (e.g. `upload-fap joy.fap`, `play`),
    /// the notifications printed as they arrive.
    Interactive,
    /// Runs a pipeline (a RON file naming external tools and the tasks that carry their
    /// outputs), e.g. text → Festival → UPLOAD_WAV + UPLOAD_PHO → RESUME_PLAYBACK.
    Pipeline {
        config: PathBuf,
        /// The text the pipeline's `{text}` stands for.
        #[arg(long, default_value = "")]
        text: String,
    },
}

pub fn run(args: ClientArgs) -> anyhow::Result<ExitCode> {
    let timeout = (args.timeout > 0).then(|| Duration::from_secs(args.timeout));
    let (mut connection, greeting) = Connection::open(&args.host, args.port, timeout)?;
    outln!("{greeting}");
    let ok = match &args.command {
        ClientCommand::Interactive => interactive(connection)?,
        ClientCommand::Pipeline { config, text } => pipeline(&mut connection, config, text)?,
        command => connection.run(&outgoing(command)?, &mut |n| print_notification(&n))?,
    };
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The task of a command.
fn outgoing(command: &ClientCommand) -> anyhow::Result<Outgoing> {
    use ClientCommand as C;
    let plain = |name, params: &[&str]| {
        Ok(Outgoing::plain(
            name,
            params.iter().map(|p| (*p).to_owned()).collect(),
        ))
    };
    let upload = |name, file: &PathBuf, extra: &[String]| Ok(Outgoing::upload(name, file, extra)?);
    match command {
        C::LoadFap { path } => plain(TaskName::LoadFap, &[path]),
        C::LoadPho { path, language } => plain(TaskName::LoadPho, &[path, language]),
        C::LoadWav { path } => plain(TaskName::LoadWav, &[path]),
        C::LoadAnim { path } => plain(TaskName::LoadAnim, &[path]),
        C::LoadFdp { file, folder } => plain(TaskName::LoadFdp, &[file, folder]),
        C::UploadFap { file } => upload(TaskName::UploadFap, file, &[]),
        C::UploadPho {
            file,
            language,
            save_as,
        } => {
            let name = save_as.clone().unwrap_or_else(|| file_name(file));
            upload(TaskName::UploadPho, file, &[language.clone(), name])
        }
        C::UploadAnim { file } => upload(TaskName::UploadAnim, file, &[]),
        C::UploadWav { file, save_as } => upload(
            TaskName::UploadWav,
            file,
            &save_as.iter().cloned().collect::<Vec<_>>(),
        ),
        C::Script { file, processor } => upload(
            TaskName::UploadScript,
            file,
            std::slice::from_ref(processor),
        ),
        C::Play => plain(TaskName::ResumePlayback, &[]),
        C::Pause => plain(TaskName::PausePlayback, &[]),
        C::Stop => plain(TaskName::StopPlayback, &[]),
        C::Rewind => plain(TaskName::RewindPlayback, &[]),
        C::RenderFrame => plain(TaskName::RenderFrame, &[]),
        C::AdvanceFrame => plain(TaskName::AdvanceFrame, &[]),
        C::SaveAvi { name } => plain(TaskName::SaveAvi, &[name]),
        C::Say { text } => plain(TaskName::Say, &[text]),
        C::SetDeformer { name, params } => plain(
            TaskName::SetDeformer,
            &[name, params.as_deref().unwrap_or("")],
        ),
        C::Kill => plain(TaskName::KillApp, &[]),
        C::Task { name, params } => Ok(Outgoing::plain(task_name(name)?, params.clone())),
        C::Interactive | C::Pipeline { .. } => anyhow::bail!("not a single task"),
    }
}

/// Reads commands from standard input, sending each at once; the notifications are printed
/// as they arrive. At the end of input it waits for the tasks sent to end.
fn interactive(connection: Connection) -> anyhow::Result<bool> {
    #[derive(Parser)]
    #[command(no_binary_name = true, disable_help_flag = true)]
    struct Line {
        #[command(subcommand)]
        command: ClientCommand,
    }
    let mut session = Session::start(connection, |n| print_notification(&n))?;
    eprintln!(
        "commands, one per line (e.g. `upload-fap joy.fap`, `play`, `stop`); end with Ctrl-D"
    );
    for line in std::io::stdin().lock().lines() {
        let words = split_words(&line?);
        if words.is_empty() {
            continue;
        }
        let outgoing = Line::try_parse_from(&words)
            .map_err(anyhow::Error::from)
            .and_then(|l| outgoing(&l.command));
        match outgoing {
            Ok(outgoing) => {
                session.send(&outgoing)?;
            }
            Err(e) => eprintln!("{e}"),
        }
    }
    Ok(session.finish())
}

/// Runs a pipeline file, printing what it does.
fn pipeline(connection: &mut Connection, config: &Path, text: &str) -> anyhow::Result<bool> {
    let pipeline = Pipeline::read(config)?;
    let xface = std::env::current_exe()?;
    let file = config.display().to_string();
    Ok(
        pipeline.run(connection, &file, text, &xface, &mut |event| match event {
            PipelineEvent::Description(text) | PipelineEvent::Running(text) => {
                eprintln!("pipeline: {text}");
            }
            PipelineEvent::Notified(n) => print_notification(&n),
            PipelineEvent::Stopped(at) => {
                eprintln!("{at}: the player answered ERROR; the pipeline stops");
            }
        })?,
    )
}

/// Prints a notification as it comes. A callback cannot fail the task it reports on, so a
/// standard output that cannot be written loses the line, not the session.
fn print_notification(notification: &impl std::fmt::Display) {
    let _ = super::write_stdout(format_args!("{notification}\n"));
}
