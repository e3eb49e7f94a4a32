//! The `abi_stable` mirror of the deformer traits, for plugins in dynamic libraries.
//!
//! **API boundary:** a dynamic plugin and the host exchange only the types here. A plugin crate
//! writes an ordinary [`Deformer`] and exports it with [`export_deformers!`]; the host loads the
//! library's [`DeformerLibraryRef`] root module and wraps each [`FfiDeformerBox`] in
//! [`DynamicDeformer`], which is a [`Deformer`] again. So a dynamic plugin looks exactly like a
//! static one on both sides.
//!
//! **Invariant:** the root module carries [`PLUGIN_ABI_VERSION`]; `abi_stable` compares it, and
//! the layout of every type here, before the host calls anything in the library. A plugin
//! panicking inside `bind` or `apply` comes back as an error, not an abort.

use std::panic::{AssertUnwindSafe, catch_unwind};

use abi_stable::library::RootModule;
use abi_stable::sabi_trait::TD_Opaque;
use abi_stable::sabi_types::VersionStrings;
use abi_stable::std_types::{
    RBox, RErr, ROk, ROption, RResult, RSlice, RSliceMut, RStr, RString, RVec,
};
use abi_stable::{StableAbi, declare_root_module_statics, sabi_trait};

use crate::deformer::{
    BoundDeformer, ControlPoint, Deformer, DeformerError, InfluenceSpec, ParamInfo, Region,
    SparseWeights, Vec3,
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
#[sabi(kind(Prefix(prefix_ref = DeformerLibraryRef)))]
#[sabi(missing_field(panic))]
pub struct DeformerLibrary {
    /// The deformers the library provides.
    #[sabi(last_prefix_field)]
    pub deformers: extern "C" fn() -> RVec<FfiDeformerBox>,
}

impl RootModule for DeformerLibraryRef {
    declare_root_module_statics! {DeformerLibraryRef}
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
    points: RVec<FfiControlPoint>,
    influences: RVec<InfluenceSpec>,
    boundary: RVec<u32>,
    part_vertices: RVec<u32>,
}

impl From<&Region> for FfiRegion {
    fn from(r: &Region) -> FfiRegion {
        FfiRegion {
            name: r.name.as_str().into(),
            vertices: r.vertices.iter().copied().collect(),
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
        }
    }
}

impl From<&FfiRegion> for Region {
    fn from(r: &FfiRegion) -> Region {
        Region {
            name: r.name.to_string(),
            vertices: r.vertices.to_vec(),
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

/// [`SparseWeights`] across the boundary.
#[repr(C)]
#[derive(StableAbi, Clone)]
pub struct FfiSparseWeights {
    cols: u64,
    row_starts: RVec<u32>,
    columns: RVec<u32>,
    values: RVec<f32>,
}

/// The kinds of [`DeformerError`].
#[repr(u8)]
#[derive(StableAbi, Clone, Copy, PartialEq, Eq, Debug)]
pub enum FfiErrorKind {
    /// [`DeformerError::Params`].
    Params,
    /// [`DeformerError::Region`].
    Region,
    /// [`DeformerError::Failed`].
    Failed,
}

/// [`DeformerError`] across the boundary.
#[repr(C)]
#[derive(StableAbi, Clone)]
pub struct FfiError {
    kind: FfiErrorKind,
    param: ROption<RString>,
    message: RString,
    /// `(line, column)` in the params, `(0, 0)` when unknown.
    position: [u32; 2],
}

impl From<DeformerError> for FfiError {
    fn from(e: DeformerError) -> FfiError {
        let failed = |message: String| FfiError {
            kind: FfiErrorKind::Failed,
            param: ROption::RNone,
            message: message.into(),
            position: [0, 0],
        };
        match e {
            DeformerError::Params {
                param,
                message,
                position,
            } => FfiError {
                kind: FfiErrorKind::Params,
                param: param.map(RString::from).into(),
                message: message.into(),
                position: position.map_or([0, 0], |(l, c)| [l, c]),
            },
            DeformerError::Region(message) => FfiError {
                kind: FfiErrorKind::Region,
                ..failed(message)
            },
            DeformerError::Failed(message) => failed(message),
        }
    }
}

impl From<FfiError> for DeformerError {
    fn from(e: FfiError) -> DeformerError {
        let message = e.message.into_string();
        match e.kind {
            FfiErrorKind::Params => DeformerError::Params {
                param: e.param.into_option().map(RString::into_string),
                message,
                position: (e.position != [0, 0]).then_some((e.position[0], e.position[1])),
            },
            FfiErrorKind::Region => DeformerError::Region(message),
            FfiErrorKind::Failed => DeformerError::Failed(message),
        }
    }
}

/// The deformer factory across the boundary.
#[sabi_trait]
pub trait FfiDeformer: Send + Sync {
    /// [`Deformer::name`].
    fn name(&self) -> RString;
    /// [`Deformer::version`].
    fn version(&self) -> RString;
    /// [`Deformer::description`].
    fn description(&self) -> RString;
    /// [`Deformer::params`].
    fn params(&self) -> RVec<FfiParamInfo>;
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
    fn linear_weights(&self) -> ROption<FfiSparseWeights>;
}

/// An owned FFI deformer.
pub type FfiDeformerBox = FfiDeformer_TO<'static, RBox<()>>;
/// An owned FFI bound deformer.
pub type FfiBoundBox = FfiBound_TO<'static, RBox<()>>;

/// Runs plugin code, turning a panic into an error.
fn guarded<T>(what: &str, f: impl FnOnce() -> Result<T, DeformerError>) -> RResult<T, FfiError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(value)) => ROk(value),
        Ok(Err(e)) => RErr(e.into()),
        Err(panic) => {
            let reason = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown cause".to_owned());
            RErr(DeformerError::Failed(format!("{what} panicked: {reason}")).into())
        }
    }
}

/// A native deformer seen through the FFI (the plugin side of the adapter).
struct NativeDeformer<D>(D);

struct NativeBound(Box<dyn BoundDeformer>);

impl<D: Deformer> FfiDeformer for NativeDeformer<D> {
    fn name(&self) -> RString {
        self.0.name().into()
    }

    fn version(&self) -> RString {
        self.0.version().into()
    }

    fn description(&self) -> RString {
        self.0.description().into()
    }

    fn params(&self) -> RVec<FfiParamInfo> {
        let info = |p: ParamInfo| FfiParamInfo {
            name: p.name.into(),
            default: p.default.into(),
            description: p.description.into(),
        };
        self.0.params().into_iter().map(info).collect()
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
            Ok(FfiBound_TO::from_value(NativeBound(bound), TD_Opaque))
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

    fn linear_weights(&self) -> ROption<FfiSparseWeights> {
        self.0
            .linear_weights()
            .map(|w| FfiSparseWeights {
                cols: w.cols as u64,
                row_starts: w.row_starts.into(),
                columns: w.columns.into(),
                values: w.values.into(),
            })
            .into()
    }
}

/// Wraps a native deformer for export from a plugin library (used by [`export_deformers!`]).
pub fn to_ffi<D: Deformer + 'static>(deformer: D) -> FfiDeformerBox {
    FfiDeformer_TO::from_value(NativeDeformer(deformer), TD_Opaque)
}

/// A deformer from a dynamic library, as a [`Deformer`] (the host side of the adapter).
pub struct DynamicDeformer {
    inner: FfiDeformerBox,
    name: String,
    version: String,
    description: String,
    params: Vec<ParamInfo>,
}

impl DynamicDeformer {
    /// Wraps a deformer a library exported.
    pub fn new(inner: FfiDeformerBox) -> DynamicDeformer {
        let params = inner
            .params()
            .into_iter()
            .map(|p| ParamInfo {
                name: p.name.into_string(),
                default: p.default.into_string(),
                description: p.description.into_string(),
            })
            .collect();
        DynamicDeformer {
            name: inner.name().into_string(),
            version: inner.version().into_string(),
            description: inner.description().into_string(),
            params,
            inner,
        }
    }
}

impl Deformer for DynamicDeformer {
    fn name(&self) -> &str {
        &self.name
    }

    fn version(&self) -> &str {
        &self.version
    }

    fn description(&self) -> &str {
        &self.description
    }

    fn params(&self) -> Vec<ParamInfo> {
        self.params.clone()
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

    fn linear_weights(&self) -> Option<SparseWeights> {
        self.0
            .linear_weights()
            .into_option()
            .map(|w| SparseWeights {
                cols: w.cols as usize,
                row_starts: w.row_starts.into_vec(),
                columns: w.columns.into_vec(),
                values: w.values.into_vec(),
            })
    }
}

/// Exports deformers from a plugin library (a `cdylib` crate that also depends on
/// `abi_stable`):
///
/// ```ignore
/// xface_plugin_api::export_deformers!(MyDeformer::default());
/// ```
#[macro_export]
macro_rules! export_deformers {
    ($($deformer:expr),+ $(,)?) => {
        // abi_stable generates the unsafe export glue; it stays inside this module.
        #[allow(unsafe_code)]
        mod xface_plugin_export {
            use super::*;

            /// The plugin's root module, found by the Xface-rs host.
            #[::abi_stable::export_root_module]
            pub fn xface_plugin_root_module() -> $crate::ffi::DeformerLibraryRef {
                extern "C" fn deformers() -> ::abi_stable::std_types::RVec<$crate::ffi::FfiDeformerBox> {
                    ::std::vec![$($crate::ffi::to_ffi($deformer)),+].into()
                }
                ::abi_stable::prefix_type::PrefixTypeTrait::leak_into_prefix($crate::ffi::DeformerLibrary { deformers })
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::deformer::{Falloff, LinearDeformer};

    /// Moves every vertex by the sum of the control displacements.
    struct Everything;

    impl Deformer for Everything {
        fn name(&self) -> &str {
            "everything"
        }
        fn version(&self) -> &str {
            "1.2.3"
        }
        fn description(&self) -> &str {
            "moves everything"
        }
        fn params(&self) -> Vec<ParamInfo> {
            vec![ParamInfo::new("gain", "1.0", "scale")]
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
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0]],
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
            part_vertices: vec![10, 11],
        }
    }

    #[test]
    fn a_deformer_round_trips_through_the_ffi() {
        let dynamic = DynamicDeformer::new(to_ffi(Everything));
        assert_eq!(
            (dynamic.name(), dynamic.version(), dynamic.description()),
            ("everything", "1.2.3", "moves everything")
        );
        assert_eq!(dynamic.params(), Everything.params());
        let bound = dynamic.bind(&region(), None).unwrap();
        let mut out = [[0.0; 3]; 2];
        bound.apply(&[[0.0, -2.0, 0.0]], &mut out).unwrap();
        assert_eq!(out, [[0.0, -2.0, 0.0]; 2]);
        assert_eq!(bound.linear_weights().unwrap().stored(), 2);
        assert_eq!(Region::from(&FfiRegion::from(&region())), region());
    }

    #[test]
    fn errors_and_panics_cross_as_errors() {
        let dynamic = DynamicDeformer::new(to_ffi(Everything));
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
        let err = bound.apply(&[], &mut [[0.0; 3]; 2]).unwrap_err();
        assert!(
            matches!(err, DeformerError::Failed(m) if m.starts_with("expected 1 control displacements"))
        );
    }
}
