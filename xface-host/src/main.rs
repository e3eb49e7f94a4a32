//! `xface`: the Xface-rs command line.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    quiet_mesa_device_select();
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(code) => code,
        // A reader that stopped early (`xface plugins list | head -1`) is not a failure.
        Err(error)
            if error
                .downcast_ref::<cli::StdoutError>()
                .is_some_and(cli::StdoutError::is_closed_pipe) =>
        {
            ExitCode::SUCCESS
        }
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::from(2)
        }
    }
}

/// Keeps Mesa's Vulkan device-selection layer from printing a Wayland error on machines without
/// a Wayland session (see `mesa_device_select_is_noisy`): a newcomer reads it as ours.
fn quiet_mesa_device_select() {
    // SAFETY: the first thing `main` does, before any thread exists to read the environment.
    #[allow(unsafe_code)]
    unsafe {
        xface_host::render::gpu::quiet_mesa_device_select()
    };
}
