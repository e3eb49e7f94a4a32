//! `xface fap …`

use std::io::{self, BufRead, BufReader};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Subcommand;
use serde_json::json;

use xface_host::formats::fap::{FapReader, FapSummary, FrameNumbers};
use xface_host::mpeg4::{FapUnit, fap_info};

#[derive(Subcommand, Debug)]
pub enum FapCommand {
    /// Show what a FAP file holds: header, frames, duration, the FAPs it moves.
    Info {
        /// The FAP file (`-` reads standard input).
        file: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(command: FapCommand) -> anyhow::Result<ExitCode> {
    match command {
        FapCommand::Info { file, json } => {
            let summary = if file.as_os_str() == "-" {
                summarize(io::stdin().lock(), "<stdin>")?
            } else {
                let name = file.display().to_string();
                let input = xface_host::files::open_input(&file)
                    .with_context(|| format!("cannot open {name}"))?;
                summarize(BufReader::new(input), &name)?
            };
            let label = file.display().to_string();
            if json {
                outln!(
                    "{}",
                    serde_json::to_string_pretty(&info_json(&label, &summary))?
                );
            } else {
                out!("{}", info_text(&label, &summary));
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn summarize(input: impl BufRead, name: &str) -> anyhow::Result<FapSummary> {
    Ok(FapSummary::read(FapReader::new(input, name)?)?)
}

fn unit_name(unit: Option<FapUnit>) -> &'static str {
    unit.map_or("-", FapUnit::name)
}

fn missing_text(summary: &FapSummary) -> String {
    let ranges: Vec<String> = summary
        .missing
        .iter()
        .map(|&(a, b)| {
            if a == b {
                a.to_string()
            } else {
                format!("{a}-{b}")
            }
        })
        .collect();
    ranges.join(", ")
}

/// What the frame numbers of the file count, in words.
fn numbering_text(numbering: FrameNumbers) -> String {
    match numbering {
        FrameNumbers::Frames => "frames".to_owned(),
        FrameNumbers::FramesAtAssumedRate => {
            "frames, at 25 fps (the stream names no rate; Greta and SEMAINE play at 25)".to_owned()
        }
        FrameNumbers::Milliseconds {
            first_ms,
            period_ms,
        } => format!("milliseconds, from {first_ms}, {period_ms} ms apart"),
    }
}

fn info_text(file: &str, summary: &FapSummary) -> String {
    let h = &summary.header;
    let format = summary.format;
    let mut out = format!("{file}\n");
    out += &format!(
        "  dialect     {} ({} mask entries)\n",
        format.dialect.name(),
        format.mask_entries
    );
    if h.version.is_empty() {
        out += "  version     (no header)\n";
    } else {
        out += &format!("  version     {}\n", h.version);
    }
    out += &format!("  name        {}\n", h.name);
    out += &format!("  numbers     {}\n", numbering_text(format.numbering));
    out += &format!("  frame rate  {} fps\n", h.fps);
    let counted = if h.version.is_empty() {
        "spanned"
    } else {
        "header"
    };
    out += &format!(
        "  frames      {} ({counted}), {} in the file\n",
        h.frame_count, summary.records
    );
    if !summary.missing.is_empty() {
        out += &format!(
            "  missing     frames {} (played with no FAP set)\n",
            missing_text(summary)
        );
    }
    out += &format!("  duration    {:.3} s\n", h.duration());
    let usage = |frames: u32| {
        if frames == 0 {
            "not used".to_owned()
        } else {
            format!("used in {frames} frames")
        }
    };
    out += &format!("  FAP 1 viseme      {}\n", usage(summary.viseme_frames));
    out += &format!("  FAP 2 expression  {}\n", usage(summary.expression_frames));
    for notice in summary.ignored.notices("  ignored") {
        out += &notice.replacen("  ignored: ", "  ignored     ", 1);
        out.push('\n');
    }
    out += &format!("  non-zero FAPs ({}):\n", summary.nonzero.len());
    out += "      FAP  name                    unit        min        max\n";
    for range in &summary.nonzero {
        let info = fap_info(range.fap);
        out += &format!(
            "    {:>5}  {:<22}  {:<5} {:>10} {:>10}\n",
            range.fap.number(),
            info.name,
            unit_name(info.unit),
            range.min,
            range.max
        );
    }
    out
}

fn info_json(file: &str, summary: &FapSummary) -> serde_json::Value {
    let h = &summary.header;
    let nonzero: Vec<serde_json::Value> = summary
        .nonzero
        .iter()
        .map(|r| {
            let info = fap_info(r.fap);
            json!({"fap": r.fap.number(), "name": info.name, "unit": unit_name(info.unit), "min": r.min, "max": r.max})
        })
        .collect();
    let (numbers, period_ms) = match summary.format.numbering {
        FrameNumbers::Frames => ("frames", None),
        FrameNumbers::FramesAtAssumedRate => ("frames-at-assumed-rate", None),
        FrameNumbers::Milliseconds { period_ms, .. } => ("milliseconds", Some(period_ms)),
    };
    let ignored = summary.ignored;
    json!({
        "file": file,
        "dialect": summary.format.dialect.name(),
        "mask_entries": summary.format.mask_entries,
        "frame_numbers": numbers,
        "period_ms": period_ms,
        "ignored": {
            "single_value_fap1_frames": ignored.single_value_visemes,
            "single_value_fap2_frames": ignored.single_value_expressions,
            "greta_slot_69_values": ignored.extra_slot_values,
        },
        "version": h.version,
        "name": h.name,
        "fps": h.fps,
        "frame_count": h.frame_count,
        "records": summary.records,
        "missing": summary.missing.iter().map(|&(a, b)| json!([a, b])).collect::<Vec<_>>(),
        "duration_s": h.duration(),
        "fap1_viseme_frames": summary.viseme_frames,
        "fap2_expression_frames": summary.expression_frames,
        "nonzero": nonzero,
    })
}
