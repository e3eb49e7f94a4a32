//! `xface builtin …`

use std::process::ExitCode;

use clap::Subcommand;
use xface_host::builtin::{HeadShape, generate};
use xface_host::config::{FeaturePointConfig, Pivots, to_ron_line};
use xface_host::mesh::to_obj;

use super::Output;

#[derive(Subcommand, Debug)]
pub enum BuiltinCommand {
    /// Write a built-in mesh as OBJ (to look at it in Blender or MeshLab).
    Export {
        /// Which: `makehuman-head` (the default face's) or `head` (the procedural head).
        name: String,
        #[command(flatten)]
        output: Output,
        /// Width relative to the default head, 0.8 to 1.2.
        #[arg(long, default_value_t = 1.0)]
        width: f32,
        /// Varies the features a little; 0 is the default head.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Print the feature points a built-in mesh places by construction, as config entries.
    Points {
        /// Which: `makehuman-head` (the default face's) or `head` (the procedural head).
        name: String,
        /// Width relative to the default head, 0.8 to 1.2.
        #[arg(long, default_value_t = 1.0)]
        width: f32,
        /// Varies the features a little; 0 is the default head.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

pub fn run(command: BuiltinCommand) -> anyhow::Result<ExitCode> {
    let (name, output, width, seed) = match command {
        BuiltinCommand::Export {
            name,
            output,
            width,
            seed,
        } => (name, output, width, seed),
        BuiltinCommand::Points { name, width, seed } => {
            let built = generate(&name, &HeadShape { width, seed })?;
            outln!("    feature_points: [");
            for p in &built.feature_points {
                let point = FeaturePointConfig {
                    point: p.point.to_string(),
                    part: p.part.to_owned(),
                    vertex: p.vertex,
                };
                outln!("        {},", to_ron_line(&point));
            }
            outln!("    ],");
            let lids = built.upper_lids.iter().filter(|lid| !lid.is_empty());
            for (point, lid) in ["3.1", "3.2"].iter().zip(lids) {
                let list: Vec<String> = lid.iter().map(u32::to_string).collect();
                outln!("    // zone of {point}: Indices([{}])", list.join(", "));
            }
            let [left, right] = built.eye_centres;
            let pivots = Pivots {
                left_eye: Some(left),
                right_eye: Some(right),
                jaw: None,
                head: Some(built.head_pivot),
            };
            outln!("    pivots: {},", to_ron_line(&pivots));
            return Ok(ExitCode::SUCCESS);
        }
    };
    let built = generate(&name, &HeadShape { width, seed })?;
    let mesh = &built.mesh;
    let comment = format!(
        "Xface-rs built-in mesh `{name}` (width {width}, seed {seed}); millimetres, +y up, +z toward the viewer"
    );
    output.write(&to_obj(mesh, &mesh.positions, &comment))?;
    let summary: Vec<String> = mesh
        .parts
        .iter()
        .map(|p| format!("{} {} triangles", p.name, p.triangles.len()))
        .collect();
    outln!(
        "wrote {}: {} vertices; {}",
        output.output.display(),
        mesh.positions.len(),
        summary.join(", ")
    );
    Ok(ExitCode::SUCCESS)
}
