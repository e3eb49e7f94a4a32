//! Driving an in-process server from tests: a server on a free loopback port, clients that
//! run tasks to their end, raw sockets for bytes no client would send, and the check that a
//! well-formed client is served. Shared by the `integration` and `server_storm` test binaries.

use std::net::TcpStream;
use std::path::Path;
use std::time::{Duration, Instant};

use xface_host::net::client::{Connection, Outgoing};
use xface_host::net::protocol::{Status, TaskName};
use xface_host::net::server::{Server, ServerConfig, ServerEvent, ServerHandle};
use xface_host::plugins::Registry;
use xface_tests::workspace;

/// A server on a free loopback port playing fast, allowed to read `dir`, uploading into
/// `dir/uploads`, with `tweak` applied to its config.
pub fn spawn(
    dir: &Path,
    registry: Registry,
    tweak: impl FnOnce(&mut ServerConfig),
) -> ServerHandle {
    let mut config = ServerConfig {
        address: "127.0.0.1:0".parse().unwrap(),
        fast: true,
        allow: vec![dir.to_owned()],
        upload_dir: Some(dir.join("uploads")),
        ..ServerConfig::default()
    };
    tweak(&mut config);
    Server::spawn(config, registry).unwrap()
}

/// A client connected to `server`, greeted with its own owner id.
pub fn connect(server: &ServerHandle) -> Connection {
    let address = server.local_addr();
    let timeout = Some(Duration::from_secs(60));
    let (connection, greeting) =
        Connection::open(&address.ip().to_string(), address.port(), timeout).unwrap();
    assert_eq!(greeting.name, "CONNECTION_OK");
    assert_eq!(greeting.owner, connection.owner());
    connection
}

/// The statuses of one task, run to its end.
pub fn run(connection: &mut Connection, task: &Outgoing) -> Vec<Status> {
    let mut seen = Vec::new();
    connection.run(task, &mut |n| seen.push(n.status)).unwrap();
    seen
}

pub fn hello() -> Outgoing {
    let fap = workspace().join("configs/examples/hello.fap");
    Outgoing::upload(TaskName::UploadFap, &fap, &[]).unwrap()
}

/// A well-formed client is served: upload and play to the end.
pub fn served(server: &ServerHandle) {
    let mut client = connect(server);
    assert_eq!(run(&mut client, &hello()).last(), Some(&Status::Finished));
    let play = Outgoing::plain(TaskName::ResumePlayback, vec![]);
    assert_eq!(run(&mut client, &play).last(), Some(&Status::Finished));
}

/// Waits (at most 30 s) for an event that `wanted` accepts; panics with those seen.
pub fn wait_for(server: &ServerHandle, wanted: impl Fn(&ServerEvent) -> bool) {
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut seen = Vec::new();
    while Instant::now() < deadline {
        if let Ok(event) = server.events().recv_timeout(Duration::from_millis(200)) {
            if wanted(&event) {
                return;
            }
            seen.push(event);
        }
    }
    panic!("no such event among {seen:?}");
}

/// Writes raw bytes to a fresh socket.
pub fn raw(server: &ServerHandle) -> TcpStream {
    let stream = TcpStream::connect(server.local_addr()).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(30)))
        .unwrap();
    stream
}

/// A task's bytes as Xface's client writes them: params raw, one NUL.
pub fn task_text(name: &str, owner: u64, id: u64, params: &[&str]) -> Vec<u8> {
    let mut text = format!("<task name=\"{name}\" ownerId=\"{owner}\" taskId=\"{id}\">");
    for p in params {
        text.push_str(&format!("<param>{p}</param>"));
    }
    text.push_str("</task>\0");
    text.into_bytes()
}
