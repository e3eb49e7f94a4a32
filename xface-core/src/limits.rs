//! Every bound the host puts on what it reads and does, in one place: no input can make it
//! allocate, recurse or loop without end. Each limit's error names it; README's "Limits"
//! section lists them for users, with the flags or config fields that raise those a user may
//! raise.
//!
//! Limits of the network server (message and upload sizes, clients, queues, quotas, deadlines)
//! are fields of `xface_host::net::server::ServerConfig` with these defaults; the deformers bound
//! their own solves (`ffd`: at most `xface_ffd::MAX_CONTROL_POINTS` movable control points;
//! `rbf`: at most `xface_rbf::MAX_CENTRES` centres).

/// The largest file any reader reads whole (a FAP file, a config, a mesh, a script), in bytes.
pub const MAX_INPUT_BYTES: u64 = 256 * 1024 * 1024;

/// The longest line of a line-based format (FAP files and streams, phoneme files, `.anim`
/// scripts), in bytes.
pub const MAX_LINE_BYTES: usize = 1024 * 1024;

/// The most frames a FAP file may announce: over 11 hours at 25 fps.
pub const MAX_FAP_FRAMES: u32 = 1_000_000;

/// The lowest frame rate played or read: a frame every 100 s.
pub const MIN_FPS: f64 = 0.01;

/// The highest frame rate played or read.
pub const MAX_FPS: f64 = 1000.0;

/// The most frames one playback has (`xface_host`'s playback `Timing`): over 11 hours
/// at 25 fps, 4.6 at 60.
pub const MAX_FRAMES: u32 = 1_000_000;

/// The longest a script (`.anim`, SMIL-Agent) may run, in seconds: what its times, its
/// keyframes and its joined speech may reach.
pub const MAX_SCRIPT_SECONDS: f64 = 3600.0;

/// The most keys one keyframe timeline holds (a blink every few seconds for an hour is about
/// a thousand).
pub const MAX_TIMELINE_KEYS: usize = 100_000;

/// The deepest nesting of a RON config, a SMIL-Agent script or an XML file.
pub const MAX_NESTING: usize = 128;

/// The most vertex displacements a glTF export bakes (over all its per-frame targets): about
/// 400 MB of buffer; a nonlinear region on a long animation is refused past it.
pub const MAX_BAKED_DISPLACEMENTS: usize = 25_000_000;

/// The largest coordinate a mesh may have, in mesh units (a kilometre in millimetres).
pub const MAX_COORDINATE: f32 = 1e6;

/// NULs a client may put between an `UPLOAD_WAV` task and its payload (Xface's client puts
/// one); more is not a client's slip but a way to make the server read without end.
pub const MAX_NULS_BEFORE_PAYLOAD: usize = 16;

/// The slowest an upload's payload may arrive: it must be whole within the server's message
/// deadline plus one second per this many bytes, so a trickle cannot hold a connection open.
pub const MIN_UPLOAD_BYTES_PER_SECOND: u64 = 64 * 1024;

/// Deformer settings one sweep may expand to (its grids' cartesian products together).
pub const MAX_SWEEP_SETTINGS: usize = 10_000;

/// Threads a local sweep run may start (`xface sweep run --jobs`).
pub const MAX_SWEEP_JOBS: usize = 1024;

/// Entries a sweep's file pattern may walk past (links are not followed, so a link loop
/// cannot make the walk endless; this bounds a walk of a huge tree).
pub const MAX_GLOB_ENTRIES: usize = 200_000;

/// Target shapes one `compare --truth` scores (each is held whole, in the head's frame, while
/// every deformer plays it).
pub const MAX_TRUTH_TARGETS: usize = 1024;

/// Pixels of one composed image (a contact sheet, a side-by-side video frame): 64 M, 256 MiB
/// of RGBA; 50 deformers at 2048² would ask for 9.8 GB.
pub const MAX_IMAGE_PIXELS: u64 = 64 * 1024 * 1024;

/// Morph weights a glTF export's baked frames make per mesh (frames × baked frames, each baked
/// frame a target weighted in every frame): 16 M, 64 MiB of floats before the file's copies.
pub const MAX_BAKED_WEIGHTS: usize = 16 * 1024 * 1024;
