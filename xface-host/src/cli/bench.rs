//! `xface bench`: how long a face takes per frame, on any face and FAP file.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use xface_host::face::bench::{Percentiles, time_frames};
use xface_host::formats::fap::FapSequence;
use xface_host::plugins::Registry;

use super::{DeformerOverride, open};

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// The face config (.face.ron); the built-in head when left out.
    #[arg(long)]
    face: Option<PathBuf>,
    /// The FAP file to play.
    #[arg(long)]
    fap: PathBuf,
    /// How many times to play the whole file.
    #[arg(long, default_value_t = 1000)]
    passes: u32,
    #[command(flatten)]
    deformer: DeformerOverride,
}

pub fn run(args: BenchArgs, registry: &Registry) -> anyhow::Result<ExitCode> {
    let face = open(args.face.as_deref(), registry, &args.deformer.options()?)?.face;
    let sequence = FapSequence::read_file(&args.fap)?;
    if sequence.frames.is_empty() || args.passes == 0 {
        bail!(
            "nothing to time: {} has no frames or --passes is 0",
            args.fap.display()
        );
    }
    let costs = time_frames(&face, &sequence.frames, args.passes);
    let mut deformers: Vec<&str> = face.regions.iter().map(|r| r.deformer.as_str()).collect();
    deformers.sort_unstable();
    deformers.dedup();
    let layout = face.frame_layout();
    outln!(
        "face {}: {} vertices, {} regions ({}), {} controls",
        face.name,
        face.vertex_count(),
        face.regions.len(),
        deformers.join(", "),
        face.control_count(),
    );
    outln!(
        "  product: {} fused weights over {} rows, in {} groups of {} lanes ({:.0} % filled), {:.1} KiB read per frame",
        layout.fused_weights,
        layout.rows,
        layout.lane_groups,
        layout.lanes,
        100.0 * layout.fused_weights as f64 / (layout.lane_groups * layout.lanes).max(1) as f64,
        layout.product_bytes as f64 / 1024.0
    );
    outln!(
        "  normals: {} triangles and {} vertices can change; {:.0} and {:.0} redone per frame",
        layout.normal_triangles,
        layout.normal_vertices,
        costs.normals_redone.0,
        costs.normals_redone.1
    );
    outln!(
        "{}: {} frames x {} passes, one clock reading per pass",
        args.fap.display(),
        sequence.frames.len(),
        args.passes
    );
    print_line(
        "deformation (controls, deformers, rigid parts)",
        costs.deformation,
    )?;
    outln!(
        "  normals (whole frame less deformation)        : median {:.2} µs per frame",
        costs.normals
    );
    print_line(
        "whole frame (the above, then normals)         ",
        costs.whole,
    )?;
    print_line(
        "batch (the file's positions in one call)      ",
        costs.batch,
    )?;
    print_line(
        "original engine (Xface's loop, 8 slots)       ",
        costs.original,
    )?;
    let (kept, dropped) = costs.original_slots;
    outln!(
        "  the deformation runs {:.1}x the original's speed, in this run ({kept} weights in slots, {dropped} dropped past eight a vertex)",
        costs.original.median / costs.deformation.median.max(f64::MIN_POSITIVE),
    );
    let nonlinear = face.nonlinear_regions();
    if !nonlinear.is_empty() {
        outln!(
            "  (the original's loop has the linear regions only: {} are in the deformation alone)",
            nonlinear.join(", ")
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn print_line(label: &str, p: Percentiles) -> anyhow::Result<()> {
    outln!(
        "  {label}: median {:.2} µs per frame (p10 {:.2}, p90 {:.2})",
        p.median,
        p.p10,
        p.p90
    );
    Ok(())
}
