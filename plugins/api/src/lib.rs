//! What Xface-rs plugins share with the host.
//!
//! **API boundary:** plain data and traits, no I/O. A deformer plugin implements [`Deformer`]
//! (and [`BoundDeformer`]) against [`Region`] data; a dynamic one also calls
//! [`export_deformers!`]. FAP numbers are 1-based everywhere (FAP 3 is `open_jaw`), as in
//! ISO/IEC 14496-2; only file formats that store 0-based indices convert at their edge.
//!
//! Code map:
//! - [`FapFrame`], [`FapId`]: one frame of MPEG-4 FAP values.
//! - [`Deformer`], [`BoundDeformer`], [`Region`], [`SparseWeights`]: the deformer interface.
//! - [`AnimationSource`], [`SourceFactory`], [`FaceState`]: the animation source interface.
//! - [`ffi`]: their `abi_stable` mirror, the root module of a plugin library, and the adapters.
//! - [`testing`]: checks for a plugin's own tests.
//!
//! # Versions
//!
//! A plugin outside the Xface-rs workspace depends on this crate by version,
//! `xface-plugin-api = "0.3"`, with `abi_stable = "0.11"` (the export macro names it).
//!
//! - The crate follows semver, reading `0.y` as the major version: `0.y.z → 0.y.(z+1)` adds
//!   (a helper, a documented default, a field appended after a prefix type's last prefix
//!   field) and breaks nothing, in Rust or across the library boundary; `0.y → 0.(y+1)`
//!   changes something a plugin relies on.
//! - The plugin ABI version, [`ffi::PLUGIN_ABI_VERSION`], is the crate's version. A host
//!   loads a plugin built against the same `0.y` (and a patch no newer than the plugin's);
//!   `abi_stable` then checks the layout of every type that crosses the boundary, so a plugin
//!   of another layout is refused even if its version agrees.
//! - Any change to the layout of the types in [`ffi`] is a `0.y` bump. A test holds the
//!   layout's fingerprint with the version it belongs to (`plugins/api/abi-layout`) and fails
//!   when the layout changes while the version does not.

mod deformer;
mod fap;
mod source;
// abi_stable's derive and trait macros generate the unsafe FFI glue (none is written by hand),
// and `#[sabi_trait]` places impls in a generated module, which `non_local_definitions` flags.
#[allow(unsafe_code, non_local_definitions)]
pub mod ffi;
pub mod testing;

pub use deformer::{
    Anchors, BoundDeformer, ControlPoint, Deformer, DeformerError, Falloff, InfluenceSpec,
    LinearDeformer, ParamInfo, ParamsError, PluginInfo, Region, SparseWeights, Vec3, check_sizes,
    parse_params, point_weights_to_influences,
};
pub use fap::{Expression, FAP_COUNT, FapFrame, FapId, Viseme};
pub use source::{
    AnimationSource, FaceState, PhonemeMap, SourceContext, SourceError, SourceFactory,
    SourceTiming, smoothstep,
};
