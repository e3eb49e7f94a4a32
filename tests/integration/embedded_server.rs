//! The server embedded in a program: `Server::spawn` on port 0, driven by the library's
//! client, its typed events read, and shut down from the handle.

use std::net::TcpStream;
use std::time::Duration;

use xface_host::net::client::{Connection, Outgoing};
use xface_host::net::protocol::{Status, TaskName};
use xface_host::net::server::{ServerEvent, ServerHandle};
use xface_host::plugins::Registry;
use xface_tests::skip;

use super::render::has_adapter;
use super::server_support::{connect, spawn};

/// Events until `last` matches (at most a minute), in order.
fn events_until(server: &ServerHandle, last: impl Fn(&ServerEvent) -> bool) -> Vec<ServerEvent> {
    let mut seen = Vec::new();
    loop {
        let event = server
            .events()
            .recv_timeout(Duration::from_secs(60))
            .unwrap_or_else(|e| panic!("no event ({e}) after {seen:?}"));
        let done = last(&event);
        seen.push(event);
        if done {
            return seen;
        }
    }
}

fn hello() -> Outgoing {
    let fap = xface_tests::workspace().join("configs/examples/hello.fap");
    Outgoing::upload(TaskName::UploadFap, &fap, &[]).unwrap()
}

/// Runs a task to its end, returning its statuses.
fn statuses(connection: &mut Connection, task: &Outgoing) -> (bool, Vec<Status>) {
    let mut seen = Vec::new();
    let finished = connection.run(task, &mut |n| seen.push(n.status)).unwrap();
    (finished, seen)
}

#[test]
fn an_embedded_server_plays_an_upload_and_reports_typed_events() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn(dir.path(), Registry::with_builtins(), |_| {});
    let mut client = connect(&server);
    let (finished, seen) = statuses(&mut client, &hello());
    assert!(finished);
    assert_eq!(seen, [Status::Queued, Status::Started, Status::Finished]);
    let play = Outgoing::plain(TaskName::ResumePlayback, vec![]);
    assert!(statuses(&mut client, &play).0);
    let events = events_until(&server, |e| {
        matches!(
            e,
            ServerEvent::TaskFinished {
                task: TaskName::ResumePlayback,
                ..
            }
        )
    });
    let owner = client.owner();
    assert_eq!(
        events
            .iter()
            .filter(|e| !matches!(e, ServerEvent::Connected { .. }))
            .cloned()
            .collect::<Vec<_>>(),
        [
            ServerEvent::TaskStarted {
                client: owner,
                task: TaskName::UploadFap
            },
            ServerEvent::TaskFinished {
                client: owner,
                task: TaskName::UploadFap
            },
            ServerEvent::TaskStarted {
                client: owner,
                task: TaskName::ResumePlayback
            },
            ServerEvent::TaskFinished {
                client: owner,
                task: TaskName::ResumePlayback
            },
        ]
    );
    assert!(matches!(
        &events[0],
        ServerEvent::Connected { client, peer } if *client == owner && peer.starts_with("127.0.0.1:")
    ));
    server.shutdown();
}

#[test]
fn a_failing_task_is_an_event_with_its_reason() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn(dir.path(), Registry::with_builtins(), |_| {});
    let mut client = connect(&server);
    let outside = Outgoing::plain(TaskName::LoadFap, vec!["/etc/passwd".into()]);
    let (finished, seen) = statuses(&mut client, &outside);
    assert!(!finished);
    assert_eq!(seen, [Status::Queued, Status::Started, Status::Error]);
    let events = events_until(&server, |e| matches!(e, ServerEvent::TaskFailed { .. }));
    let Some(ServerEvent::TaskFailed { task, error, .. }) = events.last() else {
        unreachable!()
    };
    assert_eq!(*task, TaskName::LoadFap);
    assert!(
        error.contains("is outside the folders this server may read"),
        "{error}"
    );
    // KILL_APP is refused unless allowed.
    let kill = Outgoing::plain(TaskName::KillApp, vec![]);
    assert!(!statuses(&mut client, &kill).0);
    let events = events_until(&server, |e| matches!(e, ServerEvent::TaskFailed { .. }));
    assert!(
        matches!(events.last(), Some(ServerEvent::TaskFailed { task: TaskName::KillApp, error, .. }) if error.starts_with("KILL_APP refused")),
        "{events:?}"
    );
}

#[test]
fn kill_app_asks_the_owner_who_shuts_the_server_down() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn(dir.path(), Registry::with_builtins(), |c| {
        c.allow_kill = true
    });
    let address = server.local_addr();
    let mut client = connect(&server);
    let mut other = connect(&server);
    let kill = Outgoing::plain(TaskName::KillApp, vec![]);
    assert!(statuses(&mut client, &kill).0, "KILL_APP finished");
    let events = events_until(&server, |e| matches!(e, ServerEvent::KillRequested { .. }));
    assert_eq!(
        events.last(),
        Some(&ServerEvent::KillRequested {
            client: client.owner()
        })
    );
    // Nothing stopped by itself: the server still serves until its owner says so.
    assert!(statuses(&mut other, &hello()).0);
    server.shutdown();
    assert!(
        other.next_notification().is_err(),
        "a client still connected is closed"
    );
    assert!(
        TcpStream::connect_timeout(&address, Duration::from_secs(2)).is_err(),
        "nothing listens after shutdown"
    );
    server.shutdown();
}

#[test]
fn an_embedded_server_renders_each_playback_into_its_folder() {
    if !has_adapter() {
        skip("no graphics adapter for the server's renders; install mesa-vulkan-drivers");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let renders = dir.path().join("renders");
    let output = renders.clone();
    let server = spawn(dir.path(), Registry::with_builtins(), move |c| {
        c.output = Some(output);
        c.size = (64, 64);
    });
    let mut client = connect(&server);
    assert!(statuses(&mut client, &hello()).0);
    assert!(
        statuses(
            &mut client,
            &Outgoing::plain(TaskName::ResumePlayback, vec![])
        )
        .0
    );
    let events = events_until(&server, |e| {
        matches!(e, ServerEvent::PlaybackWritten { .. })
    });
    let Some(ServerEvent::PlaybackWritten { folder, what, .. }) = events.last() else {
        unreachable!()
    };
    assert_eq!(what, &format!("UPLOAD_FAP from client {}", client.owner()));
    assert!(folder.starts_with(&renders), "{}", folder.display());
    let frames = std::fs::read_dir(folder).unwrap().count();
    let sequence = xface_host::formats::fap::FapSequence::read_file(
        &xface_tests::workspace().join("configs/examples/hello.fap"),
    )
    .unwrap();
    assert_eq!(
        frames,
        sequence.frames.len(),
        "one PNG per frame of the file"
    );
}
