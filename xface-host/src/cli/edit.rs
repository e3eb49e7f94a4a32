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
    /// A face config (.face.ron) to edit, a bare mesh (.obj) to start a config for, or a face
    /// the binary carries (`builtin:procedural`); none starts from the default face's config.
    file: Option<PathBuf>,
    /// Where a new config is saved (for a mesh: `<mesh name>.face.ron` here; for a built-in
    /// face: its config's file name here, e.g. `makehuman-head.face.ron`).
    #[arg(short, long)]
    output: Option<PathBuf>,
}

pub fn run(args: EditArgs, registry: Registry) -> anyhow::Result<ExitCode> {
    let carried = xface_host::builtin::carried(args.file.as_deref()).transpose()?;
    let session = match (&args.file, carried) {
        (_, Some((name, text))) => {
            // A face the binary carries is saved as a new file here, named after its own.
            let file_name = Path::new(name).file_name().unwrap_or_default();
            let path = args
                .output
                .clone()
                .unwrap_or_else(|| PathBuf::from(file_name));
            refuse_existing(&path)?;
            EditSession::from_config(ConfigFile::parse(text.to_owned(), &path)?)
        }
        (Some(file), None) => {
            let session = EditSession::open(file, args.output.as_deref())?;
            if session.is_dirty() {
                refuse_existing(session.path())?;
            }
            session
        }
        (None, None) => unreachable!("with no file, the default face is carried"),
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
