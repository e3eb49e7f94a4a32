//! One report over every finished task of a study: `metrics.csv` (a row per face × input ×
//! setting × frame), `summary.json` (per setting, each metric's mean, median, 95th percentile
//! and worst over the corpus, and the run it was worst in), box plots of the distributions, and
//! `index.html`. Rows are in plan order, so the report is the same (timings aside) whether the
//! tasks ran here or on a cluster.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::SweepError;
use super::plan::Plan;
use super::run::{METRICS_FILE, RESULT_FILE, TaskResult, TaskState, status, task_folder};
use crate::compare::report::{
    CSV_COLUMNS, CsvRecord, METRICS, PALETTE, csv_fields, escape, format_number, read_csv,
    register_font, value,
};
use crate::compare::truth::{
    CSV_HEADER as TRUTH_CSV_HEADER, Score, TruthSummary, csv_rows as truth_csv_rows,
};

/// The merged `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepSummary {
    /// The tool and its version.
    pub tool: String,
    /// The sweep file and its hash.
    pub sweep: crate::compare::report::InputFile,
    /// Tasks planned, finished, failed and missing (the last two by number).
    pub tasks: TaskCounts,
    /// The reference setting's label.
    pub reference: String,
    /// Every setting, in plan order.
    pub settings: Vec<SettingSummary>,
    /// Every setting against the truth tasks' target shapes, in plan order (none without
    /// truth tasks).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub truth: Vec<TruthSetting>,
}

/// One setting's dense error against every target of every truth task, in MNS0 (faces of a
/// corpus differ in size): the skin's RMS and max per target. A run here is a target: its
/// `input` names the target, its `frame` is the target's place in its folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthSetting {
    /// Its label.
    pub label: String,
    /// Targets scored (over every truth task).
    pub targets: usize,
    /// The skin's RMS error, MNS0.
    pub rms_mns0: Distribution,
    /// The skin's max error, MNS0.
    pub max_mns0: Distribution,
}

/// How many tasks are where.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TaskCounts {
    /// In the plan.
    pub planned: usize,
    /// Finished, and merged.
    pub finished: usize,
    /// Failed, by number.
    pub failed: Vec<u32>,
    /// Not run (or killed), by number.
    pub missing: Vec<u32>,
}

/// One setting over the corpus.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettingSummary {
    /// Its label.
    pub label: String,
    /// Runs merged (one per finished task).
    pub runs: usize,
    /// Mean time to bind a face with it, ms.
    pub bind_ms_mean: f64,
    /// Each metric's distribution over every frame of every run.
    pub metrics: BTreeMap<String, Distribution>,
}

/// A metric over a corpus.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Distribution {
    /// Mean.
    pub mean: f64,
    /// Median.
    pub median: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
    /// The largest value.
    pub worst: f64,
    /// Where it is.
    pub worst_run: RunFrame,
}

/// A frame of one run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunFrame {
    /// The task.
    pub task: u32,
    /// Its face.
    pub face: String,
    /// Its input.
    pub input: String,
    /// The frame.
    pub frame: u32,
}

/// What merging wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Merged {
    /// The summary (also in `summary.json`).
    pub summary: SweepSummary,
    /// Rows of the merged `metrics.csv`.
    pub rows: usize,
    /// The report folder.
    pub folder: PathBuf,
    /// Why there are no plots, when there are none.
    pub no_plots: Option<String>,
}

/// One finished task's rows.
struct TaskRows {
    result: TaskResult,
    records: Vec<CsvRecord>,
}

/// Refuses a merge into a task's folder (or one inside it): the merged `metrics.csv` and
/// `summary.json` would replace that task's own results.
fn refuse_a_task_folder(study: &Path, plan: &Plan, output: &Path) -> Result<(), SweepError> {
    let resolved = |path: &Path| {
        crate::config::normalize(&std::env::current_dir().unwrap_or_default().join(path))
    };
    let output = resolved(output);
    for task in &plan.tasks {
        let folder = resolved(&task_folder(study, task.id));
        if output.starts_with(&folder) {
            return Err(SweepError::Invalid(format!(
                "{} is the folder of task {}: merging there would replace its results; write the merge elsewhere",
                output.display(),
                task.id
            )));
        }
    }
    Ok(())
}

/// Merges the finished tasks of `study` into the report folder `output`.
pub fn merge(study: &Path, plan: &Plan, output: &Path) -> Result<Merged, SweepError> {
    let mut counts = TaskCounts {
        planned: plan.tasks.len(),
        ..TaskCounts::default()
    };
    let mut tasks = Vec::new();
    for (id, state) in status(study, plan) {
        match state {
            TaskState::Finished => tasks.push(read_task(study, id)?),
            TaskState::Failed => counts.failed.push(id),
            TaskState::Missing => counts.missing.push(id),
        }
    }
    counts.finished = tasks.len();
    refuse_a_task_folder(study, plan, output)?;
    std::fs::create_dir_all(output).map_err(|e| SweepError::io(output, &e))?;
    let rows = write_metrics(&output.join(METRICS_FILE), &tasks)?;
    let labels: Vec<String> = plan.settings.iter().map(|s| s.label.clone()).collect();
    let summary = SweepSummary {
        tool: format!("xface {}", env!("CARGO_PKG_VERSION")),
        sweep: plan.sweep.clone(),
        tasks: counts,
        reference: labels.get(plan.reference).cloned().unwrap_or_default(),
        settings: labels
            .iter()
            .map(|l| summarise_setting(l, &tasks))
            .collect(),
        truth: summarise_truth(&labels, &tasks),
    };
    if !summary.truth.is_empty() {
        write_truth_csv(&output.join(TRUTH_FILE), &tasks)?;
    }
    let json_path = output.join("summary.json");
    let json =
        serde_json::to_string_pretty(&summary).map_err(|e| SweepError::io(&json_path, &e))?;
    crate::files::write_atomic(&json_path, json.as_bytes(), true)
        .map_err(|e| SweepError::io(&json_path, &e))?;
    let no_plots = write_box_plots(output, &labels, &tasks).err();
    write_html(output, &summary, no_plots.is_none())?;
    Ok(Merged {
        summary,
        rows,
        folder: output.to_owned(),
        no_plots,
    })
}

fn read_task(study: &Path, id: u32) -> Result<TaskRows, SweepError> {
    let folder = task_folder(study, id);
    let path = folder.join(RESULT_FILE);
    let text = crate::files::read_input_text(&path).map_err(|e| SweepError::io(&path, &e))?;
    let result: TaskResult = serde_json::from_str(&text).map_err(|e| SweepError::io(&path, &e))?;
    let records = read_csv(&folder.join(METRICS_FILE)).map_err(SweepError::Invalid)?;
    Ok(TaskRows { result, records })
}

/// The merged CSV: `task`, `face`, `input`, then a task's own columns.
fn write_metrics(path: &Path, tasks: &[TaskRows]) -> Result<usize, SweepError> {
    let error = |e: csv::Error| SweepError::io(path, &e);
    let mut writer = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["task", "face", "input"];
    header.extend(CSV_COLUMNS);
    writer.write_record(&header).map_err(error)?;
    let mut rows = 0;
    for task in tasks {
        for record in &task.records {
            let mut fields = vec![
                task.result.task.to_string(),
                task.result.face.clone(),
                task.result.input.clone(),
            ];
            fields.extend(csv_fields(&record.deformer, &record.row));
            writer.write_record(&fields).map_err(error)?;
            rows += 1;
        }
    }
    let bytes = writer.into_inner().map_err(|e| SweepError::io(path, &e))?;
    crate::files::write_atomic(path, &bytes, true).map_err(|e| SweepError::io(path, &e))?;
    Ok(rows)
}

fn summarise_setting(label: &str, tasks: &[TaskRows]) -> SettingSummary {
    let runs: Vec<&TaskRows> = tasks
        .iter()
        .filter(|t| t.records.iter().any(|r| r.deformer == label))
        .collect();
    let binds: Vec<f64> = runs
        .iter()
        .filter_map(|t| t.result.summary.deformers.iter().find(|d| d.label == label))
        .map(|d| d.bind_ms)
        .collect();
    let metrics = METRICS
        .iter()
        .map(|(metric, _)| ((*metric).to_owned(), distribution(label, metric, &runs)))
        .collect();
    SettingSummary {
        label: label.to_owned(),
        runs: runs.len(),
        bind_ms_mean: binds.iter().sum::<f64>() / binds.len().max(1) as f64,
        metrics,
    }
}

fn distribution(label: &str, metric: &str, runs: &[&TaskRows]) -> Distribution {
    let values = runs.iter().flat_map(|task| {
        task.records
            .iter()
            .filter(|r| r.deformer == label)
            .map(|record| {
                let at = RunFrame {
                    task: task.result.task,
                    face: task.result.face.clone(),
                    input: task.result.input.clone(),
                    frame: record.row.frame,
                };
                (value(&record.row, metric), at)
            })
    });
    distribution_of(values)
}

/// The merged report's truth table, beside its `metrics.csv`.
const TRUTH_FILE: &str = "truth.csv";

/// Each setting over every target of every truth task.
fn summarise_truth(labels: &[String], tasks: &[TaskRows]) -> Vec<TruthSetting> {
    let truths: Vec<(&TaskResult, &TruthSummary)> = tasks
        .iter()
        .filter_map(|t| t.result.truth.as_ref().map(|truth| (&t.result, truth)))
        .collect();
    if truths.is_empty() {
        return Vec::new();
    }
    let scored = |label: &str, value: fn(&Score) -> f64| {
        let values = truths.iter().flat_map(move |(result, truth)| {
            truth
                .scores
                .iter()
                .filter(move |s| s.deformer == label)
                .map(move |s| {
                    let frame = truth.targets.iter().position(|t| t.name == s.target);
                    let at = RunFrame {
                        task: result.task,
                        face: result.face.clone(),
                        input: format!("{}: {}", result.input, s.target),
                        frame: frame.unwrap_or(0) as u32,
                    };
                    (value(s), at)
                })
        });
        distribution_of(values)
    };
    labels
        .iter()
        .map(|label| TruthSetting {
            label: label.clone(),
            targets: truths
                .iter()
                .map(|(_, t)| t.scores.iter().filter(|s| s.deformer == *label).count())
                .sum(),
            rms_mns0: scored(label, |s| s.skin.rms_mns0),
            max_mns0: scored(label, |s| s.skin.max_mns0),
        })
        .collect()
}

/// The truth tasks' `truth.csv` rows in plan order, each after its task and face.
fn write_truth_csv(path: &Path, tasks: &[TaskRows]) -> Result<(), SweepError> {
    let error = |e: csv::Error| SweepError::io(path, &e);
    let mut writer = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["task", "face"];
    header.extend(TRUTH_CSV_HEADER);
    writer.write_record(&header).map_err(error)?;
    for task in tasks {
        let Some(truth) = &task.result.truth else {
            continue;
        };
        for row in truth_csv_rows(truth) {
            let mut fields = vec![task.result.task.to_string(), task.result.face.clone()];
            fields.extend(row);
            writer.write_record(&fields).map_err(error)?;
        }
    }
    let bytes = writer.into_inner().map_err(|e| SweepError::io(path, &e))?;
    crate::files::write_atomic(path, &bytes, true).map_err(|e| SweepError::io(path, &e))
}

/// Mean, median, 95th percentile (nearest rank) and worst of `values`, with where the worst is.
fn distribution_of(values: impl Iterator<Item = (f64, RunFrame)>) -> Distribution {
    let mut worst = (f64::NEG_INFINITY, RunFrame::default());
    let mut values: Vec<f64> = values
        .map(|(v, at)| {
            if v > worst.0 {
                worst = (v, at);
            }
            v
        })
        .collect();
    values.sort_by(f64::total_cmp);
    let rank = |q: f64| -> f64 {
        if values.is_empty() {
            return 0.0;
        }
        let i = ((q * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1;
        values[i]
    };
    Distribution {
        mean: values.iter().sum::<f64>() / values.len().max(1) as f64,
        median: rank(0.5),
        p95: rank(0.95),
        worst: if worst.0.is_finite() { worst.0 } else { 0.0 },
        worst_run: worst.1,
    }
}

/// A box plot per metric (PNG and SVG): one box per setting, over every frame of every run.
fn write_box_plots(folder: &Path, labels: &[String], tasks: &[TaskRows]) -> Result<(), String> {
    if !register_font() {
        return Err(
            "no TrueType font found for the plot labels (install fonts-dejavu-core)".into(),
        );
    }
    for (metric, title) in METRICS {
        let groups: Vec<Vec<f32>> = labels
            .iter()
            .map(|label| {
                tasks
                    .iter()
                    .flat_map(|t| t.records.iter().filter(|r| &r.deformer == label))
                    .map(|r| value(&r.row, metric) as f32)
                    .collect()
            })
            .collect();
        let png = folder.join(format!("box-{metric}.png"));
        let svg = folder.join(format!("box-{metric}.svg"));
        draw_boxes(
            plotters::prelude::BitMapBackend::new(&png, (900, 420)),
            title,
            labels,
            &groups,
        )
        .map_err(|e| format!("{}: {e}", png.display()))?;
        draw_boxes(
            plotters::prelude::SVGBackend::new(&svg, (900, 420)),
            title,
            labels,
            &groups,
        )
        .map_err(|e| format!("{}: {e}", svg.display()))?;
    }
    Ok(())
}

/// A box of a box plot: quartiles, Tukey's whiskers (the furthest values within 1.5 IQR of
/// the box) and the values beyond them.
#[derive(Clone, Debug, PartialEq)]
struct BoxStats {
    q1: f64,
    median: f64,
    q3: f64,
    low: f64,
    high: f64,
    outliers: Vec<f64>,
}

impl BoxStats {
    /// `None` for no values.
    fn of(values: &[f32]) -> Option<BoxStats> {
        // Non-finite values cannot be drawn; the table and `summary.json` show them.
        let mut sorted: Vec<f64> = values
            .iter()
            .map(|&v| f64::from(v))
            .filter(|v| v.is_finite())
            .collect();
        sorted.sort_by(f64::total_cmp);
        let (&first, &last) = (sorted.first()?, sorted.last()?);
        let quantile = |q: f64| {
            let at = q * (sorted.len() - 1) as f64;
            let (below, above) = (at.floor() as usize, at.ceil() as usize);
            sorted[below] + (sorted[above] - sorted[below]) * (at - below as f64)
        };
        let (q1, median, q3) = (quantile(0.25), quantile(0.5), quantile(0.75));
        let reach = 1.5 * (q3 - q1);
        let inside = |v: &&f64| **v >= q1 - reach && **v <= q3 + reach;
        Some(BoxStats {
            q1,
            median,
            q3,
            low: sorted.iter().find(inside).copied().unwrap_or(first),
            high: sorted.iter().rev().find(inside).copied().unwrap_or(last),
            outliers: sorted.iter().filter(|v| !inside(v)).copied().collect(),
        })
    }
}

fn draw_boxes<DB: plotters::prelude::DrawingBackend>(
    backend: DB,
    title: &str,
    labels: &[String],
    groups: &[Vec<f32>],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    use plotters::prelude::*;
    let root = backend.into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let boxes: Vec<Option<BoxStats>> = groups.iter().map(|g| BoxStats::of(g)).collect();
    // Only finite values set the axis: an inf would make its ticks endless.
    let all = groups
        .iter()
        .flatten()
        .map(|&v| f64::from(v))
        .filter(|v| v.is_finite());
    let (low, high) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    let (low, high) = if low.is_finite() && high > low {
        let pad = (high - low) * 0.06;
        (low - pad, high + pad)
    } else {
        (low.min(0.0) - 1.0, high.max(0.0) + 1.0)
    };
    let count = labels.len();
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5..count as f64 - 0.5, low..high)
        .map_err(|e| e.to_string())?;
    let label_of = |x: &f64| {
        let i = x.round();
        let near = (x - i).abs() < 1e-6 && i >= 0.0;
        labels
            .get(i as usize)
            .filter(|_| near)
            .cloned()
            .unwrap_or_default()
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(count.max(1) * 2 + 1)
        .x_label_formatter(&label_of)
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, stats) in boxes.iter().enumerate() {
        let Some(b) = stats else { continue };
        let (red, green, blue) = PALETTE[i % PALETTE.len()];
        let colour = RGBColor(red, green, blue);
        let x = i as f64;
        let line = |points: Vec<(f64, f64)>| PathElement::new(points, colour.stroke_width(2));
        let shapes = vec![
            line(vec![
                (x - 0.2, b.q1),
                (x + 0.2, b.q1),
                (x + 0.2, b.q3),
                (x - 0.2, b.q3),
                (x - 0.2, b.q1),
            ]),
            line(vec![(x - 0.2, b.median), (x + 0.2, b.median)]),
            line(vec![(x, b.q3), (x, b.high)]),
            line(vec![(x, b.q1), (x, b.low)]),
            line(vec![(x - 0.1, b.high), (x + 0.1, b.high)]),
            line(vec![(x - 0.1, b.low), (x + 0.1, b.low)]),
        ];
        chart.draw_series(shapes).map_err(|e| e.to_string())?;
        chart
            .draw_series(
                b.outliers
                    .iter()
                    .map(|&v| Circle::new((x, v), 2, colour.mix(0.5).filled())),
            )
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}

/// `index.html`: the counts, a table per metric, the box plots, readable offline.
fn write_html(folder: &Path, summary: &SweepSummary, plots: bool) -> Result<(), SweepError> {
    let tasks = &summary.tasks;
    let mut html = String::from(
        "<!doctype html><meta charset=\"utf-8\"><title>xface sweep</title>\
         <style>body{font-family:sans-serif;margin:2em;max-width:1200px}img{max-width:100%}\
         td,th{padding:.2em .6em;text-align:right}td:first-child,th:first-child{text-align:left}\
         table{border-collapse:collapse;margin-bottom:1.5em}tr:nth-child(even){background:#f4f4f4}</style>\n\
         <h1>Deformer sweep</h1>\n",
    );
    html.push_str(&format!(
        "<p>{} of {} tasks merged; failed: {}; missing: {}. Reference: <b>{}</b>. Sweep: <code>{}</code> (sha256 <code>{}</code>).</p>\n",
        tasks.finished,
        tasks.planned,
        numbers(&tasks.failed),
        numbers(&tasks.missing),
        escape(&summary.reference),
        escape(&summary.sweep.path),
        summary.sweep.sha256
    ));
    for (metric, title) in METRICS {
        html.push_str(&format!(
            "<h2>{}</h2>\n<table><tr><th>setting</th><th>runs</th><th>mean</th><th>median</th><th>p95</th><th>worst</th><th>worst in</th></tr>\n",
            escape(title)
        ));
        for setting in &summary.settings {
            if let Some(d) = setting.metrics.get(metric) {
                let at = &d.worst_run;
                // A metric that is 0 throughout has no worst run to point at.
                let worst_in = if d.worst > 0.0 {
                    format!(
                        "{} × {}, frame {}",
                        escape(&at.face),
                        escape(&at.input),
                        at.frame
                    )
                } else {
                    "–".to_owned()
                };
                html.push_str(&format!(
                    "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{worst_in}</td></tr>\n",
                    escape(&setting.label),
                    setting.runs,
                    format_number(d.mean, false),
                    format_number(d.median, false),
                    format_number(d.p95, false),
                    format_number(d.worst, false),
                ));
            }
        }
        html.push_str("</table>\n");
        if plots {
            html.push_str(&format!(
                "<img src=\"box-{metric}.svg\" alt=\"{metric}\">\n"
            ));
        }
    }
    write_truth_html(&mut html, &summary.truth);
    let truth_file = if summary.truth.is_empty() {
        String::new()
    } else {
        format!(", <a href=\"{TRUTH_FILE}\">{TRUTH_FILE}</a>")
    };
    html.push_str(&format!("<p>Files: <a href=\"metrics.csv\">metrics.csv</a>, <a href=\"summary.json\">summary.json</a>{truth_file}.</p>\n"));
    let path = folder.join("index.html");
    crate::files::write_atomic(&path, html.as_bytes(), true).map_err(|e| SweepError::io(&path, &e))
}

/// Which distribution of a setting a table shows.
type DistributionOf = fn(&TruthSetting) -> &Distribution;

/// The truth tasks' tables: each setting's skin RMS and max error over every target, MNS0.
fn write_truth_html(html: &mut String, truth: &[TruthSetting]) {
    let tables: [(&str, DistributionOf); 2] = [
        ("skin RMS error against the target shapes (MNS0)", |t| {
            &t.rms_mns0
        }),
        ("skin max error against the target shapes (MNS0)", |t| {
            &t.max_mns0
        }),
    ];
    if truth.is_empty() {
        return;
    }
    for (title, of) in tables {
        html.push_str(&format!(
            "<h2>{title}</h2>\n<table><tr><th>setting</th><th>targets</th><th>mean</th><th>median</th><th>p95</th><th>worst</th><th>worst in</th></tr>\n"
        ));
        for setting in truth {
            let d = of(setting);
            html.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{} × {}</td></tr>\n",
                escape(&setting.label),
                setting.targets,
                format_number(d.mean, false),
                format_number(d.median, false),
                format_number(d.p95, false),
                format_number(d.worst, false),
                escape(&d.worst_run.face),
                escape(&d.worst_run.input),
            ));
        }
        html.push_str("</table>\n");
    }
}

fn numbers(ids: &[u32]) -> String {
    if ids.is_empty() {
        return "none".to_owned();
    }
    ids.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_values_are_left_out_of_the_axes_and_the_boxes() {
        if !crate::compare::report::register_font() {
            // A failure where skips are (xface_tests::NO_SKIPS, set by .ci/run).
            assert!(
                std::env::var_os("XFACE_NO_SKIPS").is_none(),
                "no system font for plot labels (fonts-dejavu-core)"
            );
            eprintln!("SKIPPED: no system font for plot labels (fonts-dejavu-core)");
            return;
        }
        let mut pixels = vec![0u8; 400 * 300 * 3];
        let backend = plotters::prelude::BitMapBackend::with_buffer(&mut pixels, (400, 300));
        let labels = ["rbf".to_owned(), "ffd".to_owned()];
        let groups = [
            vec![0.5, f32::INFINITY, 1.5],
            vec![f32::NAN, 2.0, f32::NEG_INFINITY],
        ];
        // This drew for ever with an infinite axis.
        draw_boxes(backend, "diff_max", &labels, &groups).unwrap();
        let boxes = BoxStats::of(&groups[0]).unwrap();
        assert_eq!((boxes.low, boxes.high), (0.5, 1.5));
    }

    #[test]
    fn boxes_have_tukey_whiskers_and_outliers_beyond_them() {
        // Quartiles 2 and 4 (IQR 2): whiskers reach what lies within [-1, 7]; 20 is beyond.
        let values = [1.0, 2.0, 2.0, 3.0, 4.0, 4.0, 6.0, 20.0, 3.0];
        let b = BoxStats::of(&values).unwrap();
        assert_eq!((b.q1, b.median, b.q3), (2.0, 3.0, 4.0));
        assert_eq!((b.low, b.high), (1.0, 6.0));
        assert_eq!(b.outliers, [20.0]);
        assert_eq!(BoxStats::of(&[]), None);
        let one = BoxStats::of(&[5.0]).unwrap();
        assert_eq!(
            (one.low, one.q1, one.high, one.outliers.len()),
            (5.0, 5.0, 5.0, 0)
        );
    }
}
