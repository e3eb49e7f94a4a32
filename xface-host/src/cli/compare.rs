//! `xface compare`: several deformers on the same animation, with a report to publish from.

use std::path::PathBuf;
use std::process::ExitCode;

use xface_host::compare::Contender;
use xface_host::compare::study::{Study, contenders, reference_index};
use xface_host::compare::truth::{SHEET_FILE, TruthStudy};
use xface_host::fit::{DEFAULT_TIKHONOV, FitOptions};
use xface_host::plugins::Registry;

use super::args::AnimationArgs;
use super::{Bar, print_notices};

#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    #[command(flatten)]
    animation: AnimationArgs,
    /// A deformer to compare (repeatable; at least one), e.g. raised-cosine, rbf, ffd, or a
    /// plugin's.
    #[arg(long = "deformer", value_name = "NAME", required = true)]
    deformers: Vec<String>,
    /// Params for one of the deformers, NAME:RON, e.g. `rbf:(support: 1.5)` (repeatable).
    #[arg(long = "params", value_name = "NAME:RON")]
    params: Vec<String>,
    /// Switch only these regions (repeatable); the others keep the config's own deformer.
    #[arg(long = "region", value_name = "NAME")]
    regions: Vec<String>,
    /// The deformer the others are measured against (default: the first).
    #[arg(long)]
    reference: Option<String>,
    /// Size of each picture of the contact sheet and the side-by-side video, in pixels (16 to
    /// 2048).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(16..=2048))]
    sheet_size: u32,
    /// Leave out the side-by-side video (side-by-side.mp4: every frame drawn once per
    /// deformer).
    #[arg(long)]
    no_video: bool,
    /// The report folder.
    #[arg(short, long)]
    output: PathBuf,
    /// Replace an existing report.
    #[arg(long)]
    force: bool,
    /// Score the deformers against real target shapes instead of an animation: every OBJ in
    /// DIR (with the topology of one of the face's meshes) is fitted to FAP values once, each
    /// deformer plays them, and its dense error against the whole target is measured.
    #[arg(long, value_name = "DIR")]
    truth: Option<PathBuf>,
    /// The Tikhonov weight of the fits (with --truth; see `xface fit`).
    #[arg(long, default_value_t = DEFAULT_TIKHONOV, requires = "truth")]
    tikhonov: f64,
}

pub fn run(
    args: CompareArgs,
    registry: &Registry,
    command: Vec<String>,
) -> anyhow::Result<ExitCode> {
    let contenders = contenders(&args.deformers, &args.params)?;
    if let Some(truth) = &args.truth {
        return run_truth(&args, truth, contenders, registry, command);
    }
    let reference = match &args.reference {
        None => 0,
        Some(name) => reference_index(&contenders, name)?,
    };
    let study = Study {
        face: args.animation.face.clone(),
        animation: args.animation.spec(),
        contenders,
        regions: args.regions.clone(),
        reference,
        sheet_size: args.sheet_size,
        no_video: args.no_video,
        output: args.output.clone(),
        force: args.force,
        command,
    };
    let bar = Bar::new("{bar:40} {pos}/{len} frames × deformers {eta}");
    let progress = |done: u64, total: u64| bar.show(done, total);
    let report = study.run(registry, &progress)?;
    bar.0.finish_and_clear();
    print_notices(report.notices);
    if let Some(reason) = &report.no_plots {
        eprintln!("notice: no plots: {reason}");
    }
    if let Some(reason) = &report.no_sheet {
        eprintln!("notice: no contact sheet: {reason}");
    }
    if let Some(reason) = &report.no_viewer {
        eprintln!("notice: no 3D viewer: {reason}");
    }
    if let Some(reason) = report.no_video.as_ref().filter(|_| !args.no_video) {
        eprintln!("notice: no side-by-side video: {reason}");
    }
    out!("{}", report.table);
    outln!(
        "wrote {}: metrics.csv ({} rows), summary.json, index.html{}{}{}{}",
        args.output.display(),
        report.rows,
        if report.no_plots.is_none() {
            ", plots (PNG, SVG)"
        } else {
            ""
        },
        if report.no_sheet.is_none() {
            ", contact-sheet.png"
        } else {
            ""
        },
        if report.no_viewer.is_none() {
            ", viewer/ (3D, glb)"
        } else {
            ""
        },
        if report.no_video.is_none() {
            ", side-by-side.mp4"
        } else {
            ""
        }
    );
    Ok(ExitCode::SUCCESS)
}

fn run_truth(
    args: &CompareArgs,
    truth: &std::path::Path,
    contenders: Vec<Contender>,
    registry: &Registry,
    command: Vec<String>,
) -> anyhow::Result<ExitCode> {
    let study = TruthStudy {
        face: args.animation.face.clone(),
        truth: truth.to_path_buf(),
        contenders,
        regions: args.regions.clone(),
        fit: FitOptions {
            tikhonov: args.tikhonov,
            ..FitOptions::default()
        },
        sheet_size: args.sheet_size,
        output: args.output.clone(),
        force: args.force,
        command,
    };
    let bar = Bar::new("{bar:40} {pos}/{len} targets × deformers {eta}");
    let progress = |done: u64, total: u64| bar.show(done, total);
    let report = study.run(registry, &progress)?;
    bar.0.finish_and_clear();
    if let Some(reason) = &report.no_sheet {
        eprintln!("notice: no contact sheet: {reason}");
    }
    out!("{}", report.table);
    outln!(
        "wrote {}: summary.json, truth.csv{}",
        args.output.display(),
        if report.no_sheet.is_none() {
            format!(", {SHEET_FILE}")
        } else {
            String::new()
        }
    );
    Ok(ExitCode::SUCCESS)
}
