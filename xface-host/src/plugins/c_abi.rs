//! Deformers and animation sources written in C or C++ against `plugins/c/xface_deformer.h`,
//! loaded with libloading.
//!
//! **API boundary:** [`open`] takes a library's path and gives its deformers as ordinary
//! [`Deformer`]s and its sources as [`SourceFactory`]s (`c_sources`), or `None` when the
//! library is not a C plugin (no `xface_c_abi_version`).
//!
//! **Invariant:** the header's version is read from the library's data before any of its
//! functions runs; a library of another version is refused without a call. Everything a plugin
//! returns is checked before use: strings, function pointers, weight indices, finiteness, sizes.
//! What cannot be guarded is a crash inside the library itself (it runs in our process).
//!
//! The header's types are those of `xface-c-abi`, its Rust mirror.
#![allow(unsafe_code)] // Calls into a C library; each unsafe block says what it relies on.

use std::collections::BTreeMap;
use std::ffi::{CStr, CString, c_char, c_void};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use xface_c_abi::{
    ApplyFn, DEFORMERS_SYMBOL, DeformersFn, FreeErrorFn, PYTHON_DEFORMERS_SYMBOL,
    PYTHON_FREE_ERROR_SYMBOL, PYTHON_SOURCES_SYMBOL, PythonDeformersFn, PythonSourcesFn,
    SOURCES_SYMBOL, SourcesFn, VERSION_SYMBOL, XFACE_C_ABI_OLDEST, XFACE_C_ABI_VERSION,
    XFACE_FALLOFF_ALONG_X, XFACE_FALLOFF_ALONG_Y, XFACE_FALLOFF_ALONG_Z, XFACE_FALLOFF_SPHERICAL,
    XFACE_FALLOFF_UNIFORM, XfaceControlPoint, XfaceDeformer, XfaceInfluence, XfaceParam,
    XfaceParamInfo, XfaceRegion, XfaceWeights,
};
use xface_plugin_api::{
    BoundDeformer, Deformer, DeformerError, Falloff, ParamInfo, ParamsError, PluginInfo, Region,
    SourceFactory, SparseWeights, Vec3, check_sizes,
};

use super::PluginError;
use super::c_sources::sources_of;
use crate::diag::nearest;

/// The version of `xface_deformer.h` this host reads (`XFACE_C_ABI_VERSION`).
pub const C_ABI_VERSION: u32 = XFACE_C_ABI_VERSION;
/// More deformers (or sources) than any library has: a count past it is garbage.
pub(super) const MAX_DEFORMERS: u32 = 1024;
/// More params than any deformer declares: a count past it is garbage.
const MAX_PARAMS: u32 = 1024;

/// What a C plugin (or a Python module, through the bridge) gives.
pub(super) struct CPlugin {
    /// Its deformers.
    pub deformers: Vec<Arc<dyn Deformer>>,
    /// Its animation sources (none before header version 3).
    pub sources: Vec<Arc<dyn SourceFactory>>,
}

/// The deformers and sources of the C plugin at `path`, or `None` when it is not one (it may
/// be an abi_stable plugin, or no library at all: the caller's loader says which).
pub(super) fn open(path: &Path) -> Result<Option<CPlugin>, PluginError> {
    let Some((library, version)) = open_checked(path)? else {
        return Ok(None);
    };
    // SAFETY: the header declares `xface_deformers` with this signature, at these versions.
    let list: DeformersFn = unsafe { library.get::<DeformersFn>(DEFORMERS_SYMBOL) }
        .map(|symbol| *symbol)
        .map_err(|_| broken(path, "a C plugin without `xface_deformers`".to_owned()))?;
    // SAFETY: version 3 declares the optional `xface_sources` with this signature.
    let sources: Option<SourcesFn> = (version >= 3)
        .then(|| {
            unsafe { library.get::<SourcesFn>(SOURCES_SYMBOL) }
                .ok()
                .map(|s| *s)
        })
        .flatten();
    keep(library);
    let mut count = 0u32;
    // SAFETY: the plugin's function, called as declared; the count is checked after.
    let table = unsafe { list(&mut count) };
    let deformers = deformers_of(path, table, count, "xface_deformers", version)?;
    let sources = match sources {
        Some(list) => {
            let mut count = 0u32;
            // SAFETY: as for `xface_deformers`.
            let table = unsafe { list(&mut count) };
            sources_of(path, table, count, "xface_sources", version)?
        }
        None => Vec::new(),
    };
    Ok(Some(CPlugin { deformers, sources }))
}

/// The library at `path` and its header version when it is a C plugin of a version this host
/// reads: `None` when it is no library or not a C plugin, an error when it is one of another
/// version.
fn open_checked(path: &Path) -> Result<Option<(libloading::Library, u32)>, PluginError> {
    // SAFETY: opening a library runs its initialisers; that is what loading a plugin means,
    // and the user named this file as one.
    let Ok(library) = (unsafe { libloading::Library::new(path) }) else {
        return Ok(None);
    };
    // SAFETY: the symbol is read as the header declares it, a `const uint32_t`.
    let version = match unsafe { library.get::<*const u32>(VERSION_SYMBOL) } {
        Ok(symbol) => unsafe { **symbol },
        Err(_) => return Ok(None),
    };
    if !(XFACE_C_ABI_OLDEST..=C_ABI_VERSION).contains(&version) {
        return Err(PluginError::WrongCVersion {
            path: path.to_owned(),
            plugin: version,
            host: C_ABI_VERSION,
        });
    }
    Ok(Some((library, version)))
}

/// A plugin's code and data may be referenced as long as the process lives: never unloaded.
fn keep(library: libloading::Library) {
    std::mem::forget(library);
}

pub(super) fn broken(path: &Path, reason: String) -> PluginError {
    PluginError::Broken {
        path: path.to_owned(),
        reason,
    }
}

/// The deformers of a table of `count` descriptors that `function` gave, checked.
fn deformers_of(
    path: &Path,
    table: *const *const XfaceDeformer,
    count: u32,
    function: &str,
    version: u32,
) -> Result<Vec<Arc<dyn Deformer>>, PluginError> {
    if table.is_null() || count > MAX_DEFORMERS {
        return Err(broken(
            path,
            format!(
                "`{function}` gave {} with a count of {count}",
                if table.is_null() { "no list" } else { "a list" }
            ),
        ));
    }
    (0..count as usize)
        .map(|i| {
            // SAFETY: the plugin says `table` holds `count` pointers to deformers that live as
            // long as the library (which is never unloaded).
            let raw = unsafe { (*table.add(i)).as_ref() }
                .ok_or_else(|| broken(path, format!("deformer {i} of `{function}` is NULL")))?;
            CDeformer::new(raw, version)
                .map(|d| Arc::new(d) as Arc<dyn Deformer>)
                .map_err(|reason| broken(path, format!("deformer {i} of `{function}`: {reason}")))
        })
        .collect()
}

/// A deformer descriptor that is already in this process — a C plugin linked into the program,
/// or the Python package's deformers (`python/`, through the bridge linked as a library) — as
/// a [`Deformer`], checked and called exactly as a loaded C plugin's are.
///
/// # Safety
/// `raw` keeps to `xface_deformer.h` for the rest of the process: its strings are
/// NUL-terminated and its functions do what the header says with what they are given.
pub unsafe fn in_process_deformer(
    raw: &'static XfaceDeformer,
) -> Result<Arc<dyn Deformer>, String> {
    CDeformer::new(raw, C_ABI_VERSION).map(|d| Arc::new(d) as Arc<dyn Deformer>)
}

/// The environment variable naming the Python bridge library.
pub const PYTHON_BRIDGE_VARIABLE: &str = "XFACE_PYTHON_BRIDGE";

/// The deformers and sources of the Python module at `path`, through the Python bridge library
/// `bridge` (`plugins/python`: a C plugin library that embeds CPython and has more entries).
pub(super) fn open_python(path: &Path, bridge: &Path) -> Result<CPlugin, PluginError> {
    let (library, version) = open_checked(bridge)?.ok_or_else(|| {
        broken(
            path,
            format!(
                "{} is not the Python bridge (no loadable C plugin)",
                bridge.display()
            ),
        )
    })?;
    let not_built = || {
        broken(
            path,
            format!(
                "the Python bridge {} was built without Python: {BUILD_BRIDGE}",
                bridge.display()
            ),
        )
    };
    // SAFETY: the bridge's entries, with the signatures `xface-c-abi` gives them (the sources'
    // entry from version 3 on).
    let (load, load_sources, free_error) = unsafe {
        let load = library.get::<PythonDeformersFn>(PYTHON_DEFORMERS_SYMBOL);
        let free = library.get::<FreeErrorFn>(PYTHON_FREE_ERROR_SYMBOL);
        let sources = library.get::<PythonSourcesFn>(PYTHON_SOURCES_SYMBOL);
        match (load, free) {
            (Ok(load), Ok(free)) => (*load, sources.ok().map(|s| *s), *free),
            _ => return Err(not_built()),
        }
    };
    keep(library);
    let module = path
        .canonicalize()
        .ok()
        .and_then(|p| p.to_str().and_then(|p| CString::new(p).ok()))
        .ok_or_else(|| broken(path, "the module's path is not UTF-8".to_owned()))?;
    let failed = |error: *mut c_char, what: &str| {
        let message = if error.is_null() {
            format!("the Python bridge gave no {what} and no message")
        } else {
            // SAFETY: a NUL-terminated message of the bridge's, freed by it once copied.
            let text = unsafe { CStr::from_ptr(error) }
                .to_string_lossy()
                .into_owned();
            unsafe { free_error(error) };
            text
        };
        broken(path, message)
    };
    let mut count = 0u32;
    let mut error: *mut c_char = std::ptr::null_mut();
    // SAFETY: the bridge's entry, called as declared with a NUL-terminated path.
    let table = unsafe { load(module.as_ptr(), &mut count, &mut error) };
    if table.is_null() {
        return Err(failed(error, "deformers"));
    }
    let deformers = deformers_of(path, table, count, "the Python module", version)?;
    let sources = match load_sources {
        Some(load_sources) => {
            // SAFETY: as for the deformers (the module is loaded once, by the first call).
            let table = unsafe { load_sources(module.as_ptr(), &mut count, &mut error) };
            if table.is_null() {
                return Err(failed(error, "sources"));
            }
            sources_of(path, table, count, "the Python module", version)?
        }
        None => Vec::new(),
    };
    Ok(CPlugin { deformers, sources })
}

/// How to build the bridge, for the messages that need it.
const BUILD_BRIDGE: &str = "build it with `cargo build --release -p xface-python --features python` (it needs Python 3 and its shared library, libpython3)";

/// The bridge library: `XFACE_PYTHON_BRIDGE`, or beside the running program (or one folder up,
/// as for a test binary in `target/debug/deps`).
pub(super) fn python_bridge(module: &Path) -> Result<PathBuf, PluginError> {
    let file = format!(
        "{}xface_python{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    let mut searched = Vec::new();
    if let Some(named) = std::env::var_os(PYTHON_BRIDGE_VARIABLE) {
        let named = PathBuf::from(named);
        if named.is_file() {
            return Ok(named);
        }
        return Err(broken(
            module,
            format!(
                "{PYTHON_BRIDGE_VARIABLE} names {}, which is not a file; {BUILD_BRIDGE}",
                named.display()
            ),
        ));
    }
    if let Some(folder) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_owned))
    {
        for candidate in [folder.join(&file), folder.join("..").join(&file)] {
            if candidate.is_file() {
                return Ok(candidate);
            }
            searched.push(candidate);
        }
    }
    let searched: Vec<String> = searched.iter().map(|p| p.display().to_string()).collect();
    Err(broken(
        module,
        format!(
            "a Python plugin needs the Python bridge {file}, which is not beside xface ({}) and {PYTHON_BRIDGE_VARIABLE} is not set: {BUILD_BRIDGE}, then put it beside xface or name it in {PYTHON_BRIDGE_VARIABLE}",
            searched.join(", ")
        ),
    ))
}

/// A string of the plugin's, or what is wrong with it.
pub(super) fn plugin_str(text: *const c_char, what: &str) -> Result<String, String> {
    if text.is_null() {
        return Err(format!("its {what} is NULL"));
    }
    // SAFETY: a non-NULL string of the plugin's, NUL-terminated as the header requires.
    let text = unsafe { CStr::from_ptr(text) };
    text.to_str()
        .map(str::to_owned)
        .map_err(|_| format!("its {what} is not UTF-8"))
}

/// One deformer of a C plugin.
struct CDeformer {
    raw: &'static XfaceDeformer,
    info: PluginInfo,
    /// The declared params and their defaults, in order.
    defaults: Vec<(CString, f64)>,
}

// SAFETY: the header requires `bind`, `linear_weights` and `apply` to be callable from any
// thread; the descriptor itself is read-only.
unsafe impl Send for CDeformer {}
unsafe impl Sync for CDeformer {}

impl CDeformer {
    fn new(raw: &'static XfaceDeformer, version: u32) -> Result<CDeformer, String> {
        if raw.abi_version != version {
            return Err(format!(
                "it says header version {}, the library {version}",
                raw.abi_version
            ));
        }
        let name = plugin_str(raw.name, "name")?;
        if raw.bind.is_none() || raw.free_bound.is_none() || raw.free_error.is_none() {
            return Err(format!("`{name}` lacks bind, free_bound or free_error"));
        }
        if raw.linear_weights.is_none() && raw.apply.is_none() {
            return Err(format!("`{name}` has neither linear_weights nor apply"));
        }
        let mut info = PluginInfo::new(
            &name,
            &plugin_str(raw.version, "version")?,
            &plugin_str(raw.description, "description")?,
        );
        let defaults = declared_params(&name, raw.params, raw.param_count, &mut info)?;
        Ok(CDeformer {
            raw,
            info,
            defaults,
        })
    }

    /// The declared params with the config's values in place of their defaults.
    fn params(&self, text: Option<&str>) -> Result<Vec<(CString, f64)>, ParamsError> {
        let given = match text {
            Some(text) => numbers(text)?,
            None => Vec::new(),
        };
        param_values(&self.info, &self.defaults, given)
    }
}

/// The params a C plugin's deformer or source `name` declares, added to its `info`: their
/// names and defaults, in order.
pub(super) fn declared_params(
    name: &str,
    params: *const XfaceParamInfo,
    count: u32,
    info: &mut PluginInfo,
) -> Result<Vec<(CString, f64)>, String> {
    if count > MAX_PARAMS {
        return Err(format!(
            "`{name}` declares {count} params (at most {MAX_PARAMS})"
        ));
    }
    if count > 0 && params.is_null() {
        return Err(format!("`{name}` declares {count} params but gives none"));
    }
    let mut defaults = Vec::new();
    for p in 0..count as usize {
        // SAFETY: the plugin declares `count` params at `params` (not NULL, checked).
        let param = unsafe { &*params.add(p) };
        let param_name = plugin_str(param.name, "param's name")?;
        info.params.push(ParamInfo::new(
            &param_name,
            &format_number(param.default_value),
            &plugin_str(param.description, "param's description")?,
        ));
        let c_name = CString::new(param_name).map_err(|e| e.to_string())?;
        defaults.push((c_name, param.default_value));
    }
    Ok(defaults)
}

/// The declared params (`defaults`) with the `given` values in their place; a name the plugin
/// `info` does not declare is refused with the nearest one.
pub(super) fn param_values(
    info: &PluginInfo,
    defaults: &[(CString, f64)],
    given: Vec<(String, f64)>,
) -> Result<Vec<(CString, f64)>, ParamsError> {
    let mut values = defaults.to_vec();
    for (name, value) in given {
        let slot = values
            .iter_mut()
            .find(|(declared, _)| declared.to_bytes() == name.as_bytes());
        match slot {
            Some((_, slot)) => *slot = value,
            None => return Err(unknown_param(info, &name)),
        }
    }
    Ok(values)
}

fn unknown_param(info: &PluginInfo, name: &str) -> ParamsError {
    let declared: Vec<&str> = info.params.iter().map(|p| p.name.as_str()).collect();
    let hint = match nearest(name, &declared) {
        Some(near) => format!(" (did you mean `{near}`?)"),
        None => String::new(),
    };
    let known = if declared.is_empty() {
        "it has none".to_owned()
    } else {
        format!("its params: {}", declared.join(", "))
    };
    ParamsError::param(
        name,
        format!("not a param of `{}`{hint}; {known}", info.name),
    )
}

/// The params as the header passes them: pointers into `values`, which must outlive the call.
pub(super) fn raw_params(values: &[(CString, f64)]) -> Vec<XfaceParam> {
    values
        .iter()
        .map(|(name, value)| XfaceParam {
            name: name.as_ptr(),
            value: *value,
        })
        .collect()
}

/// A message a plugin set, copied and given back to its `free_error`.
pub(super) fn take_error(
    free_error: Option<FreeErrorFn>,
    error: *mut c_char,
    otherwise: &str,
) -> String {
    if error.is_null() {
        return otherwise.to_owned();
    }
    // SAFETY: a message the plugin set, NUL-terminated; it is freed by the plugin's own
    // `free_error` (checked present when the descriptor was read) once copied.
    let message = unsafe { CStr::from_ptr(error) }
        .to_string_lossy()
        .into_owned();
    if let Some(free) = free_error {
        unsafe { free(error) };
    }
    message
}

/// The RON params struct `(name: number, …)` as names and values, by name.
fn numbers(text: &str) -> Result<Vec<(String, f64)>, ParamsError> {
    let (input, numbers) = fields(text)?;
    match input {
        Some(_) => Err(ParamsError::param(
            "input",
            "a deformer reads no input: its params are numbers",
        )),
        None => Ok(numbers),
    }
}

/// A params struct's one string field, `input` (a source's), and its numbers by name.
pub(super) type Fields = (Option<String>, Vec<(String, f64)>);

/// The RON params struct `(input: "file", name: number, …)` as [`Fields`].
pub(super) fn fields(text: &str) -> Result<Fields, ParamsError> {
    let value: ron::Value = ron::from_str(text).map_err(|e| ParamsError {
        param: None,
        message: e.code.to_string(),
        position: Some((e.span.start.line as u32, e.span.start.col as u32)),
    })?;
    let ron::Value::Map(map) = value else {
        return Err(ParamsError {
            param: None,
            message: "expected a struct of numbers, e.g. `(sigma: 0.5)`".to_owned(),
            position: None,
        });
    };
    let mut seen = BTreeMap::new();
    let mut input = None;
    for (key, value) in map.iter() {
        let ron::Value::String(name) = key else {
            return Err(ParamsError {
                param: None,
                message: format!("expected a param name, found {key:?}"),
                position: None,
            });
        };
        match value {
            ron::Value::Number(number) => {
                seen.insert(name.clone(), (*number).into_f64());
            }
            ron::Value::String(file) if name == "input" => input = Some(file.clone()),
            _ => {
                return Err(ParamsError::param(
                    name,
                    format!("expected a number, found {value:?}"),
                ));
            }
        }
    }
    Ok((input, seen.into_iter().collect()))
}

/// A default as RON shows it: `0.4`, `2.0`.
fn format_number(value: f64) -> String {
    if value.fract() == 0.0 && value.is_finite() {
        format!("{value:.1}")
    } else {
        value.to_string()
    }
}

/// The region in the header's layout, with the storage its pointers point into.
struct RegionView {
    _name: CString,
    _point_names: Vec<CString>,
    vertices: Vec<f32>,
    triangles: Vec<u32>,
    points: Vec<XfaceControlPoint>,
    influences: Vec<XfaceInfluence>,
    raw: XfaceRegion,
}

impl RegionView {
    fn new(region: &Region) -> Result<Box<RegionView>, DeformerError> {
        let c_string = |text: &str| {
            CString::new(text).map_err(|_| {
                DeformerError::Failed(format!("the name `{text}` holds a NUL character"))
            })
        };
        let name = c_string(&region.name)?;
        let point_names = region
            .points
            .iter()
            .map(|p| c_string(&p.name))
            .collect::<Result<Vec<_>, _>>()?;
        let count = |n: usize| {
            u32::try_from(n)
                .map_err(|_| DeformerError::Failed(format!("{n} elements are too many for C")))
        };
        let mut view = Box::new(RegionView {
            vertices: region.vertices.iter().flatten().copied().collect(),
            triangles: region.triangles.iter().flatten().copied().collect(),
            points: Vec::new(),
            influences: region
                .influences
                .iter()
                .map(|i| XfaceInfluence {
                    point: i.point,
                    falloff: falloff_code(i.falloff),
                    weight: i.weight,
                    fap: u32::from(i.fap),
                })
                .collect(),
            raw: XfaceRegion {
                name: name.as_ptr(),
                vertices: std::ptr::null(),
                vertex_count: count(region.vertices.len())?,
                triangles: std::ptr::null(),
                triangle_count: count(region.triangles.len())?,
                points: std::ptr::null(),
                point_count: count(region.points.len())?,
                influences: std::ptr::null(),
                influence_count: count(region.influences.len())?,
                boundary: region.boundary.as_ptr(),
                boundary_count: count(region.boundary.len())?,
            },
            _name: name,
            _point_names: Vec::new(),
        });
        for (point, point_name) in region.points.iter().zip(&point_names) {
            view.points.push(XfaceControlPoint {
                name: point_name.as_ptr(),
                position: point.position,
                vertex: point.vertex.map_or(-1, i64::from),
                zone: point.zone.as_ptr(),
                zone_count: count(point.zone.len())?,
            });
        }
        view._point_names = point_names;
        view.raw.vertices = view.vertices.as_ptr();
        view.raw.triangles = view.triangles.as_ptr();
        view.raw.points = view.points.as_ptr();
        view.raw.influences = view.influences.as_ptr();
        Ok(view)
    }
}

fn falloff_code(falloff: Falloff) -> u32 {
    match falloff {
        Falloff::Spherical => XFACE_FALLOFF_SPHERICAL,
        Falloff::AlongX => XFACE_FALLOFF_ALONG_X,
        Falloff::AlongY => XFACE_FALLOFF_ALONG_Y,
        Falloff::AlongZ => XFACE_FALLOFF_ALONG_Z,
        Falloff::Uniform => XFACE_FALLOFF_UNIFORM,
    }
}

impl Deformer for CDeformer {
    fn info(&self) -> PluginInfo {
        self.info.clone()
    }

    fn bind(
        &self,
        region: &Region,
        params: Option<&str>,
    ) -> Result<Box<dyn BoundDeformer>, DeformerError> {
        let params = self.params(params)?;
        let raw_params = raw_params(&params);
        // The region's boundary and zones are borrowed from `region`, which outlives the call.
        let view = RegionView::new(region)?;
        let Some(bind) = self.raw.bind else {
            return Err(DeformerError::Failed("no bind".to_owned()));
        };
        let mut error: *mut c_char = std::ptr::null_mut();
        // SAFETY: the header's `bind`, given a region and params whose storage lives until it
        // returns.
        let state = unsafe {
            bind(
                self.raw,
                &view.raw,
                raw_params.as_ptr(),
                raw_params.len() as u32,
                &mut error,
            )
        };
        if state.is_null() {
            return Err(DeformerError::Region(take_error(
                self.raw.free_error,
                error,
                "bind returned no bound state and no message",
            )));
        }
        let bound = CBound {
            state,
            raw: self.raw,
            vertices: region.vertices.len(),
            influences: region.influences.len(),
        };
        match bound.weights()? {
            // Linear: the weights are ours now; the plugin's state is freed (by `bound`'s drop).
            Some(weights) => Ok(Box::new(xface_plugin_api::LinearDeformer(weights))),
            None => Ok(Box::new(NonlinearC {
                bound,
                apply: self.raw.apply.ok_or_else(|| {
                    DeformerError::Failed(
                        "linear_weights says it is not linear, and there is no apply".to_owned(),
                    )
                })?,
            })),
        }
    }
}

/// A bound state of a C plugin: freed once, when dropped.
struct CBound {
    state: *mut c_void,
    raw: &'static XfaceDeformer,
    vertices: usize,
    influences: usize,
}

impl Drop for CBound {
    fn drop(&mut self) {
        if let Some(free_bound) = self.raw.free_bound {
            // SAFETY: the state `bind` returned, freed once, after the last call on it.
            unsafe { free_bound(self.state) }
        }
    }
}

impl CBound {
    /// The weights of a linear deformer, checked; `None` when it is not linear.
    fn weights(&self) -> Result<Option<SparseWeights>, DeformerError> {
        let Some(linear_weights) = self.raw.linear_weights else {
            return Ok(None);
        };
        let mut raw = XfaceWeights {
            count: 0,
            rows: std::ptr::null(),
            columns: std::ptr::null(),
            values: std::ptr::null(),
        };
        // SAFETY: the header's `linear_weights` on the state `bind` returned.
        match unsafe { linear_weights(self.state, &mut raw) } {
            0 => {}
            1 => return Ok(None),
            status => {
                return Err(DeformerError::Failed(format!(
                    "linear_weights returned {status} (0: linear, 1: not linear)"
                )));
            }
        }
        let (rows, cols) = (self.vertices, self.influences);
        let most = rows as u64 * cols as u64;
        if raw.count > most {
            return Err(DeformerError::Failed(format!(
                "{} weights for {rows} vertices × {cols} influences",
                raw.count
            )));
        }
        if raw.count > 0 && (raw.rows.is_null() || raw.columns.is_null() || raw.values.is_null()) {
            return Err(DeformerError::Failed(format!(
                "{} weights but a NULL array",
                raw.count
            )));
        }
        let slice = |data: *const u32| -> &[u32] {
            if raw.count == 0 {
                return &[];
            }
            // SAFETY: the plugin gives `count` entries in each array (not NULL, checked),
            // valid until its state is freed, which is after this.
            unsafe { std::slice::from_raw_parts(data, raw.count as usize) }
        };
        let (row_of, column_of) = (slice(raw.rows), slice(raw.columns));
        let values: &[f32] = if raw.count == 0 {
            &[]
        } else {
            // SAFETY: as above.
            unsafe { std::slice::from_raw_parts(raw.values, raw.count as usize) }
        };
        entries_to_rows(row_of, column_of, values, rows, cols)
            .map(Some)
            .map_err(DeformerError::Failed)
    }
}

/// A matrix from its entries (row, column, value), each row's entries in column order;
/// entries out of range, not finite, or given twice are refused.
fn entries_to_rows(
    row_of: &[u32],
    column_of: &[u32],
    values: &[f32],
    rows: usize,
    cols: usize,
) -> Result<SparseWeights, String> {
    let mut by_row: Vec<Vec<(u32, f32)>> = vec![Vec::new(); rows];
    for ((&r, &c), &w) in row_of.iter().zip(column_of).zip(values) {
        if r as usize >= rows || c as usize >= cols {
            return Err(format!(
                "a weight at vertex {r}, influence {c}, outside {rows} vertices × {cols} influences"
            ));
        }
        if !w.is_finite() {
            return Err(format!("the weight of vertex {r}, influence {c}, is {w}"));
        }
        by_row[r as usize].push((c, w));
    }
    for (r, row) in by_row.iter_mut().enumerate() {
        row.sort_by_key(|&(c, _)| c);
        if let Some(pair) = row.windows(2).find(|pair| pair[0].0 == pair[1].0) {
            return Err(format!(
                "the weight of vertex {r}, influence {}, is given twice",
                pair[0].0
            ));
        }
    }
    Ok(SparseWeights::from_rows(cols, by_row))
}

/// A C deformer that is not linear: `apply` runs in the plugin every frame.
struct NonlinearC {
    bound: CBound,
    apply: ApplyFn,
}

// SAFETY: the header requires `apply` to be callable from several threads at once on the same
// state, which it must not change.
unsafe impl Send for NonlinearC {}
unsafe impl Sync for NonlinearC {}

impl BoundDeformer for NonlinearC {
    fn apply(
        &self,
        influence_displacements: &[Vec3],
        out: &mut [Vec3],
    ) -> Result<(), DeformerError> {
        let (vertices, influences) = (self.bound.vertices, self.bound.influences);
        check_sizes(influences, vertices, influence_displacements, out)?;
        let controls: Vec<f32> = influence_displacements.iter().flatten().copied().collect();
        let mut flat = vec![0.0f32; vertices * 3];
        let mut error: *mut c_char = std::ptr::null_mut();
        // SAFETY: the header's `apply` on the state `bind` returned, with `controls` and
        // `flat` of the sizes it is told.
        let status = unsafe {
            (self.apply)(
                self.bound.state,
                controls.as_ptr(),
                influences as u32,
                flat.as_mut_ptr(),
                vertices as u32,
                &mut error,
            )
        };
        if status != 0 {
            let message = take_error(
                self.bound.raw.free_error,
                error,
                "apply failed without a message",
            );
            return Err(DeformerError::Failed(message));
        }
        for (slot, moved) in out.iter_mut().zip(flat.chunks_exact(3)) {
            *slot = [moved[0], moved[1], moved[2]];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_become_rows_in_column_order_without_zeros() {
        let weights =
            entries_to_rows(&[1, 0, 1, 1], &[2, 0, 0, 1], &[0.5, 1.0, 0.25, 0.0], 2, 3).unwrap();
        assert_eq!(weights.row(0).collect::<Vec<_>>(), [(0, 1.0)]);
        assert_eq!(weights.row(1).collect::<Vec<_>>(), [(0, 0.25), (2, 0.5)]);
        assert_eq!(weights.validate(2, 3), Ok(()));
        assert_eq!(
            entries_to_rows(&[0], &[3], &[1.0], 2, 3).unwrap_err(),
            "a weight at vertex 0, influence 3, outside 2 vertices × 3 influences"
        );
    }

    #[test]
    fn params_are_numbers_by_name() {
        assert_eq!(
            numbers("(sigma: 0.5, gain: 2)").unwrap(),
            [("gain".to_owned(), 2.0), ("sigma".to_owned(), 0.5)]
        );
        let err = numbers("(sigma: 0.5").unwrap_err();
        assert_eq!(err.param, None);
        assert!(err.position.is_some(), "{err:?}");
        assert_eq!(format_number(2.0), "2.0");
        assert_eq!(format_number(0.4), "0.4");
    }
}
