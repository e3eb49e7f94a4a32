//! The types of `xface_deformer.h`, the C interface of Xface-rs deformers, as Rust sees them.
//!
//! The host reads C plugins through these, and a plugin written in Rust against the C interface
//! (the Python bridge, `plugins/python`) implements it with them. They mirror the header field
//! for field: keep them in step with it, and raise [`XFACE_C_ABI_VERSION`] with it. The
//! `header_layout` test compiles the header and compares every size and offset.
//!
//! The header's comments are the documentation of each field.
#![allow(non_camel_case_types)] // The header's own names.

use std::ffi::{c_char, c_int, c_void};

/// The header version (`XFACE_C_ABI_VERSION`).
pub const XFACE_C_ABI_VERSION: u32 = 3;
/// The oldest header version a host still loads: version 3 only added the sources.
pub const XFACE_C_ABI_OLDEST: u32 = 2;

/// The data symbol holding a plugin's header version.
pub const VERSION_SYMBOL: &[u8] = b"xface_c_abi_version\0";
/// The function listing a plugin's deformers ([`DeformersFn`]).
pub const DEFORMERS_SYMBOL: &[u8] = b"xface_deformers\0";
/// The function listing a plugin's animation sources ([`SourcesFn`]); optional.
pub const SOURCES_SYMBOL: &[u8] = b"xface_sources\0";

/// `XfaceFalloff`: how an influence measures distance from its feature point.
pub type XfaceFalloff = u32;
/// Euclidean distance.
pub const XFACE_FALLOFF_SPHERICAL: XfaceFalloff = 0;
/// `|dx|` only.
pub const XFACE_FALLOFF_ALONG_X: XfaceFalloff = 1;
/// `|dy|` only.
pub const XFACE_FALLOFF_ALONG_Y: XfaceFalloff = 2;
/// `|dz|` only.
pub const XFACE_FALLOFF_ALONG_Z: XfaceFalloff = 3;
/// No falloff: the whole zone moves with the point.
pub const XFACE_FALLOFF_UNIFORM: XfaceFalloff = 4;

/// A feature point of the region.
#[repr(C)]
pub struct XfaceControlPoint {
    /// Its MPEG-4 name, e.g. "2.1".
    pub name: *const c_char,
    /// Rest position.
    pub position: [f32; 3],
    /// Its vertex (an index into the region's vertices), or -1.
    pub vertex: i64,
    /// Its zone of influence: region vertex indices, ascending.
    pub zone: *const u32,
    /// The zone's length.
    pub zone_count: u32,
}

/// One control channel: a FAP's influence on a feature point.
#[repr(C)]
pub struct XfaceInfluence {
    /// Index into the region's points.
    pub point: u32,
    /// An `XfaceFalloff`.
    pub falloff: XfaceFalloff,
    /// The config's weight (already part of the control displacement).
    pub weight: f32,
    /// The FAP number, 3 to 68.
    pub fap: u32,
}

/// What a deformer binds to: the rest geometry of one region.
#[repr(C)]
pub struct XfaceRegion {
    /// The region's name in the config.
    pub name: *const c_char,
    /// Rest positions, 3 floats per vertex.
    pub vertices: *const f32,
    /// The vertex count.
    pub vertex_count: u32,
    /// The triangles among the region's vertices, 3 indices each.
    pub triangles: *const u32,
    /// The triangle count.
    pub triangle_count: u32,
    /// The feature points.
    pub points: *const XfaceControlPoint,
    /// Their count.
    pub point_count: u32,
    /// The control channels, in config order.
    pub influences: *const XfaceInfluence,
    /// Their count.
    pub influence_count: u32,
    /// Vertices with an edge to the skin outside.
    pub boundary: *const u32,
    /// Their count.
    pub boundary_count: u32,
}

/// A param as declared by the deformer.
#[repr(C)]
pub struct XfaceParamInfo {
    /// Field name in the params RON.
    pub name: *const c_char,
    /// Used where the config gives none.
    pub default_value: f64,
    /// What it does.
    pub description: *const c_char,
}

/// A param's value, as the host passes it to `bind`.
#[repr(C)]
pub struct XfaceParam {
    /// Its name.
    pub name: *const c_char,
    /// Its value.
    pub value: f64,
}

/// Weights as entries (row = region vertex, column = influence), owned by the bound state.
#[repr(C)]
pub struct XfaceWeights {
    /// The entry count.
    pub count: u64,
    /// Each entry's vertex.
    pub rows: *const u32,
    /// Each entry's influence.
    pub columns: *const u32,
    /// Each entry's weight.
    pub values: *const f32,
}

/// `bind`: the deformer, the region and params → the bound state, or NULL with `*error` set.
pub type BindFn = unsafe extern "C" fn(
    deformer: *const XfaceDeformer,
    region: *const XfaceRegion,
    params: *const XfaceParam,
    param_count: u32,
    error: *mut *mut c_char,
) -> *mut c_void;
/// `linear_weights`: 0 with `*weights` filled, or 1 when not linear.
pub type LinearWeightsFn =
    unsafe extern "C" fn(bound: *const c_void, weights: *mut XfaceWeights) -> c_int;
/// `apply`: 3 floats per influence in, 3 per vertex out; 0, or non-zero with `*error` set.
pub type ApplyFn = unsafe extern "C" fn(
    bound: *const c_void,
    controls: *const f32,
    control_count: u32,
    out: *mut f32,
    vertex_count: u32,
    error: *mut *mut c_char,
) -> c_int;
/// `free_bound`.
pub type FreeBoundFn = unsafe extern "C" fn(bound: *mut c_void);
/// `free_error`.
pub type FreeErrorFn = unsafe extern "C" fn(error: *mut c_char);

/// A deformer.
#[repr(C)]
pub struct XfaceDeformer {
    /// `XFACE_C_ABI_VERSION`.
    pub abi_version: u32,
    /// Registry name.
    pub name: *const c_char,
    /// Of the implementation.
    pub version: *const c_char,
    /// One line.
    pub description: *const c_char,
    /// The declared params.
    pub params: *const XfaceParamInfo,
    /// Their count.
    pub param_count: u32,
    /// The plugin's own, for `bind` (the host never reads it).
    pub user_data: *mut c_void,
    /// See [`BindFn`].
    pub bind: Option<BindFn>,
    /// See [`LinearWeightsFn`].
    pub linear_weights: Option<LinearWeightsFn>,
    /// See [`ApplyFn`].
    pub apply: Option<ApplyFn>,
    /// See [`FreeBoundFn`].
    pub free_bound: Option<FreeBoundFn>,
    /// See [`FreeErrorFn`].
    pub free_error: Option<FreeErrorFn>,
}

/// `xface_deformers`: the plugin's deformers and their count.
pub type DeformersFn = unsafe extern "C" fn(count: *mut u32) -> *const *const XfaceDeformer;

/// An opened source (the plugin's own).
pub type XfaceStream = c_void;

/// What an opened source says about itself; its pointers are the stream's.
#[repr(C)]
pub struct XfaceStreamInfo {
    /// Length in seconds, or negative for an endless source.
    pub duration: f64,
    /// The rate its data comes at, or 0.
    pub frame_rate: f64,
    /// The FAP numbers it sets, in the order of `sample`'s values.
    pub faps: *const u32,
    /// Their count.
    pub fap_count: u32,
    /// The morph targets it sets, in the order of `sample`'s weights.
    pub morph_targets: *const *const c_char,
    /// Their count.
    pub morph_target_count: u32,
}

/// `open`: the source, its input (or NULL) and params → the stream with `*info` filled, or
/// NULL with `*error` set.
pub type OpenFn = unsafe extern "C" fn(
    source: *const XfaceSource,
    input: *const c_char,
    params: *const XfaceParam,
    param_count: u32,
    info: *mut XfaceStreamInfo,
    error: *mut *mut c_char,
) -> *mut XfaceStream;
/// `sample`: the state at a time, as FAP values and weights; 0, or non-zero with `*error` set.
pub type SampleFn = unsafe extern "C" fn(
    stream: *mut XfaceStream,
    time: f64,
    faps: *mut f32,
    weights: *mut f32,
    error: *mut *mut c_char,
) -> c_int;
/// `notices`: what the source fell back on since the last call, a notice a line, or NULL.
pub type NoticesFn = unsafe extern "C" fn(stream: *mut XfaceStream) -> *mut c_char;
/// `free_stream`.
pub type FreeStreamFn = unsafe extern "C" fn(stream: *mut XfaceStream);

/// An animation source.
#[repr(C)]
pub struct XfaceSource {
    /// `XFACE_C_ABI_VERSION`.
    pub abi_version: u32,
    /// Registry name.
    pub name: *const c_char,
    /// Of the implementation.
    pub version: *const c_char,
    /// One line.
    pub description: *const c_char,
    /// The declared params.
    pub params: *const XfaceParamInfo,
    /// Their count.
    pub param_count: u32,
    /// The plugin's own (the host never reads it).
    pub user_data: *mut c_void,
    /// See [`OpenFn`].
    pub open: Option<OpenFn>,
    /// See [`SampleFn`].
    pub sample: Option<SampleFn>,
    /// See [`NoticesFn`].
    pub notices: Option<NoticesFn>,
    /// See [`FreeStreamFn`].
    pub free_stream: Option<FreeStreamFn>,
    /// See [`FreeErrorFn`].
    pub free_error: Option<FreeErrorFn>,
}

/// `xface_sources`: the plugin's sources and their count.
pub type SourcesFn = unsafe extern "C" fn(count: *mut u32) -> *const *const XfaceSource;

/// The Python bridge's entry (`plugins/python`), not part of the header: the deformers of the
/// Python module at `path` (a NUL-terminated UTF-8 path), or NULL with `*error` set (freed by
/// [`PYTHON_FREE_ERROR_SYMBOL`]). A bridge library also defines the header's two symbols.
pub const PYTHON_DEFORMERS_SYMBOL: &[u8] = b"xface_python_deformers\0";
/// The Python bridge's entry that frees an error of [`PYTHON_DEFORMERS_SYMBOL`].
pub const PYTHON_FREE_ERROR_SYMBOL: &[u8] = b"xface_python_free_error\0";
/// See [`PYTHON_DEFORMERS_SYMBOL`].
pub type PythonDeformersFn = unsafe extern "C" fn(
    path: *const c_char,
    count: *mut u32,
    error: *mut *mut c_char,
) -> *const *const XfaceDeformer;

/// The Python bridge's entry giving the sources of the Python module at `path`, as
/// [`PYTHON_DEFORMERS_SYMBOL`] gives its deformers (errors freed the same way).
pub const PYTHON_SOURCES_SYMBOL: &[u8] = b"xface_python_sources\0";
/// See [`PYTHON_SOURCES_SYMBOL`].
pub type PythonSourcesFn = unsafe extern "C" fn(
    path: *const c_char,
    count: *mut u32,
    error: *mut *mut c_char,
) -> *const *const XfaceSource;
