//! `xface._native`: the Xface-rs host for Python, under the typed wrappers of `xface/`.
//!
//! Everything a frame needs crosses as numpy arrays: FAP values in (frames × 68, NaN where a
//! frame does not set a FAP), vertices out (frames × vertices × 3), filled by the host's batch
//! kernel with the GIL released. Errors are `xface.XfaceError` with the host's located message.

use pyo3::prelude::*;

mod compare;
mod face;
mod files;
mod registry;
mod take;

pyo3::create_exception!(
    _native,
    XfaceError,
    pyo3::exceptions::PyException,
    "An error of the Xface-rs host: a file, config, deformer or input it refused, with its message."
);

/// An [`XfaceError`] of anything the host displays.
pub(crate) fn error(what: impl std::fmt::Display) -> PyErr {
    XfaceError::new_err(what.to_string())
}

#[pymodule]
fn _native(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add("XfaceError", module.py().get_type::<XfaceError>())?;
    module.add("FAP_COUNT", xface_host::plugin_api::FAP_COUNT)?;
    module.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    module.add_class::<face::Face>()?;
    module.add_class::<registry::Registry>()?;
    module.add_function(wrap_pyfunction!(files::read_fap, module)?)?;
    module.add_function(wrap_pyfunction!(files::write_fap, module)?)?;
    module.add_function(wrap_pyfunction!(files::read_fdp, module)?)?;
    module.add_function(wrap_pyfunction!(files::read_phonemes, module)?)?;
    module.add_function(wrap_pyfunction!(files::read_arkit, module)?)?;
    module.add_function(wrap_pyfunction!(compare::compare, module)?)?;
    Ok(())
}
