//! The `abi_stable` mirror of the deformer and source traits, for plugins in dynamic libraries.
//!
//! **API boundary:** a dynamic plugin and the host exchange only the types here. A plugin crate
//! writes an ordinary [`Deformer`] or [`SourceFactory`] and exports it with [`export_plugin!`](crate::export_plugin)
//! (or [`export_deformers!`](crate::export_deformers)); the host loads the library's [`PluginLibraryRef`] root module and
//! wraps each [`FfiDeformerBox`] in [`DynamicDeformer`] and each [`FfiSourceFactoryBox`] in
//! [`DynamicSourceFactory`], which are a [`Deformer`] and a [`SourceFactory`] again. So a
//! dynamic plugin looks exactly like a static one on both sides.
//!
//! **Invariant:** the root module carries [`PLUGIN_ABI_VERSION`]; `abi_stable` compares it, and
//! the layout of every type here, before the host calls anything in the library. A plugin
//! panicking inside any call comes back as an error, not an abort. The `sources` field comes
//! after the root module's prefix, so a library that exports only deformers still loads.

use std::panic::{AssertUnwindSafe, catch_unwind};

use abi_stable::library::RootModule;
use abi_stable::sabi_trait::TD_Opaque;
use abi_stable::sabi_types::VersionStrings;
use abi_stable::std_types::{
    RBox, RErr, ROk, ROption, RResult, RSlice, RSliceMut, RStr, RString, RVec,
};
use abi_stable::{StableAbi, declare_root_module_statics, sabi_trait};

use abi_stable::std_types::Tuple2;

use crate::deformer::{
    BoundDeformer, ControlPoint, Deformer, DeformerError, InfluenceSpec, ParamInfo, ParamsError,
    PluginInfo, Region, SparseWeights, Vec3,
};
use crate::fap::{Expression, FapId, Viseme};
use crate::source::{
    AnimationSource, FaceState, PhonemeMap, SourceContext, SourceError, SourceFactory, SourceTiming,
};

/// The plugin ABI version: host and plugin must agree on it (`0.y.z` versions agree when `y` is
/// the same and the host's `z` is not newer). A build may set `XFACE_PLUGIN_ABI_OVERRIDE` to
/// claim another version; the tests use that to make a plugin the host must refuse.
pub const PLUGIN_ABI_VERSION: &str = match option_env!("XFACE_PLUGIN_ABI_OVERRIDE") {
    Some(version) => version,
    None => env!("CARGO_PKG_VERSION"),
};

/// The root module a plugin library exports.
#[repr(C)]
#[derive(StableAbi)]
#[sabi(kind(Prefix(prefix_ref = PluginLibraryRef)))]
#[sabi(missing_field(panic))]
pub struct PluginLibrary {
    /// The deformers the library provides.
    #[sabi(last_prefix_field)]
    pub deformers: extern "C" fn() -> RVec<FfiDeformerBox>,
    /// The animation sources the library provides (absent in deformer-only libraries).
    #[sabi(missing_field(option))]
    pub sources: extern "C" fn() -> RVec<FfiSourceFactoryBox>,
}

impl RootModule for PluginLibraryRef {
    declare_root_module_statics! {PluginLibraryRef}
    const BASE_NAME: &'static str = "xface_plugin";
    const NAME: &'static str = "xface_plugin";
    const VERSION_STRINGS: VersionStrings = VersionStrings {
        version: RStr::from_str(PLUGIN_ABI_VERSION),
    };
}

/// [`ControlPoint`] across the boundary.
#[repr(C)]
#[derive(StableAbi, Clone)]
pub struct FfiControlPoint {
    name: RString,
    position: Vec3,
    vertex: ROption<u32>,
    zone: RVec<u32>,
}

/// [`Region`] across the boundary.
#[repr(C)]
#[derive(StableAbi, Clone)]
pub struct FfiRegion {
    name: RString,
    vertices: RVec<Vec3>,
    triangles: RVec<[u32; 3]>,
    points: RVec<FfiControlPoint>,
    influences: RVec<InfluenceSpec>,
    boundary: RVec<u32>,
    part_vertices: RVec<u32>,
    /// Only in a build made to test the host's layout check (`--cfg xface_layout_probe`):
    /// such a plugin's layout differs from the host's, which must refuse it.
    #[cfg(xface_layout_probe)]
    layout_probe: u8,
}

impl From<&Region> for FfiRegion {
    fn from(r: &Region) -> FfiRegion {
        FfiRegion {
            name: r.name.as_str().into(),
            vertices: r.vertices.iter().copied().collect(),
            triangles: r.triangles.iter().copied().collect(),
            points: r
                .points
                .iter()
                .map(|p| FfiControlPoint {
                    name: p.name.as_str().into(),
                    position: p.position,
                    vertex: p.vertex.into(),
                    zone: p.zone.iter().copied().collect(),
                })
                .collect(),
            influences: r.influences.iter().copied().collect(),
            boundary: r.boundary.iter().copied().collect(),
            part_vertices: r.part_vertices.iter().copied().collect(),
            #[cfg(xface_layout_probe)]
            layout_probe: 0,
        }
    }
}

impl From<&FfiRegion> for Region {
    fn from(r: &FfiRegion) -> Region {
        Region {
            name: r.name.to_string(),
            vertices: r.vertices.to_vec(),
            triangles: r.triangles.to_vec(),
            points: r
                .points
                .iter()
                .map(|p| ControlPoint {
                    name: p.name.to_string(),
                    position: p.position,
                    vertex: p.vertex.into_option(),
                    zone: p.zone.to_vec(),
                })
                .collect(),
            influences: r.influences.to_vec(),
            boundary: r.boundary.to_vec(),
            part_vertices: r.part_vertices.to_vec(),
        }
    }
}

/// [`ParamInfo`] across the boundary.
#[repr(C)]
#[derive(StableAbi, Clone)]
pub struct FfiParamInfo {
    name: RString,
    default: RString,
    description: RString,
}

/// [`PluginInfo`] across the boundary.
#[repr(C)]
#[derive(StableAbi, Clone)]
pub struct FfiPluginInfo {
    name: RString,
    version: RString,
    description: RString,
    params: RVec<FfiParamInfo>,
}

impl From<PluginInfo> for FfiPluginInfo {
    fn from(info: PluginInfo) -> FfiPluginInfo {
        let param = |p: ParamInfo| FfiParamInfo {
            name: p.name.into(),
            default: p.default.into(),
            description: p.description.into(),
        };
        FfiPluginInfo {
            name: info.name.into(),
            version: info.version.into(),
            description: info.description.into(),
            params: info.params.into_iter().map(param).collect(),
        }
    }
}

impl From<FfiPluginInfo> for PluginInfo {
    fn from(info: FfiPluginInfo) -> PluginInfo {
        let param = |p: FfiParamInfo| ParamInfo {
            name: p.name.into_string(),
            default: p.default.into_string(),
            description: p.description.into_string(),
        };
        PluginInfo {
            name: info.name.into_string(),
            version: info.version.into_string(),
            description: info.description.into_string(),
            params: info.params.into_iter().map(param).collect(),
        }
    }
}

/// [`SparseWeights`] across the boundary.
#[repr(C)]
#[derive(StableAbi, Clone)]
pub struct FfiSparseWeights {
    cols: u64,
    row_starts: RVec<u32>,
    columns: RVec<u32>,
    values: RVec<f32>,
}

/// The kinds of [`DeformerError`] and [`SourceError`].
#[repr(u8)]
#[derive(StableAbi, Clone, Copy, PartialEq, Eq, Debug)]
pub enum FfiErrorKind {
    /// [`DeformerError::Params`], [`SourceError::Params`].
    Params,
    /// [`DeformerError::Region`].
    Region,
    /// [`DeformerError::Failed`], [`SourceError::Failed`].
    Failed,
    /// [`SourceError::Input`].
    Input,
    /// [`SourceError::Unsupported`].
    Unsupported,
}

/// [`DeformerError`] and [`SourceError`] across the boundary.
#[repr(C)]
#[derive(StableAbi, Clone)]
pub struct FfiError {
    kind: FfiErrorKind,
    param: ROption<RString>,
    message: RString,
    /// `(line, column)` in the params, `(0, 0)` when unknown.
    position: [u32; 2],
}

impl FfiError {
    fn plain(kind: FfiErrorKind, message: String) -> FfiError {
        FfiError {
            kind,
            param: ROption::RNone,
            message: message.into(),
            position: [0, 0],
        }
    }

    fn params_error(&self) -> ParamsError {
        ParamsError {
            param: self.param.clone().into_option().map(RString::into_string),
            message: self.message.to_string(),
            position: (self.position != [0, 0]).then_some((self.position[0], self.position[1])),
        }
    }
}

impl From<ParamsError> for FfiError {
    fn from(e: ParamsError) -> FfiError {
        FfiError {
            kind: FfiErrorKind::Params,
            param: e.param.map(RString::from).into(),
            message: e.message.into(),
            position: e.position.map_or([0, 0], |(l, c)| [l, c]),
        }
    }
}

impl From<DeformerError> for FfiError {
    fn from(e: DeformerError) -> FfiError {
        match e {
            DeformerError::Params(e) => e.into(),
            DeformerError::Region(message) => FfiError::plain(FfiErrorKind::Region, message),
            DeformerError::Failed(message) => FfiError::plain(FfiErrorKind::Failed, message),
        }
    }
}

impl From<FfiError> for DeformerError {
    fn from(e: FfiError) -> DeformerError {
        match e.kind {
            FfiErrorKind::Params => DeformerError::Params(e.params_error()),
            FfiErrorKind::Region => DeformerError::Region(e.message.into_string()),
            FfiErrorKind::Failed | FfiErrorKind::Input | FfiErrorKind::Unsupported => {
                DeformerError::Failed(e.message.into_string())
            }
        }
    }
}

impl From<SourceError> for FfiError {
    fn from(e: SourceError) -> FfiError {
        match e {
            SourceError::Params(e) => e.into(),
            SourceError::Input(message) => FfiError::plain(FfiErrorKind::Input, message),
            SourceError::Unsupported(message) => {
                FfiError::plain(FfiErrorKind::Unsupported, message)
            }
            SourceError::Failed(message) => FfiError::plain(FfiErrorKind::Failed, message),
        }
    }
}

impl From<FfiError> for SourceError {
    fn from(e: FfiError) -> SourceError {
        match e.kind {
            FfiErrorKind::Params => SourceError::Params(e.params_error()),
            FfiErrorKind::Input => SourceError::Input(e.message.into_string()),
            FfiErrorKind::Unsupported => SourceError::Unsupported(e.message.into_string()),
            FfiErrorKind::Failed | FfiErrorKind::Region => {
                SourceError::Failed(e.message.into_string())
            }
        }
    }
}

/// The deformer factory across the boundary.
#[sabi_trait]
pub trait FfiDeformer: Send + Sync {
    /// [`Deformer::info`].
    fn info(&self) -> RResult<FfiPluginInfo, FfiError>;
    /// [`Deformer::bind`].
    fn bind(&self, region: &FfiRegion, params: ROption<RStr<'_>>)
    -> RResult<FfiBoundBox, FfiError>;
}

/// A bound deformer across the boundary.
#[sabi_trait]
pub trait FfiBound: Send + Sync {
    /// [`BoundDeformer::apply`].
    fn apply(
        &self,
        influence_displacements: RSlice<'_, Vec3>,
        out: RSliceMut<'_, Vec3>,
    ) -> RResult<(), FfiError>;
    /// [`BoundDeformer::linear_weights`].
    fn linear_weights(&self) -> RResult<ROption<FfiSparseWeights>, FfiError>;
}

/// An owned FFI deformer.
pub type FfiDeformerBox = FfiDeformer_TO<'static, RBox<()>>;
/// An owned FFI bound deformer.
pub type FfiBoundBox = FfiBound_TO<'static, RBox<()>>;

/// Runs plugin code, turning a panic into an error.
fn guarded<T, E: Into<FfiError>>(
    what: &str,
    f: impl FnOnce() -> Result<T, E>,
) -> RResult<T, FfiError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(value)) => ROk(value),
        Ok(Err(e)) => RErr(e.into()),
        Err(panic) => {
            let reason = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown cause".to_owned());
            RErr(FfiError::plain(
                FfiErrorKind::Failed,
                format!("{what} panicked: {reason}"),
            ))
        }
    }
}

/// Runs plugin code that cannot fail but may panic.
fn guarded_value<T>(what: &str, f: impl FnOnce() -> T) -> RResult<T, FfiError> {
    guarded(what, || Ok::<T, ParamsError>(f()))
}

/// A native deformer seen through the FFI (the plugin side of the adapter).
struct NativeDeformer<D>(D);

struct NativeBound(Box<dyn BoundDeformer>);

impl<D: Deformer> FfiDeformer for NativeDeformer<D> {
    fn info(&self) -> RResult<FfiPluginInfo, FfiError> {
        guarded_value("info", || self.0.info().into())
    }

    fn bind(
        &self,
        region: &FfiRegion,
        params: ROption<RStr<'_>>,
    ) -> RResult<FfiBoundBox, FfiError> {
        guarded("bind", || {
            let bound = self.0.bind(
                &Region::from(region),
                params.map(|p| p.as_str()).into_option(),
            )?;
            Ok::<_, DeformerError>(FfiBound_TO::from_value(NativeBound(bound), TD_Opaque))
        })
    }
}

impl FfiBound for NativeBound {
    fn apply(
        &self,
        influence_displacements: RSlice<'_, Vec3>,
        mut out: RSliceMut<'_, Vec3>,
    ) -> RResult<(), FfiError> {
        guarded("apply", || {
            self.0
                .apply(influence_displacements.as_slice(), out.as_mut_slice())
        })
    }

    fn linear_weights(&self) -> RResult<ROption<FfiSparseWeights>, FfiError> {
        guarded_value("linear_weights", || {
            self.0
                .linear_weights()
                .map(|w| FfiSparseWeights {
                    cols: w.cols as u64,
                    row_starts: w.row_starts.into(),
                    columns: w.columns.into(),
                    values: w.values.into(),
                })
                .into()
        })
    }
}

/// Wraps a native deformer for export from a plugin library (used by [`export_deformers!`](crate::export_deformers)).
pub fn to_ffi<D: Deformer + 'static>(deformer: D) -> FfiDeformerBox {
    FfiDeformer_TO::from_value(NativeDeformer(deformer), TD_Opaque)
}

/// A deformer from a dynamic library, as a [`Deformer`] (the host side of the adapter).
pub struct DynamicDeformer {
    inner: FfiDeformerBox,
    info: PluginInfo,
}

impl DynamicDeformer {
    /// Wraps a deformer a library exported; fails when it cannot say what it is.
    pub fn new(inner: FfiDeformerBox) -> Result<DynamicDeformer, DeformerError> {
        let info = inner.info().into_result()?.into();
        Ok(DynamicDeformer { inner, info })
    }
}

impl Deformer for DynamicDeformer {
    fn info(&self) -> PluginInfo {
        self.info.clone()
    }

    fn bind(
        &self,
        region: &Region,
        params: Option<&str>,
    ) -> Result<Box<dyn BoundDeformer>, DeformerError> {
        let bound = self
            .inner
            .bind(&FfiRegion::from(region), params.map(RStr::from).into())
            .into_result()?;
        Ok(Box::new(DynamicBound(bound)))
    }
}

struct DynamicBound(FfiBoundBox);

impl BoundDeformer for DynamicBound {
    fn apply(
        &self,
        influence_displacements: &[Vec3],
        out: &mut [Vec3],
    ) -> Result<(), DeformerError> {
        self.0
            .apply(influence_displacements.into(), out.into())
            .into_result()
            .map_err(DeformerError::from)
    }

    /// A plugin that panics here is treated as nonlinear (its `apply` still runs, guarded).
    fn linear_weights(&self) -> Option<SparseWeights> {
        self.0
            .linear_weights()
            .into_result()
            .ok()?
            .into_option()
            .map(|w| SparseWeights {
                cols: w.cols as usize,
                row_starts: w.row_starts.into_vec(),
                columns: w.columns.into_vec(),
                values: w.values.into_vec(),
            })
    }
}

/// [`FaceState`] across the boundary: the present low-level FAPs, FAP 1 and FAP 2 as their
/// fields (`[select1, select2, blend, define]`, `[select1, intensity1, select2, intensity2,
/// init_face, define]`), and the non-zero weights.
#[repr(C)]
#[derive(StableAbi, Clone, Default)]
pub struct FfiFaceState {
    faps: RVec<Tuple2<u8, f32>>,
    viseme: ROption<[u8; 4]>,
    expression: ROption<[u8; 6]>,
    weights: RVec<Tuple2<RString, f32>>,
}

impl From<&FaceState> for FfiFaceState {
    fn from(state: &FaceState) -> FfiFaceState {
        let frame = &state.faps;
        FfiFaceState {
            faps: frame
                .low_level()
                .map(|(fap, value)| Tuple2(fap.number(), value))
                .collect(),
            viseme: frame.viseme().map(|v| v.fields()).into(),
            expression: frame.expression().map(|e| e.fields()).into(),
            weights: state
                .weights()
                .map(|(name, w)| Tuple2(RString::from(name), w))
                .collect(),
        }
    }
}

impl FfiFaceState {
    /// Adds what this state sets to `state` (cleared by the caller).
    fn fill(&self, state: &mut FaceState) {
        let frame = &mut state.faps;
        for &Tuple2(number, value) in &self.faps {
            if let Some(fap) = FapId::new(u32::from(number)) {
                frame.set(fap, value);
            }
        }
        frame.set_viseme(self.viseme.into_option().map(Viseme::from_fields));
        frame.set_expression(self.expression.into_option().map(Expression::from_fields));
        for Tuple2(name, w) in &self.weights {
            state.set_weight(name, *w);
        }
    }
}

/// [`SourceTiming`] across the boundary.
#[repr(C)]
#[derive(StableAbi, Clone, Copy)]
pub struct FfiTiming {
    duration: ROption<f64>,
    frame_rate: ROption<f64>,
}

/// [`SourceContext`] across the boundary.
#[repr(C)]
#[derive(StableAbi, Clone)]
pub struct FfiSourceContext {
    morph_targets: RVec<RString>,
    phoneme_maps: RVec<FfiPhonemeMap>,
}

/// [`PhonemeMap`] across the boundary.
#[repr(C)]
#[derive(StableAbi, Clone)]
pub struct FfiPhonemeMap {
    language: RString,
    phoneme_set: RString,
    visemes: RVec<Tuple2<RString, RString>>,
}

impl From<&SourceContext> for FfiSourceContext {
    fn from(c: &SourceContext) -> FfiSourceContext {
        let map = |m: &PhonemeMap| FfiPhonemeMap {
            language: m.language.as_str().into(),
            phoneme_set: m.phoneme_set.as_str().into(),
            visemes: m
                .visemes
                .iter()
                .map(|(p, v)| Tuple2(p.as_str().into(), v.as_str().into()))
                .collect(),
        };
        FfiSourceContext {
            morph_targets: c.morph_targets.iter().map(|n| n.as_str().into()).collect(),
            phoneme_maps: c.phoneme_maps.iter().map(map).collect(),
        }
    }
}

impl From<&FfiSourceContext> for SourceContext {
    fn from(c: &FfiSourceContext) -> SourceContext {
        let map = |m: &FfiPhonemeMap| PhonemeMap {
            language: m.language.to_string(),
            phoneme_set: m.phoneme_set.to_string(),
            visemes: m
                .visemes
                .iter()
                .map(|Tuple2(p, v)| (p.to_string(), v.to_string()))
                .collect(),
        };
        SourceContext {
            morph_targets: c.morph_targets.iter().map(|n| n.to_string()).collect(),
            phoneme_maps: c.phoneme_maps.iter().map(map).collect(),
        }
    }
}

/// The source factory across the boundary.
#[sabi_trait]
pub trait FfiSourceFactory: Send + Sync {
    /// [`SourceFactory::info`].
    fn info(&self) -> RResult<FfiPluginInfo, FfiError>;
    /// [`SourceFactory::create`].
    fn create(
        &self,
        params: ROption<RStr<'_>>,
        context: &FfiSourceContext,
    ) -> RResult<FfiSourceBox, FfiError>;
}

/// An animation source across the boundary.
#[sabi_trait]
pub trait FfiSource: Send {
    /// [`AnimationSource::timing`].
    fn timing(&self) -> RResult<FfiTiming, FfiError>;
    /// [`AnimationSource::sample`]: overwrites `out`.
    fn sample(&mut self, time: f64, out: &mut FfiFaceState) -> RResult<(), FfiError>;
    /// [`AnimationSource::seek`].
    fn seek(&mut self, time: f64) -> RResult<(), FfiError>;
    /// [`AnimationSource::reset`].
    fn reset(&mut self) -> RResult<(), FfiError>;
    /// [`AnimationSource::notices`].
    fn notices(&mut self) -> RVec<RString>;
}

/// An owned FFI source factory.
pub type FfiSourceFactoryBox = FfiSourceFactory_TO<'static, RBox<()>>;
/// An owned FFI source.
pub type FfiSourceBox = FfiSource_TO<'static, RBox<()>>;

/// A native source factory seen through the FFI (the plugin side of the adapter).
struct NativeSourceFactory<F>(F);

/// A native source seen through the FFI, with the state it fills reused between samples.
struct NativeSource {
    source: Box<dyn AnimationSource>,
    state: FaceState,
}

impl<F: SourceFactory> FfiSourceFactory for NativeSourceFactory<F> {
    fn info(&self) -> RResult<FfiPluginInfo, FfiError> {
        guarded_value("info", || self.0.info().into())
    }

    fn create(
        &self,
        params: ROption<RStr<'_>>,
        context: &FfiSourceContext,
    ) -> RResult<FfiSourceBox, FfiError> {
        guarded("create", || {
            let context = SourceContext::from(context);
            let source = self
                .0
                .create(params.map(|p| p.as_str()).into_option(), &context)?;
            Ok::<_, SourceError>(FfiSource_TO::from_value(
                NativeSource {
                    source,
                    state: FaceState::new(),
                },
                TD_Opaque,
            ))
        })
    }
}

impl FfiSource for NativeSource {
    fn timing(&self) -> RResult<FfiTiming, FfiError> {
        guarded_value("timing", || {
            let timing = self.source.timing();
            FfiTiming {
                duration: timing.duration.into(),
                frame_rate: timing.frame_rate.into(),
            }
        })
    }

    fn sample(&mut self, time: f64, out: &mut FfiFaceState) -> RResult<(), FfiError> {
        guarded("sample", || {
            self.state.clear();
            self.source.sample(time, &mut self.state)?;
            *out = FfiFaceState::from(&self.state);
            Ok::<_, SourceError>(())
        })
    }

    fn seek(&mut self, time: f64) -> RResult<(), FfiError> {
        guarded("seek", || self.source.seek(time))
    }

    fn reset(&mut self) -> RResult<(), FfiError> {
        guarded("reset", || self.source.reset())
    }

    fn notices(&mut self) -> RVec<RString> {
        match guarded("notices", || Ok::<_, SourceError>(self.source.notices())) {
            ROk(notices) => notices.into_iter().map(RString::from).collect(),
            RErr(e) => RVec::from(vec![e.message]),
        }
    }
}

/// Wraps a native source factory for export from a plugin library (used by [`export_plugin!`](crate::export_plugin)).
pub fn source_to_ffi<F: SourceFactory + 'static>(factory: F) -> FfiSourceFactoryBox {
    FfiSourceFactory_TO::from_value(NativeSourceFactory(factory), TD_Opaque)
}

/// A source factory from a dynamic library, as a [`SourceFactory`] (the host side).
pub struct DynamicSourceFactory {
    inner: FfiSourceFactoryBox,
    info: PluginInfo,
}

impl DynamicSourceFactory {
    /// Wraps a source factory a library exported; fails when it cannot say what it is.
    pub fn new(inner: FfiSourceFactoryBox) -> Result<DynamicSourceFactory, SourceError> {
        let info = inner.info().into_result()?.into();
        Ok(DynamicSourceFactory { inner, info })
    }
}

impl SourceFactory for DynamicSourceFactory {
    fn info(&self) -> PluginInfo {
        self.info.clone()
    }

    fn create(
        &self,
        params: Option<&str>,
        context: &SourceContext,
    ) -> Result<Box<dyn AnimationSource>, SourceError> {
        let context = FfiSourceContext::from(context);
        let source = self
            .inner
            .create(params.map(RStr::from).into(), &context)
            .into_result()?;
        Ok(Box::new(DynamicSource {
            inner: source,
            state: FfiFaceState::default(),
        }))
    }
}

/// A source from a dynamic library; each sample crosses the boundary once and copies the
/// state (a few dozen values), reusing this buffer.
struct DynamicSource {
    inner: FfiSourceBox,
    state: FfiFaceState,
}

impl AnimationSource for DynamicSource {
    /// A plugin that panics here says nothing of its timing (the host then asks the user).
    fn timing(&self) -> SourceTiming {
        match self.inner.timing().into_result() {
            Ok(timing) => SourceTiming {
                duration: timing.duration.into_option(),
                frame_rate: timing.frame_rate.into_option(),
            },
            Err(_) => SourceTiming::default(),
        }
    }

    fn sample(&mut self, time: f64, state: &mut FaceState) -> Result<(), SourceError> {
        self.inner
            .sample(time, &mut self.state)
            .into_result()
            .map_err(SourceError::from)?;
        self.state.fill(state);
        Ok(())
    }

    fn seek(&mut self, time: f64) -> Result<(), SourceError> {
        self.inner
            .seek(time)
            .into_result()
            .map_err(SourceError::from)
    }

    fn reset(&mut self) -> Result<(), SourceError> {
        self.inner.reset().into_result().map_err(SourceError::from)
    }

    fn notices(&mut self) -> Vec<String> {
        self.inner
            .notices()
            .into_iter()
            .map(RString::into_string)
            .collect()
    }
}

/// Exports deformers and animation sources from a plugin library (a `cdylib` crate that also
/// depends on `abi_stable`); either list may be empty:
///
/// ```ignore
/// xface_plugin_api::export_plugin! {
///     deformers: [MyDeformer::default()],
///     sources: [MySource],
/// }
/// ```
#[macro_export]
macro_rules! export_plugin {
    (deformers: [$($deformer:expr),* $(,)?], sources: [$($source:expr),* $(,)?] $(,)?) => {
        // abi_stable generates the unsafe export glue; it stays inside this module.
        #[allow(unsafe_code)]
        mod xface_plugin_export {
            use super::*;

            /// The plugin's root module, found by the Xface-rs host.
            #[::abi_stable::export_root_module]
            pub fn xface_plugin_root_module() -> $crate::ffi::PluginLibraryRef {
                extern "C" fn deformers() -> ::abi_stable::std_types::RVec<$crate::ffi::FfiDeformerBox> {
                    let all: ::std::vec::Vec<$crate::ffi::FfiDeformerBox> =
                        ::std::vec![$($crate::ffi::to_ffi($deformer)),*];
                    all.into()
                }
                extern "C" fn sources() -> ::abi_stable::std_types::RVec<$crate::ffi::FfiSourceFactoryBox> {
                    let all: ::std::vec::Vec<$crate::ffi::FfiSourceFactoryBox> =
                        ::std::vec![$($crate::ffi::source_to_ffi($source)),*];
                    all.into()
                }
                ::abi_stable::prefix_type::PrefixTypeTrait::leak_into_prefix(
                    $crate::ffi::PluginLibrary { deformers, sources },
                )
            }
        }
    };
}

/// Exports deformers from a plugin library (a `cdylib` crate that also depends on
/// `abi_stable`): [`export_plugin!`](crate::export_plugin) with no sources.
///
/// ```ignore
/// xface_plugin_api::export_deformers!(MyDeformer::default());
/// ```
#[macro_export]
macro_rules! export_deformers {
    ($($deformer:expr),+ $(,)?) => {
        $crate::export_plugin! { deformers: [$($deformer),+], sources: [] }
    };
}

/// A fingerprint of the plugin ABI's layout: every type the root module reaches, with their
/// names, fields, sizes and alignments, but not what differs from build to build of the same
/// layout — source lines, crate versions (the version check covers those), the compiler's
/// type ids, addresses in this process. FNV-1a, 64 bits, hex.
pub fn layout_fingerprint() -> String {
    let layout = format!("{:#?}", <PluginLibraryRef as StableAbi>::LAYOUT);
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    // The indentation of a `type_id: UTypeId {` block being skipped.
    let mut in_type_id: Option<usize> = None;
    let kept = layout.lines().filter(|line| {
        let text = line.trim_start();
        let indent = line.len() - text.len();
        if let Some(open) = in_type_id {
            if indent == open && text.starts_with('}') {
                in_type_id = None;
            }
            return false;
        }
        if text.starts_with("type_id:") {
            in_type_id = text.ends_with('{').then_some(indent);
            return false;
        }
        !(text.starts_with("line:")
            || text.starts_with("package_and_version:")
            || text.starts_with("0x"))
    });
    for line in kept.map(str::trim_start) {
        for byte in line.bytes().chain([b'\n']) {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{hash:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::deformer::{Falloff, LinearDeformer};

    /// `plugins/api/abi-layout`: `<0.y> <fingerprint>`, the last layout released and its ABI
    /// version.
    const RECORDED: &str = include_str!("../abi-layout");

    #[test]
    fn the_abi_version_changes_when_the_layout_does() {
        let mut recorded = RECORDED.split_whitespace();
        let (version, fingerprint) = (recorded.next().unwrap(), recorded.next().unwrap());
        let ours = PLUGIN_ABI_VERSION
            .rsplit_once('.')
            .map_or("", |(major, _)| major);
        let layout = layout_fingerprint();
        assert!(
            layout == fingerprint || ours != version,
            "the plugin ABI's layout changed (fingerprint {layout}, recorded {fingerprint} for \
             {version}) but its version did not: bump xface-plugin-api's minor version (0.y) and \
             write `<0.y> {layout}` into plugins/api/abi-layout"
        );
    }

    /// Moves every vertex by the sum of the control displacements.
    struct Everything;

    impl Deformer for Everything {
        fn info(&self) -> PluginInfo {
            PluginInfo::new("everything", "1.2.3", "moves everything").param("gain", "1.0", "scale")
        }
        fn bind(
            &self,
            region: &Region,
            params: Option<&str>,
        ) -> Result<Box<dyn BoundDeformer>, DeformerError> {
            if params == Some("(panic: true)") {
                panic!("asked to panic");
            }
            if params.is_some() {
                return Err(DeformerError::param("gain", "must be 1"));
            }
            let rows = (0..region.vertices.len()).map(|_| {
                (0..region.influences.len() as u32)
                    .map(|i| (i, 1.0))
                    .collect::<Vec<_>>()
            });
            Ok(Box::new(LinearDeformer(SparseWeights::from_rows(
                region.influences.len(),
                rows,
            ))))
        }
    }

    fn region() -> Region {
        Region {
            name: "r".into(),
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            triangles: vec![[0, 1, 2]],
            points: vec![ControlPoint {
                name: "2.1".into(),
                position: [0.0; 3],
                vertex: Some(0),
                zone: vec![0, 1],
            }],
            influences: vec![InfluenceSpec {
                point: 0,
                falloff: Falloff::AlongY,
                weight: 0.3,
                fap: 3,
            }],
            boundary: vec![1],
            part_vertices: vec![10, 11, 12],
        }
    }

    #[test]
    fn a_deformer_round_trips_through_the_ffi() {
        let dynamic = DynamicDeformer::new(to_ffi(Everything)).unwrap();
        assert_eq!(dynamic.info(), Everything.info());
        let bound = dynamic.bind(&region(), None).unwrap();
        let mut out = [[0.0; 3]; 3];
        bound.apply(&[[0.0, -2.0, 0.0]], &mut out).unwrap();
        assert_eq!(out, [[0.0, -2.0, 0.0]; 3]);
        assert_eq!(bound.linear_weights().unwrap().stored(), 3);
        assert_eq!(Region::from(&FfiRegion::from(&region())), region());
    }

    /// Plays one weight and FAP 1 back; panics when sampled before 0.
    struct Echo;

    impl AnimationSource for Echo {
        fn timing(&self) -> SourceTiming {
            SourceTiming {
                duration: Some(2.0),
                frame_rate: None,
            }
        }
        fn sample(&mut self, time: f64, state: &mut FaceState) -> Result<(), SourceError> {
            assert!(time >= 0.0, "negative time");
            state.set_weight("joy", time as f32);
            state.faps.set(FapId::new(3).unwrap(), 7.0);
            state.faps.set_viseme(Some(Viseme {
                select1: 10,
                select2: 1,
                blend: 40,
                define: true,
            }));
            Ok(())
        }
    }

    struct EchoFactory;

    impl SourceFactory for EchoFactory {
        fn info(&self) -> PluginInfo {
            PluginInfo::new("echo", "0.0.1", "echoes time")
        }
        fn create(
            &self,
            params: Option<&str>,
            context: &SourceContext,
        ) -> Result<Box<dyn AnimationSource>, SourceError> {
            if params.is_some() {
                return Err(SourceError::param("x", "no params"));
            }
            assert_eq!(context.phoneme_maps[0].visemes, [("aa".into(), "A".into())]);
            Ok(Box::new(Echo))
        }
    }

    #[test]
    fn a_source_round_trips_through_the_ffi() {
        let factory = DynamicSourceFactory::new(source_to_ffi(EchoFactory)).unwrap();
        assert_eq!(factory.info(), EchoFactory.info());
        let context = SourceContext {
            morph_targets: vec!["joy".into()],
            phoneme_maps: vec![PhonemeMap {
                language: "english".into(),
                phoneme_set: "festival".into(),
                visemes: vec![("aa".into(), "A".into())],
            }],
        };
        let mut source = factory.create(None, &context).unwrap();
        assert_eq!(source.timing().duration, Some(2.0));
        let mut state = FaceState::new();
        source.sample(0.5, &mut state).unwrap();
        let mut native = FaceState::new();
        Echo.sample(0.5, &mut native).unwrap();
        assert_eq!(state, native);
        let err = source.sample(-1.0, &mut FaceState::new()).unwrap_err();
        assert_eq!(
            err,
            SourceError::Failed("sample panicked: negative time".into())
        );
        let err = factory.create(Some("(x: 1)"), &context).err().unwrap();
        assert_eq!(err, SourceError::param("x", "no params"));
    }

    #[test]
    fn errors_and_panics_cross_as_errors() {
        let dynamic = DynamicDeformer::new(to_ffi(Everything)).unwrap();
        let err = dynamic.bind(&region(), Some("(gain: 2)")).err().unwrap();
        assert_eq!(err, DeformerError::param("gain", "must be 1"));
        let err = dynamic
            .bind(&region(), Some("(panic: true)"))
            .err()
            .unwrap();
        assert_eq!(
            err,
            DeformerError::Failed("bind panicked: asked to panic".into())
        );
        let bound = dynamic.bind(&region(), None).unwrap();
        let err = bound.apply(&[], &mut [[0.0; 3]; 3]).unwrap_err();
        assert!(
            matches!(err, DeformerError::Failed(m) if m.starts_with("expected 1 control displacements"))
        );
    }
}
