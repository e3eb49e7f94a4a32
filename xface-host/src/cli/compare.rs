//! `xface compare`: several deformers on the same animation, with a report to publish from.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use xface_host::animation::tts::{TtsEngine, synthesise};
use xface_host::animation::{AnimationSource, FaceState, context_of};
use xface_host::compare::report::{
    InputFile, read_csv, summarise, table, write_csv, write_html, write_plots,
};
use xface_host::compare::{Contender, compare, load_contenders};
use xface_host::config::DeformerChoice;
use xface_host::face::Face;
use xface_host::plugins::{Origin, Registry};
use xface_host::render::scene::srgb_to_linear;
use xface_host::render::{Offscreen, RenderError, View};

use super::animate::{SourceArgs, frame_count};
use super::read_config;

#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    /// The face config (.face.ron); the built-in head when left out.
    #[arg(long)]
    face: Option<PathBuf>,
    #[command(flatten)]
    sources: SourceArgs,
    /// Speak this text with Festival and compare on the speech.
    #[arg(long)]
    say: Option<String>,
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
    /// Frames per second to sample the animation at (default: its own, else 25).
    #[arg(long)]
    fps: Option<f64>,
    /// Length in seconds, for animations that do not end.
    #[arg(long)]
    duration: Option<f64>,
    /// Size of each picture of the contact sheet, in pixels.
    #[arg(long, default_value_t = 256)]
    sheet_size: u32,
    /// The report folder.
    #[arg(short, long)]
    output: PathBuf,
    /// Replace an existing report.
    #[arg(long)]
    force: bool,
}

pub fn run(
    args: CompareArgs,
    registry: &Registry,
    command: Vec<String>,
) -> anyhow::Result<ExitCode> {
    let contenders = contenders(&args)?;
    let reference = match &args.reference {
        None => 0,
        Some(name) => contenders
            .iter()
            .position(|c| c.choice.name == *name)
            .with_context(|| format!("--reference {name} is not one of the --deformer names"))?,
    };
    if args.output.join("summary.json").exists() && !args.force {
        bail!(
            "{} holds a report already; pass --force to replace it",
            args.output.display()
        );
    }
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    let file = read_config(args.face.as_deref())?;
    let context = context_of(&file.config);
    let speech = match &args.say {
        Some(text) => {
            let stem = args.output.join("speech");
            let speech = synthesise(text, &TtsEngine::Festival, &stem)?;
            let timeline = args
                .sources
                .speech(&speech.phonemes, speech.format, &context)?;
            Some(Box::new(timeline) as Box<dyn AnimationSource>)
        }
        None => None,
    };
    let mut source = args.sources.build(&context, registry, speech)?;
    let timing = source.timing();
    let fps = args.fps.or(timing.frame_rate).unwrap_or(25.0);
    let Some(duration) = args.duration.or(timing.duration) else {
        bail!("the animation does not end; give --duration SECONDS");
    };
    let states = sample(&mut source, fps, duration)?;
    let regions = (!args.regions.is_empty()).then_some(args.regions.as_slice());
    let loaded = load_contenders(&file, registry, &contenders, regions)?;
    let bar = ProgressBar::new((states.len() * loaded.len()) as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames × deformers {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let done = AtomicU64::new(0);
    let tick = || {
        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
        if n.is_multiple_of(16) {
            bar.set_position(n);
        }
    };
    let results = compare(loaded, registry, &states, fps, reference, &tick);
    bar.finish_and_clear();
    let inputs = inputs(&args, registry, &contenders)?;
    let summary = summarise(&results, inputs, command, fps, &args.regions, reference);
    let text = table(&summary);
    let out = &args.output;
    write_csv(&out.join("metrics.csv"), &results).context("cannot write metrics.csv")?;
    let json = serde_json::to_string_pretty(&summary)?;
    std::fs::write(out.join("summary.json"), json).context("cannot write summary.json")?;
    let plots = match write_plots(out, &results) {
        Ok(files) => !files.is_empty(),
        Err(reason) => {
            eprintln!("notice: no plots: {reason}");
            false
        }
    };
    let faces: Vec<&Face> = results.iter().map(|r| &r.face).collect();
    let sheet = match contact_sheet(
        &faces,
        &states,
        reference,
        args.sheet_size,
        &out.join("contact-sheet.png"),
    ) {
        Ok(()) => Some("contact-sheet.png"),
        Err(e) => {
            eprintln!("notice: no contact sheet: {e}");
            None
        }
    };
    write_html(out, &summary, &text, plots, sheet).context("cannot write index.html")?;
    // The CSV is what a paper's figures come from: make sure it reads back whole.
    let rows = read_csv(&out.join("metrics.csv")).map_err(anyhow::Error::msg)?;
    print!("{text}");
    println!(
        "wrote {}: metrics.csv ({} rows), summary.json, index.html{}{}",
        out.display(),
        rows.len(),
        if plots { ", plots (PNG, SVG)" } else { "" },
        if sheet.is_some() {
            ", contact-sheet.png"
        } else {
            ""
        }
    );
    Ok(ExitCode::SUCCESS)
}

/// The contenders of the command line, with their params.
fn contenders(args: &CompareArgs) -> anyhow::Result<Vec<Contender>> {
    let mut params = std::collections::BTreeMap::new();
    for spec in &args.params {
        let (name, ron) = spec.split_once(':').with_context(|| {
            format!("--params {spec}: expected NAME:RON, e.g. rbf:(support: 1.5)")
        })?;
        if !args.deformers.iter().any(|d| d == name) {
            bail!("--params {spec}: `{name}` is not one of the --deformer names");
        }
        let raw = ron::value::RawValue::from_boxed_ron(ron.to_owned().into_boxed_str())
            .map_err(|e| anyhow::anyhow!("--params {spec}: not valid RON: {e}"))?;
        params.insert(name.to_owned(), raw);
    }
    let mut seen = std::collections::BTreeSet::new();
    args.deformers
        .iter()
        .map(|name| {
            if !seen.insert(name.clone()) {
                bail!("--deformer {name} is given twice");
            }
            let params = params.get(name).cloned();
            let label = match &params {
                Some(p) => format!("{name} {}", p.get_ron()),
                None => name.clone(),
            };
            Ok(Contender {
                label,
                choice: DeformerChoice {
                    name: name.clone(),
                    params,
                },
            })
        })
        .collect()
}

/// One state per frame.
fn sample(
    source: &mut dyn AnimationSource,
    fps: f64,
    duration: f64,
) -> anyhow::Result<Vec<FaceState>> {
    if fps.is_nan() || fps <= 0.0 {
        bail!("--fps must be above 0, found {fps}");
    }
    let frames = frame_count(duration, fps);
    let mut states = Vec::with_capacity(frames as usize);
    for k in 0..frames {
        let mut state = FaceState::new();
        source.sample(f64::from(k) / fps, &mut state)?;
        states.push(state);
    }
    for notice in source.notices() {
        eprintln!("notice: {notice}");
    }
    Ok(states)
}

/// The files the run read, hashed.
fn inputs(
    args: &CompareArgs,
    registry: &Registry,
    contenders: &[Contender],
) -> anyhow::Result<Vec<InputFile>> {
    let mut inputs = vec![match &args.face {
        Some(path) => InputFile::of("face", path)?,
        None => InputFile::of_bytes(
            "face",
            &format!("built-in ({})", xface_host::builtin::HEAD_CONFIG_NAME),
            xface_host::builtin::HEAD_CONFIG.as_bytes(),
        ),
    }];
    let files: [(&str, Option<PathBuf>); 4] = [
        ("fap", args.sources.fap_file().map(PathBuf::from)),
        ("anim", args.sources.anim_file().map(Path::to_path_buf)),
        ("phonemes", args.sources.pho_file().map(Path::to_path_buf)),
        ("arkit", args.sources.arkit_file().map(Path::to_path_buf)),
    ];
    for (role, path) in files {
        if let Some(path) = path {
            inputs.push(
                InputFile::of(role, &path)
                    .with_context(|| format!("cannot read {}", path.display()))?,
            );
        }
    }
    if let Some(text) = &args.say {
        inputs.push(InputFile::of_bytes("say", text, text.as_bytes()));
    }
    for contender in contenders {
        if let Ok(entry) = registry.deformer(&contender.choice.name)
            && let Origin::Library(path) = &entry.origin
        {
            inputs.push(InputFile::of("plugin", path)?);
        }
    }
    Ok(inputs)
}

/// Heat-map colours from dark blue (no difference) to yellow (the largest), linear.
fn heat(t: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.27, 0.00, 0.33],
        [0.23, 0.32, 0.55],
        [0.13, 0.57, 0.55],
        [0.37, 0.79, 0.38],
        [0.99, 0.91, 0.14],
    ];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|k| srgb_to_linear(a[k] + (b[k] - a[k]) * f))
}

/// Five frames of the sequence under each face (rows), then the difference from the
/// reference of each other face as a heat map (rows), into one PNG.
fn contact_sheet(
    faces: &[&Face],
    states: &[FaceState],
    reference: usize,
    size: u32,
    path: &Path,
) -> Result<(), RenderError> {
    let columns: Vec<usize> = [0.1, 0.3, 0.5, 0.7, 0.9]
        .iter()
        .map(|f| ((states.len() as f64 - 1.0) * f).round() as usize)
        .collect();
    let view = View {
        width: size,
        height: size,
        ..View::default()
    };
    // Closer than the whole-head framing: the face from brows to chin fills each picture.
    let framed = Offscreen::new(faces[reference], view)?.camera();
    let target = framed.target + glam::Vec3::new(0.0, 0.03, 0.0) * (framed.eye.z - framed.target.z);
    let camera = xface_host::render::Camera {
        eye: target + (framed.eye - framed.target) * 0.62,
        target,
        fov_y: framed.fov_y,
    };
    let mut offscreen = Offscreen::new(
        faces[reference],
        View {
            camera: Some(camera),
            ..view
        },
    )?;
    let poses: Vec<Vec<xface_host::face::Pose>> = faces
        .iter()
        .map(|face| {
            columns
                .iter()
                .map(|&k| {
                    let mut pose = face.rest_pose();
                    face.deform_state(&states[k], &mut pose);
                    pose
                })
                .collect()
        })
        .collect();
    let others: Vec<usize> = (0..faces.len()).filter(|&i| i != reference).collect();
    let distance = |a: &[f32; 3], b: &[f32; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let largest = others
        .iter()
        .flat_map(|&i| poses[i].iter().zip(&poses[reference]))
        .flat_map(|(a, b)| {
            a.positions
                .iter()
                .zip(&b.positions)
                .map(|(p, q)| distance(p, q))
        })
        .fold(0.0f32, f32::max)
        .max(1e-6);
    let rows = faces.len() + others.len();
    let mut sheet = image::RgbaImage::new(size * columns.len() as u32, size * rows as u32);
    let mut paste = |row: usize, column: usize, pixels: &[u8]| {
        for y in 0..size {
            for x in 0..size {
                let i = ((y * size + x) * 4) as usize;
                let pixel = image::Rgba([pixels[i], pixels[i + 1], pixels[i + 2], 255]);
                sheet.put_pixel(column as u32 * size + x, row as u32 * size + y, pixel);
            }
        }
    };
    for (row, face_poses) in poses.iter().enumerate() {
        for (column, pose) in face_poses.iter().enumerate() {
            paste(row, column, offscreen.render(pose)?);
        }
    }
    for (n, &i) in others.iter().enumerate() {
        for (column, (pose, reference_pose)) in poses[i].iter().zip(&poses[reference]).enumerate() {
            let colors: Vec<[f32; 3]> = pose
                .positions
                .iter()
                .zip(&reference_pose.positions)
                .map(|(p, q)| heat(distance(p, q) / largest))
                .collect();
            offscreen.set_colors(Some(&colors));
            paste(faces.len() + n, column, offscreen.render(pose)?);
        }
    }
    offscreen.set_colors(None);
    sheet
        .save(path)
        .map_err(|e| RenderError::Readback(format!("{}: {e}", path.display())))
}
