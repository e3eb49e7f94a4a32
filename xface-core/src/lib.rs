//! The ground floor of Xface-rs: what every room of the host stands on and what stands on
//! nothing of the host. The crate boundary is the rule: nothing here can import a face, a
//! deformer, animation, rendering or the network, so no reader comes to depend on them.
//!
//! - [`mpeg4`]: the standard's tables (FAPs, feature points, FAPU) and the one angle↔FAP
//!   conversion.
//! - [`formats`]: readers and writers of the Xface file formats (`.fap`, `.fdp`, `.anim`,
//!   SMIL-Agent) and of phoneme timings.
//! - [`mesh`]: OBJ meshes, with vertices numbered in file order.
//! - [`located_ron`]: RON read into a tree that remembers where each value was.
//! - [`diag`]: located errors shared by every reader, and the nearest valid name.
//! - [`limits`]: every bound the host puts on what it reads and does.
//! - [`files`]: atomic writes that never replace a file unasked.
//!
//! `xface_host` re-exports each module under the same name (`xface_host::formats`, …).

pub mod diag;
pub mod files;
pub mod formats;
pub mod limits;
pub mod located_ron;
pub mod mesh;
pub mod mpeg4;
