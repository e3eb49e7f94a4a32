//! `xface face …`

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Subcommand;

use xface_host::config::{
    ConfigError, ConfigFile, FaceCheck, FapuConfig, MeshStatus, MorphCategory, Pivots, config_name,
    to_ron_line,
};
use xface_host::face::{Face, load_face};
use xface_host::placement::place_from_file;
use xface_host::plugins::Registry;

use super::DeformerOverride;

#[derive(Subcommand, Debug)]
pub enum FaceCommand {
    /// Check a face config: summarise it and report every problem. Exits 0 only when there
    /// are none.
    Check {
        /// The face config (.face.ron); the built-in head when left out.
        config: Option<PathBuf>,
        #[command(flatten)]
        deformer: DeformerOverride,
    },
    /// Place feature points on a mesh by the rules of a placement file, and print them with
    /// the FAPU they give, as config sections.
    Place {
        /// The placement file (.placement.ron).
        rules: PathBuf,
    },
}

pub fn run(command: FaceCommand, registry: &Registry) -> anyhow::Result<ExitCode> {
    let (config, deformer) = match command {
        FaceCommand::Check { config, deformer } => (config, deformer),
        FaceCommand::Place { rules } => return place(&rules),
    };
    let file = match ConfigFile::read_or_builtin(config.as_deref()) {
        Ok(file) => file,
        Err(ConfigError::Invalid(problems)) => {
            outln!(
                "{}: not a valid face config",
                config_name(config.as_deref())
            );
            print_problems(&problems)?;
            return Ok(ExitCode::from(1));
        }
        Err(e) => return Err(e.into()),
    };
    let (check, face) = load_face(&file, registry, &deformer.options()?);
    out!("{}", summary(&file, &check, face.as_ref()));
    if !check.warnings.is_empty() {
        outln!("warnings ({}):", check.warnings.len());
        for warning in &check.warnings {
            outln!("  {warning}");
        }
    }
    if check.problems.is_empty() {
        outln!("ok: no problems");
        Ok(ExitCode::SUCCESS)
    } else {
        print_problems(&check.problems)?;
        Ok(ExitCode::from(1))
    }
}

fn place(rules: &Path) -> anyhow::Result<ExitCode> {
    let placement = place_from_file(rules)?;
    outln!("    // Placed by `xface face place {}`.", rules.display());
    let fapu = FapuConfig::Explicit(placement.fapu);
    outln!("    fapu: {},", to_ron_line(&fapu));
    outln!("    feature_points: [");
    for point in placement.feature_points() {
        outln!("        {},", to_ron_line(&point));
    }
    outln!("    ],");
    if let Some(head) = placement.head_pivot {
        let pivots = Pivots {
            head: Some(head),
            ..Pivots::default()
        };
        outln!("    pivots: {},", to_ron_line(&pivots));
    }
    Ok(ExitCode::SUCCESS)
}

fn print_problems(problems: &[xface_host::config::Problem]) -> anyhow::Result<()> {
    outln!("problems ({}):", problems.len());
    for problem in problems {
        outln!("  {problem}");
    }
    Ok(())
}

fn summary(file: &ConfigFile, check: &FaceCheck, face: Option<&Face>) -> String {
    let config = &file.config;
    let unknown = || "?".to_owned();
    let mut out = format!(
        "face `{}` (schema {}) from {}\n",
        config.name,
        config.schema,
        file.path.display()
    );
    out += "meshes:\n";
    for mesh in &check.meshes {
        match mesh {
            MeshStatus::Loaded { file, obj, .. } => {
                out += &format!(
                    "  {file}: {} vertices, {} parts\n",
                    obj.mesh.positions.len(),
                    obj.mesh.parts.len()
                );
            }
            MeshStatus::Generated { name, built } => {
                let mesh = &built.mesh;
                out += &format!(
                    "  built-in `{name}`: {} vertices, {} parts\n",
                    mesh.positions.len(),
                    mesh.parts.len()
                );
            }
            MeshStatus::NotLoaded { file, reason, .. } => {
                out += &format!("  {file}: not loaded ({reason})\n")
            }
        }
    }
    out += &format!("parts ({}):\n", check.parts.len());
    out += "    name                  role         vertices  triangles\n";
    for part in &check.parts {
        out += &format!(
            "    {:<20}  {:<11}  {:>8}  {:>9}\n",
            part.name,
            part.role.name(),
            part.vertices.map_or_else(unknown, |v| v.to_string()),
            part.triangles.map_or_else(unknown, |t| t.to_string())
        );
    }
    let source = match config.fapu {
        FapuConfig::Explicit(_) => "given",
        FapuConfig::Computed => "computed from feature points",
    };
    match check.fapu {
        Some(f) => {
            out += &format!(
                "FAPU ({source}): ES0={} IRISD0={} ENS0={} MNS0={} MW0={}\n",
                f.es0, f.irisd0, f.ens0, f.mns0, f.mw0
            )
        }
        None => out += &format!("FAPU ({source}): not available\n"),
    }
    let mut on_parts: Vec<&str> = config
        .feature_points
        .iter()
        .map(|f| f.part.as_str())
        .collect();
    on_parts.sort_unstable();
    on_parts.dedup();
    out += &format!(
        "feature points: {} on {} parts\n",
        config.feature_points.len(),
        on_parts.len()
    );
    out += &format!("regions ({}):\n", config.regions.len());
    let name_width = config
        .regions
        .iter()
        .map(|r| r.name.len())
        .max()
        .unwrap_or(0);
    let part_width = config
        .regions
        .iter()
        .map(|r| r.part.len())
        .max()
        .unwrap_or(0);
    for (r, region) in config.regions.iter().enumerate() {
        let influences: usize = region.points.iter().map(|p| p.influences.len()).sum();
        // Once loaded: the deformer actually bound (an override may replace the config's) and
        // the vertices the zones resolved to.
        let bound = face.and_then(|f| f.regions.get(r));
        let deformer = bound.map_or(region.deformer.as_str(), |b| b.deformer.as_str());
        let vertices = bound.map_or_else(|| "?".to_owned(), |b| b.vertices.len().to_string());
        out += &format!(
            "    {:<name_width$} on {:<part_width$} deformer {:<14} {:>3} points {:>3} influences {:>6} vertices\n",
            region.name,
            region.part,
            deformer,
            region.points.len(),
            influences,
            vertices
        );
    }
    let count = |category| {
        config
            .morph_targets
            .iter()
            .filter(|t| t.category == category)
            .count()
    };
    out += &format!(
        "morph targets: {} ({} visemes, {} expressions, {} modifiers)\n",
        config.morph_targets.len(),
        count(MorphCategory::Viseme),
        count(MorphCategory::Expression),
        count(MorphCategory::Modifier)
    );
    out += &format!("phoneme maps: {}\n", config.phoneme_maps.len());
    if !config.presets.is_empty() {
        let names: Vec<&str> = config.presets.keys().map(String::as_str).collect();
        out += &format!("presets (--preset): {}\n", names.join(", "));
    }
    out
}
