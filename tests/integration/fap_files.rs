//! The six FAP files of the original Xface distribution.

use std::fs;

use xface_host::formats::fap::{FapError, FapReader, FapRecord, FapSummary, FapWriter};
use xface_plugin_api::FapId;
use xface_tests::shared_file;

const FILES: [(&str, u32); 6] = [
    ("anger", 108),
    ("disgust", 107),
    ("fear", 107),
    ("happy-for", 107),
    ("hate", 107),
    ("joy", 108),
];

fn read(path: &std::path::Path) -> (xface_host::formats::fap::FapHeader, Vec<FapRecord>) {
    let text = fs::read_to_string(path).unwrap();
    let reader = FapReader::new(text.as_bytes(), path.display().to_string()).unwrap();
    let header = reader.header().clone();
    (header, reader.collect::<Result<_, _>>().unwrap())
}

#[test]
fn every_file_parses_with_its_header_counts() {
    for (name, frames) in FILES {
        let Some(path) = shared_file(&format!("data/xface/faps/{name}.fap")) else {
            return;
        };
        let (header, records) = read(&path);
        assert_eq!(header.fps, 25.0, "{name}");
        assert_eq!(header.frame_count, frames, "{name}");
        assert_eq!(
            records.len() as u32,
            frames,
            "{name}: every frame is in the file"
        );
        let indices: Vec<u32> = records.iter().map(|r| r.index).collect();
        assert_eq!(
            indices,
            (0..frames).collect::<Vec<_>>(),
            "{name}: frames in order"
        );
        assert!(
            records
                .iter()
                .all(|r| r.frame.viseme().is_none() && r.frame.expression().is_none())
        );
    }
}

#[test]
fn joy_frame_zero_and_ranges() {
    let Some(path) = shared_file("data/xface/faps/joy.fap") else {
        return;
    };
    let (_, records) = read(&path);
    // `0 0 10 10 0 0 10 10 10 10 0 …`: frame 0, then FAPs 3, 4, 5, 6, … in mask order.
    let frame = &records[0].frame;
    let value = |n| frame.get(FapId::new(n).unwrap());
    assert_eq!(
        [value(3), value(4), value(5), value(6), value(7)],
        [Some(0.0), Some(10.0), Some(10.0), Some(0.0), Some(0.0)]
    );
    assert_eq!(value(27), None, "FAP 27 is masked out in joy.fap");

    let text = fs::read_to_string(&path).unwrap();
    let summary = FapSummary::read(FapReader::new(text.as_bytes(), "joy.fap").unwrap()).unwrap();
    let open_jaw = summary
        .nonzero
        .iter()
        .find(|r| r.fap.number() == 3)
        .unwrap();
    assert_eq!((open_jaw.min, open_jaw.max), (-6.0, 315.0));
    assert_eq!(summary.nonzero.len(), 37);
    assert!(summary.missing.is_empty());
    assert!((summary.header.duration() - 4.32).abs() < 1e-12);
}

#[test]
fn writer_round_trips_every_file() {
    for (name, _) in FILES {
        let Some(path) = shared_file(&format!("data/xface/faps/{name}.fap")) else {
            return;
        };
        let (header, records) = read(&path);
        let mut writer = FapWriter::new(Vec::new(), &header).unwrap();
        records.iter().for_each(|r| writer.write(r).unwrap());
        let written = writer.finish().unwrap();
        let again = FapReader::new(written.as_slice(), "written.fap").unwrap();
        assert_eq!(again.header(), &header, "{name}");
        let reread: Vec<FapRecord> = again.collect::<Result<_, _>>().unwrap();
        assert_eq!(reread, records, "{name}");
    }
}

#[test]
fn a_file_cut_in_a_data_line_names_its_place() {
    let Some(path) = shared_file("data/xface/faps/joy.fap") else {
        return;
    };
    let text = fs::read_to_string(&path).unwrap();
    // Cut line 101 (frame 49's data line) after its 12th value.
    let lines: Vec<&str> = text.split("\r\n").collect();
    let kept: Vec<&str> = lines[100].split(' ').take(13).collect();
    let cut = format!("{}\r\n{}", lines[..100].join("\r\n"), kept.join(" "));
    let errors: Vec<FapError> = FapReader::new(cut.as_bytes(), "joy-cut.fap")
        .unwrap()
        .filter_map(Result::err)
        .collect();
    assert_eq!(errors.len(), 1);
    let column = kept.join(" ").len() + 1;
    assert_eq!(
        errors[0].to_string(),
        format!(
            "joy-cut.fap:101:{column}: expected 42 values for frame 49 (as its mask asks), found 12 at the end of the line"
        )
    );
}
