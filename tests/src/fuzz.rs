//! What each fuzz target feeds its input to: every reader of the host, and the server's
//! framing and task parsing. A target must never panic, hang or exhaust memory on any input:
//! an error is a fine answer. `tests/fuzz` runs these under libFuzzer (`cargo fuzz`); the
//! regression corpus (`tests/fuzz/regressions/<target>/`) is replayed by `cargo test`.

use std::path::Path;

use xface_host::animation::arkit::ArkitSource;
use xface_host::config::ConfigFile;
use xface_host::config::fdp::import_fdp;
use xface_host::config::{FapConventions, PathRebase};
use xface_host::formats::anim::read_anim;
use xface_host::formats::fap::{FapReader, FapSequence, FapSummary};
use xface_host::formats::fdp::read_fdp;
use xface_host::formats::phonemes::{PhonemeFormat, detect_format, read_phonemes};
use xface_host::formats::smil::read_smil;
use xface_host::mesh::parse_obj;
use xface_host::net::client::Pipeline;
use xface_host::net::protocol::{Frame, Framer, Notification, Task};
use xface_host::placement::read_rules;
use xface_host::sweep::file::SweepFile;
use xface_host::sweep::plan::Plan;
use xface_plugin_api::{SourceContext, parse_params};

/// A fuzz target: its name (the folder of its corpus) and what it runs.
pub type Target = (&'static str, fn(&[u8]));

/// Every target.
pub const TARGETS: [Target; 14] = [
    ("fap", fap),
    ("fdp", fdp),
    ("anim", anim),
    ("smil", smil),
    ("phonemes", phonemes),
    ("face_config", face_config),
    ("placement", placement),
    ("pipeline", pipeline),
    ("obj", obj),
    ("wav", wav),
    ("arkit", arkit),
    ("protocol", protocol),
    ("sweep", sweep),
    ("plan", plan),
];

fn text(data: &[u8]) -> std::borrow::Cow<'_, str> {
    String::from_utf8_lossy(data)
}

/// A FAP file: read as a stream and whole, and summarised.
pub fn fap(data: &[u8]) {
    if let Ok(reader) = FapReader::new(data, "fuzz.fap") {
        let _ = FapSequence::read(reader);
    }
    if let Ok(reader) = FapReader::new(data, "fuzz.fap") {
        let _ = FapSummary::read(reader);
    }
}

/// An `.fdp`, and its import as a face config.
pub fn fdp(data: &[u8]) {
    if let Ok(file) = read_fdp(&text(data), "fuzz.fdp") {
        let _ = import_fdp(
            &file,
            "fuzz",
            &PathRebase::identity(),
            FapConventions::Xface,
        );
    }
}

/// An `.anim` script.
pub fn anim(data: &[u8]) {
    let _ = read_anim(&text(data), Path::new("fuzz.anim"));
}

/// An SMIL-Agent script.
pub fn smil(data: &[u8]) {
    let _ = read_smil(&text(data), "fuzz.smil");
}

/// Phoneme timings in each format.
pub fn phonemes(data: &[u8]) {
    let text = text(data);
    let _ = detect_format(Some(Path::new("fuzz.pho")), &text);
    for format in PhonemeFormat::ALL {
        let _ = read_phonemes(&text, "fuzz.pho", format);
    }
}

/// A face config (read, not loaded: loading reads the meshes it names), and deformer params.
pub fn face_config(data: &[u8]) {
    let text = text(data);
    let _ = ConfigFile::parse(text.to_string(), Path::new("fuzz.face.ron"));
    let _ = parse_params::<xface_raised_cosine::RaisedCosineParams>(Some(&text));
}

/// Placement rules.
pub fn placement(data: &[u8]) {
    let _ = read_rules(&text(data), Path::new("fuzz.placement.ron"));
}

/// A client pipeline file.
pub fn pipeline(data: &[u8]) {
    let _ = Pipeline::parse(&text(data), "fuzz.pipeline.ron");
}

/// An OBJ mesh (its material libraries are looked for in a folder that does not exist).
pub fn obj(data: &[u8]) {
    let _ = parse_obj(
        &text(data),
        "fuzz.obj",
        Path::new("/nonexistent-fuzz-folder"),
    );
}

/// A WAV as the server checks an upload and reads a recorded speech.
pub fn wav(data: &[u8]) {
    if let Ok(reader) = hound::WavReader::new(std::io::Cursor::new(data)) {
        let _ = reader.duration();
        for sample in reader.into_samples::<i16>().take(1 << 20) {
            if sample.is_err() {
                break;
            }
        }
    }
}

/// An ARKit CSV take, against a face with two blendshapes.
pub fn arkit(data: &[u8]) {
    let context = SourceContext {
        morph_targets: vec!["jawOpen".into(), "eyeBlinkLeft".into()],
        ..SourceContext::default()
    };
    let _ = ArkitSource::parse(data, "fuzz.csv", 60.0, &context);
}

/// The server's side of a connection: bytes framed (in the chunks the first byte says), each
/// message parsed as a task, and as a notification.
pub fn protocol(data: &[u8]) {
    let Some((&first, rest)) = data.split_first() else {
        return;
    };
    let chunk = usize::from(first).max(1);
    let mut framer = Framer::new(64 * 1024);
    for piece in rest.chunks(chunk) {
        framer.push(piece);
        while let Some(frame) = framer.next_frame() {
            if let Frame::Message(message) = frame {
                if let Ok(task) = Task::parse(&message) {
                    let _ = Task::parse(&String::from_utf8_lossy(&task.to_wire()));
                }
                let _ = Notification::parse(&message);
            }
        }
        let _ = framer.take_raw(usize::from(first) % 7);
    }
}

/// A sweep file: read, its settings expanded (grids bounded) and its reference found.
pub fn sweep(data: &[u8]) {
    if let Ok(file) = SweepFile::parse(&text(data), Path::new("fuzz.sweep.ron"))
        && let Ok(settings) = file.settings()
    {
        let _ = file.reference(&settings);
    }
}

/// A study's `plan.json` as `sweep run` and `sweep merge` read it.
pub fn plan(data: &[u8]) {
    if let Ok(plan) = Plan::parse(&text(data), Path::new("fuzz/plan.json")) {
        for task in &plan.tasks {
            let _ = (task.face_name(), task.input_name());
        }
    }
}
