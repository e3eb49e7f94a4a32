//! `xface fdp …`

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Subcommand;

use xface_host::config::fdp::{export_fdp, import_fdp};
use xface_host::config::{ConfigFile, FapConventions, FapuConfig, PathRebase, Zone, to_ron};
use xface_host::edit::{EditSession, ops};
use xface_host::formats::fdp::{read_fdp_file, write_fdp};
use xface_host::mpeg4::FeaturePointId;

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
        /// How the face plays FAPs: `xface` reproduces the original engine (its units and
        /// directions, 8 influences per vertex, inner/outer lip FAPs copied), `mpeg4` follows
        /// the standard.
        #[arg(long, value_enum, default_value = "xface")]
        conventions: ConventionsArg,
    },
    /// Convert a face config back to an Xface .fdp.
    Export {
        /// The face config.
        config: PathBuf,
        #[command(flatten)]
        output: Output,
    },
    /// Give feature points zones of influence by distance (the editor's "zone by radius" and
    /// "by geodesic" buttons): every placed point, or those of --point; a point no region has
    /// gets a zone with the FAPs that move it (weight 0.5) in its area's region.
    AutoZones {
        /// The face config.
        config: PathBuf,
        /// Zones of every vertex within this straight-line distance (mesh units).
        #[arg(
            long,
            conflicts_with = "geodesic",
            required_unless_present = "geodesic"
        )]
        radius: Option<f32>,
        /// Zones of every vertex within this distance along the mesh's edges (mesh units); a
        /// lip's zone then stops at the mouth.
        #[arg(long)]
        geodesic: Option<f32>,
        /// Only these feature points (repeatable), e.g. `--point 2.1`.
        #[arg(long = "point", value_name = "POINT")]
        points: Vec<FeaturePointId>,
        /// Write each zone as the vertex list the rule selects, rather than the rule.
        #[arg(long)]
        resolve: bool,
        #[command(flatten)]
        output: Output,
    },
    /// Compute the FAPU from the feature points and print them; with -o, write them into the
    /// config as explicit values. A distance whose points are not placed keeps the config's
    /// explicit value, if it has one.
    Fapu {
        /// The face config.
        config: PathBuf,
        /// Where to write the config with the computed FAPU.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Replace the output file if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Complete a half-defined face from its other half: place each placed point's unplaced
    /// left/right twin at the mirror image (across x = 0), and give each twin the mirrored
    /// zone with the twin FAPs.
    Mirror {
        /// The face config.
        config: PathBuf,
        #[command(flatten)]
        output: Output,
    },
}

pub fn run(command: FdpCommand) -> anyhow::Result<ExitCode> {
    match command {
        FdpCommand::Import {
            file,
            output,
            name,
            conventions,
        } => {
            let fdp = read_fdp_file(&file)?;
            let name = name.unwrap_or_else(|| stem(&file));
            let paths = rebase(&file, &output.output)?;
            let conventions = match conventions {
                ConventionsArg::Xface => FapConventions::Xface,
                ConventionsArg::Mpeg4 => FapConventions::Mpeg4,
            };
            let config = import_fdp(&fdp, &name, &paths, conventions)
                .with_context(|| format!("cannot import {}", file.display()))?;
            output.write(&to_ron(&config))?;
            let zones: usize = config.regions.iter().map(|r| r.points.len()).sum();
            let influences: usize = config
                .regions
                .iter()
                .flat_map(|r| &r.points)
                .map(|p| p.influences.len())
                .sum();
            outln!(
                "wrote {}: {} feature-point zones in {} regions, {} influences, {} morph targets",
                output.output.display(),
                zones,
                config.regions.len(),
                influences,
                config.morph_targets.len()
            );
            outln!("{}", conventions_summary(conventions));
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
            outln!(
                "wrote {}: {} feature-point zones",
                output.output.display(),
                exported.fdp.items.len()
            );
            Ok(ExitCode::SUCCESS)
        }
        FdpCommand::AutoZones {
            config,
            radius,
            geodesic,
            points,
            resolve,
            output,
        } => {
            let rule = match (radius, geodesic) {
                (Some(r), _) => Zone::Radius(r),
                (None, Some(g)) => Zone::Geodesic(g),
                (None, None) => bail!("give --radius or --geodesic"),
            };
            let mut session = open_session(&config)?;
            let report = session.apply("auto zones", |c, m| {
                ops::auto_zones(c, m, &rule, &points, resolve)
            })?;
            save(&mut session, &output)?;
            outln!(
                "wrote {}: {} zones set, {} added{}",
                output.output.display(),
                report.updated,
                report.added,
                if report.regions.is_empty() {
                    String::new()
                } else {
                    format!(" (new regions: {})", report.regions.join(", "))
                }
            );
            if !report.skipped.is_empty() {
                let names: Vec<String> = report.skipped.iter().map(ToString::to_string).collect();
                outln!("no FAP translates {}: no zone given", names.join(", "));
            }
            Ok(ExitCode::SUCCESS)
        }
        FdpCommand::Fapu {
            config,
            output,
            force,
        } => {
            let mut session = open_session(&config)?;
            let estimate = ops::estimate_fapu(session.config(), session.meshes());
            let given = match &session.config().fapu {
                FapuConfig::Explicit(fapu) => Some(*fapu),
                FapuConfig::Computed => None,
            };
            let fapu = session.apply("FAPU from feature points", |c, m| {
                ops::set_fapu_from_points(c, m, given)
            })?;
            for ((name, value), (_, computed)) in fapu.named().into_iter().zip(estimate.named()) {
                let from = if computed.is_some() {
                    "from the feature points"
                } else {
                    "the config's own value (its points are not placed)"
                };
                outln!("{name:<7} {value:<12} {from}");
            }
            if let Some(path) = output {
                save(
                    &mut session,
                    &Output {
                        output: path,
                        force,
                    },
                )?;
                outln!("wrote {}", session.path().display());
            }
            Ok(ExitCode::SUCCESS)
        }
        FdpCommand::Mirror { config, output } => {
            let mut session = open_session(&config)?;
            let report = session.apply("mirror", ops::mirror_all)?;
            save(&mut session, &output)?;
            outln!(
                "wrote {}: {} feature points and {} zones mirrored",
                output.output.display(),
                report.points,
                report.zones
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// How an `.fdp` import may play FAPs.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum ConventionsArg {
    Xface,
    Mpeg4,
}

/// What the import chose, in a line.
fn conventions_summary(conventions: FapConventions) -> &'static str {
    match conventions {
        FapConventions::Xface => {
            "conventions: Xface (the original engine's FAP units and directions, 8 influences per vertex, inner/outer lip FAPs copied; --conventions mpeg4 for the standard's)"
        }
        FapConventions::Mpeg4 => {
            "conventions: MPEG-4 (the standard's FAP units and directions, every influence, no lip FAP copies)"
        }
    }
}

/// A config opened for editing, its meshes loaded; every problem reading it is an error.
fn open_session(config: &Path) -> anyhow::Result<EditSession> {
    let session = EditSession::open(config, None)?;
    for field in session.unknown_fields() {
        eprintln!("warning: {field} (it is not written to the output)");
    }
    Ok(session)
}

fn save(session: &mut EditSession, output: &Output) -> anyhow::Result<()> {
    session.save_as(&output.output, output.force)?;
    Ok(())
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
    PathRebase::between_files(input, output).with_context(|| {
        format!(
            "cannot relate the folders of {} and {}",
            input.display(),
            output.display()
        )
    })
}
