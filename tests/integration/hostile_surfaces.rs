//! Hostile input on the surfaces added after the first hardening (issue 30): uploads that
//! would make the server read without end, speech written outside a client's quota, loads
//! that would block the player, settings that wrap, output into closed pipes and full disks.

use std::io::{Read, Write};
use std::process::Stdio;
use std::time::{Duration, Instant};

use xface_host::net::client::Outgoing;
use xface_host::net::protocol::{Status, TaskName};
use xface_host::net::server::ServerEvent;
use xface_host::plugins::Registry;
use xface_tests::{skip, workspace, xface, xface_command};

use crate::server_support::{connect, raw, run, served, spawn, task_text, wait_for};

/// The statuses the server sent on `socket` until it closed it (or 30 s passed).
fn read_until_closed(socket: &mut std::net::TcpStream) -> String {
    let mut all = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut buffer = [0u8; 4096];
    while Instant::now() < deadline {
        match socket.read(&mut buffer) {
            Ok(0) | Err(_) => break,
            Ok(n) => all.extend_from_slice(&buffer[..n]),
        }
    }
    String::from_utf8_lossy(&all).into_owned()
}

#[test]
fn nuls_before_an_upload_payload_are_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn(dir.path(), Registry::with_builtins(), |_| {});
    let mut socket = raw(&server);
    socket
        .write_all(&task_text("UPLOAD_WAV", 1, 1, &["a.wav", "1000"]))
        .unwrap();
    // Megabytes of NULs where a 1000-byte WAV should come: the server stops after 16.
    let nuls = vec![0u8; 64 * 1024];
    for _ in 0..64 {
        if socket.write_all(&nuls).is_err() {
            break;
        }
    }
    let said = read_until_closed(&mut socket);
    assert!(said.contains("status=\"7\""), "{said}");
    wait_for(
        &server,
        |e| matches!(e, ServerEvent::TaskFailed { error, .. } if error.contains("over 16 NULs before the payload")),
    );
    served(&server);
}

#[test]
fn a_trickled_payload_ends_at_its_deadline() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn(dir.path(), Registry::with_builtins(), |c| {
        c.message_deadline = Duration::from_secs(2);
    });
    let mut socket = raw(&server);
    socket
        .write_all(&task_text("UPLOAD_WAV", 1, 1, &["a.wav", "1000"]))
        .unwrap();
    let started = Instant::now();
    for byte in b"RIFF".iter().cycle().take(200) {
        if socket.write_all(&[*byte]).is_err() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    wait_for(
        &server,
        |e| matches!(e, ServerEvent::TaskFailed { error, .. } if error.contains("came before the deadline")),
    );
    // Within the deadline (2 s, plus nothing for 1000 bytes) and a tick, not the 10 s the
    // trickle would take.
    assert!(
        started.elapsed() < Duration::from_secs(8),
        "{:?}",
        started.elapsed()
    );
    served(&server);
}

#[test]
fn a_fifo_is_refused_before_it_blocks_the_player() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.fap");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        skip("no mkfifo: the FIFO load test");
        return;
    }
    let server = spawn(dir.path(), Registry::with_builtins(), |_| {});
    let mut client = connect(&server);
    let load = Outgoing::plain(TaskName::LoadFap, vec![fifo.display().to_string()]);
    assert_eq!(run(&mut client, &load).last(), Some(&Status::Error));
    wait_for(
        &server,
        |e| matches!(e, ServerEvent::TaskFailed { error, .. } if error.contains("pipe.fap` is a FIFO, not a plain file")),
    );
    served(&server);
}

#[test]
fn speech_a_client_asks_for_is_written_into_its_own_folder_within_its_quota() {
    if std::process::Command::new("festival")
        .arg("--version")
        .output()
        .is_err()
    {
        skip("no Festival: the SAY quota test (sudo apt-get install festival)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let uploads = dir.path().join("uploads");
    let server = spawn(dir.path(), Registry::with_builtins(), |c| {
        c.upload_quota = 4096;
    });
    let mut client = connect(&server);
    let say = Outgoing::plain(
        TaskName::Say,
        vec!["Hello, this is far too long for the quota.".into()],
    );
    assert_eq!(run(&mut client, &say).last(), Some(&Status::Error));
    wait_for(
        &server,
        |e| matches!(e, ServerEvent::TaskFailed { error, .. } if error.contains("its quota is 4096")),
    );
    let folder = uploads.join(format!("client-{}", client.owner()));
    let left: Vec<_> = std::fs::read_dir(&folder)
        .map(|d| d.filter_map(Result::ok).map(|e| e.file_name()).collect())
        .unwrap_or_default();
    assert!(left.is_empty(), "the refused speech is removed: {left:?}");
    let at_root: Vec<_> = std::fs::read_dir(&uploads)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .map(|e| e.file_name())
        .collect();
    assert!(
        at_root.is_empty(),
        "nothing in the upload root: {at_root:?}"
    );
    served(&server);
}

#[test]
fn size_settings_that_would_wrap_are_refused() {
    let (ok, _, stderr) = xface(
        &["serve", "--upload-quota-mib", "18446744073709551615"],
        &workspace(),
    )
    .parts();
    assert!(!ok);
    assert!(
        stderr.contains("18446744073709551615 is not in 1..=1048576"),
        "{stderr}"
    );
}

#[test]
fn a_reader_that_stops_early_ends_the_command_quietly() {
    let mut child = xface_command(&workspace())
        .args(["plugins", "list"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut first = [0u8; 16];
    stdout.read_exact(&mut first).unwrap();
    drop(stdout);
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{:?}: {stderr}", output.status);
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn a_full_disk_under_standard_output_is_an_error_message() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        skip("no /dev/full: the full-output test");
        return;
    };
    let fap = workspace().join("configs/examples/hello.fap");
    let output = xface_command(&workspace())
        .args(["fap", "info", fap.to_str().unwrap()])
        .stdout(full)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert_eq!(
        stderr.trim(),
        "error: cannot write to standard output: No space left on device (os error 28)"
    );
}

#[test]
fn an_output_onto_an_input_is_refused_even_with_force() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.fap");
    std::fs::copy(workspace().join("configs/examples/hello.fap"), &input).unwrap();
    let before = std::fs::read(&input).unwrap();
    let (ok, _, stderr) = xface(
        &["bake", "--fap", "in.fap", "-o", "./in.fap", "--force"],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert_eq!(
        stderr.trim(),
        "error: ./in.fap is also an input of this command; write the output elsewhere"
    );
    assert_eq!(
        std::fs::read(&input).unwrap(),
        before,
        "the input is as it was"
    );
}

#[test]
fn a_fifo_or_device_is_never_replaced_by_an_output() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("out.fap");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        skip("no mkfifo: the output-onto-a-FIFO test");
        return;
    }
    let hello = workspace().join("configs/examples/hello.fap");
    let (ok, _, stderr) = xface(
        &[
            "bake",
            "--fap",
            hello.to_str().unwrap(),
            "-o",
            "out.fap",
            "--force",
        ],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert_eq!(
        stderr.trim(),
        "error: out.fap is a FIFO, not a file to write; name a file"
    );
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
}

/// A small tmpfs that `.ci/run` mounts (`XFACE_SMALL_DISK`), filled to a few KiB of free
/// space while `run` runs.
fn on_a_full_disk(run: impl FnOnce(&std::path::Path)) {
    let Some(disk) = std::env::var_os("XFACE_SMALL_DISK") else {
        skip("XFACE_SMALL_DISK unset: the full-disk tests (.ci/run mounts a small tmpfs)");
        return;
    };
    let dir = tempfile::tempdir_in(disk).unwrap();
    let filler = dir.path().join("filler");
    let mut file = std::fs::File::create(&filler).unwrap();
    let block = vec![7u8; 4096];
    while file.write_all(&block).is_ok() {}
    drop(file);
    // Leave a little room: enough for a file to be created, not for a PNG to be written.
    let len = std::fs::metadata(&filler).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&filler)
        .unwrap()
        .set_len(len.saturating_sub(8192))
        .unwrap();
    run(dir.path());
}

#[test]
fn a_full_disk_fails_a_render_and_leaves_no_file_that_looks_finished() {
    on_a_full_disk(|dir| {
        let hello = workspace().join("configs/examples/hello.fap");
        let ffmpeg = std::process::Command::new("ffmpeg")
            .arg("-version")
            .output()
            .is_ok();
        let mut outputs = vec!["x.png", "frames/", "x.gif"];
        if ffmpeg {
            outputs.push("x.mp4");
        } else {
            skip("no ffmpeg: the full-disk MP4 render");
        }
        for output in outputs {
            let (ok, stdout, stderr) = xface(
                &[
                    "render",
                    "--fap",
                    hello.to_str().unwrap(),
                    "--size",
                    "256x256",
                    "-o",
                    output,
                ],
                dir,
            )
            .parts();
            assert!(!ok, "{output}: {stdout}");
            assert!(!stdout.contains("wrote"), "{output}: {stdout}");
            assert!(
                stderr.contains("No space left on device"),
                "{output}: {stderr}"
            );
            let left: Vec<String> = walk(dir)
                .into_iter()
                .filter(|p| !p.ends_with("filler"))
                .filter(|p| std::fs::metadata(p).is_ok_and(|m| m.is_file()))
                .map(|p| p.display().to_string())
                .collect();
            let finished: Vec<&String> = left.iter().filter(|p| !p.contains("frame_")).collect();
            assert!(finished.is_empty(), "{output}: {finished:?}");
        }
    });
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut all = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap().filter_map(Result::ok) {
        let path = entry.path();
        if path.is_dir() {
            all.extend(walk(&path));
        }
        all.push(path);
    }
    all
}

#[test]
fn a_million_sweep_threads_are_refused() {
    let (ok, _, stderr) = xface(
        &["sweep", "run", "study", "--local", "--jobs", "1000000"],
        &workspace(),
    )
    .parts();
    assert!(!ok);
    assert!(
        stderr.contains(
            "expected a number of threads from 1 to 1024 (limits::MAX_SWEEP_JOBS), found `1000000`"
        ),
        "{stderr}"
    );
}

#[test]
fn an_edited_plan_with_swapped_ids_is_refused() {
    let dir = planned_study(&["a.fap", "b.fap"], r#"Fap("faps/*.fap")"#, "");
    let plan = dir.path().join("study/plan.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    json["tasks"][1]["id"] = serde_json::json!(0);
    std::fs::write(&plan, serde_json::to_string(&json).unwrap()).unwrap();
    let (ok, _, err) = xface(&["sweep", "run", "study", "--local"], dir.path()).parts();
    assert!(!ok);
    assert!(
        err.contains("task 1 has id 0; ids must be 0, 1, 2, … in order"),
        "{err}"
    );
}

#[test]
fn a_merge_into_a_tasks_own_folder_is_refused() {
    let dir = planned_study(
        &["a.fap"],
        r#"Fap("faps/*.fap")"#,
        ", fps: Some(5.0), duration: Some(0.4)",
    );
    let (ok, out, err) = xface(&["sweep", "run", "study", "--local"], dir.path()).parts();
    assert!(ok, "{out}{err}");
    let results = std::fs::read(dir.path().join("study/tasks/0/metrics.csv")).unwrap();
    let (ok, _, err) = xface(
        &["sweep", "merge", "study", "-o", "study/tasks/0"],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert!(
        err.contains("is the folder of task 0: merging there would replace its results"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(dir.path().join("study/tasks/0/metrics.csv")).unwrap(),
        results
    );
}

#[test]
fn a_changed_input_without_a_file_is_named_by_its_input() {
    let dir = planned_study(&[], r#"Say("Hi.")"#, "");
    let plan = dir.path().join("study/plan.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    json["tasks"][0]["input_sha256"] = serde_json::json!("0".repeat(64));
    std::fs::write(&plan, serde_json::to_string(&json).unwrap()).unwrap();
    let (ok, _, err) = xface(&["sweep", "run", "study", "--task", "0"], dir.path()).parts();
    assert!(!ok);
    assert!(
        err.contains("say: Hi."),
        "the message names the input: {err}"
    );
    assert!(
        !err.contains("makehuman-head"),
        "not the head's config: {err}"
    );
}

/// A folder with copies of hello.fap under `faps/` named `faps`, and a study planned in
/// `study/` of a sweep of the built-in head over `input` under raised cosine (`extra` adds
/// fields to the sweep).
fn planned_study(faps: &[&str], input: &str, extra: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("faps")).unwrap();
    for name in faps {
        let hello = workspace().join("configs/examples/hello.fap");
        std::fs::copy(hello, dir.path().join("faps").join(name)).unwrap();
    }
    let sweep = format!(
        r#"Sweep(faces: ["builtin"], inputs: [{input}], deformers: [Deformer(name: "raised-cosine")]{extra})"#
    );
    std::fs::write(dir.path().join("s.sweep.ron"), sweep).unwrap();
    let (ok, out, err) =
        xface(&["sweep", "plan", "s.sweep.ron", "-o", "study"], dir.path()).parts();
    assert!(ok, "{out}{err}");
    dir
}

#[test]
fn a_face_with_nothing_to_draw_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("empty.obj"), "# no vertex, no triangle\n").unwrap();
    std::fs::write(
        dir.path().join("empty.face.ron"),
        r#"FaceConfig(
            schema: 1,
            name: "empty",
            meshes: [Mesh(source: File("empty.obj"), parts: [])],
            fapu: Explicit((es0: 60.0, irisd0: 20.0, ens0: 40.0, mns0: 10.0, mw0: 40.0)),
            feature_points: [],
            regions: [],
        )"#,
    )
    .unwrap();
    let hello = workspace().join("configs/examples/hello.fap");
    let hello = hello.to_str().unwrap();
    let face = ["--face", "empty.face.ron", "--fap", hello];
    let render = xface(
        &[
            &["render"][..],
            &face,
            &["--frame", "3", "--size", "64x64", "-o", "still.png"],
        ]
        .concat(),
        dir.path(),
    );
    if render.stderr.contains("no graphics adapter") {
        skip("no graphics adapter (install mesa-vulkan-drivers)");
    } else {
        assert_eq!(render.status.code(), Some(2), "{}", render.stderr);
        assert!(
            render.stderr.contains(
                "error: the face has no triangles to draw (its meshes have 0 vertices in all)"
            ),
            "{}",
            render.stderr
        );
    }
    let export = xface(
        &[&["export"][..], &face, &["-o", "face.glb"]].concat(),
        dir.path(),
    );
    assert_eq!(export.status.code(), Some(2), "{}", export.stderr);
    assert!(
        export.stderr.contains(
            "error: the face has no triangles to export (its meshes have 0 vertices in all)"
        ),
        "{}",
        export.stderr
    );
    assert!(!dir.path().join("still.png").exists() && !dir.path().join("face.glb").exists());
}

#[test]
fn a_deformer_that_fails_while_the_server_plays_is_the_tasks_error() {
    let dir = tempfile::tempdir().unwrap();
    let grid = workspace().join("configs/examples/grid.face.ron");
    let server = spawn(dir.path(), crate::hostile::registry_with_broken(), |c| {
        c.face = Some(grid);
        c.load.deformer = Some(xface_host::config::DeformerChoice::new("broken", None).unwrap());
    });
    let mut client = connect(&server);
    assert_eq!(
        run(&mut client, &crate::server_support::hello()).last(),
        Some(&Status::Finished)
    );
    let play = Outgoing::plain(TaskName::ResumePlayback, vec![]);
    assert_eq!(run(&mut client, &play).last(), Some(&Status::Error));
    wait_for(&server, |e| {
        matches!(e, ServerEvent::TaskFailed { error, .. }
            if error.contains("could not be deformed") && error.contains("deformer `broken`"))
    });
}
