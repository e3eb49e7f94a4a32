//! `xface bench`: how long a face takes per frame, on any face and FAP file.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::bail;
use xface_host::formats::fap::FapSequence;
use xface_host::plugins::Registry;

use super::{DeformerOverride, load};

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
    let face = load(args.face.as_deref(), registry, &args.deformer.options()?)?;
    let sequence = FapSequence::read_file(&args.fap)?;
    if sequence.frames.is_empty() || args.passes == 0 {
        bail!(
            "nothing to time: {} has no frames or --passes is 0",
            args.fap.display()
        );
    }
    let mut pose = face.rest_pose();
    // One untimed pass, so caches and the allocator are warm.
    sequence
        .frames
        .iter()
        .for_each(|f| face.deform(f, &mut pose));

    let samples = sequence.frames.len() * args.passes as usize;
    let (mut deformation, mut whole) = (Vec::with_capacity(samples), Vec::with_capacity(samples));
    for _ in 0..args.passes {
        for frame in &sequence.frames {
            let start = Instant::now();
            face.deform_positions(frame, &mut pose);
            let deformed = Instant::now();
            face.update_normals(&mut pose);
            let done = Instant::now();
            deformation.push((deformed - start).as_secs_f64() * 1e6);
            whole.push((done - start).as_secs_f64() * 1e6);
        }
    }
    let mut deformers: Vec<&str> = face.regions.iter().map(|r| r.deformer.as_str()).collect();
    deformers.sort_unstable();
    deformers.dedup();
    println!(
        "face {}: {} vertices, {} regions ({}), {} controls, {} fused weights",
        face.name,
        face.vertex_count(),
        face.regions.len(),
        deformers.join(", "),
        face.control_count(),
        face.fused_entries()
    );
    println!(
        "{}: {} frames x {} passes",
        args.fap.display(),
        sequence.frames.len(),
        args.passes
    );
    print_line(
        "deformation (controls, deformers, rigid parts)",
        &mut deformation,
    );
    print_line("whole frame (the above, then normals)         ", &mut whole);
    Ok(ExitCode::SUCCESS)
}

fn print_line(label: &str, samples: &mut [f64]) {
    samples.sort_by(f64::total_cmp);
    let at = |q: f64| samples[((samples.len() - 1) as f64 * q).round() as usize];
    println!(
        "  {label}: median {:.2} µs per frame (p10 {:.2}, p90 {:.2})",
        at(0.5),
        at(0.1),
        at(0.9)
    );
}
