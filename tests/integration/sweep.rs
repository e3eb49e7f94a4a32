//! `xface sweep`: a stable plan; a local run killed midway that finishes only the rest; a
//! broken face's tasks reported with their logs and rerun alone; and on the test cluster of
//! `tests/slurm/` (skipped visibly without Slurm), a job array whose merged report equals the
//! local run's row for row.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use xface_host::sweep::plan::Plan;
use xface_tests::{skip, workspace, xface, xface_binary};

/// Two faces (the example grid, and the same grid a quarter wider) and three FAP files (hello,
/// at half strength, and its first two seconds), in `dir`.
fn corpus(dir: &Path) {
    let examples = workspace().join("configs/examples");
    let config = std::fs::read_to_string(examples.join("grid.face.ron")).unwrap();
    let obj = std::fs::read_to_string(examples.join("grid.obj")).unwrap();
    std::fs::create_dir_all(dir.join("faces")).unwrap();
    std::fs::write(dir.join("faces/grid.face.ron"), &config).unwrap();
    std::fs::write(dir.join("faces/grid.obj"), &obj).unwrap();
    let wide = config.replace("File(\"grid.obj\")", "File(\"grid-wide.obj\")");
    assert_ne!(wide, config);
    std::fs::write(dir.join("faces/grid-wide.face.ron"), wide).unwrap();
    std::fs::write(dir.join("faces/grid-wide.obj"), widen(&obj, 1.25)).unwrap();

    let hello = std::fs::read_to_string(examples.join("hello.fap")).unwrap();
    std::fs::create_dir_all(dir.join("faps")).unwrap();
    std::fs::write(dir.join("faps/hello.fap"), &hello).unwrap();
    std::fs::write(
        dir.join("faps/hello-half.fap"),
        scale_fap(&hello, 0.5, usize::MAX),
    )
    .unwrap();
    std::fs::write(dir.join("faps/hello-short.fap"), scale_fap(&hello, 1.0, 50)).unwrap();
}

/// The OBJ with every `v` line's x times `factor`.
fn widen(obj: &str, factor: f64) -> String {
    obj.lines()
        .map(|line| match line.strip_prefix("v ") {
            Some(rest) => {
                let mut xyz: Vec<f64> = rest
                    .split_whitespace()
                    .map(|w| w.parse().unwrap())
                    .collect();
                xyz[0] *= factor;
                format!("v {} {} {}", xyz[0], xyz[1], xyz[2])
            }
            None => line.to_owned(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// A FAP file with its values times `factor` and at most `frames` frames.
fn scale_fap(fap: &str, factor: f64, frames: usize) -> String {
    let mut lines = fap.lines();
    let header = lines.next().unwrap();
    let body: Vec<&str> = lines.collect();
    let mut out = vec![header.replace(" 100", &format!(" {}", frames.min(body.len() / 2)))];
    for pair in body.chunks(2).take(frames) {
        out.push(pair[0].to_owned());
        let mut words = pair[1].split_whitespace();
        let frame = words.next().unwrap().to_owned();
        let values =
            words.map(|w| ((w.parse::<f64>().unwrap() * factor).round() as i64).to_string());
        out.push(
            std::iter::once(frame)
                .chain(values)
                .collect::<Vec<_>>()
                .join(" "),
        );
    }
    out.join("\n") + "\n"
}

/// A sweep file over `faces` and the corpus's FAP files, raised cosine against rbf at two
/// support radii (the grid is 100 wide): 3 settings.
fn sweep_file(dir: &Path, faces: &str) -> PathBuf {
    let path = dir.join("study.sweep.ron");
    std::fs::write(
        &path,
        format!(
            r#"Sweep(
    faces: [{faces}],
    inputs: [Fap("faps/*.fap")],
    deformers: [
        Deformer(name: "raised-cosine"),
        Deformer(name: "rbf", grid: {{"support": [15.0, 30.0]}}),
    ],
    reference: Some("raised-cosine"),
    fps: Some(10.0),
)
"#
        ),
    )
    .unwrap();
    path
}

fn sweep(args: &[&str], dir: &Path) -> (bool, String, String) {
    let mut all = vec!["sweep"];
    all.extend(args);
    xface(&all, dir).parts()
}

fn plan_study(dir: &Path, study: &str) {
    let (ok, out, err) = sweep(&["plan", "study.sweep.ron", "-o", study], dir);
    assert!(ok, "{out}{err}");
}

#[test]
fn the_plan_is_the_same_for_the_same_sweep() {
    let dir = tempfile::tempdir().unwrap();
    corpus(dir.path());
    sweep_file(dir.path(), r#""faces/*.face.ron""#);
    let (ok, out, err) = sweep(&["plan", "study.sweep.ron", "-o", "a"], dir.path());
    assert!(ok, "{err}");
    assert!(
        out.ends_with("6 tasks (faces × inputs: 2 × 3), each under 3 deformer settings\n"),
        "{out}"
    );
    plan_study(dir.path(), "b");
    let a = std::fs::read(dir.path().join("a/plan.json")).unwrap();
    assert_eq!(a, std::fs::read(dir.path().join("b/plan.json")).unwrap());
    let (ok, out, _) = sweep(&["plan", "study.sweep.ron", "-o", "a"], dir.path());
    assert!(ok && out.starts_with("unchanged "), "{out}");

    let plan = Plan::read(&dir.path().join("a")).unwrap();
    let tasks: Vec<(u32, String, String)> = plan
        .tasks
        .iter()
        .map(|t| (t.id, t.face_name(), t.input_name()))
        .collect();
    let expected: Vec<(u32, String, String)> = [
        ("grid-wide", "hello-half"),
        ("grid-wide", "hello-short"),
        ("grid-wide", "hello"),
        ("grid", "hello-half"),
        ("grid", "hello-short"),
        ("grid", "hello"),
    ]
    .iter()
    .enumerate()
    .map(|(i, (f, n))| (i as u32, (*f).to_owned(), (*n).to_owned()))
    .collect();
    assert_eq!(tasks, expected);
    let labels: Vec<&str> = plan.settings.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "raised-cosine",
            "rbf (support: 15.0)",
            "rbf (support: 30.0)"
        ]
    );
    // The hashes are the files' own, as `compare` records them.
    for task in &plan.tasks {
        let input = PathBuf::from(task.input.pattern().unwrap());
        let file = xface_host::compare::report::InputFile::of("fap", &input).unwrap();
        assert_eq!(task.input_sha256, file.sha256);
    }
    assert_ne!(plan.tasks[0].face_sha256, plan.tasks[3].face_sha256);

    // Another sweep in the same folder is refused, and the plan there kept.
    sweep_file(dir.path(), r#""faces/grid.face.ron""#);
    let (ok, _, err) = sweep(&["plan", "study.sweep.ron", "-o", "a"], dir.path());
    assert!(!ok);
    assert!(
        err.contains("a holds the plan of another sweep (or of this one before it changed)"),
        "{err}"
    );
    assert_eq!(a, std::fs::read(dir.path().join("a/plan.json")).unwrap());
}

#[test]
fn sweep_file_mistakes_are_located() {
    let dir = tempfile::tempdir().unwrap();
    corpus(dir.path());
    std::fs::write(
        dir.path().join("bad.sweep.ron"),
        "Sweep(\n    faces: [\"faces/*.face.ron\"],\n    inputs: [Fap(\"faps/*.fap\")],\n    deformers: [Deformer(nme: \"rbf\")],\n)\n",
    )
    .unwrap();
    let (ok, _, err) = sweep(&["plan", "bad.sweep.ron", "-o", "s"], dir.path());
    assert!(!ok);
    assert!(
        err.contains("bad.sweep.ron:4:26: unknown field `nme`; did you mean `name`?"),
        "{err}"
    );
    std::fs::write(
        dir.path().join("none.sweep.ron"),
        "Sweep(faces: [\"faces/*.face.ron\"], inputs: [Fap(\"takes/*.fap\")], deformers: [Deformer(name: \"rbf\")])",
    )
    .unwrap();
    let (ok, _, err) = sweep(&["plan", "none.sweep.ron", "-o", "s"], dir.path());
    assert!(!ok);
    assert!(
        err.contains("fap: `takes/*.fap` names no file (looked in "),
        "{err}"
    );
    assert!(!dir.path().join("s").exists());
}

/// Finished task folders, by number.
fn finished(study: &Path) -> Vec<u32> {
    let mut ids: Vec<u32> = std::fs::read_dir(study.join("tasks"))
        .map(|entries| {
            entries
                .flatten()
                .filter(|e| e.path().join("result.json").exists())
                .filter_map(|e| e.file_name().to_str()?.parse().ok())
                .collect()
        })
        .unwrap_or_default();
    ids.sort_unstable();
    ids
}

#[test]
fn a_killed_local_run_finishes_only_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    corpus(dir.path());
    sweep_file(dir.path(), r#""faces/*.face.ron""#);
    plan_study(dir.path(), "study");
    let study = dir.path().join("study");
    let mut child = Command::new(xface_binary())
        .current_dir(dir.path())
        .args(["sweep", "run", "study", "--local", "--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while finished(&study).is_empty() && started.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = finished(&study);
    assert!(
        !before.is_empty() && before.len() < 6,
        "killed after the first task, {before:?} had finished"
    );
    let results: Vec<Vec<u8>> = before
        .iter()
        .map(|id| std::fs::read(study.join(format!("tasks/{id}/result.json"))).unwrap())
        .collect();

    let (ok, out, err) = sweep(&["run", "study", "--local", "--jobs", "2"], dir.path());
    assert!(ok, "{out}{err}");
    assert_eq!(
        out,
        format!(
            "{} tasks run on 2 threads; {} had finished before; 0 failed\n",
            6 - before.len(),
            before.len()
        )
    );
    assert_eq!(finished(&study), (0..6).collect::<Vec<_>>());
    for (id, result) in before.iter().zip(&results) {
        let now = std::fs::read(study.join(format!("tasks/{id}/result.json"))).unwrap();
        assert_eq!(&now, result, "task {id} was run again");
    }
    // Nothing the killed run left behind remains.
    let leftovers: Vec<String> = std::fs::read_dir(study.join("tasks"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name.contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let (ok, out, _) = sweep(&["status", "study"], dir.path());
    assert!(ok);
    assert_eq!(out, "6 tasks: 6 finished, 0 failed, 0 missing\n");
}

/// A corpus with a second face whose mesh is not there: its tasks fail.
fn corpus_with_broken_face(dir: &Path) {
    corpus(dir);
    let config = std::fs::read_to_string(dir.join("faces/grid.face.ron")).unwrap();
    std::fs::write(
        dir.join("faces/broken.face.ron"),
        config.replace("File(\"grid.obj\")", "File(\"missing.obj\")"),
    )
    .unwrap();
    sweep_file(dir, r#""faces/grid.face.ron", "faces/broken.face.ron""#);
}

#[test]
fn a_broken_face_is_reported_with_its_log_and_rerun_alone() {
    let dir = tempfile::tempdir().unwrap();
    corpus_with_broken_face(dir.path());
    plan_study(dir.path(), "study");
    let study = dir.path().join("study");
    let ran = xface(&["sweep", "run", "study", "--local"], dir.path());
    assert_eq!(ran.status.code(), Some(2), "{}{}", ran.stdout, ran.stderr);
    assert!(ran.stdout.contains("3 tasks run on "), "{}", ran.stdout);
    assert!(
        ran.stdout.ends_with("0 had finished before; 3 failed\n"),
        "{}",
        ran.stdout
    );
    let log = std::fs::read_to_string(study.join("tasks/3.failed.log")).unwrap();
    assert!(
        log.starts_with("task 3 (broken × hello-half) failed:\n"),
        "{log}"
    );
    assert!(log.contains("missing.obj"), "{log}");
    assert!(ran.stderr.contains("tasks/3.failed.log"), "{}", ran.stderr);

    let status = xface(&["sweep", "status", "study"], dir.path());
    assert_eq!(status.status.code(), Some(1));
    assert!(
        status.stdout.starts_with(
            "6 tasks: 3 finished, 3 failed, 0 missing\n  task 3 (broken × hello-half): failed\n"
        ),
        "{}",
        status.stdout
    );
    assert!(status.stdout.contains("missing.obj"), "{}", status.stdout);

    // The mesh put in place, a second run does the three failed tasks only.
    let kept = std::fs::read(study.join("tasks/0/result.json")).unwrap();
    std::fs::copy(
        dir.path().join("faces/grid.obj"),
        dir.path().join("faces/missing.obj"),
    )
    .unwrap();
    let (ok, out, err) = sweep(&["run", "study", "--local"], dir.path());
    assert!(ok, "{out}{err}");
    assert!(
        out.starts_with("3 tasks run on ") && out.contains("3 had finished before"),
        "{out}"
    );
    assert!(!study.join("tasks/3.failed.log").exists());
    assert_eq!(
        kept,
        std::fs::read(study.join("tasks/0/result.json")).unwrap()
    );
}

/// Whether the test cluster (or any Slurm) answers; says why not when it does not (a failure
/// where skips are, as in `.ci/run`).
fn slurm_is_up() -> bool {
    let answers = Command::new("sinfo")
        .args(["-h", "-o", "%a"])
        .output()
        .map(|o| o.status.success() && String::from_utf8_lossy(&o.stdout).contains("up"));
    let why = match answers {
        Ok(true) => return true,
        Ok(false) => "Slurm does not answer (start the test cluster: sudo tests/slurm/start.sh)",
        Err(_) => "no Slurm here (sinfo is not installed; Debian: slurm-wlm)",
    };
    skip(why);
    false
}

/// A merged report's metrics and summary without the timings, which differ run to run.
fn report_without_timings(report: &Path) -> (Vec<String>, serde_json::Value) {
    let text = std::fs::read_to_string(report.join("metrics.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let apply = header.iter().position(|c| *c == "apply_us").unwrap();
    let rows = lines
        .map(|line| {
            let mut fields: Vec<&str> = line.split(',').collect();
            fields[apply] = "-";
            fields.join(",")
        })
        .collect();
    let mut summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("summary.json")).unwrap())
            .unwrap();
    for setting in summary["settings"].as_array_mut().unwrap() {
        setting["bind_ms_mean"] = 0.into();
        setting["metrics"]["apply_us"] = serde_json::Value::Null;
    }
    (rows, summary)
}

#[test]
fn a_slurm_job_array_merges_to_the_same_report_as_a_local_run() {
    if !slurm_is_up() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    corpus(dir.path());
    // Two faces × three inputs × two faces again under other names: 12 tasks of 3 settings.
    std::fs::copy(
        dir.path().join("faces/grid.face.ron"),
        dir.path().join("faces/grid-copy.face.ron"),
    )
    .unwrap();
    std::fs::copy(
        dir.path().join("faces/grid-wide.face.ron"),
        dir.path().join("faces/grid-wide-copy.face.ron"),
    )
    .unwrap();
    sweep_file(dir.path(), r#""faces/*.face.ron""#);
    plan_study(dir.path(), "local");
    plan_study(dir.path(), "cluster");
    let (ok, out, err) = sweep(&["run", "local", "--local", "--jobs", "2"], dir.path());
    assert!(ok, "{out}{err}");

    let (ok, out, err) = sweep(
        &[
            "slurm", "cluster", "--time", "00:10:00", "--mem", "512M", "--submit", "--wait",
        ],
        dir.path(),
    );
    assert!(ok, "{out}{err}");
    assert!(
        out.contains("a job array over 12 unfinished tasks\nsubmitted job "),
        "{out}"
    );
    assert!(
        out.ends_with("12 tasks: 12 finished, 0 failed, 0 missing\n"),
        "{out}"
    );
    let script = std::fs::read_to_string(dir.path().join("cluster/sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-11\n"), "{script}");
    assert!(script.contains("#SBATCH --mem=512M\n"), "{script}");
    let log = std::fs::read_to_string(dir.path().join("cluster/logs/task-7.out")).unwrap();
    assert!(log.starts_with("task 7 ("), "{log}");

    for study in ["local", "cluster"] {
        let (ok, out, err) = sweep(&["merge", study], dir.path());
        assert!(ok, "{out}{err}");
        // 12 tasks × 3 settings × frames at 10 fps: hello is 4 s (40), half (40), short 2 s (20).
        assert!(out.contains("metrics.csv (1200 rows)"), "{out}");
    }
    let local = report_without_timings(&dir.path().join("local/report"));
    let cluster = report_without_timings(&dir.path().join("cluster/report"));
    assert_eq!(local.0.len(), 1200);
    for (row, (a, b)) in local.0.iter().zip(&cluster.0).enumerate() {
        assert_eq!(a, b, "row {row}");
    }
    assert_eq!(local.1, cluster.1);
    let html = std::fs::read_to_string(dir.path().join("cluster/report/index.html")).unwrap();
    assert!(
        html.contains("<p>12 of 12 tasks merged; failed: none; missing: none."),
        "{html}"
    );

    // Nothing left to do: no job.
    let (ok, out, _) = sweep(&["slurm", "cluster", "--submit"], dir.path());
    assert!(ok);
    assert_eq!(out, "every task has finished; nothing to submit\n");
}

#[test]
fn a_failed_array_task_is_listed_and_resubmitted_alone() {
    if !slurm_is_up() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    corpus_with_broken_face(dir.path());
    plan_study(dir.path(), "study");
    let study = dir.path().join("study");
    let ran = xface(
        &["sweep", "slurm", "study", "--submit", "--wait"],
        dir.path(),
    );
    assert_eq!(ran.status.code(), Some(2), "{}{}", ran.stdout, ran.stderr);
    assert!(
        ran.stdout.contains(
            "6 tasks: 3 finished, 3 failed, 0 missing\n  task 3 (broken × hello-half): failed\n"
        ),
        "{}",
        ran.stdout
    );
    assert!(ran.stdout.contains("logs/task-3.out: "), "{}", ran.stdout);
    let slurm_log = std::fs::read_to_string(study.join("logs/task-3.out")).unwrap();
    assert!(slurm_log.contains("missing.obj"), "{slurm_log}");

    std::fs::copy(
        dir.path().join("faces/grid.obj"),
        dir.path().join("faces/missing.obj"),
    )
    .unwrap();
    let kept = std::fs::read(study.join("tasks/0/result.json")).unwrap();
    let (ok, out, err) = sweep(&["slurm", "study", "--submit", "--wait"], dir.path());
    assert!(ok, "{out}{err}");
    assert!(out.contains("a job array over 3 unfinished tasks"), "{out}");
    let script = std::fs::read_to_string(study.join("sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=3-5\n"), "{script}");
    assert!(
        out.ends_with("6 tasks: 6 finished, 0 failed, 0 missing\n"),
        "{out}"
    );
    assert_eq!(
        kept,
        std::fs::read(study.join("tasks/0/result.json")).unwrap()
    );
}

#[test]
fn a_run_writes_each_settings_frames_as_deform_would() {
    let dir = tempfile::tempdir().unwrap();
    corpus(dir.path());
    std::fs::write(
        dir.path().join("study.sweep.ron"),
        r#"Sweep(
    faces: ["faces/grid.face.ron"],
    inputs: [Fap("faps/hello.fap")],
    deformers: [Deformer(name: "raised-cosine"), Deformer(name: "rbf", params: [(support: 30.0)])],
    fps: Some(5.0),
    outputs: Outputs(obj_frames: true, video: Some("png")),
)
"#,
    )
    .unwrap();
    plan_study(dir.path(), "study");
    let ran = xface(&["sweep", "run", "study", "--task", "0"], dir.path());
    let task = dir.path().join("study/tasks/0");
    if ran.stderr.contains("no graphics adapter") || ran.stderr.contains("NoAdapter") {
        skip("no graphics adapter for the sweep's PNG frames; install mesa-vulkan-drivers");
        return;
    }
    assert!(ran.status.success(), "{}{}", ran.stdout, ran.stderr);
    for setting in ["raised-cosine", "rbf-support-30.0"] {
        let objs = std::fs::read_dir(task.join("obj").join(setting))
            .unwrap()
            .count();
        let pngs = std::fs::read_dir(task.join("video").join(setting))
            .unwrap()
            .count();
        // hello.fap is 4 s: 20 frames at 5 fps.
        assert_eq!((objs, pngs), (20, 20), "{setting}");
    }
    // Frame 10 at 5 fps is 2 s in: what `xface deform` writes for that time, byte for byte.
    let (ok, out, err) = xface(
        &[
            "deform",
            "--face",
            "faces/grid.face.ron",
            "--fap",
            "faps/hello.fap",
            "--time",
            "2",
            "--deformer",
            "rbf",
            "--params",
            "(support: 30.0)",
            "-o",
            "rbf.obj",
        ],
        dir.path(),
    )
    .parts();
    assert!(ok, "{out}{err}");
    assert_eq!(
        std::fs::read(dir.path().join("rbf.obj")).unwrap(),
        std::fs::read(task.join("obj/rbf-support-30.0/frame_00010.obj")).unwrap()
    );
    let frame = image::open(task.join("video/raised-cosine/frame_00010.png")).unwrap();
    assert_eq!((frame.width(), frame.height()), (640, 640));
}

#[test]
fn the_example_sweep_plans() {
    let dir = tempfile::tempdir().unwrap();
    let example = workspace().join("configs/examples/study.sweep.ron");
    let (ok, out, err) = sweep(
        &["plan", example.to_str().unwrap(), "-o", "study"],
        dir.path(),
    );
    assert!(ok, "{out}{err}");
    assert!(
        out.ends_with("2 tasks (faces × inputs: 2 × 1), each under 6 deformer settings\n"),
        "{out}"
    );
}
