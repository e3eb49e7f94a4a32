//! `Registry`: the deformers a face can be loaded with, by name — the built-ins, plugin
//! libraries (Rust and C), `.py` modules and Python deformer objects.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use pyo3::prelude::*;
use pyo3::types::{PyList, PyType};
use xface_host::plugin_api::Deformer;
use xface_host::plugins::{Origin, in_process_deformer};
use xface_python::{module_deformers, object_deformers};

use crate::error;

/// The deformers and sources faces of this registry are loaded with.
#[pyclass(module = "xface._native", frozen)]
pub(crate) struct Registry {
    registry: Mutex<xface_host::prelude::Registry>,
}

impl Registry {
    /// The registry as it is now, for a face to keep.
    pub(crate) fn snapshot(&self) -> xface_host::prelude::Registry {
        self.lock().clone()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, xface_host::prelude::Registry> {
        self.registry.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Registers every deformer or none (a name taken, a descriptor refused).
    fn register_all(&self, deformers: Vec<(Arc<dyn Deformer>, Origin)>) -> PyResult<Vec<String>> {
        let mut registry = self.lock();
        let mut grown = registry.clone();
        let mut names = Vec::new();
        for (deformer, origin) in deformers {
            names.push(deformer.info().name);
            grown.register_deformer(deformer, origin).map_err(error)?;
        }
        *registry = grown;
        Ok(names)
    }
}

/// Descriptors of the Python bridge as deformers of the host.
fn in_process(
    descriptors: Vec<&'static xface_c_abi::XfaceDeformer>,
    origin: impl Fn(&str) -> Origin,
) -> PyResult<Vec<(Arc<dyn Deformer>, Origin)>> {
    descriptors
        .into_iter()
        .map(|raw| {
            // SAFETY: the bridge made these descriptors for this process and never frees them.
            #[allow(unsafe_code)]
            let deformer = unsafe { in_process_deformer(raw) }.map_err(error)?;
            let origin = origin(&deformer.info().name);
            Ok((deformer, origin))
        })
        .collect()
}

#[pymethods]
impl Registry {
    /// The built-in deformers (`raised-cosine`, `rbf`, `ffd`) and sources.
    #[new]
    fn new() -> Registry {
        Registry {
            registry: Mutex::new(xface_host::prelude::Registry::with_builtins()),
        }
    }

    /// Every deformer: `(name, version, description, origin)`.
    #[getter]
    fn deformers(&self) -> Vec<(String, String, String, String)> {
        self.lock()
            .deformers()
            .iter()
            .map(|entry| {
                let info = &entry.info;
                let origin = entry.origin.to_string();
                (
                    info.name.clone(),
                    info.version.clone(),
                    info.description.clone(),
                    origin,
                )
            })
            .collect()
    }

    /// Loads a plugin — a Rust or C library, or a `.py` module (run in this interpreter) —
    /// and registers its deformers, all or none; returns their names.
    fn load(&self, py: Python<'_>, path: PathBuf) -> PyResult<Vec<String>> {
        if path.extension().is_some_and(|e| e == "py") {
            let text = path.to_string_lossy().into_owned();
            if !path.exists() {
                return Err(error(format!("{text}: no such plugin")));
            }
            let deformers = module_deformers(py, &text).map_err(error)?;
            let origin = Origin::Library(path.clone());
            return self.register_all(in_process(deformers, |_| origin.clone())?);
        }
        self.lock().load_library(&path).map_err(error)
    }

    /// Registers a Python deformer object (or class, made with no arguments), or a list of
    /// them, given directly and checked as a `.py` module's `DEFORMERS` are; returns their
    /// names.
    fn add(&self, py: Python<'_>, objects: Bound<'_, PyAny>) -> PyResult<Vec<String>> {
        let one = objects.is_instance_of::<PyType>() || objects.hasattr("bind")?;
        let objects = if one {
            PyList::new(py, [objects])?.into_any()
        } else {
            objects
        };
        let deformers = object_deformers(py, &objects).map_err(error)?;
        self.register_all(in_process(deformers, |name| {
            Origin::Program(format!("Python object `{name}`"))
        })?)
    }
}
