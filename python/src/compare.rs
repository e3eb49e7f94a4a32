//! `compare`: several deformers on the same take, measured as `xface compare` measures them —
//! the per-frame metrics as columns (those of `metrics.csv`) and the summary.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use xface_host::compare::report::{CSV_COLUMNS, summarise, value};
use xface_host::compare::study::{contenders, reference_index};
use xface_host::compare::{compare as measure, load_contenders};

use crate::error;
use crate::face::Face;
use crate::take::TakeArrays;

/// Plays `take` at `fps` on `face` under each of `deformers` (`params`: `NAME:RON` specs for
/// some) and measures each against `reference` (the first when `None`), switching only
/// `regions` when given: the metrics by column and `summary.json`'s text.
#[pyfunction]
#[pyo3(signature = (face, take, fps, deformers, params=Vec::new(), reference=None, regions=None))]
#[allow(clippy::too_many_arguments)] // Python's keywords, one per option of `xface compare`.
pub(crate) fn compare<'py>(
    py: Python<'py>,
    face: &Face,
    take: TakeArrays<'py>,
    fps: f64,
    deformers: Vec<String>,
    params: Vec<String>,
    reference: Option<String>,
    regions: Option<Vec<String>>,
) -> PyResult<(Bound<'py, PyDict>, String)> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(error(format!("fps: expected a rate above 0, found {fps}")));
    }
    let states = take.states()?;
    let contenders = contenders(&deformers, &params).map_err(error)?;
    let reference = reference
        .map(|name| reference_index(&contenders, &name))
        .transpose()
        .map_err(error)?
        .unwrap_or(0);
    let regions = regions.unwrap_or_default();
    let results = py
        .detach(|| {
            let switched = (!regions.is_empty()).then_some(regions.as_slice());
            let loaded = load_contenders(&face.file, &face.registry, &contenders, switched)?;
            measure(loaded, &face.registry, &states, fps, reference, &|| {})
        })
        .map_err(error)?;
    let command = vec!["xface.compare".to_owned()];
    let summary = summarise(&results, Vec::new(), command, fps, &regions, reference);
    let summary = serde_json::to_string_pretty(&summary).map_err(error)?;
    let rows: Vec<(&str, &xface_host::compare::metrics::FrameMetrics)> = results
        .iter()
        .flat_map(|r| r.frames.iter().map(|row| (r.contender.label.as_str(), row)))
        .collect();
    let columns = PyDict::new(py);
    for column in CSV_COLUMNS {
        match column {
            "deformer" => {
                columns.set_item(column, rows.iter().map(|(l, _)| *l).collect::<Vec<_>>())?
            }
            "worst_region" => {
                let regions: Vec<&str> =
                    rows.iter().map(|(_, r)| r.worst_region.as_str()).collect();
                columns.set_item(column, regions)?
            }
            "frame" => {
                let frames: Vec<u32> = rows.iter().map(|(_, r)| r.frame).collect();
                columns.set_item(column, PyArray1::from_vec(py, frames))?
            }
            "inverted" => {
                let counts: Vec<u32> = rows.iter().map(|(_, r)| r.inverted).collect();
                columns.set_item(column, PyArray1::from_vec(py, counts))?
            }
            "time" => {
                let times: Vec<f64> = rows.iter().map(|(_, r)| r.time).collect();
                columns.set_item(column, PyArray1::from_vec(py, times))?
            }
            metric => {
                let values: Vec<f64> = rows.iter().map(|(_, r)| value(r, metric)).collect();
                columns.set_item(column, PyArray1::from_vec(py, values))?
            }
        }
    }
    Ok((columns, summary))
}
