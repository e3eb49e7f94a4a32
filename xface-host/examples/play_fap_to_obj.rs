//! Load a face, play a FAP file on it, write every frame as OBJ — with the core library alone
//! (no rendering, no window, no network).
//!
//! ```sh
//! cargo run -p xface-host --example play_fap_to_obj -- [FAP] [OUT_DIR] [FACE.face.ron]
//! ```
//!
//! Defaults: the project's `configs/examples/hello.fap`, a folder `hello-frames`, the built-in
//! head.

use std::path::PathBuf;

use xface_host::play::export::write_obj_frames;
use xface_host::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let fap = args.next().unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/examples/hello.fap").to_owned()
    });
    let out = PathBuf::from(args.next().unwrap_or_else(|| "hello-frames".to_owned()));
    let config = args.next().map(PathBuf::from);

    // The face: its config read and checked, every region's deformer bound.
    let registry = Registry::with_builtins();
    let face = open_face(config.as_deref(), &registry, &LoadOptions::default())?.face;

    // The animation at its own frame rate and length, on that face.
    let source = open_fap(&fap, Sampling::Hold)?;
    let sampler = Sampler::of(source, None, None)?;
    let mut playback = Playback::new(face, sampler);

    // Every frame as OBJ, in the mesh file's vertex order; `true` replaces earlier runs.
    let frames = write_obj_frames(&mut playback, &out, "frame", true, &mut ())?;
    println!(
        "wrote {frames} frames ({} fps) of {fap} into {}",
        playback.timing().fps(),
        out.display()
    );
    Ok(())
}
