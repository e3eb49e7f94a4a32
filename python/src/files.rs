//! The files the host reads and writes, as arrays with their timing: FAP files, `.fdp`
//! files, phoneme timings and ARKit blendshape takes.

use std::path::PathBuf;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use xface_host::animation::arkit::ArkitSource;
use xface_host::animation::speech::{FormatChoice, read_phoneme_file};
use xface_host::formats::fap::{FapHeader, FapRecord, FapSequence, FapWriter};
use xface_host::formats::fdp::read_fdp_file;
use xface_host::formats::phonemes::PhonemeFormat;
use xface_host::plugin_api::{FaceState, SourceContext};

use crate::error;
use crate::take::{TakeArrays, arrays};

/// A FAP file's frames as a take's arrays, with `fps`, `name` and `version` from its header.
#[pyfunction]
pub(crate) fn read_fap(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let sequence = py.detach(|| FapSequence::read_file(&path)).map_err(error)?;
    let states: Vec<FaceState> = sequence.frames.into_iter().map(FaceState::from).collect();
    let take = arrays(py, &states)?;
    take.set_item("fps", sequence.header.fps)?;
    take.set_item("name", sequence.header.name)?;
    take.set_item("version", sequence.header.version)?;
    Ok(take)
}

/// Writes a take's FAPs (morph weights have no place in a FAP file) as a FAP file of `name`;
/// an existing file is replaced only with `force`, and never left half written.
#[pyfunction]
#[pyo3(signature = (path, take, fps, name="xface-rs", force=false))]
pub(crate) fn write_fap(
    path: PathBuf,
    take: TakeArrays<'_>,
    fps: f64,
    name: &str,
    force: bool,
) -> PyResult<()> {
    let states = take.states()?;
    let header = FapHeader {
        version: "2.1".to_owned(),
        name: name.to_owned(),
        fps,
        frame_count: u32::try_from(states.len())
            .map_err(|_| error(format!("{} frames do not fit a FAP file", states.len())))?,
    };
    let mut writer = FapWriter::new(Vec::new(), &header).map_err(error)?;
    for (index, state) in (0u32..).zip(states) {
        writer
            .write(&FapRecord {
                index,
                frame: state.faps,
            })
            .map_err(error)?;
    }
    let bytes = writer.finish().map_err(error)?;
    xface_host::files::write_atomic(&path, &bytes, force).map_err(error)
}

/// An `.fdp` file: its FAPU, rigid placement, entities and feature points with their zones
/// and influences (FAPs numbered from 1).
#[pyfunction]
pub(crate) fn read_fdp(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let fdp = read_fdp_file(&path).map_err(error)?;
    let out = PyDict::new(py);
    out.set_item("version", &fdp.version)?;
    let fapu = PyDict::new(py);
    let units = &fdp.fapu;
    for (name, value) in [
        ("ES0", units.es0),
        ("IRISD0", units.irisd0),
        ("ENS0", units.ens0),
        ("MNS0", units.mns0),
        ("MW0", units.mw0),
    ] {
        fapu.set_item(name, value)?;
    }
    out.set_item("fapu", fapu)?;
    out.set_item("translation", fdp.translation)?;
    out.set_item("rotation", fdp.rotation.map(|r| (r.axis, r.angle)))?;
    let entities = PyList::empty(py);
    for entity in &fdp.entities {
        let item = PyDict::new(py);
        item.set_item("alias", &entity.alias)?;
        item.set_item("category", entity.category.to_string())?;
        let meshes: Vec<&str> = entity.meshes.iter().map(|m| m.file.as_str()).collect();
        item.set_item("meshes", meshes)?;
        let binds: Vec<(&str, &str)> = entity
            .binds
            .iter()
            .map(|b| (b.submesh.as_str(), b.item.name()))
            .collect();
        item.set_item("binds", binds)?;
        entities.append(item)?;
    }
    out.set_item("entities", entities)?;
    let points = PyList::empty(py);
    for point in &fdp.items {
        let item = PyDict::new(py);
        item.set_item("name", &point.name)?;
        item.set_item("index", point.index)?;
        item.set_item("affects", &point.affects)?;
        item.set_item("indices", PyArray1::from_slice(py, &point.indices))?;
        let influences: Vec<(f32, u32, &str)> = point
            .influences
            .iter()
            .map(|i| (i.weight, i.fap_index + 1, i.kind.name()))
            .collect();
        item.set_item("influences", influences)?;
        points.append(item)?;
    }
    out.set_item("points", points)?;
    Ok(out)
}

/// Phoneme timings (`format` by name, or told from the contents): symbols with start and
/// end times in seconds.
#[pyfunction]
#[pyo3(signature = (path, format=None))]
pub(crate) fn read_phonemes<'py>(
    py: Python<'py>,
    path: PathBuf,
    format: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let choice = match format {
        Some(name) => FormatChoice::Named(name.parse::<PhonemeFormat>().map_err(|e| {
            error(format!(
                "{e}; known formats: {}",
                PhonemeFormat::NAMES.join(", ")
            ))
        })?),
        None => FormatChoice::Detected,
    };
    let file = read_phoneme_file(&path, choice).map_err(error)?;
    let phonemes = &file.timeline.phonemes;
    let out = PyDict::new(py);
    let symbols: Vec<&str> = phonemes.iter().map(|p| p.symbol.as_str()).collect();
    out.set_item("symbols", symbols)?;
    let starts: Vec<f64> = phonemes.iter().map(|p| p.start).collect();
    let ends: Vec<f64> = phonemes.iter().map(|p| p.end).collect();
    out.set_item("starts", PyArray1::from_vec(py, starts))?;
    out.set_item("ends", PyArray1::from_vec(py, ends))?;
    out.set_item("format", file.format.name())?;
    out.set_item("notices", file.notices)?;
    Ok(out)
}

/// An ARKit blendshape take (Live Link Face CSV): the columns it plays, each row's time in
/// seconds, and the values (rows × columns); `frame_rate` reads `HH:MM:SS:FF` timecodes.
#[pyfunction]
#[pyo3(signature = (path, frame_rate=60.0))]
pub(crate) fn read_arkit(
    py: Python<'_>,
    path: PathBuf,
    frame_rate: f64,
) -> PyResult<Bound<'_, PyDict>> {
    let take = ArkitSource::read(&path, frame_rate, &SourceContext::default()).map_err(error)?;
    let (names, times, values) = take.table();
    let values = Array2::from_shape_vec((times.len(), names.len()), values.to_vec())
        .map_err(|e| error(format!("{}: {e}", path.display())))?;
    let out = PyDict::new(py);
    out.set_item("columns", names)?;
    out.set_item("times", PyArray1::from_slice(py, times))?;
    out.set_item("values", values.into_pyarray(py))?;
    Ok(out)
}
