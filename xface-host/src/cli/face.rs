//! `xface face …`

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Subcommand;

use xface_host::config::{
    ConfigError, ConfigFile, FaceCheck, FapuConfig, MeshStatus, MorphCategory, check_face,
};

#[derive(Subcommand, Debug)]
pub enum FaceCommand {
    /// Check a face config: summarise it and report every problem. Exits 0 only when there
    /// are none.
    Check {
        /// The face config (.face.ron).
        config: PathBuf,
    },
}

pub fn run(command: FaceCommand) -> anyhow::Result<ExitCode> {
    let FaceCommand::Check { config } = command;
    let file = match ConfigFile::read(&config) {
        Ok(file) => file,
        Err(ConfigError::Invalid(problems)) => {
            println!("{}: not a valid face config", config.display());
            print_problems(&problems);
            return Ok(ExitCode::from(1));
        }
        Err(e) => return Err(e.into()),
    };
    let check = check_face(&file);
    print!("{}", summary(&file, &check));
    if !check.warnings.is_empty() {
        println!("warnings ({}):", check.warnings.len());
        for warning in &check.warnings {
            println!("  {warning}");
        }
    }
    if check.problems.is_empty() {
        println!("ok: no problems");
        Ok(ExitCode::SUCCESS)
    } else {
        print_problems(&check.problems);
        Ok(ExitCode::from(1))
    }
}

fn print_problems(problems: &[xface_host::config::Problem]) {
    println!("problems ({}):", problems.len());
    for problem in problems {
        println!("  {problem}");
    }
}

fn summary(file: &ConfigFile, check: &FaceCheck) -> String {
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
    for region in &config.regions {
        let influences: usize = region.points.iter().map(|p| p.influences.len()).sum();
        out += &format!(
            "    {:<14} on {:<14} deformer {:<14} {:>3} points {:>3} influences\n",
            region.name,
            region.part,
            region.deformer,
            region.points.len(),
            influences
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
    out
}
