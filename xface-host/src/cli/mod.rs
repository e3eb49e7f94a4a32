//! Command-line interface: argument definitions and dispatch.
//!
//! Exit codes: 0 success, 1 the input was read and has problems (`face check`), 2 the
//! command failed.

/// `println!` that fails with a [`StdoutError`] instead of panicking when standard output
/// cannot be written (a closed pipe, a full disk); for functions returning `anyhow::Result`.
macro_rules! outln {
    () => {
        $crate::cli::write_stdout(format_args!("\n"))?
    };
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!("{}\n", format_args!($($arg)*)))?
    };
}

/// `print!` as [`outln!`] is `println!`.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!($($arg)*))?
    };
}

mod animate;
mod args;
mod bench;
mod builtin;
mod client;
mod compare;
mod deform;
mod demo;
mod edit;
mod export;
mod face;
mod fap;
mod fdp;
mod fit;
mod pho;
mod play;
mod plugins;
mod render;
mod serve;
mod sweep;
mod track;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{CommandFactory, Parser, Subcommand};
use xface_host::config::DeformerChoice;
use xface_host::face::{LoadOptions, LoadedFace, open_face};
use xface_host::plugins::Registry;

/// Xface-rs: MPEG-4 talking heads — faces, FAP streams, deformers.
#[derive(Parser, Debug)]
#[command(name = "xface", version = version(), about, propagate_version = true)]
pub struct Cli {
    /// Load a plugin library of deformers and/or animation sources (repeatable); the folders
    /// in XFACE_PLUGIN_PATH are searched too.
    #[arg(long = "plugin", value_name = "PATH", global = true)]
    plugins: Vec<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// MPEG-4 FAP files (.fap).
    #[command(subcommand)]
    Fap(fap::FapCommand),
    /// Xface face definition files (.fdp).
    #[command(subcommand)]
    Fdp(fdp::FdpCommand),
    /// Face configs (.face.ron).
    #[command(subcommand)]
    Face(face::FaceCommand),
    /// Phoneme timing files (Xface, MBROLA, Greta/MARY .pho, MaryXML, Furhat JSON, Festival).
    #[command(subcommand)]
    Pho(pho::PhoCommand),
    /// Deformer and animation source plugins.
    #[command(subcommand)]
    Plugins(plugins::PluginsCommand),
    /// Deform a face by a FAP file and write the mesh as OBJ.
    Deform(deform::DeformArgs),
    /// Export the face, its morph targets and its animation as glTF 2.0 (.glb or .gltf), for
    /// Blender, three.js and any glTF viewer.
    Export(Box<export::ExportArgs>),
    /// Fit FAP values to target shapes (OBJs, feature-point positions, a blendshape take):
    /// the inverse of deforming, written as a FAP file.
    Fit(Box<fit::FitArgs>),
    /// Time the per-frame path of a face playing a FAP file.
    Bench(bench::BenchArgs),
    /// Sample animation sources (FAP, .anim, phonemes, ARKit, video, layers) into a FAP file.
    Bake(animate::BakeArgs),
    /// Track a video of a face into a FAP file: MediaPipe's face mesh (needs the Python bridge
    /// and `pip install mediapipe==0.10.14`).
    Track(track::TrackArgs),
    /// The main job: the built-in head performing a short sequence, rendered to demo.mp4
    /// (installing lavapipe, ffmpeg and Festival first when run as root without them).
    Demo(demo::DemoArgs),
    /// Compare deformers on the same animation: metrics, plots and pictures in a report.
    Compare(Box<compare::CompareArgs>),
    /// Render the face animated, headless: to MP4 (with audio), PNG, GIF or PNG frames.
    Render(Box<render::RenderArgs>),
    /// Play the face animated in a window, in real time, with its audio.
    Play(Box<play::PlayArgs>),
    /// Speak text with a TTS engine (Festival by default): a WAV, its phonemes and the
    /// lip-synced animation as a FAP file.
    Say(animate::SayArgs),
    /// The player remote-controlled over Xface's TCP/XML protocol (headless).
    Serve(Box<serve::ServeArgs>),
    /// Drive a player over Xface's TCP/XML protocol: one task, interactive, or a pipeline.
    Client(client::ClientArgs),
    /// The face editor: feature points, FAPU, zones, regions and deformers, morph targets,
    /// with a live preview (a window; `xface fdp auto-zones|fapu|mirror` do its operations
    /// without one).
    Edit(edit::EditArgs),
    /// Deformer studies over a corpus of faces × animations × deformer settings, run here or
    /// as a Slurm job array: plan, run, slurm, merge, status.
    #[command(subcommand)]
    Sweep(sweep::SweepCommand),
    /// The built-in meshes.
    #[command(subcommand)]
    Builtin(builtin::BuiltinCommand),
    /// Print a shell completion script: `xface completions bash > /etc/bash_completion.d/xface`
    /// (zsh: into a folder of `$fpath` as `_xface`; fish: `~/.config/fish/completions/xface.fish`).
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff): `xface man > xface.1; man ./xface.1`; with `--dir`, write
    /// a page per command and subcommand there (`xface.1`, `xface-render.1`, `xface-fap-info.1`, …).
    Man {
        /// The folder to write every page into.
        #[arg(long, value_name = "DIR")]
        dir: Option<PathBuf>,
    },
}

/// Standard output that could not be written. A reader that stopped early (`| head`) ends the
/// command quietly ([`StdoutError::is_closed_pipe`]); anything else (a full disk) is an error.
#[derive(Debug, thiserror::Error)]
#[error("cannot write to standard output")]
pub struct StdoutError(#[from] std::io::Error);

impl StdoutError {
    /// The reader closed its end: not the command's failure.
    pub fn is_closed_pipe(&self) -> bool {
        self.0.kind() == std::io::ErrorKind::BrokenPipe
    }
}

/// Writes to standard output, flushed, so that every failure is seen where it happens.
pub fn write_stdout(text: std::fmt::Arguments) -> Result<(), StdoutError> {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    stdout.write_fmt(text)?;
    stdout.flush()?;
    Ok(())
}

/// Writes generated bytes to standard output.
fn print_bytes(bytes: &[u8]) -> anyhow::Result<ExitCode> {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    stdout
        .write_all(bytes)
        .and_then(|()| stdout.flush())
        .map_err(StdoutError)?;
    Ok(ExitCode::SUCCESS)
}

/// Writes the page of `command` (named `name`, e.g. `xface-fap-info`) and of each of its
/// subcommands into `dir`; returns how many.
fn man_pages(command: clap::Command, name: &str, dir: &Path) -> anyhow::Result<usize> {
    let command = command.name(name.to_owned());
    let mut page = Vec::new();
    clap_mangen::Man::new(command.clone()).render(&mut page)?;
    write_file(&dir.join(format!("{name}.1")), &page, true)?;
    let mut written = 1;
    for sub in command.get_subcommands().filter(|s| s.get_name() != "help") {
        written += man_pages(sub.clone(), &format!("{name}-{}", sub.get_name()), dir)?;
    }
    Ok(written)
}

/// The version line: the program's and the plugin ABI's.
fn version() -> &'static str {
    static LINE: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    LINE.get_or_init(|| {
        format!(
            "{} (plugin ABI {})",
            env!("CARGO_PKG_VERSION"),
            xface_host::plugin_api::ffi::PLUGIN_ABI_VERSION
        )
    })
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Fap(command) => fap::run(command),
        Command::Fdp(command) => fdp::run(command),
        Command::Face(command) => face::run(command, &registry(&cli.plugins)?),
        Command::Pho(command) => pho::run(command),
        Command::Plugins(command) => plugins::run(command, &registry(&cli.plugins)?),
        Command::Deform(args) => deform::run(args, &registry(&cli.plugins)?),
        Command::Export(args) => export::run(*args, &registry(&cli.plugins)?),
        Command::Bench(args) => bench::run(args, &registry(&cli.plugins)?),
        Command::Fit(args) => fit::run(*args, &registry(&cli.plugins)?),
        Command::Bake(args) => animate::bake(args, &registry(&cli.plugins)?),
        Command::Track(args) => track::run(args),
        Command::Compare(args) => {
            compare::run(*args, &registry(&cli.plugins)?, std::env::args().collect())
        }
        Command::Demo(args) => demo::run(args, &registry(&cli.plugins)?),
        Command::Render(args) => render::run(*args, &registry(&cli.plugins)?),
        Command::Play(args) => play::run(*args, &registry(&cli.plugins)?),
        Command::Say(args) => animate::say(args, &registry(&cli.plugins)?),
        Command::Serve(args) => serve::run(*args, registry(&cli.plugins)?),
        Command::Client(args) => client::run(args),
        Command::Builtin(command) => builtin::run(command),
        Command::Sweep(command) => sweep::run(command, &cli.plugins),
        Command::Edit(args) => edit::run(args, registry(&cli.plugins)?),
        Command::Completions { shell } => {
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut Cli::command(), "xface", &mut script);
            print_bytes(&script)
        }
        Command::Man { dir: None } => {
            let mut page = Vec::new();
            clap_mangen::Man::new(Cli::command()).render(&mut page)?;
            print_bytes(&page)
        }
        Command::Man { dir: Some(dir) } => {
            std::fs::create_dir_all(&dir)?;
            let written = man_pages(Cli::command(), "xface", &dir)?;
            outln!("wrote {written} manual pages into {}", dir.display());
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// The built-in deformers, the libraries in `XFACE_PLUGIN_PATH`, and those given with
/// `--plugin`. A library named on the command line must load; one found on the path that does
/// not is reported and skipped.
fn registry(plugins: &[PathBuf]) -> anyhow::Result<Registry> {
    let (registry, skipped) = Registry::with_plugins(plugins)?;
    for error in skipped {
        eprintln!("warning: {error}");
    }
    Ok(registry)
}

/// Which deformer to use for every region, from `--deformer NAME` and `--params RON`.
#[derive(clap::Args, Debug, Clone, Default)]
struct DeformerOverride {
    /// Use this deformer for every region (e.g. raised-cosine, rbf, ffd, or a plugin's).
    #[arg(long, conflicts_with = "preset")]
    deformer: Option<String>,
    /// Use the config's preset of this name for every region (e.g. rbf, ffd).
    #[arg(long)]
    preset: Option<String>,
    /// Params for --deformer, as RON, e.g. "(support: 40.0)".
    #[arg(long, requires = "deformer")]
    params: Option<String>,
}

impl DeformerOverride {
    fn options(&self) -> anyhow::Result<LoadOptions> {
        let deformer = match &self.deformer {
            Some(name) => {
                Some(DeformerChoice::new(name, self.params.as_deref()).context("--params")?)
            }
            None => None,
        };
        Ok(LoadOptions {
            deformer,
            preset: self.preset.clone(),
            regions: None,
        })
    }
}

/// Loads a face (the built-in head when `config` is `None`), printing its warnings.
fn open(
    config: Option<&Path>,
    registry: &Registry,
    options: &LoadOptions,
) -> anyhow::Result<LoadedFace> {
    let loaded = open_face(config, registry, options)?;
    for warning in &loaded.warnings {
        eprintln!("warning: {warning}");
    }
    Ok(loaded)
}

/// Where a command writes its result, and whether it may replace an existing file.
#[derive(clap::Args, Debug)]
struct Output {
    /// The file to write.
    #[arg(short, long)]
    output: PathBuf,
    /// Replace the output file if it exists (by default an existing file is never touched).
    #[arg(long)]
    force: bool,
}

impl Output {
    /// Writes `contents` to the output file (see [`write_file`]).
    fn write(&self, contents: &str) -> anyhow::Result<()> {
        write_file(&self.output, contents, self.force)
    }
}

/// Writes `contents` to `path`, refusing to replace a file unless `force`
/// ([`xface_host::files::write_atomic`]: a failure leaves no half-written output).
fn write_file(path: &Path, contents: impl AsRef<[u8]>, force: bool) -> anyhow::Result<()> {
    Ok(xface_host::files::write_atomic(
        path,
        contents.as_ref(),
        force,
    )?)
}

/// A progress bar of frames for long work, on standard error.
struct Bar(indicatif::ProgressBar);

impl Bar {
    fn new(template: &str) -> Bar {
        let style = indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
        Bar(indicatif::ProgressBar::hidden().with_style(style))
    }

    /// Frames, with their rate and the time left.
    fn frames() -> Bar {
        Bar::new("{bar:40} {pos}/{len} frames {per_sec} {eta}")
    }

    /// Shows `done` of `total`, drawing from the first call on.
    fn show(&self, done: u64, total: u64) {
        self.0.set_length(total);
        self.0
            .set_draw_target(indicatif::ProgressDrawTarget::stderr());
        self.0.set_position(done);
    }
}

impl xface_host::animation::sampling::Progress for Bar {
    fn start(&mut self, total: u32) {
        self.0.set_length(u64::from(total));
        self.0
            .set_draw_target(indicatif::ProgressDrawTarget::stderr());
    }

    fn tick(&mut self) {
        self.0.inc(1);
    }

    fn finish(&mut self) {
        self.0.finish_and_clear();
    }

    fn notice(&mut self, message: &str) {
        self.0.suspend(|| eprintln!("{message}"));
    }
}

/// Prints what a source fell back on.
fn print_notices(notices: impl IntoIterator<Item = String>) {
    for notice in notices {
        eprintln!("notice: {notice}");
    }
}
