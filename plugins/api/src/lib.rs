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
    LinearDeformer, ParamInfo, ParamsError, PluginInfo, Region, SparseWeights, Vec3, parse_params,
    point_weights_to_influences,
};
pub use fap::{Expression, FAP_COUNT, FapFrame, FapId, Viseme};
pub use source::{
    AnimationSource, FaceState, PhonemeMap, SourceContext, SourceError, SourceFactory,
    SourceTiming, smoothstep,
};
