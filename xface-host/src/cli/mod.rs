//! Command-line interface: argument definitions and dispatch.
//!
//! Exit codes: 0 success, 1 the input was read and has problems (`face check`), 2 the
//! command failed.

mod animate;
mod bench;
mod builtin;
mod client;
mod compare;
mod deform;
mod demo;
mod edit;
mod face;
mod fap;
mod fdp;
mod pho;
mod play;
mod plugins;
mod render;
mod serve;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::bail;
use clap::{Parser, Subcommand};
use xface_host::config::{ConfigFile, DeformerChoice};
use xface_host::face::{Face, LoadOptions, load_face};
use xface_host::plugins::Registry;

/// Xface-rs: MPEG-4 talking heads — faces, FAP streams, deformers.
#[derive(Parser, Debug)]
#[command(name = "xface", version, about, propagate_version = true)]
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
    /// Phoneme timing files (Xface .pho, MBROLA .pho, Festival segments).
    #[command(subcommand)]
    Pho(pho::PhoCommand),
    /// Deformer and animation source plugins.
    #[command(subcommand)]
    Plugins(plugins::PluginsCommand),
    /// Deform a face by a FAP file and write the mesh as OBJ.
    Deform(deform::DeformArgs),
    /// Time the per-frame path of a face playing a FAP file.
    Bench(bench::BenchArgs),
    /// Sample animation sources (FAP, .anim, phonemes, ARKit, layers) into a FAP file.
    Bake(animate::BakeArgs),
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
    /// The built-in meshes.
    #[command(subcommand)]
    Builtin(builtin::BuiltinCommand),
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
        Command::Bench(args) => bench::run(args, &registry(&cli.plugins)?),
        Command::Bake(args) => animate::bake(args, &registry(&cli.plugins)?),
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
        Command::Edit(args) => edit::run(args, registry(&cli.plugins)?),
    }
}

/// The built-in deformers, the libraries in `XFACE_PLUGIN_PATH`, and those given with
/// `--plugin`. A library named on the command line must load; one found on the path that does
/// not is reported and skipped.
fn registry(plugins: &[PathBuf]) -> anyhow::Result<Registry> {
    let mut registry = Registry::with_builtins();
    for error in registry.load_plugin_path() {
        eprintln!("warning: {error}");
    }
    for path in plugins {
        registry.load_library(path)?;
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
        let params = match &self.params {
            Some(text) => Some(
                ron::value::RawValue::from_boxed_ron(text.clone().into_boxed_str())
                    .map_err(|e| anyhow::anyhow!("--params is not valid RON: {e}"))?,
            ),
            None => None,
        };
        let deformer = self
            .deformer
            .clone()
            .map(|name| DeformerChoice { name, params });
        Ok(LoadOptions {
            deformer,
            preset: self.preset.clone(),
            regions: None,
        })
    }
}

/// Reads a face config; with none given, the built-in head's, which the binary carries.
fn read_config(config: Option<&Path>) -> Result<ConfigFile, xface_host::config::ConfigError> {
    match config {
        Some(path) => ConfigFile::read(path),
        None => ConfigFile::parse(
            xface_host::builtin::HEAD_CONFIG.to_owned(),
            Path::new(xface_host::builtin::HEAD_CONFIG_NAME),
        ),
    }
}

/// How a face config is named in messages.
fn config_name(config: Option<&Path>) -> String {
    config.map_or_else(
        || {
            format!(
                "the built-in head ({})",
                xface_host::builtin::HEAD_CONFIG_NAME
            )
        },
        |path| path.display().to_string(),
    )
}

/// Loads a face (the built-in head when `config` is `None`), or fails with every problem found.
fn load(config: Option<&Path>, registry: &Registry, options: &LoadOptions) -> anyhow::Result<Face> {
    load_file(&read_config(config)?, config, registry, options)
}

/// Loads the face of a config read already (named `config` in messages).
fn load_file(
    file: &ConfigFile,
    config: Option<&Path>,
    registry: &Registry,
    options: &LoadOptions,
) -> anyhow::Result<Face> {
    let (check, face) = load_face(file, registry, options);
    for warning in &check.warnings {
        eprintln!("warning: {warning}");
    }
    match face {
        Some(face) => Ok(face),
        None => {
            let problems: Vec<String> = check.problems.iter().map(|p| format!("  {p}")).collect();
            bail!(
                "{} does not load ({} problems):\n{}",
                config_name(config),
                problems.len(),
                problems.join("\n")
            )
        }
    }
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

/// Writes `contents` to `path`, refusing to replace a file unless `force`. Writes to a
/// temporary file in the same folder first, then renames it, so a failure leaves no
/// half-written output and two writers never share a temporary file.
pub fn write_file(path: &Path, contents: impl AsRef<[u8]>, force: bool) -> anyhow::Result<()> {
    Ok(xface_host::files::write_atomic(
        path,
        contents.as_ref(),
        force,
    )?)
}
