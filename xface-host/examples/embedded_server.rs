//! Embed the Xface-compatible server in your own program and drive it with the library's
//! client: upload a FAP file, play it, read the server's events, shut it down.
//!
//! ```sh
//! cargo run -p xface-host --example embedded_server
//! ```

use std::time::Duration;

use xface_host::net::client::{Connection, Outgoing};
use xface_host::net::protocol::TaskName;
use xface_host::net::server::{Server, ServerConfig, ServerEvent};
use xface_host::plugins::Registry;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Port 0: a free port, said by `local_addr`. `fast`: play without waiting for the clock.
    let config = ServerConfig {
        address: "127.0.0.1:0".parse()?,
        fast: true,
        allow_kill: true,
        ..ServerConfig::default()
    };
    let server = Server::spawn(config, Registry::with_builtins())?;
    let address = server.local_addr();
    println!("server listening on {address}");

    // A client, as agent software would be one: the same protocol Xface's player speaks.
    let timeout = Some(Duration::from_secs(30));
    let (mut client, greeting) = Connection::open("127.0.0.1", address.port(), timeout)?;
    println!("client: {greeting}");
    let fap = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/examples/hello.fap");
    let tasks = [
        Outgoing::upload(TaskName::UploadFap, fap.as_ref(), &[])?,
        Outgoing::plain(TaskName::ResumePlayback, Vec::new()),
        Outgoing::plain(TaskName::KillApp, Vec::new()),
    ];
    for task in &tasks {
        let finished = client.run(task, &mut |n| println!("client: {n}"))?;
        assert!(finished, "{} did not finish", task.name);
    }

    // The server's side of it, as typed events; KILL_APP asks us, its owner, to stop it.
    for event in server.events() {
        println!("server: {event}");
        if matches!(event, ServerEvent::KillRequested { .. }) {
            break;
        }
    }
    server.shutdown();
    println!("server shut down");
    Ok(())
}
