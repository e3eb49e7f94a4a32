//! Command-line interface: argument definitions and dispatch.
//!
//! Exit codes: 0 success, 1 the input was read and has problems (`face check`), 2 the
//! command failed.

mod face;
mod fap;
mod fdp;
mod pho;

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Parser, Subcommand};

/// Xface-rs: MPEG-4 talking heads — faces, FAP streams, deformers.
#[derive(Parser, Debug)]
#[command(name = "xface", version, about, propagate_version = true)]
pub struct Cli {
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
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Fap(command) => fap::run(command),
        Command::Fdp(command) => fdp::run(command),
        Command::Face(command) => face::run(command),
        Command::Pho(command) => pho::run(command),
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
    /// Writes `contents`, refusing to replace a file unless `--force`. Writes to a temporary
    /// file first, so a failure leaves no half-written output.
    fn write(&self, contents: &str) -> anyhow::Result<()> {
        let path = &self.output;
        if path.exists() && !self.force {
            bail!(
                "{} already exists; pass --force to replace it",
                path.display()
            );
        }
        let folder = match path.parent() {
            Some(dir) if !dir.as_os_str().is_empty() => dir,
            _ => Path::new("."),
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let temporary = folder.join(format!(".{name}.partial"));
        let mut file = fs::File::create(&temporary)
            .with_context(|| format!("cannot write {}", temporary.display()))?;
        file.write_all(contents.as_bytes())
            .and_then(|()| file.sync_all())
            .with_context(|| format!("cannot write {}", temporary.display()))?;
        fs::rename(&temporary, path).with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
    }
}
