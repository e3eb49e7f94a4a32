//! `xface fit`: the FAP values that make a target shape, written as a FAP file.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use xface_host::animation::context_of;
use xface_host::animation::inputs::Inputs;
use xface_host::animation::sampling::{Sampler, Timing};
use xface_host::fit::sequence::{fap_file, fit_files, fit_played, obj_files};
use xface_host::fit::table::fit_mesh_targets;
use xface_host::fit::{DEFAULT_TIKHONOV, Fit, FitMap, FitOptions, Fitter, TargetShape};
use xface_host::mpeg4::FeaturePointId;
use xface_host::plugins::Registry;

use super::{Bar, DeformerOverride, open, print_notices, write_file};

#[derive(clap::Args, Debug)]
pub struct FitArgs {
    /// The targets: an OBJ with the topology of one of the face's meshes, feature-point
    /// positions (`.csv` with `point,x,y,z`, or `.ron` `{"2.1": (x, y, z)}`), several files
    /// (one frame each, in order) or a folder of OBJs (frames by file name).
    #[arg(required_unless_present_any = ["arkit", "morph_targets"])]
    targets: Vec<PathBuf>,
    /// Fit each of the face's mesh-defined morph targets at a weight of 1 and write the
    /// retargeting table (RON; `configs/arkit-retarget.ron` is made so, from the MakeHuman
    /// head of `tests/data`) instead of a FAP file.
    #[arg(long, conflicts_with_all = ["targets", "arkit"])]
    morph_targets: bool,
    /// Fit every frame of a blendshape take played on the face's own morph targets instead.
    #[arg(long, conflicts_with = "targets")]
    arkit: Option<PathBuf>,
    /// The face config (.face.ron); the built-in head when left out.
    #[arg(long)]
    face: Option<PathBuf>,
    /// The FAP file to write.
    #[arg(short, long)]
    output: PathBuf,
    /// Replace the output file if it exists.
    #[arg(long)]
    force: bool,
    /// Frames per second of the FAP file (and of the take's sampling).
    #[arg(long, default_value_t = 25.0)]
    fps: f64,
    /// The weight on the squared FAP values, as shares of their ranges, against the squared
    /// residuals in MNS0.
    #[arg(long, default_value_t = DEFAULT_TIKHONOV)]
    tikhonov: f64,
    /// The feature points to fit the head's rigid motion on (comma-separated, e.g.
    /// `11.1,11.2,11.3`); by default the points and vertices no FAP moves.
    #[arg(long, value_delimiter = ',')]
    stable: Option<Vec<FeaturePointId>>,
    /// Take the target as it is: no rigid motion fitted, FAPs 48–50 left out.
    #[arg(long)]
    no_rigid: bool,
    /// The motion fitted through: `standard`, each feature point moved by its own controls
    /// (values that carry to any face and deformer); `face`, the feature points as this face's
    /// deformers move them; `dense`, every vertex a FAP moves (OBJ targets).
    #[arg(long, value_enum, default_value_t)]
    map: MapArg,
    #[command(flatten)]
    deformer: DeformerOverride,
}

/// `--map`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default)]
enum MapArg {
    #[default]
    Standard,
    Face,
    Dense,
}

pub fn run(args: FitArgs, registry: &Registry) -> anyhow::Result<ExitCode> {
    let inputs = args.targets.iter().chain(&args.arkit).map(PathBuf::as_path);
    xface_host::files::refuse_input_as_output(&args.output, inputs)?;
    // The FAP file's rate, checked before any frame is fitted.
    Timing::new(args.fps, 0.0).context("--fps")?;
    let loaded = open(args.face.as_deref(), registry, &args.deformer.options()?)?;
    let options = FitOptions {
        tikhonov: args.tikhonov,
        stable_points: args.stable.clone(),
        rigid: !args.no_rigid,
        map: match args.map {
            MapArg::Standard => FitMap::Standard,
            MapArg::Face => FitMap::Face,
            MapArg::Dense => FitMap::Dense,
        },
    };
    let fitter = Fitter::new(&loaded.face, options)?;
    print_map(&fitter)?;
    if args.morph_targets {
        let map = match args.map {
            MapArg::Standard => "",
            MapArg::Face => " --map face",
            MapArg::Dense => " --map dense",
        };
        let command = format!(
            "xface fit --morph-targets{map} --face {} -o {}",
            face_name(&args),
            args.output.display()
        );
        let table = fit_mesh_targets(&fitter, &command, &mut Bar::frames())?;
        write_file(&args.output, table.to_ron(&command)?, args.force)?;
        outln!(
            "wrote {}: FAP values of {} morph targets",
            args.output.display(),
            table.blendshapes.len()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let started = std::time::Instant::now();
    let fits = match (&args.arkit, args.targets.as_slice()) {
        (Some(take), _) => {
            let inputs = Inputs {
                arkit: Some(take.clone()),
                ..Inputs::default()
            };
            let source = inputs.build(&context_of(&loaded.file.config), registry, None)?;
            let mut sampler = Sampler::of(Box::new(source), Some(args.fps), None)?;
            let fits = fit_played(&fitter, &mut sampler, &mut Bar::frames())?;
            print_notices(sampler.notices());
            fits
        }
        (None, [one]) if one.is_dir() => fit_files(&fitter, &obj_files(one)?, &mut Bar::frames())?,
        (None, [one]) => {
            let target = TargetShape::read(one, &loaded.face)?;
            vec![
                fitter
                    .fit(&target)
                    .with_context(|| one.display().to_string())?,
            ]
        }
        (None, []) => bail!("name a target, a folder of OBJs, or --arkit TAKE"),
        (None, many) => fit_files(&fitter, many, &mut Bar::frames())?,
    };
    let elapsed = started.elapsed();
    let name = args
        .output
        .file_stem()
        .map_or("fit".into(), |s| s.to_string_lossy().into_owned());
    write_file(&args.output, fap_file(&fits, args.fps, &name)?, args.force)?;
    let unit = loaded.face.millimetres_per_unit;
    match fits.as_slice() {
        [fit] => print_residuals(fit, &loaded.face, unit)?,
        _ => print_sequence(&fits, unit)?,
    }
    outln!(
        "wrote {}: {} frame(s) at {} fps, fitted in {:.3} s ({:.2} ms a frame)",
        args.output.display(),
        fits.len(),
        args.fps,
        elapsed.as_secs_f64(),
        elapsed.as_secs_f64() * 1e3 / fits.len().max(1) as f64
    );
    Ok(ExitCode::SUCCESS)
}

fn face_name(args: &FitArgs) -> String {
    args.face
        .as_ref()
        .map_or("builtin:makehuman".into(), |f| f.display().to_string())
}

fn fap_list(faps: &[xface_host::plugin_api::FapId]) -> String {
    faps.iter()
        .map(|f| f.number().to_string())
        .collect::<Vec<_>>()
        .join(" ")
}

fn print_map(fitter: &Fitter<'_>) -> anyhow::Result<()> {
    outln!(
        "map: {} feature points, {} FAPs fitted, rank {}",
        fitter.points().len(),
        fitter.faps().len(),
        fitter.rank()
    );
    for group in fitter.indistinct() {
        outln!("  FAPs it cannot tell apart: {}", fap_list(group));
    }
    if !fitter.unmoving().is_empty() {
        outln!(
            "  FAPs that move no feature point (left at 0): {}",
            fap_list(fitter.unmoving())
        );
    }
    Ok(())
}

/// A length in mm (when the face's unit is known) and in a FAPU.
fn lengths(distance: f64, fapu: f64, fapu_name: &str, unit: Option<f64>) -> String {
    let in_fapu = distance / fapu;
    match unit {
        Some(mm) => format!("{:>8.3} mm {in_fapu:>8.4} {fapu_name}", distance * mm),
        None => format!("{distance:>10.5} units {in_fapu:>8.4} {fapu_name}"),
    }
}

fn print_residuals(
    fit: &Fit,
    face: &xface_host::face::Face,
    unit: Option<f64>,
) -> anyhow::Result<()> {
    if fit.rigid {
        outln!(
            "head turn: pitch {:.3}°, yaw {:.3}°, roll {:.3}° (FAPs 48–50); translation left {:?}",
            fit.turn.pitch.to_degrees(),
            fit.turn.yaw.to_degrees(),
            fit.turn.roll.to_degrees(),
            fit.translation
        );
    } else {
        outln!("head turn: not fitted (fewer than 3 stable points, or --no-rigid)");
    }
    outln!("residual per feature point:");
    for r in &fit.residuals {
        let fapu = f64::from(face.fapu.unit(r.unit)) * 1024.0;
        outln!(
            "  {:<5} {}",
            r.point.to_string(),
            lengths(r.distance(), fapu, r.unit.name(), unit)
        );
    }
    let mns0 = f64::from(face.fapu.mns0);
    outln!("RMS {}", lengths(fit.rms_residual(), mns0, "MNS0", unit));
    if !fit.at_bounds.is_empty() {
        outln!(
            "FAPs at a bound of their range: {}",
            fap_list(&fit.at_bounds)
        );
    }
    Ok(())
}

fn print_sequence(fits: &[Fit], unit: Option<f64>) -> anyhow::Result<()> {
    let rms: Vec<f64> = fits.iter().map(Fit::rms_residual).collect();
    let mean = rms.iter().sum::<f64>() / rms.len().max(1) as f64;
    let (worst, largest) =
        rms.iter().enumerate().fold(
            (0, 0.0f64),
            |(w, l), (i, &r)| if r > l { (i, r) } else { (w, l) },
        );
    let show = |d: f64| match unit {
        Some(mm) => format!("{:.3} mm", d * mm),
        None => format!("{d:.5} units"),
    };
    outln!(
        "feature-point RMS residual: mean {} over {} frames, worst {} (frame {worst})",
        show(mean),
        fits.len(),
        show(largest)
    );
    Ok(())
}
