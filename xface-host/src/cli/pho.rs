//! `xface pho …`

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Subcommand;
use serde_json::json;

use xface_host::formats::phonemes::{PhonemeFormat, detect_format, read_phonemes};

#[derive(Subcommand, Debug)]
pub enum PhoCommand {
    /// List the phonemes of a timing file with their exact times.
    Info {
        /// The file.
        file: PathBuf,
        /// Its format (xface, mbrola, seconds, maryxml, furhat, festival); told from the
        /// contents by default, and a file that fits two is refused.
        #[arg(long, alias = "pho-format", value_name = "FORMAT", value_parser = str::parse::<PhonemeFormat>)]
        format: Option<PhonemeFormat>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(command: PhoCommand) -> anyhow::Result<ExitCode> {
    let PhoCommand::Info { file, format, json } = command;
    let text = xface_host::files::read_input_text(&file)
        .with_context(|| format!("cannot read {}", file.display()))?;
    let format = match format {
        Some(format) => format,
        None => detect_format(Some(&file), &text)?,
    };
    let timeline = read_phonemes(&text, &file.display().to_string(), format)?;
    if json {
        let phonemes: Vec<serde_json::Value> = timeline
            .phonemes
            .iter()
            .map(|p| json!({"symbol": p.symbol, "start_s": p.start, "end_s": p.end}))
            .collect();
        let value = json!({"file": file.display().to_string(), "format": format.name(), "format_description": format.to_string(), "duration_s": timeline.duration(), "phonemes": phonemes});
        outln!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        outln!(
            "{}: {format} (--pho-format {}), {} phonemes, {} s",
            file.display(),
            format.name(),
            timeline.phonemes.len(),
            timeline.duration()
        );
        for p in &timeline.phonemes {
            outln!("  {:>10.4} {:>10.4}  {}", p.start, p.end, p.symbol);
        }
    }
    Ok(ExitCode::SUCCESS)
}
