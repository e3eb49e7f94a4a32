//! `xface plugins …`

use std::process::ExitCode;

use clap::Subcommand;
use xface_host::plugins::{Origin, Registry};
use xface_plugin_api::PluginInfo;
use xface_plugin_api::ffi::PLUGIN_ABI_VERSION;

#[derive(Subcommand, Debug)]
pub enum PluginsCommand {
    /// List every deformer and animation source: name, origin, version, parameters with
    /// defaults and meaning.
    List,
}

pub fn run(command: PluginsCommand, registry: &Registry) -> anyhow::Result<ExitCode> {
    let PluginsCommand::List = command;
    outln!(
        "plugin ABI {PLUGIN_ABI_VERSION}; {} deformers",
        registry.deformers().len()
    );
    for entry in registry.deformers() {
        print_info(&entry.info, &entry.origin)?;
    }
    outln!("\n{} animation sources", registry.sources().len());
    for entry in registry.sources() {
        print_info(&entry.info, &entry.origin)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn print_info(info: &PluginInfo, origin: &Origin) -> anyhow::Result<()> {
    outln!("\n{} {} ({origin})", info.name, info.version);
    outln!("  {}", info.description);
    for param in &info.params {
        outln!(
            "  - {} = {}: {}",
            param.name,
            param.default,
            param.description
        );
    }
    Ok(())
}
