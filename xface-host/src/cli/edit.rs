//! `xface edit`

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use xface_host::config::ConfigFile;
use xface_host::edit::EditSession;
use xface_host::plugins::Registry;

/// Arguments of `xface edit`.
#[derive(clap::Args, Debug)]
pub struct EditArgs {
    /// A face config (.face.ron) to edit, or a bare mesh (.obj) to start a config for; none
    /// starts from the built-in head's config.
    file: Option<PathBuf>,
    /// Where a new config is saved (for a mesh: `<mesh name>.face.ron` here; for the built-in
    /// head: `builtin-head.face.ron` here).
    #[arg(short, long)]
    output: Option<PathBuf>,
}

pub fn run(args: EditArgs, registry: Registry) -> anyhow::Result<ExitCode> {
    let session = match &args.file {
        Some(file) => {
            let session = EditSession::open(file, args.output.as_deref())?;
            if session.is_dirty() {
                refuse_existing(session.path())?;
            }
            session
        }
        None => {
            let path = args
                .output
                .clone()
                .unwrap_or_else(|| PathBuf::from("builtin-head.face.ron"));
            refuse_existing(&path)?;
            let file = ConfigFile::parse(xface_host::builtin::HEAD_CONFIG.to_owned(), &path)?;
            EditSession::from_config(file)
        }
    };
    for field in session.unknown_fields() {
        eprintln!("warning: {field} (Save refuses to drop it; Save as writes a file without it)");
    }
    eprintln!("editing {}", session.path().display());
    xface_host::edit::ui::run(session, registry)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .context("the editor needs a display (run it under a desktop, or xvfb-run)")?;
    Ok(ExitCode::SUCCESS)
}

/// A new config must not land on a file that exists.
fn refuse_existing(path: &Path) -> anyhow::Result<()> {
    if path.exists() {
        bail!(
            "{} already exists: edit it with `xface edit {}`, or name another file with -o",
            path.display(),
            path.display()
        );
    }
    Ok(())
}
