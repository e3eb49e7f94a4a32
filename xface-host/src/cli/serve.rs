//! `xface serve`: the player remote-controlled over Xface's TCP/XML protocol.
//!
//! The server is [`xface_host::net::server`]; here its flags become a `ServerConfig`, its
//! events are logged, and `--window` shows its stage.

use std::io::Write;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::bail;
use xface_host::net::server::{Server, ServerConfig, ServerEvent, ServerHandle};
use xface_host::plugins::Registry;
use xface_host::render::window::{self, has_display};

use super::DeformerOverride;
use super::args::{parse_size, size_text};

/// The largest value of a size setting (KiB or MiB): 2^20, so that in bytes it cannot wrap.
const MAX_SIZE_SETTING: u64 = 1 << 20;
const KIB: u64 = 1024;
const MIB: u64 = 1024 * 1024;

/// The library's defaults, which the flags' defaults are.
fn defaults() -> ServerConfig {
    ServerConfig::default()
}

#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    /// The TCP port; 0 picks a free one (the line `listening on ADDRESS` says which).
    #[arg(long, default_value_t = defaults().address.port())]
    port: u16,
    /// The address to listen on. Loopback by default: another address lets other machines
    /// drive this player.
    #[arg(long, default_value_t = defaults().address.ip())]
    bind: IpAddr,
    /// The face config (.face.ron); the built-in head when left out.
    #[arg(long)]
    face: Option<PathBuf>,
    #[command(flatten)]
    deformer: DeformerOverride,
    /// Render what plays into this folder: each playback's PNG frames (and its WAV) in a
    /// folder `playback-N`, RENDER_FRAME's PNGs, SAVE_AVI's videos. Without it playback
    /// deforms the face in real time and draws nothing.
    #[arg(short, long, value_name = "DIR")]
    output: Option<PathBuf>,
    /// Play headless (the default; accepted so scripts can say so).
    #[arg(long, conflicts_with = "window")]
    headless: bool,
    /// Show the face in a window as it plays, with its audio (as XfacePlayer did).
    #[arg(long)]
    window: bool,
    /// A folder clients may LOAD_* files from (repeatable); the current folder when none is
    /// given. The upload folder is always allowed.
    #[arg(long = "allow", value_name = "DIR")]
    allow: Vec<PathBuf>,
    /// Where uploads are saved; a temporary folder, removed at exit, when left out.
    #[arg(long, value_name = "DIR")]
    upload_dir: Option<PathBuf>,
    /// Play as fast as the machine can instead of in real time.
    #[arg(long)]
    fast: bool,
    /// Image size of renders, WIDTHxHEIGHT.
    #[arg(long, default_value = size_text(defaults().size), value_parser = parse_size)]
    size: (u32, u32),
    /// The longest message accepted, in KiB (a longer one gets ERROR and the socket closed).
    #[arg(long, default_value_t = defaults().max_message as u64 / KIB, value_parser = clap::value_parser!(u64).range(1..=MAX_SIZE_SETTING))]
    max_message_kib: u64,
    /// The largest UPLOAD_WAV accepted, in MiB.
    #[arg(long, default_value_t = defaults().max_upload / MIB, value_parser = clap::value_parser!(u64).range(1..=MAX_SIZE_SETTING))]
    max_upload_mib: u64,
    /// Close a client's socket after this many seconds without a byte from it while none of
    /// its tasks is waiting or running.
    #[arg(long, default_value_t = defaults().idle_timeout.as_secs())]
    idle_timeout: u64,
    /// The most clients connected at once; more are refused with ERROR.
    #[arg(long, default_value_t = defaults().max_clients)]
    max_clients: usize,
    /// Obey KILL_APP. By default it gets ERROR, so one client cannot stop the player for all.
    #[arg(long)]
    allow_kill: bool,
    /// The most tasks of one client waiting or running; more get ERROR.
    #[arg(long, default_value_t = defaults().max_queued_tasks)]
    max_queued_tasks: usize,
    /// What one client's uploads may take in all, in MiB (each client uploads into a folder
    /// of its own).
    #[arg(long, default_value_t = defaults().upload_quota / MIB, value_parser = clap::value_parser!(u64).range(1..=MAX_SIZE_SETTING))]
    upload_quota_mib: u64,
    /// The most files one client may upload.
    #[arg(long, default_value_t = defaults().max_upload_files)]
    max_upload_files: usize,
    /// Seconds a message may take to arrive once its first byte has; a client that trickles
    /// slower is closed.
    #[arg(long, default_value_t = defaults().message_deadline.as_secs())]
    message_deadline: u64,
}

pub fn run(args: ServeArgs, registry: Registry) -> anyhow::Result<ExitCode> {
    if args.window && !has_display() {
        bail!(
            "no display (neither DISPLAY nor WAYLAND_DISPLAY is set) for --window: serve headless (leave it out, with -o DIR to render), or run under `xvfb-run`"
        );
    }
    let config = ServerConfig {
        address: SocketAddr::new(args.bind, args.port),
        face: args.face.clone(),
        load: args.deformer.options()?,
        output: args.output.clone(),
        show: args.window,
        allow: args.allow.clone(),
        upload_dir: args.upload_dir.clone(),
        fast: args.fast,
        size: args.size,
        max_message: usize::try_from(args.max_message_kib.saturating_mul(KIB))
            .unwrap_or(usize::MAX),
        max_upload: args.max_upload_mib.saturating_mul(MIB),
        idle_timeout: Duration::from_secs(args.idle_timeout.max(1)),
        max_clients: args.max_clients.max(1),
        allow_kill: args.allow_kill,
        max_queued_tasks: args.max_queued_tasks.max(1),
        upload_quota: args.upload_quota_mib.saturating_mul(MIB),
        max_upload_files: args.max_upload_files,
        message_deadline: Duration::from_secs(args.message_deadline.max(1)),
    };
    let server = Server::spawn(config, registry.clone())?;
    outln!(
        "xface serve: listening on {}; loads from {}; uploads into {}{}",
        server.local_addr(),
        server
            .allowed()
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        server.uploads().display(),
        args.output
            .as_ref()
            .map(|o| format!("; renders into {}", o.display()))
            .unwrap_or_default()
    );
    std::io::stdout().flush()?;
    match server.stage().cloned() {
        None => {
            for event in server.events() {
                if log(&event) {
                    break;
                }
            }
        }
        Some(stage) => {
            let frames = window::show_stage(
                stage,
                &registry,
                args.size,
                &mut || drain(&server),
                &mut |notice| eprintln!("xface serve: {notice}"),
            )?;
            outln!("xface serve: the window closed after {frames} frames drawn");
        }
    }
    server.shutdown();
    Ok(ExitCode::SUCCESS)
}

/// Logs what is worth a look; returns whether a client asked the server to stop.
fn log(event: &ServerEvent) -> bool {
    if !event.is_routine() {
        eprintln!("xface serve: {event}");
    }
    matches!(event, ServerEvent::KillRequested { .. })
}

/// Logs the events so far; returns whether to go on.
fn drain(server: &ServerHandle) -> bool {
    !server.events().try_iter().any(|event| log(&event))
}
