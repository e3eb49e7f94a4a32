//! The report of a comparison: `metrics.csv`, `summary.json`, a terminal table, plots (PNG and
//! SVG) and `index.html`.

use std::io;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::Result;
use super::metrics::FrameMetrics;

/// The metrics summarised over a sequence, and the plots drawn of them.
pub const METRICS: [(&str, &str); 10] = [
    ("fp_error_max", "feature-point error, max (mesh units)"),
    ("fp_error_mean", "feature-point error, mean (mesh units)"),
    ("diff_rms", "RMS difference from the reference (mesh units)"),
    ("diff_max", "max difference from the reference (mesh units)"),
    ("diff_max_mns0", "max difference from the reference (MNS0)"),
    (
        "laplacian_rms",
        "Laplacian of the displacement, RMS (mesh units)",
    ),
    ("inverted", "inverted triangles"),
    ("area_distortion_max", "area distortion, max |A/A0 - 1|"),
    ("edge_distortion_max", "edge distortion, max |l/l0 - 1|"),
    ("apply_us", "deformation time per frame (µs)"),
];

/// A metric's value in a row, by name (the names of [`METRICS`] and `min_angle_deg`,
/// `volume_change_max`).
pub fn value(row: &FrameMetrics, metric: &str) -> f64 {
    match metric {
        "fp_error_max" => row.fp_error_max,
        "fp_error_mean" => row.fp_error_mean,
        "diff_rms" => row.diff_rms,
        "diff_max" => row.diff_max,
        "diff_rms_mns0" => row.diff_rms_mns0,
        "diff_max_mns0" => row.diff_max_mns0,
        "laplacian_rms" => row.laplacian_rms,
        "inverted" => f64::from(row.inverted),
        "min_angle_deg" => row.min_angle_deg,
        "area_distortion_max" => row.area_distortion_max,
        "edge_distortion_max" => row.edge_distortion_max,
        "volume_change_max" => row.volume_change_max,
        "apply_us" => row.apply_us,
        _ => f64::NAN,
    }
}

/// Numbers of a report that may be infinite or NaN (a deformer whose output overflowed the
/// metric's arithmetic): JSON has no such numbers (serde_json would write `null` and never
/// read it back), so they are written as the strings `"inf"`, `"-inf"` and `"NaN"`.
mod json_float {
    use serde::{Deserialize, Deserializer, Serializer};

    pub(crate) fn serialize<S: Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
        if value.is_finite() {
            serializer.serialize_f64(*value)
        } else {
            serializer.serialize_str(&value.to_string())
        }
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Written {
            Number(f64),
            Text(String),
        }
        match Written::deserialize(deserializer)? {
            Written::Number(value) => Ok(value),
            Written::Text(text) => match text.as_str() {
                "inf" | "-inf" | "NaN" => Ok(text.parse().unwrap_or(f64::NAN)),
                _ => Err(serde::de::Error::custom(format!(
                    "expected a number, \"inf\", \"-inf\" or \"NaN\", found \"{text}\""
                ))),
            },
        }
    }
}

/// Mean, min, max and the frame of the max of one metric. A non-finite value in a frame
/// makes them non-finite too: a deformer that overflowed is not reported as 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aggregate {
    /// Mean over the frames.
    #[serde(with = "json_float")]
    pub mean: f64,
    /// Smallest value.
    #[serde(with = "json_float")]
    pub min: f64,
    /// Largest value.
    #[serde(with = "json_float")]
    pub max: f64,
    /// The first frame with the largest value.
    pub max_frame: u32,
}

fn aggregate(frames: &[FrameMetrics], metric: &str) -> Aggregate {
    let values: Vec<f64> = frames.iter().map(|f| value(f, metric)).collect();
    if values.is_empty() {
        return Aggregate {
            mean: 0.0,
            min: 0.0,
            max: 0.0,
            max_frame: 0,
        };
    }
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    // A NaN is the largest (and the smallest) value: it must show, not be passed over.
    let (max_frame, max) =
        values
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |best, (i, &v)| {
                if v > best.1 || (v.is_nan() && !best.1.is_nan()) {
                    (i, v)
                } else {
                    best
                }
            });
    let min = values.iter().copied().fold(f64::INFINITY, |low, v| {
        if v.is_nan() || low.is_nan() {
            f64::NAN
        } else {
            low.min(v)
        }
    });
    Aggregate {
        mean,
        min,
        max,
        max_frame: frames.get(max_frame).map_or(0, |f| f.frame),
    }
}

/// An input file of the run and its SHA-256.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputFile {
    /// What it is (`face`, `fap`, `anim`, …).
    pub role: String,
    /// Its path as given, or `built-in`.
    pub path: String,
    /// SHA-256 of its bytes, hex.
    pub sha256: String,
}

impl InputFile {
    /// Hashes a file.
    pub fn of(role: &str, path: &Path) -> io::Result<InputFile> {
        let bytes = crate::files::read_input(path)?;
        Ok(InputFile::of_bytes(
            role,
            &path.display().to_string(),
            &bytes,
        ))
    }

    /// Hashes bytes that stand for an input.
    pub(crate) fn of_bytes(role: &str, path: &str, bytes: &[u8]) -> InputFile {
        use sha2::Digest;
        let digest = sha2::Sha256::digest(bytes);
        InputFile {
            role: role.to_owned(),
            path: path.to_owned(),
            sha256: digest.iter().map(|b| format!("{b:02x}")).collect(),
        }
    }
}

/// One contender in `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeformerSummary {
    /// Its label.
    pub label: String,
    /// The deformer's registry name.
    pub name: String,
    /// Its version.
    pub version: String,
    /// `built-in` or the plugin library's path.
    pub origin: String,
    /// Its params (RON), when given.
    pub params: Option<String>,
    /// Time to load the face with it, ms.
    pub bind_ms: f64,
    /// Each metric over the sequence.
    pub metrics: std::collections::BTreeMap<String, Aggregate>,
}

/// `summary.json`: everything needed to run the comparison again, and its results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The tool and its version.
    pub tool: String,
    /// The input files with their hashes.
    pub inputs: Vec<InputFile>,
    /// The command line.
    pub command: Vec<String>,
    /// Frames per second of the sampled animation.
    pub fps: f64,
    /// Number of frames.
    pub frames: u32,
    /// Regions switched (all when empty).
    pub regions: Vec<String>,
    /// The reference contender's label.
    pub reference: String,
    /// The contenders, in command-line order.
    pub deformers: Vec<DeformerSummary>,
}

/// Builds the summary of a run.
pub fn summarise(
    results: &[Result],
    inputs: Vec<InputFile>,
    command: Vec<String>,
    fps: f64,
    regions: &[String],
    reference: usize,
) -> Summary {
    let mut names: Vec<&str> = METRICS.iter().map(|(m, _)| *m).collect();
    names.extend(["diff_rms_mns0", "min_angle_deg", "volume_change_max"]);
    Summary {
        tool: format!("xface {}", env!("CARGO_PKG_VERSION")),
        inputs,
        command,
        fps,
        frames: results.first().map_or(0, |r| r.frames.len() as u32),
        regions: regions.to_vec(),
        reference: results
            .get(reference)
            .map(|r| r.contender.label.clone())
            .unwrap_or_default(),
        deformers: results
            .iter()
            .map(|r| DeformerSummary {
                label: r.contender.label.clone(),
                name: r.contender.choice.name.clone(),
                version: r.version.clone(),
                origin: r.origin.clone(),
                params: r
                    .contender
                    .choice
                    .params
                    .as_ref()
                    .map(|p| p.get_ron().to_owned()),
                bind_ms: r.bind_ms,
                metrics: names
                    .iter()
                    .map(|m| ((*m).to_owned(), aggregate(&r.frames, m)))
                    .collect(),
            })
            .collect(),
    }
}

/// The summary as a text table: one row per deformer.
pub fn table(summary: &Summary) -> String {
    let columns: [(&str, &str, bool); 9] = [
        ("fp_error_max", "fp err max", false),
        ("diff_rms", "diff rms", false),
        ("diff_max", "diff max", false),
        ("diff_max_mns0", "max/MNS0", false),
        ("laplacian_rms", "laplacian", false),
        ("inverted", "inverted", true),
        ("area_distortion_max", "area dist", false),
        ("min_angle_deg", "min angle", false),
        ("apply_us", "µs/frame", false),
    ];
    let width = summary
        .deformers
        .iter()
        .map(|d| d.label.chars().count())
        .max()
        .unwrap_or(8)
        .max(8);
    let mut out = format!("{:width$}", "deformer");
    out.push_str(&format!(" {:>9}", "bind ms"));
    for (_, title, _) in columns {
        out.push_str(&format!(" {title:>10}"));
    }
    out.push('\n');
    for d in &summary.deformers {
        out.push_str(&format!("{:width$} {:>9.1}", d.label, d.bind_ms));
        for (metric, _, integer) in columns {
            let a = &d.metrics[metric];
            let shown = match metric {
                "min_angle_deg" => format_number(a.min, false),
                "apply_us" => format_number(a.mean, false),
                _ => format_number(a.max, integer),
            };
            out.push_str(&format!(" {shown:>10}"));
        }
        out.push('\n');
    }
    out.push_str(&format!(
        "(max over {} frames; µs/frame is the mean; reference: {}; min angle is the smallest over the sequence)\n",
        summary.frames, summary.reference
    ));
    out
}

pub(crate) fn format_number(v: f64, integer: bool) -> String {
    if integer {
        format!("{v:.0}")
    } else if v == 0.0 {
        "0".to_owned()
    } else if v.abs() >= 100.0 {
        format!("{v:.1}")
    } else if v.abs() >= 0.01 {
        format!("{v:.4}")
    } else {
        format!("{v:.2e}")
    }
}

/// The columns of `metrics.csv`, in order.
pub const CSV_COLUMNS: [&str; 17] = [
    "deformer",
    "frame",
    "time",
    "fp_error_mean",
    "fp_error_max",
    "diff_rms",
    "diff_max",
    "diff_rms_mns0",
    "diff_max_mns0",
    "worst_region",
    "laplacian_rms",
    "inverted",
    "min_angle_deg",
    "area_distortion_max",
    "edge_distortion_max",
    "volume_change_max",
    "apply_us",
];

/// Writes `metrics.csv`: one row per deformer and frame, whole or not at all
/// ([`crate::files::write_atomic`]).
pub(crate) fn write_csv(path: &Path, results: &[Result]) -> std::result::Result<(), String> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let fail = |e: csv::Error| format!("{}: {e}", path.display());
    writer.write_record(CSV_COLUMNS).map_err(fail)?;
    for r in results {
        for row in &r.frames {
            writer
                .write_record(csv_fields(&r.contender.label, row))
                .map_err(fail)?;
        }
    }
    let bytes = writer
        .into_inner()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    crate::files::write_atomic(path, &bytes, true).map_err(|e| e.to_string())
}

/// One row of `metrics.csv`, the fields in [`CSV_COLUMNS`] order.
pub(crate) fn csv_fields(deformer: &str, row: &FrameMetrics) -> Vec<String> {
    CSV_COLUMNS
        .iter()
        .map(|&column| match column {
            "deformer" => deformer.to_owned(),
            "frame" => row.frame.to_string(),
            "time" => row.time.to_string(),
            "inverted" => row.inverted.to_string(),
            "worst_region" => row.worst_region.clone(),
            metric => value(row, metric).to_string(),
        })
        .collect()
}

/// One row of `metrics.csv` read back.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvRecord {
    /// The deformer's label.
    pub deformer: String,
    /// The frame's metrics.
    pub row: FrameMetrics,
}

/// Reads `metrics.csv` back; a missing column or a malformed number is an error naming the
/// line and column.
pub fn read_csv(path: &Path) -> std::result::Result<Vec<CsvRecord>, String> {
    let file = path.display().to_string();
    // Through the bounded reader: at most limits::MAX_INPUT_BYTES, never a device.
    let input = crate::files::open_input(path).map_err(|e| format!("{file}: {e}"))?;
    let mut reader = csv::Reader::from_reader(input);
    let headers = reader
        .headers()
        .map_err(|e| format!("{file}: {e}"))?
        .clone();
    for column in CSV_COLUMNS {
        if !headers.iter().any(|h| h == column) {
            return Err(format!("{file}: no column `{column}`"));
        }
    }
    let mut records = Vec::new();
    for (n, record) in reader.records().enumerate() {
        let record = record.map_err(|e| format!("{file}: {e}"))?;
        let field = |name: &str| {
            headers
                .iter()
                .position(|h| h == name)
                .and_then(|i| record.get(i))
                .unwrap_or("")
        };
        let number = |name: &str| {
            field(name).parse::<f64>().map_err(|_| {
                format!(
                    "{file}:{}: column `{name}`: expected a number, found `{}`",
                    n + 2,
                    field(name)
                )
            })
        };
        let row = FrameMetrics {
            frame: number("frame")? as u32,
            time: number("time")?,
            fp_error_mean: number("fp_error_mean")?,
            fp_error_max: number("fp_error_max")?,
            diff_rms: number("diff_rms")?,
            diff_max: number("diff_max")?,
            diff_rms_mns0: number("diff_rms_mns0")?,
            diff_max_mns0: number("diff_max_mns0")?,
            worst_region: field("worst_region").to_owned(),
            laplacian_rms: number("laplacian_rms")?,
            inverted: number("inverted")? as u32,
            min_angle_deg: number("min_angle_deg")?,
            area_distortion_max: number("area_distortion_max")?,
            edge_distortion_max: number("edge_distortion_max")?,
            volume_change_max: number("volume_change_max")?,
            apply_us: number("apply_us")?,
        };
        records.push(CsvRecord {
            deformer: field("deformer").to_owned(),
            row,
        });
    }
    Ok(records)
}

/// The font plots are labelled with, from the usual system places (plotters draws text with
/// ab_glyph and carries no font of its own).
pub(crate) fn register_font() -> bool {
    const CANDIDATES: [&str; 4] = [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/TTF/DejaVuSans.ttf",
        "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
        "/System/Library/Fonts/Supplemental/Arial.ttf",
    ];
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *REGISTERED.get_or_init(|| {
        CANDIDATES.iter().any(|path| {
            std::fs::read(path).ok().is_some_and(|bytes| {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                plotters::style::register_font(
                    "sans-serif",
                    plotters::style::FontStyle::Normal,
                    bytes,
                )
                .is_ok()
            })
        })
    })
}

/// Draws one plot per metric of [`METRICS`], one line per deformer, as PNG and SVG; returns the
/// files written (none when no font is found, with the reason).
pub(crate) fn write_plots(
    folder: &Path,
    results: &[Result],
) -> std::result::Result<Vec<PathBuf>, String> {
    if !register_font() {
        return Err(
            "no TrueType font found for the plot labels (install fonts-dejavu-core)".into(),
        );
    }
    let mut written = Vec::new();
    for (metric, title) in METRICS {
        let png = folder.join(format!("{metric}.png"));
        let svg = folder.join(format!("{metric}.svg"));
        {
            let backend = plotters::prelude::BitMapBackend::new(&png, (800, 400));
            draw_plot(backend, metric, title, results)
                .map_err(|e| format!("{}: {e}", png.display()))?;
        }
        {
            let backend = plotters::prelude::SVGBackend::new(&svg, (800, 400));
            draw_plot(backend, metric, title, results)
                .map_err(|e| format!("{}: {e}", svg.display()))?;
        }
        written.push(png);
        written.push(svg);
    }
    Ok(written)
}

/// Line colours, one per deformer (a colour-blind-safe palette).
pub(crate) const PALETTE: [(u8, u8, u8); 6] = [
    (0, 114, 178),
    (230, 159, 0),
    (0, 158, 115),
    (204, 121, 167),
    (86, 180, 233),
    (213, 94, 0),
];

fn draw_plot<DB: plotters::prelude::DrawingBackend>(
    backend: DB,
    metric: &str,
    title: &str,
    results: &[Result],
) -> std::result::Result<(), String>
where
    DB::ErrorType: 'static,
{
    use plotters::prelude::*;
    let root = backend.into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let frames = results.first().map_or(1, |r| r.frames.len()).max(2);
    let end = results
        .first()
        .and_then(|r| r.frames.last())
        .map_or(1.0, |f| f.time.max(1e-3));
    let top = results
        .iter()
        .flat_map(|r| r.frames.iter().map(|f| value(f, metric)))
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    let top = if top > 0.0 { top * 1.08 } else { 1.0 };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..end, 0.0..top)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, r) in results.iter().enumerate() {
        let (red, green, blue) = PALETTE[i % PALETTE.len()];
        let colour = RGBColor(red, green, blue);
        // Non-finite values are left out of the plot (its axes need finite ends); the
        // table and the summary show them.
        let points = r
            .frames
            .iter()
            .map(|f| (f.time, value(f, metric)))
            .filter(|(_, v)| v.is_finite());
        chart
            .draw_series(LineSeries::new(points, colour.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(r.contender.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())?;
    let _ = frames;
    root.present().map_err(|e| e.to_string())
}

/// Text for HTML: `&`, `<`, `>` and `"` escaped.
pub(crate) fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// `index.html`: the table, the 3D viewer, the side-by-side video, the contact sheet and the
/// plots, readable offline.
pub(crate) fn write_html(
    folder: &Path,
    summary: &Summary,
    table: &str,
    plots: bool,
    sheet: Option<&str>,
    viewer: bool,
    video: Option<&str>,
) -> io::Result<()> {
    let mut html = String::from(
        "<!doctype html><meta charset=\"utf-8\"><title>xface compare</title>\
         <style>body{font-family:sans-serif;margin:2em;max-width:1100px}pre{background:#f4f4f4;padding:1em;overflow-x:auto}\
         img{max-width:100%}td,th{padding:.2em .6em;text-align:left}</style>\n<h1>Deformer comparison</h1>\n",
    );
    html.push_str(&format!(
        "<p>{} frames at {} fps; reference: <b>{}</b>; regions: {}.</p>\n<pre>{}</pre>\n",
        summary.frames,
        summary.fps,
        escape(&summary.reference),
        if summary.regions.is_empty() {
            "all".to_owned()
        } else {
            escape(&summary.regions.join(", "))
        },
        escape(table)
    ));
    if viewer {
        html.push_str(super::viewer::html());
    }
    if let Some(video) = video {
        html.push_str(&format!(
            "<h2>Side by side</h2>\n<video controls loop src=\"{video}\" style=\"max-width:100%\"></video>\n"
        ));
    }
    if let Some(sheet) = sheet {
        html.push_str(&format!(
            "<h2>The same frames under each deformer</h2>\n<p>Rows: deformers, then the difference from the reference as a heat map (dark blue none, yellow the largest).</p><img src=\"{sheet}\">\n"
        ));
    }
    if plots {
        html.push_str("<h2>Over time</h2>\n");
        for (metric, _) in METRICS {
            html.push_str(&format!("<img src=\"{metric}.svg\" alt=\"{metric}\">\n"));
        }
    }
    html.push_str("<h2>Inputs</h2>\n<table><tr><th>role</th><th>file</th><th>sha256</th></tr>\n");
    for input in &summary.inputs {
        html.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td><code>{}</code></td></tr>\n",
            escape(&input.role),
            escape(&input.path),
            input.sha256
        ));
    }
    html.push_str(&format!(
        "</table>\n<p>Command: <code>{}</code></p>\n<p>Files: <a href=\"metrics.csv\">metrics.csv</a>, <a href=\"summary.json\">summary.json</a>.</p>\n",
        escape(&summary.command.join(" "))
    ));
    crate::files::write_atomic(&folder.join("index.html"), html.as_bytes(), true)
        .map_err(std::io::Error::other)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_malformed_csv_is_a_located_error() {
        let dir = tempfile::tempdir().expect("temporary folder");
        let path = dir.path().join("metrics.csv");
        let mut text = CSV_COLUMNS.join(",");
        text.push_str(
            "\nrbf,0,0,0,0,0,0,0,0,,0,0,0,0,0,0,12\nrbf,1,0.04,x,0,0,0,0,0,,0,0,0,0,0,0,12\n",
        );
        std::fs::write(&path, text).expect("written");
        let err = read_csv(&path).expect_err("malformed");
        assert_eq!(
            err,
            format!(
                "{}:3: column `fp_error_mean`: expected a number, found `x`",
                path.display()
            )
        );
        std::fs::write(&path, "deformer,frame\n").expect("written");
        assert_eq!(
            read_csv(&path).expect_err("short"),
            format!("{}: no column `time`", path.display())
        );
    }

    #[test]
    fn an_overflowed_metric_shows_as_inf_and_its_summary_reads_back() {
        let frames: Vec<FrameMetrics> = [0.5, f64::INFINITY, 2.0]
            .iter()
            .enumerate()
            .map(|(i, &v)| FrameMetrics {
                frame: i as u32,
                diff_max: v,
                ..FrameMetrics::default()
            })
            .collect();
        let aggregate = aggregate(&frames, "diff_max");
        assert_eq!((aggregate.max, aggregate.max_frame), (f64::INFINITY, 1));
        assert_eq!((aggregate.min, aggregate.mean), (0.5, f64::INFINITY));
        let json = serde_json::to_string(&aggregate).unwrap();
        assert_eq!(
            json,
            r#"{"mean":"inf","min":0.5,"max":"inf","max_frame":1}"#
        );
        let back: Aggregate = serde_json::from_str(&json).unwrap();
        assert_eq!(back, aggregate);
        let nan: Aggregate =
            serde_json::from_str(r#"{"mean":"NaN","min":"-inf","max":1,"max_frame":0}"#).unwrap();
        assert!(nan.mean.is_nan() && nan.min == f64::NEG_INFINITY);
        let err =
            serde_json::from_str::<Aggregate>(r#"{"mean":"big","min":0,"max":1,"max_frame":0}"#)
                .unwrap_err()
                .to_string();
        assert!(
            err.contains("expected a number, \"inf\", \"-inf\" or \"NaN\", found \"big\""),
            "{err}"
        );
    }
}
