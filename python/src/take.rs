//! FAP frames as arrays and back: values (frames × 68, column `i` is FAP `i + 1`, NaN where a
//! frame does not set it), FAP 1's viseme (frames × 4: select1, select2, blend, define) and FAP
//! 2's expression (frames × 6: select1, intensity1, select2, intensity2, init_face, define),
//! -1 in a row's first field where the frame has none, and morph-target weights by name.

use numpy::ndarray::{Array2, ArrayView2, ArrayViewMut1};
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use xface_host::plugin_api::{Expression, FAP_COUNT, FaceState, FapFrame, FapId, Viseme};

use crate::error;

/// Fields of a viseme row.
const VISEME_FIELDS: [(&str, i32); 4] = [
    ("select1", 14),
    ("select2", 14),
    ("blend", 63),
    ("define", 1),
];

/// Fields of an expression row.
const EXPRESSION_FIELDS: [(&str, i32); 6] = [
    ("select1", 6),
    ("intensity1", 63),
    ("select2", 6),
    ("intensity2", 63),
    ("init_face", 1),
    ("define", 1),
];

/// A take as Python gives it: a dict of arrays of the layout above (the wrapper makes them
/// contiguous and of these types).
#[derive(FromPyObject)]
pub(crate) struct TakeArrays<'py> {
    #[pyo3(item)]
    values: PyReadonlyArray2<'py, f64>,
    #[pyo3(item)]
    viseme: Option<PyReadonlyArray2<'py, i32>>,
    #[pyo3(item)]
    expression: Option<PyReadonlyArray2<'py, i32>>,
    #[pyo3(item)]
    weight_names: Vec<String>,
    #[pyo3(item)]
    weights: Option<PyReadonlyArray2<'py, f32>>,
}

impl TakeArrays<'_> {
    /// One state per row, or why a value cannot be played.
    pub(crate) fn states(&self) -> PyResult<Vec<FaceState>> {
        let values = self.values.as_array();
        if values.ncols() != FAP_COUNT {
            return Err(error(format!(
                "faps: expected {FAP_COUNT} columns (FAP 1 to {FAP_COUNT}), found {}",
                values.ncols()
            )));
        }
        let frames = values.nrows();
        let viseme = self.viseme.as_ref().map(|a| a.as_array());
        let expression = self.expression.as_ref().map(|a| a.as_array());
        let weights = self.weights.as_ref().map(|a| a.as_array());
        check_rows("viseme", viseme, frames, VISEME_FIELDS.len())?;
        check_rows("expression", expression, frames, EXPRESSION_FIELDS.len())?;
        check_rows("weights", weights, frames, self.weight_names.len())?;
        (0..frames)
            .map(|f| {
                let mut frame = fap_frame(values, f)?;
                if let Some(rows) = viseme {
                    frame.set_viseme(viseme_of(rows, f)?);
                }
                if let Some(rows) = expression {
                    frame.set_expression(expression_of(rows, f)?);
                }
                let mut state = FaceState::from(frame);
                if let Some(rows) = weights {
                    for (name, &weight) in self.weight_names.iter().zip(rows.row(f)) {
                        if !weight.is_finite() {
                            return Err(error(format!(
                                "weights, frame {f}: `{name}` is {weight}; expected a finite number"
                            )));
                        }
                        state.set_weight(name, weight);
                    }
                }
                Ok(state)
            })
            .collect()
    }
}

fn check_rows<T>(
    what: &str,
    rows: Option<ArrayView2<'_, T>>,
    frames: usize,
    columns: usize,
) -> PyResult<()> {
    match rows {
        Some(rows) if rows.dim() != (frames, columns) => Err(error(format!(
            "{what}: expected {frames} × {columns} (a row per frame of the FAP values), found {} × {}",
            rows.nrows(),
            rows.ncols()
        ))),
        _ => Ok(()),
    }
}

/// Row `f`'s low-level FAPs; FAP 1 and 2 have their own arrays, so their columns must be NaN.
fn fap_frame(values: ArrayView2<'_, f64>, f: usize) -> PyResult<FapFrame> {
    let mut frame = FapFrame::new();
    for (i, &value) in values.row(f).iter().enumerate() {
        let Some(fap) = FapId::from_index(i) else {
            continue;
        };
        if value.is_nan() {
            continue;
        }
        if fap.is_high_level() {
            let array = if fap == FapId::VISEME {
                "viseme"
            } else {
                "expression"
            };
            return Err(error(format!(
                "faps, frame {f}: column {i} ({fap}) is {value}; FAP 1 and 2 are not numbers: \
                 leave their columns NaN and give the `{array}` array"
            )));
        }
        let narrowed = value as f32;
        if !narrowed.is_finite() {
            return Err(error(format!(
                "faps, frame {f}: column {i} ({fap}) is {value}; expected a finite number within f32's range, or NaN for not set"
            )));
        }
        frame.set(fap, narrowed);
    }
    Ok(frame)
}

/// Row `f`'s fields as `u8`, each within its bound, or `None` when the first is -1.
fn fields<const N: usize>(
    what: &str,
    rows: ArrayView2<'_, i32>,
    f: usize,
    bounds: [(&str, i32); N],
) -> PyResult<Option<[u8; N]>> {
    let row = rows.row(f);
    if row[0] == -1 {
        return Ok(None);
    }
    let mut out = [0u8; N];
    for (k, ((name, most), slot)) in bounds.iter().zip(&mut out).enumerate() {
        let value = row[k];
        if !(0..=*most).contains(&value) {
            return Err(error(format!(
                "{what}, frame {f}: {name} is {value}; expected 0 to {most} (or -1 in select1 for none)"
            )));
        }
        *slot = value as u8;
    }
    Ok(Some(out))
}

fn viseme_of(rows: ArrayView2<'_, i32>, f: usize) -> PyResult<Option<Viseme>> {
    Ok(fields("viseme", rows, f, VISEME_FIELDS)?.map(Viseme::from_fields))
}

fn expression_of(rows: ArrayView2<'_, i32>, f: usize) -> PyResult<Option<Expression>> {
    Ok(fields("expression", rows, f, EXPRESSION_FIELDS)?.map(Expression::from_fields))
}

/// States as the arrays `TakeArrays` reads, in a dict (`values`, `viseme`, `expression`,
/// `weight_names`, `weights`).
pub(crate) fn arrays<'py>(py: Python<'py>, states: &[FaceState]) -> PyResult<Bound<'py, PyDict>> {
    let frames = states.len();
    let mut values = Array2::from_elem((frames, FAP_COUNT), f64::NAN);
    let mut viseme = Array2::from_elem((frames, VISEME_FIELDS.len()), -1i32);
    let mut expression = Array2::from_elem((frames, EXPRESSION_FIELDS.len()), -1i32);
    let mut names: Vec<String> = Vec::new();
    for state in states {
        for (name, _) in state.weights() {
            if !names.iter().any(|n| n == name) {
                names.push(name.to_owned());
            }
        }
    }
    let mut weights = Array2::zeros((frames, names.len()));
    for (f, state) in states.iter().enumerate() {
        for (fap, value) in state.faps.low_level() {
            values[[f, fap.index()]] = f64::from(value);
        }
        if let Some(v) = state.faps.viseme() {
            fill(viseme.row_mut(f), &v.fields());
        }
        if let Some(e) = state.faps.expression() {
            fill(expression.row_mut(f), &e.fields());
        }
        for (k, name) in names.iter().enumerate() {
            weights[[f, k]] = state.weight(name);
        }
    }
    let dict = PyDict::new(py);
    dict.set_item("values", values.into_pyarray(py))?;
    dict.set_item("viseme", viseme.into_pyarray(py))?;
    dict.set_item("expression", expression.into_pyarray(py))?;
    dict.set_item("weight_names", names)?;
    dict.set_item("weights", weights.into_pyarray(py))?;
    Ok(dict)
}

fn fill(mut row: ArrayViewMut1<'_, i32>, fields: &[u8]) {
    row.iter_mut()
        .zip(fields)
        .for_each(|(slot, &v)| *slot = i32::from(v));
}
