//! The bridge with Python: CPython embedded with PyO3, the module's deformers as
//! `XfaceDeformer`s, and every call of the host passed on to `bridge.py`, which does the numpy
//! side (the region as arrays in, the weights as entries out, and the checks of both).

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::{Mutex, OnceLock};

use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyModule};
use xface_c_abi::{
    XFACE_C_ABI_VERSION, XfaceDeformer, XfaceParam, XfaceParamInfo, XfaceRegion, XfaceSource,
    XfaceStreamInfo, XfaceWeights,
};

/// The Python side, `bridge.py`, NUL-terminated for `PyModule::from_code`.
const HELPER_SOURCE: &str = concat!(include_str!("bridge.py"), "\0");

/// `bridge.py` as a module, made once.
static HELPER: OnceLock<Py<PyModule>> = OnceLock::new();

/// Whether Python started, or why it did not.
static STARTED: Mutex<Option<Result<(), String>>> = Mutex::new(None);

/// Starts CPython once. The libpython this bridge links is first made global: numpy's extension
/// modules look for Python's symbols in the process, not in the library that loaded them.
fn start_python() -> Result<(), String> {
    let mut started = STARTED
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    started
        .get_or_insert_with(|| {
            promote_libpython()?;
            Python::initialize();
            Ok(())
        })
        .clone()
}

fn promote_libpython() -> Result<(), String> {
    let Some(path) = option_env!("XFACE_LIBPYTHON") else {
        return Ok(()); // linked statically: its symbols are the bridge's own
    };
    #[cfg(unix)]
    {
        use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_NOW};
        // SAFETY: libpython is already loaded (the bridge links it); this only widens its scope.
        let library = unsafe { Library::open(Some(path), RTLD_NOW | RTLD_GLOBAL) }
            .map_err(|e| format!("cannot make {path} global: {e}"))?;
        std::mem::forget(library);
    }
    Ok(())
}

fn helper(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    if let Some(module) = HELPER.get() {
        return Ok(module.bind(py).clone());
    }
    let source = CStr::from_bytes_with_nul(HELPER_SOURCE.as_bytes())
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    let module = PyModule::from_code(py, source, c"<xface python bridge>", c"xface_bridge")?;
    // Under the GIL: no other thread made it in between.
    let _ = HELPER.set(module.clone().unbind());
    Ok(module)
}

/// An exception as the host shows it (`bridge.py`'s `describe_error`).
fn describe(py: Python<'_>, error: PyErr) -> String {
    let described = helper(py).and_then(|h| {
        h.call_method1("describe_error", (error.value(py), error.traceback(py)))?
            .extract::<String>()
    });
    described.unwrap_or_else(|_| error.to_string())
}

/// Runs `work`, a panic included, as a result: nothing unwinds into the host's C call.
fn guarded<T>(work: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(work)).unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        Err(format!("the Python bridge panicked: {what}"))
    })
}

/// A message for the host, freed by [`free_message`].
fn message(text: String) -> *mut c_char {
    CString::new(text.replace('\0', "\\0"))
        .map(CString::into_raw)
        .unwrap_or(std::ptr::null_mut())
}

/// Frees a message of [`message`].
///
/// # Safety
/// `text` is NULL or came from [`message`], and is freed once.
pub(crate) unsafe extern "C" fn free_message(text: *mut c_char) {
    if !text.is_null() {
        // SAFETY: as the caller promises.
        drop(unsafe { CString::from_raw(text) });
    }
}

/// # Safety
/// `error` is NULL or a writable slot.
unsafe fn set_error(error: *mut *mut c_char, text: String) {
    if !error.is_null() {
        // SAFETY: as the caller promises.
        unsafe { *error = message(text) };
    }
}

/// A Python deformer: its descriptor for the host (first, so the host's pointer is ours) and
/// its object. Made once per deformer and never freed (the host keeps descriptors for good).
#[repr(C)]
struct PyDeformer {
    raw: XfaceDeformer,
    object: Py<PyAny>,
    name: String,
    _strings: Vec<CString>,
    _params: Vec<XfaceParamInfo>,
}

/// The module's deformers, for `xface_python_deformers`.
///
/// # Safety
/// `path` is NUL-terminated; `count` and `error` are writable.
pub(crate) unsafe fn deformers(
    path: *const c_char,
    count: *mut u32,
    error: *mut *mut c_char,
) -> *const *const XfaceDeformer {
    // SAFETY: as the caller promises.
    unsafe { table_of(path, count, error, load) }
}

/// The module's sources, for `xface_python_sources`.
///
/// # Safety
/// As [`deformers`].
pub(crate) unsafe fn sources(
    path: *const c_char,
    count: *mut u32,
    error: *mut *mut c_char,
) -> *const *const XfaceSource {
    // SAFETY: as the caller promises.
    unsafe { table_of(path, count, error, load_sources) }
}

/// The descriptors `load` makes of the module at `path`, as a table for the host.
///
/// # Safety
/// As [`deformers`].
unsafe fn table_of<T>(
    path: *const c_char,
    count: *mut u32,
    error: *mut *mut c_char,
    load: fn(Python<'_>, &str) -> PyResult<Vec<*const T>>,
) -> *const *const T {
    let loaded = guarded(|| {
        if path.is_null() || count.is_null() {
            return Err("no path or no count".to_owned());
        }
        // SAFETY: a NUL-terminated path, as the caller promises.
        let path = unsafe { CStr::from_ptr(path) }
            .to_str()
            .map_err(|_| "the module's path is not UTF-8".to_owned())?;
        start_python()?;
        Python::attach(|py| load(py, path).map_err(|e| describe(py, e)))
    });
    match loaded {
        Ok(table) => {
            // SAFETY: checked not NULL above.
            unsafe { *count = table.len() as u32 };
            Box::leak(table.into_boxed_slice()).as_ptr()
        }
        Err(text) => {
            // SAFETY: as the caller promises.
            unsafe { set_error(error, text) };
            std::ptr::null()
        }
    }
}

type Described = (
    Py<PyAny>,
    String,
    String,
    String,
    Vec<(String, f64, String)>,
);

fn load(py: Python<'_>, path: &str) -> PyResult<Vec<*const XfaceDeformer>> {
    descriptors(&helper(py)?.call_method1("load", (path,))?)
}

fn load_sources(py: Python<'_>, path: &str) -> PyResult<Vec<*const XfaceSource>> {
    let mut table = Vec::new();
    for item in helper(py)?
        .call_method1("load_sources", (path,))?
        .try_iter()?
    {
        let (object, name, version, description, params): Described = item?.extract()?;
        table.push(source_descriptor(
            object,
            name,
            version,
            description,
            params,
        )?);
    }
    Ok(table)
}

/// A descriptor for each of `bridge.py`'s described deformers.
fn descriptors(described: &Bound<'_, PyAny>) -> PyResult<Vec<*const XfaceDeformer>> {
    let mut table = Vec::new();
    for item in described.try_iter()? {
        let (object, name, version, description, params): Described = item?.extract()?;
        table.push(descriptor(object, name, version, description, params)?);
    }
    Ok(table)
}

/// The deformers of the Python module at `path`, for a program that already runs Python and
/// holds the GIL (the `xface` Python package): what `xface_python_deformers` gives the host,
/// as descriptors that live for the rest of the process.
pub fn module_deformers(py: Python<'_>, path: &str) -> Result<Vec<&'static XfaceDeformer>, String> {
    guarded(|| load(py, path).map_err(|e| describe(py, e))).map(leaked)
}

/// Python deformer objects (or classes, instantiated) given directly, checked as a module's
/// `DEFORMERS` are: the same descriptors as [`module_deformers`].
pub fn object_deformers(
    py: Python<'_>,
    objects: &Bound<'_, PyAny>,
) -> Result<Vec<&'static XfaceDeformer>, String> {
    guarded(|| {
        helper(py)
            .and_then(|h| descriptors(&h.call_method1("describe_all", (objects,))?))
            .map_err(|e| describe(py, e))
    })
    .map(leaked)
}

/// Descriptors made by [`descriptor`], which leaks them: they live as long as the process.
fn leaked(table: Vec<*const XfaceDeformer>) -> Vec<&'static XfaceDeformer> {
    // SAFETY: every pointer is a leaked `PyDeformer`'s first field, never freed.
    table.into_iter().map(|raw| unsafe { &*raw }).collect()
}

fn c_string(text: &str) -> PyResult<CString> {
    CString::new(text).map_err(|_| {
        pyo3::exceptions::PyValueError::new_err(format!("`{text}` holds a NUL character"))
    })
}

/// A described deformer's or source's strings (name, version, description first, then the
/// params') and its params, pointing into them.
fn described_strings(
    name: &str,
    version: &str,
    description: &str,
    params: &[(String, f64, String)],
) -> PyResult<(Vec<CString>, Vec<XfaceParamInfo>)> {
    let mut strings = vec![c_string(name)?, c_string(version)?, c_string(description)?];
    let mut infos = Vec::new();
    for (param, default_value, text) in params {
        let (param, text) = (c_string(param)?, c_string(text)?);
        infos.push(XfaceParamInfo {
            name: param.as_ptr(),
            default_value: *default_value,
            description: text.as_ptr(),
        });
        strings.extend([param, text]);
    }
    Ok((strings, infos))
}

fn descriptor(
    object: Py<PyAny>,
    name: String,
    version: String,
    description: String,
    params: Vec<(String, f64, String)>,
) -> PyResult<*const XfaceDeformer> {
    let (strings, infos) = described_strings(&name, &version, &description, &params)?;
    let deformer = Box::leak(Box::new(PyDeformer {
        raw: XfaceDeformer {
            abi_version: XFACE_C_ABI_VERSION,
            name: strings[0].as_ptr(),
            version: strings[1].as_ptr(),
            description: strings[2].as_ptr(),
            params: infos.as_ptr(),
            param_count: infos.len() as u32,
            user_data: std::ptr::null_mut(),
            bind: Some(bind),
            linear_weights: Some(linear_weights),
            apply: Some(apply),
            free_bound: Some(free_bound),
            free_error: Some(free_message),
        },
        object,
        name,
        _strings: strings,
        _params: infos,
    }));
    deformer.raw.user_data = (deformer as *mut PyDeformer).cast();
    Ok(&deformer.raw)
}

/// What `bind` made: the weights of a linear deformer, or the object whose `apply` runs.
enum BoundState {
    Linear {
        rows: Vec<u32>,
        columns: Vec<u32>,
        values: Vec<f32>,
    },
    Nonlinear {
        object: Py<PyAny>,
        name: String,
    },
}

/// `count` items at `data` as a slice (empty when NULL or none).
///
/// # Safety
/// When not NULL, `data` holds `count` items valid for `'a`.
unsafe fn items<'a, T>(data: *const T, count: u32) -> &'a [T] {
    if data.is_null() || count == 0 {
        return &[];
    }
    // SAFETY: as the caller promises.
    unsafe { std::slice::from_raw_parts(data, count as usize) }
}

unsafe extern "C" fn bind(
    deformer: *const XfaceDeformer,
    region: *const XfaceRegion,
    params: *const XfaceParam,
    param_count: u32,
    error: *mut *mut c_char,
) -> *mut c_void {
    let bound = guarded(|| {
        // SAFETY: the host passes the descriptor this bridge made (user_data is its
        // PyDeformer) and a region and params valid during the call.
        let (this, region, params) = unsafe {
            let this = &*((*deformer).user_data as *const PyDeformer);
            (this, &*region, items(params, param_count))
        };
        Python::attach(|py| bind_in_python(py, this, region, params).map_err(|e| describe(py, e)))
    });
    match bound {
        Ok(state) => Box::into_raw(Box::new(state)).cast(),
        Err(text) => {
            // SAFETY: the host's error slot.
            unsafe { set_error(error, text) };
            std::ptr::null_mut()
        }
    }
}

fn bind_in_python(
    py: Python<'_>,
    this: &PyDeformer,
    region: &XfaceRegion,
    params: &[XfaceParam],
) -> PyResult<BoundState> {
    let helper = helper(py)?;
    let region = region_in_python(py, &helper, region)?;
    let values = params_dict(py, params)?;
    let result = helper.call_method1("bind", (this.object.bind(py), &this.name, region, values))?;
    let kind: String = result.get_item(0)?.extract()?;
    if kind == "apply" {
        return Ok(BoundState::Nonlinear {
            object: result.get_item(1)?.unbind(),
            name: this.name.clone(),
        });
    }
    let part = |i: usize| -> PyResult<Vec<u8>> {
        Ok(result
            .get_item(i)?
            .cast_into::<PyBytes>()?
            .as_bytes()
            .to_vec())
    };
    Ok(BoundState::Linear {
        rows: bytemuck::allocation::pod_collect_to_vec(&part(1)?),
        columns: bytemuck::allocation::pod_collect_to_vec(&part(2)?),
        values: bytemuck::allocation::pod_collect_to_vec(&part(3)?),
    })
}

/// The host's params as a dict of numbers by name.
fn params_dict<'py>(py: Python<'py>, params: &[XfaceParam]) -> PyResult<Bound<'py, PyDict>> {
    let values = PyDict::new(py);
    for param in params {
        // SAFETY: the host's param names are NUL-terminated, valid during the call.
        let name = unsafe { CStr::from_ptr(param.name) }.to_string_lossy();
        values.set_item(name.as_ref(), param.value)?;
    }
    Ok(values)
}

/// The region as `bridge.py`'s `Region`.
fn region_in_python<'py>(
    py: Python<'py>,
    helper: &Bound<'py, PyModule>,
    region: &XfaceRegion,
) -> PyResult<Bound<'py, PyAny>> {
    // SAFETY: the host's region and everything it points to are valid during `bind`, with the
    // counts it gives (xface_deformer.h).
    unsafe {
        let name = CStr::from_ptr(region.name).to_string_lossy().into_owned();
        let vertices = items(region.vertices, region.vertex_count.saturating_mul(3));
        let triangles = items(region.triangles, region.triangle_count.saturating_mul(3));
        let boundary = items(region.boundary, region.boundary_count);
        let points: Vec<_> = items(region.points, region.point_count)
            .iter()
            .map(|p| {
                let [x, y, z] = p.position;
                let zone = PyBytes::new(py, bytemuck::cast_slice(items(p.zone, p.zone_count)));
                let point_name = CStr::from_ptr(p.name).to_string_lossy().into_owned();
                (point_name, x, y, z, p.vertex, zone)
            })
            .collect();
        let influences: Vec<_> = items(region.influences, region.influence_count)
            .iter()
            .map(|i| (i.point, i.falloff, i.weight, i.fap))
            .collect();
        helper.call_method1(
            "region",
            (
                name,
                PyBytes::new(py, bytemuck::cast_slice(vertices)),
                PyBytes::new(py, bytemuck::cast_slice(triangles)),
                PyBytes::new(py, bytemuck::cast_slice(boundary)),
                points,
                influences,
            ),
        )
    }
}

unsafe extern "C" fn linear_weights(bound: *const c_void, weights: *mut XfaceWeights) -> c_int {
    // SAFETY: the host passes a state `bind` returned, and its weights slot.
    let (state, weights) = unsafe { (&*bound.cast::<BoundState>(), &mut *weights) };
    match state {
        BoundState::Linear {
            rows,
            columns,
            values,
        } => {
            *weights = XfaceWeights {
                count: values.len().min(rows.len()).min(columns.len()) as u64,
                rows: rows.as_ptr(),
                columns: columns.as_ptr(),
                values: values.as_ptr(),
            };
            0
        }
        BoundState::Nonlinear { .. } => 1,
    }
}

unsafe extern "C" fn apply(
    bound: *const c_void,
    controls: *const f32,
    control_count: u32,
    out: *mut f32,
    vertex_count: u32,
    error: *mut *mut c_char,
) -> c_int {
    let moved = guarded(|| {
        // SAFETY: a state `bind` returned; 3 floats per control and per vertex (the header).
        let (state, controls) = unsafe {
            (
                &*bound.cast::<BoundState>(),
                items(controls, control_count.saturating_mul(3)),
            )
        };
        let BoundState::Nonlinear { object, name } = state else {
            return Err("apply called on a linear deformer".to_owned());
        };
        Python::attach(|py| {
            let moved = helper(py)
                .and_then(|h| {
                    h.call_method1(
                        "apply",
                        (
                            object.bind(py),
                            name,
                            PyBytes::new(py, bytemuck::cast_slice(controls)),
                            vertex_count,
                        ),
                    )
                })
                .and_then(|r| Ok(r.cast_into::<PyBytes>()?.as_bytes().to_vec()))
                .map_err(|e| describe(py, e))?;
            Ok(bytemuck::allocation::pod_collect_to_vec::<u8, f32>(&moved))
        })
    });
    match moved {
        Ok(moved) if moved.len() == vertex_count as usize * 3 => {
            // SAFETY: the host's `out` holds 3 floats per vertex.
            unsafe { std::ptr::copy_nonoverlapping(moved.as_ptr(), out, moved.len()) };
            0
        }
        Ok(moved) => {
            let text = format!(
                "apply gave {} numbers for {vertex_count} vertices",
                moved.len()
            );
            // SAFETY: the host's error slot.
            unsafe { set_error(error, text) };
            1
        }
        Err(text) => {
            // SAFETY: the host's error slot.
            unsafe { set_error(error, text) };
            1
        }
    }
}

unsafe extern "C" fn free_bound(bound: *mut c_void) {
    // SAFETY: a state `bind` returned, freed once (the header).
    let state = unsafe { Box::from_raw(bound.cast::<BoundState>()) };
    if matches!(*state, BoundState::Nonlinear { .. }) {
        Python::attach(|_| drop(state));
    }
}

/// A Python source: its descriptor for the host (first, so the host's pointer is ours) and its
/// object, leaked like a [`PyDeformer`].
#[repr(C)]
struct PySource {
    raw: XfaceSource,
    object: Py<PyAny>,
    name: String,
    _strings: Vec<CString>,
    _params: Vec<XfaceParamInfo>,
}

fn source_descriptor(
    object: Py<PyAny>,
    name: String,
    version: String,
    description: String,
    params: Vec<(String, f64, String)>,
) -> PyResult<*const XfaceSource> {
    let (strings, infos) = described_strings(&name, &version, &description, &params)?;
    let source = Box::leak(Box::new(PySource {
        raw: XfaceSource {
            abi_version: XFACE_C_ABI_VERSION,
            name: strings[0].as_ptr(),
            version: strings[1].as_ptr(),
            description: strings[2].as_ptr(),
            params: infos.as_ptr(),
            param_count: infos.len() as u32,
            user_data: std::ptr::null_mut(),
            open: Some(open_stream),
            sample: Some(sample_stream),
            notices: Some(stream_notices),
            free_stream: Some(free_stream),
            free_error: Some(free_message),
        },
        object,
        name,
        _strings: strings,
        _params: infos,
    }));
    source.raw.user_data = (source as *mut PySource).cast();
    Ok(&source.raw)
}

/// An opened Python source: the stream object and the storage `XfaceStreamInfo` points into.
struct PyStream {
    object: Py<PyAny>,
    name: String,
    faps: Vec<u32>,
    _targets: Vec<CString>,
    target_names: Vec<*const c_char>,
}

unsafe extern "C" fn open_stream(
    source: *const XfaceSource,
    input: *const c_char,
    params: *const XfaceParam,
    param_count: u32,
    info: *mut XfaceStreamInfo,
    error: *mut *mut c_char,
) -> *mut c_void {
    let opened = guarded(|| {
        // SAFETY: the host passes the descriptor this bridge made (user_data is its PySource),
        // an input that is NULL or NUL-terminated, and params valid during the call.
        let (this, input, params) = unsafe {
            let this = &*((*source).user_data as *const PySource);
            let input = (!input.is_null()).then(|| CStr::from_ptr(input).to_string_lossy());
            (this, input, items(params, param_count))
        };
        Python::attach(|py| {
            open_in_python(py, this, input.as_deref(), params).map_err(|e| describe(py, e))
        })
    });
    match opened {
        Ok((stream, duration, frame_rate)) => {
            let stream = Box::new(stream);
            // SAFETY: the host's info slot; the pointers are into the boxed stream, which lives
            // until `free_stream`.
            unsafe {
                *info = XfaceStreamInfo {
                    duration,
                    frame_rate,
                    faps: stream.faps.as_ptr(),
                    fap_count: stream.faps.len() as u32,
                    morph_targets: stream.target_names.as_ptr(),
                    morph_target_count: stream.target_names.len() as u32,
                };
            }
            Box::into_raw(stream).cast()
        }
        Err(text) => {
            // SAFETY: the host's error slot.
            unsafe { set_error(error, text) };
            std::ptr::null_mut()
        }
    }
}

fn open_in_python(
    py: Python<'_>,
    this: &PySource,
    input: Option<&str>,
    params: &[XfaceParam],
) -> PyResult<(PyStream, f64, f64)> {
    let values = params_dict(py, params)?;
    let opened = helper(py)?.call_method1(
        "open_source",
        (this.object.bind(py), &this.name, input, values),
    )?;
    let (object, duration, frame_rate, faps, targets): (Py<PyAny>, f64, f64, Vec<u8>, Vec<String>) =
        opened.extract()?;
    let targets = targets
        .iter()
        .map(|t| c_string(t))
        .collect::<PyResult<Vec<_>>>()?;
    let stream = PyStream {
        object,
        name: this.name.clone(),
        faps: bytemuck::allocation::pod_collect_to_vec(&faps),
        target_names: targets.iter().map(|t| t.as_ptr()).collect(),
        _targets: targets,
    };
    Ok((stream, duration, frame_rate))
}

unsafe extern "C" fn sample_stream(
    stream: *mut c_void,
    time: f64,
    faps: *mut f32,
    weights: *mut f32,
    error: *mut *mut c_char,
) -> c_int {
    // SAFETY: a stream `open_stream` returned.
    let stream = unsafe { &*stream.cast::<PyStream>() };
    let (fap_count, target_count) = (stream.faps.len(), stream.target_names.len());
    let sampled = guarded(|| {
        Python::attach(|py| {
            let helper = helper(py).map_err(|e| describe(py, e))?;
            let (values, sampled_weights): (Vec<u8>, Vec<u8>) = helper
                .call_method1(
                    "sample",
                    (
                        stream.object.bind(py),
                        &stream.name,
                        time,
                        fap_count,
                        target_count,
                    ),
                )
                .and_then(|r| r.extract())
                .map_err(|e| describe(py, e))?;
            Ok((
                bytemuck::allocation::pod_collect_to_vec::<u8, f32>(&values),
                bytemuck::allocation::pod_collect_to_vec::<u8, f32>(&sampled_weights),
            ))
        })
    });
    match sampled {
        Ok((values, sampled_weights))
            if values.len() == fap_count && sampled_weights.len() == target_count =>
        {
            // SAFETY: the host's buffers hold the counts `open_stream` gave.
            unsafe {
                std::ptr::copy_nonoverlapping(values.as_ptr(), faps, fap_count);
                std::ptr::copy_nonoverlapping(sampled_weights.as_ptr(), weights, target_count);
            }
            0
        }
        Ok(_) => {
            // SAFETY: the host's error slot.
            unsafe { set_error(error, "sample gave the wrong number of values".to_owned()) };
            1
        }
        Err(text) => {
            // SAFETY: the host's error slot.
            unsafe { set_error(error, text) };
            1
        }
    }
}

unsafe extern "C" fn stream_notices(stream: *mut c_void) -> *mut c_char {
    // SAFETY: a stream `open_stream` returned.
    let stream = unsafe { &*stream.cast::<PyStream>() };
    let notices = guarded(|| {
        Python::attach(|py| {
            helper(py)
                .and_then(|h| h.call_method1("notices", (stream.object.bind(py),)))
                .and_then(|r| r.extract::<String>())
                .map_err(|e| describe(py, e))
        })
    });
    match notices {
        Ok(text) if text.is_empty() => std::ptr::null_mut(),
        Ok(text) => message(text),
        Err(text) => message(format!("its notices could not be read: {text}")),
    }
}

unsafe extern "C" fn free_stream(stream: *mut c_void) {
    // SAFETY: a stream `open_stream` returned, freed once (the header); its object is dropped
    // with the GIL held, and its `close` (when it has one) called first.
    let stream = unsafe { Box::from_raw(stream.cast::<PyStream>()) };
    Python::attach(|py| {
        let object = stream.object.bind(py);
        if object.hasattr("close").unwrap_or(false) {
            let _ = object.call_method0("close");
        }
        drop(stream);
    });
}
