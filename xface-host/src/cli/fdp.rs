//! `xface fdp …`

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Subcommand;

use xface_host::config::fdp::{export_fdp, import_fdp};
use xface_host::config::{ConfigFile, PathRebase, to_ron};
use xface_host::formats::fdp::{read_fdp_file, write_fdp};

use super::Output;

#[derive(Subcommand, Debug)]
pub enum FdpCommand {
    /// Convert an Xface .fdp into a face config (RON).
    Import {
        /// The .fdp file.
        file: PathBuf,
        #[command(flatten)]
        output: Output,
        /// Name of the face (default: the file name without extension).
        #[arg(long)]
        name: Option<String>,
    },
    /// Convert a face config back to an Xface .fdp.
    Export {
        /// The face config.
        config: PathBuf,
        #[command(flatten)]
        output: Output,
    },
}

pub fn run(command: FdpCommand) -> anyhow::Result<ExitCode> {
    match command {
        FdpCommand::Import { file, output, name } => {
            let fdp = read_fdp_file(&file)?;
            let name = name.unwrap_or_else(|| stem(&file));
            let paths = rebase(&file, &output.output)?;
            let config = import_fdp(&fdp, &name, &paths)
                .with_context(|| format!("cannot import {}", file.display()))?;
            output.write(&to_ron(&config))?;
            let zones: usize = config.regions.iter().map(|r| r.points.len()).sum();
            let influences: usize = config
                .regions
                .iter()
                .flat_map(|r| &r.points)
                .map(|p| p.influences.len())
                .sum();
            println!(
                "wrote {}: {} feature-point zones in {} regions, {} influences, {} morph targets",
                output.output.display(),
                zones,
                config.regions.len(),
                influences,
                config.morph_targets.len()
            );
            Ok(ExitCode::SUCCESS)
        }
        FdpCommand::Export { config, output } => {
            let file = ConfigFile::read(&config)?;
            let paths = rebase(&config, &output.output)?;
            let exported = export_fdp(&file, &paths)
                .with_context(|| format!("cannot export {}", config.display()))?;
            for warning in &exported.warnings {
                eprintln!("warning: {warning}");
            }
            output.write(&write_fdp(&exported.fdp))?;
            println!(
                "wrote {}: {} feature-point zones",
                output.output.display(),
                exported.fdp.items.len()
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn stem(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    name.split('.').next().unwrap_or(&name).to_owned()
}

/// Rewrites paths written relative to `input` so they stay right when written into `output`.
fn rebase(input: &Path, output: &Path) -> anyhow::Result<PathRebase> {
    let folder = |p: &Path| match p.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.to_owned(),
        _ => PathBuf::from("."),
    };
    let (from, to) = (folder(input), folder(output));
    PathRebase::new(&from, &to)
        .with_context(|| format!("cannot relate {} to {}", from.display(), to.display()))
}
