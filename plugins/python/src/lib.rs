//! The Python bridge: deformers written in Python, as plugins of the Xface-rs host.
//!
//! The bridge is a C plugin library (`xface_deformer.h`, through `xface-c-abi`) with more
//! entries, `xface_python_deformers(path)` and `xface_python_sources(path)`: the host loads it
//! when it meets a `.py` plugin and asks it for that module's deformers and animation sources. With the `python` feature it embeds CPython (PyO3);
//! without it, it builds anywhere and says it was built without Python. The host itself never
//! links Python.
//!
//! A linear Python deformer computes its weights once, at bind time; the host then does the
//! per-frame product in its own fused kernel, so it costs per frame what a Rust one does. A
//! deformer that is not linear runs its `apply` in Python every frame.
//!
//! A program that already runs Python (the `xface` package, `python/`) links the bridge as a
//! Rust library instead and gets the same descriptors, checked by the same code, from
//! `module_deformers` and `object_deformers` (with `python`).
#![allow(unsafe_code)] // The C interface: extern functions and the pointers they are given.

use xface_c_abi::{XFACE_C_ABI_VERSION, XfaceDeformer};

#[cfg(feature = "python")]
mod bridge;
#[cfg(feature = "python")]
pub use bridge::{module_deformers, object_deformers};

/// The header version this bridge implements, read by the host before any call.
#[unsafe(no_mangle)]
pub static xface_c_abi_version: u32 = XFACE_C_ABI_VERSION;

/// The bridge's own deformers: none (they come from the Python modules it loads).
///
/// # Safety
/// `count` is NULL or points to a `uint32_t`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn xface_deformers(count: *mut u32) -> *const *const XfaceDeformer {
    if !count.is_null() {
        // SAFETY: the caller's count, not NULL.
        unsafe { *count = 0 };
    }
    std::ptr::NonNull::dangling().as_ptr()
}

/// The deformers of the Python module at `path`, or NULL with `*error` set.
///
/// # Safety
/// `path` is a NUL-terminated string, `count` and `error` point to writable slots.
#[cfg(feature = "python")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn xface_python_deformers(
    path: *const std::ffi::c_char,
    count: *mut u32,
    error: *mut *mut std::ffi::c_char,
) -> *const *const XfaceDeformer {
    // SAFETY: as the caller promises.
    unsafe { bridge::deformers(path, count, error) }
}

/// The animation sources of the Python module at `path` (its `SOURCES`, or its class
/// `Source`), or NULL with `*error` set.
///
/// # Safety
/// As [`xface_python_deformers`].
#[cfg(feature = "python")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn xface_python_sources(
    path: *const std::ffi::c_char,
    count: *mut u32,
    error: *mut *mut std::ffi::c_char,
) -> *const *const xface_c_abi::XfaceSource {
    // SAFETY: as the caller promises.
    unsafe { bridge::sources(path, count, error) }
}

/// Frees an error of `xface_python_deformers` or `xface_python_sources`.
///
/// # Safety
/// `error` is NULL or a message the bridge set.
#[cfg(feature = "python")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn xface_python_free_error(error: *mut std::ffi::c_char) {
    // SAFETY: as the caller promises.
    unsafe { bridge::free_message(error) }
}
