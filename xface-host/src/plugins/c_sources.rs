//! Animation sources written in C (or in Python, through the bridge) against
//! `plugins/c/xface_deformer.h` version 3, as [`SourceFactory`]s.
//!
//! **Invariant:** what a source says about itself when opened (its FAPs, morph targets and
//! timing) and every value it samples are checked before use: a FAP number outside 3–68 or
//! given twice, a count past the bounds, a NaN or infinite value is refused with the source's
//! name, never passed on.
#![allow(unsafe_code)] // Calls into a C library; each unsafe block says what it relies on.

use std::collections::BTreeSet;
use std::ffi::{CString, c_char};
use std::path::Path;
use std::sync::Arc;

use xface_c_abi::{XfaceSource, XfaceStream, XfaceStreamInfo};
use xface_plugin_api::{
    AnimationSource, FaceState, FapId, ParamsError, PluginInfo, SourceContext, SourceError,
    SourceFactory, SourceTiming,
};

use super::PluginError;
use super::c_abi::{
    MAX_DEFORMERS, broken, declared_params, fields, param_values, plugin_str, raw_params,
    take_error,
};

/// More morph targets than any source sets: a count past it is garbage.
const MAX_MORPH_TARGETS: u32 = 4096;

/// The sources of a table of `count` descriptors that `function` gave, checked.
pub(super) fn sources_of(
    path: &Path,
    table: *const *const XfaceSource,
    count: u32,
    function: &str,
    version: u32,
) -> Result<Vec<Arc<dyn SourceFactory>>, PluginError> {
    if count == 0 {
        return Ok(Vec::new());
    }
    if table.is_null() || count > MAX_DEFORMERS {
        return Err(broken(
            path,
            format!("`{function}` gave a bad list of sources (count {count})"),
        ));
    }
    (0..count as usize)
        .map(|i| {
            // SAFETY: the plugin says `table` holds `count` pointers to sources that live as
            // long as the library (which is never unloaded).
            let raw = unsafe { (*table.add(i)).as_ref() }
                .ok_or_else(|| broken(path, format!("source {i} of `{function}` is NULL")))?;
            CSource::new(raw, version)
                .map(|s| Arc::new(s) as Arc<dyn SourceFactory>)
                .map_err(|reason| broken(path, format!("source {i} of `{function}`: {reason}")))
        })
        .collect()
}

/// One source of a C plugin.
struct CSource {
    raw: &'static XfaceSource,
    info: PluginInfo,
    defaults: Vec<(CString, f64)>,
}

// SAFETY: the header lets `open` run on any thread; the descriptor itself is read-only.
unsafe impl Send for CSource {}
unsafe impl Sync for CSource {}

impl CSource {
    fn new(raw: &'static XfaceSource, version: u32) -> Result<CSource, String> {
        if raw.abi_version != version {
            return Err(format!(
                "it says header version {}, the library {version}",
                raw.abi_version
            ));
        }
        let name = plugin_str(raw.name, "name")?;
        if raw.open.is_none()
            || raw.sample.is_none()
            || raw.free_stream.is_none()
            || raw.free_error.is_none()
        {
            return Err(format!(
                "`{name}` lacks open, sample, free_stream or free_error"
            ));
        }
        let mut info = PluginInfo::new(
            &name,
            &plugin_str(raw.version, "version")?,
            &plugin_str(raw.description, "description")?,
        );
        let defaults = declared_params(&name, raw.params, raw.param_count, &mut info)?;
        Ok(CSource {
            raw,
            info,
            defaults,
        })
    }

    fn fail(&self, error: *mut c_char, otherwise: &str) -> String {
        format!(
            "source `{}`: {}",
            self.info.name,
            take_error(self.raw.free_error, error, otherwise)
        )
    }
}

impl SourceFactory for CSource {
    fn info(&self) -> PluginInfo {
        self.info.clone()
    }

    fn create(
        &self,
        params: Option<&str>,
        _context: &SourceContext,
    ) -> Result<Box<dyn AnimationSource>, SourceError> {
        let (input, given) = match params {
            Some(text) => fields(text)?,
            None => (None, Vec::new()),
        };
        let values = param_values(&self.info, &self.defaults, given)?;
        let input = input
            .map(CString::new)
            .transpose()
            .map_err(|_| ParamsError::param("input", "holds a NUL character"))?;
        let raw_params = raw_params(&values);
        let (Some(open), Some(free_stream)) = (self.raw.open, self.raw.free_stream) else {
            return Err(SourceError::Failed("no open".to_owned()));
        };
        let mut info = XfaceStreamInfo {
            duration: -1.0,
            frame_rate: 0.0,
            faps: std::ptr::null(),
            fap_count: 0,
            morph_targets: std::ptr::null(),
            morph_target_count: 0,
        };
        let mut error: *mut c_char = std::ptr::null_mut();
        // SAFETY: the header's `open`, given an input and params whose storage lives until it
        // returns, and an info slot to fill.
        let stream = unsafe {
            open(
                self.raw,
                input.as_ref().map_or(std::ptr::null(), |i| i.as_ptr()),
                raw_params.as_ptr(),
                raw_params.len() as u32,
                &mut info,
                &mut error,
            )
        };
        if stream.is_null() {
            return Err(SourceError::Input(
                self.fail(error, "open returned no stream and no message"),
            ));
        }
        let opened = Opened {
            stream,
            free_stream,
        };
        let described = describe(&info).map_err(|reason| {
            SourceError::Failed(format!("source `{}`: {reason}", self.info.name))
        })?;
        Ok(Box::new(CStream {
            source: self.info.name.clone(),
            raw: self.raw,
            values: vec![0.0; described.faps.len()],
            weights: vec![0.0; described.morph_targets.len()],
            described,
            opened,
        }))
    }
}

/// A stream `open` returned: closed once, when dropped.
struct Opened {
    stream: *mut XfaceStream,
    free_stream: unsafe extern "C" fn(*mut XfaceStream),
}

impl Drop for Opened {
    fn drop(&mut self) {
        // SAFETY: the stream `open` returned, freed once, after the last call on it.
        unsafe { (self.free_stream)(self.stream) }
    }
}

/// What an opened stream says about itself, checked and copied.
struct Described {
    faps: Vec<FapId>,
    morph_targets: Vec<String>,
    timing: SourceTiming,
}

fn describe(info: &XfaceStreamInfo) -> Result<Described, String> {
    if info.fap_count > 68 || (info.fap_count > 0 && info.faps.is_null()) {
        return Err(format!("open said it sets {} FAPs", info.fap_count));
    }
    if info.morph_target_count > MAX_MORPH_TARGETS
        || (info.morph_target_count > 0 && info.morph_targets.is_null())
    {
        return Err(format!(
            "open said it sets {} morph targets",
            info.morph_target_count
        ));
    }
    let mut faps = Vec::new();
    let mut seen = BTreeSet::new();
    for i in 0..info.fap_count as usize {
        // SAFETY: `fap_count` numbers at `faps` (not NULL, checked), valid while the stream is.
        let number = unsafe { *info.faps.add(i) };
        let fap = FapId::new(number)
            .filter(|f| f.number() >= 3)
            .ok_or_else(|| format!("open said it sets FAP {number}; FAPs are 3 to 68"))?;
        if !seen.insert(number) {
            return Err(format!("open said it sets FAP {number} twice"));
        }
        faps.push(fap);
    }
    let morph_targets = (0..info.morph_target_count as usize)
        // SAFETY: `morph_target_count` strings at `morph_targets` (not NULL, checked).
        .map(|i| plugin_str(unsafe { *info.morph_targets.add(i) }, "morph target's name"))
        .collect::<Result<Vec<_>, _>>()?;
    let duration = info.duration;
    if duration.is_nan() || duration == f64::INFINITY {
        return Err(format!("open gave the duration {duration}"));
    }
    let rate = info.frame_rate;
    if !rate.is_finite() || rate < 0.0 {
        return Err(format!("open gave the frame rate {rate}"));
    }
    Ok(Described {
        faps,
        morph_targets,
        timing: SourceTiming {
            duration: (duration >= 0.0).then_some(duration),
            frame_rate: (rate > 0.0).then_some(rate),
        },
    })
}

/// An opened source of a C plugin.
struct CStream {
    source: String,
    raw: &'static XfaceSource,
    described: Described,
    values: Vec<f32>,
    weights: Vec<f32>,
    opened: Opened,
}

// SAFETY: the header has one thread at a time call `sample` on a stream, which is what `Send`
// without `Sync` allows.
unsafe impl Send for CStream {}

impl AnimationSource for CStream {
    fn timing(&self) -> SourceTiming {
        self.described.timing
    }

    fn sample(&mut self, time: f64, state: &mut FaceState) -> Result<(), SourceError> {
        let Some(sample) = self.raw.sample else {
            return Err(SourceError::Failed("no sample".to_owned()));
        };
        let mut error: *mut c_char = std::ptr::null_mut();
        // SAFETY: the stream `open` returned, with buffers of the sizes it said.
        let status = unsafe {
            sample(
                self.opened.stream,
                time,
                self.values.as_mut_ptr(),
                self.weights.as_mut_ptr(),
                &mut error,
            )
        };
        if status != 0 {
            let message = take_error(
                self.raw.free_error,
                error,
                "sample failed without a message",
            );
            return Err(SourceError::Failed(format!(
                "source `{}` at {time:.3} s: {message}",
                self.source
            )));
        }
        let bad = |what: String, value: f32| {
            SourceError::Failed(format!(
                "source `{}` at {time:.3} s gave {what} = {value}",
                self.source
            ))
        };
        for (fap, &value) in self.described.faps.iter().zip(&self.values) {
            if !value.is_finite() {
                return Err(bad(format!("FAP {}", fap.number()), value));
            }
        }
        for (name, &weight) in self.described.morph_targets.iter().zip(&self.weights) {
            if !weight.is_finite() {
                return Err(bad(format!("the weight of `{name}`"), weight));
            }
        }
        for (fap, &value) in self.described.faps.iter().zip(&self.values) {
            state.faps.set(*fap, value);
        }
        for (name, &weight) in self.described.morph_targets.iter().zip(&self.weights) {
            state.set_weight(name, weight);
        }
        Ok(())
    }

    fn notices(&mut self) -> Vec<String> {
        let Some(notices) = self.raw.notices else {
            return Vec::new();
        };
        // SAFETY: the stream `open` returned; the text is the plugin's, NULL or NUL-terminated.
        let text = unsafe { notices(self.opened.stream) };
        if text.is_null() {
            return Vec::new();
        }
        take_error(self.raw.free_error, text, "")
            .lines()
            .map(|line| format!("source `{}`: {line}", self.source))
            .collect()
    }
}
