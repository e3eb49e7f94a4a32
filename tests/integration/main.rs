//! Integration tests across the workspace, on the real data of `../shared` where it exists
//! (tests that need it print `SKIPPED: …` and pass when it does not).

#![allow(clippy::unwrap_used)]

mod architecture;
mod builtin_head;
mod c_plugins;
mod cli;
mod compare;
mod default_head;
mod deformers;
mod editor;
mod embedded_server;
mod face_config;
mod fap_files;
mod fdp_import;
mod fuzz_regressions;
mod gltf;
mod ground_truth;
mod hostile;
mod hostile_surfaces;
mod interop;
mod makehuman;
mod meshes;
mod mpeg4_tables;
mod network;
mod plugins;
mod python_plugins;
mod quality;
mod render;
mod round_trips;
mod server_support;
mod sources;
mod sweep;
mod track;
mod xface_exact;
