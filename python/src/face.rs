//! `Face`: a face loaded from its config with the deformers chosen, its rest geometry as
//! arrays, and frames deformed in batches.

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use xface_host::animation::context_of;
use xface_host::fit::{FitMap, FitOptions, Fitter, TargetShape};
use xface_host::plugin_api::FaceState;
use xface_host::prelude::{
    AnimationSpec, ConfigFile, DeformerChoice, Inputs, LoadOptions, Pose, Registry, open_face,
};

use crate::take::{TakeArrays, arrays};
use crate::{error, registry};

/// A face and what it was loaded with.
#[pyclass(module = "xface._native", frozen)]
pub(crate) struct Face {
    pub(crate) file: ConfigFile,
    pub(crate) face: xface_host::prelude::Face,
    pub(crate) registry: Registry,
    warnings: Vec<String>,
    /// Carries a batch's work from frame to frame; one batch at a time.
    pose: Mutex<Pose>,
}

#[pymethods]
impl Face {
    /// Loads the face of `config` (the built-in head when `None`), with `deformer` (and its
    /// RON `params`) or the config's `preset` for every region, or only for `regions`.
    #[staticmethod]
    #[pyo3(signature = (config=None, deformer=None, params=None, preset=None, regions=None, registry=None))]
    fn open(
        py: Python<'_>,
        config: Option<PathBuf>,
        deformer: Option<String>,
        params: Option<String>,
        preset: Option<String>,
        regions: Option<Vec<String>>,
        registry: Option<&registry::Registry>,
    ) -> PyResult<Face> {
        if params.is_some() && deformer.is_none() {
            return Err(error(
                "params need a deformer: Face.open(deformer=…, params=…)",
            ));
        }
        let deformer = deformer
            .map(|name| DeformerChoice::new(&name, params.as_deref()))
            .transpose()
            .map_err(error)?;
        let options = LoadOptions {
            deformer,
            preset,
            regions,
        };
        let registry = registry.map_or_else(Registry::with_builtins, registry::Registry::snapshot);
        let loaded = py
            .detach(|| open_face(config.as_deref(), &registry, &options))
            .map_err(error)?;
        let pose = Mutex::new(loaded.face.rest_pose());
        Ok(Face {
            file: loaded.file,
            face: loaded.face,
            registry,
            warnings: loaded.warnings.iter().map(ToString::to_string).collect(),
            pose,
        })
    }

    /// The config's name for the face.
    #[getter]
    fn name(&self) -> &str {
        &self.face.name
    }

    /// Rest positions of every face vertex (all meshes), vertices × 3.
    #[getter]
    fn rest<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let rest = self.face.rest_positions();
        rows(rest.len(), rest.as_flattened().to_vec()).into_pyarray(py)
    }

    /// The meshes in config order: each one's file (`None` for a built-in mesh) and its face
    /// vertices as `(first, end)`.
    #[getter]
    fn meshes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for (m, file) in self.face.mesh_files.iter().enumerate() {
            let range = self.face.mesh_range(m);
            let item = PyDict::new(py);
            item.set_item("file", file)?;
            item.set_item("vertices", (range.start, range.end))?;
            list.append(item)?;
        }
        Ok(list)
    }

    /// Triangles as face vertex indices, triangles × 3.
    #[getter]
    fn triangles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u32>> {
        let triangles = self.face.triangles();
        rows(triangles.len(), triangles.as_flattened().to_vec()).into_pyarray(py)
    }

    /// Each placed feature point (`"2.1"`, …) and its face vertex.
    #[getter]
    fn feature_points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let points = PyDict::new(py);
        for (point, vertex) in self.face.feature_points() {
            points.set_item(point.to_string(), vertex)?;
        }
        Ok(points)
    }

    /// The regions in config order: name, deformer and face vertices of each.
    #[getter]
    fn regions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for region in &self.face.regions {
            let item = PyDict::new(py);
            item.set_item("name", &region.name)?;
            item.set_item("deformer", &region.deformer)?;
            item.set_item("vertices", PyArray1::from_slice(py, &region.vertices))?;
            list.append(item)?;
        }
        Ok(list)
    }

    /// The FAPU distances in mesh units (ES0, IRISD0, ENS0, MNS0, MW0; a FAP's unit is its
    /// distance / 1024).
    #[getter]
    fn fapu<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let fapu = &self.face.fapu;
        let units = PyDict::new(py);
        for (name, value) in [
            ("ES0", fapu.es0),
            ("IRISD0", fapu.irisd0),
            ("ENS0", fapu.ens0),
            ("MNS0", fapu.mns0),
            ("MW0", fapu.mw0),
        ] {
            units.set_item(name, value)?;
        }
        Ok(units)
    }

    /// The length of the rest face's bounding box diagonal, mesh units.
    #[getter]
    fn size(&self) -> f32 {
        self.face.size()
    }

    /// What the face ignores or what looks wrong in its config but does not stop it.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }

    /// The world positions of each frame of `take` (visemes, expressions and morph weights
    /// played, the head turned), frames × vertices × 3, computed with the GIL released; into
    /// `out` when given (a C-contiguous float32 array of that shape, reused from call to call),
    /// else into a new array.
    #[pyo3(signature = (take, out=None))]
    fn deform<'py>(
        &self,
        py: Python<'py>,
        take: TakeArrays<'py>,
        out: Option<Bound<'py, PyArray3<f32>>>,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let states = take.states()?;
        let shape = [states.len(), self.face.vertex_count(), 3];
        let out = match out {
            Some(out) => out,
            None => PyArray1::<f32>::zeros(py, shape[0] * shape[1] * 3, false).reshape(shape)?,
        };
        {
            let mut buffer = out
                .try_readwrite()
                .map_err(|e| error(format!("out: {e}")))?;
            if buffer.shape() != shape {
                return Err(error(format!(
                    "out: expected shape {shape:?} (frames × vertices × 3), found {:?}",
                    buffer.shape()
                )));
            }
            let flat = buffer
                .as_slice_mut()
                .map_err(|_| error("out: expected a C-contiguous array"))?;
            self.deform_into(py, &states, flat)?;
        }
        Ok(out)
    }

    /// The animation of these inputs as this face plays it (the `xface` command's `--fap`,
    /// `--pho`, `--anim` and `--arkit`), sampled at `fps` (the input's own rate, else 25) for
    /// `duration` seconds (the input's own): a take's arrays with `fps`, and the notices.
    #[pyo3(signature = (fap=None, pho=None, anim=None, arkit=None, fps=None, duration=None))]
    #[allow(clippy::too_many_arguments)] // Python's keywords, one per input of `xface render`.
    fn play<'py>(
        &self,
        py: Python<'py>,
        fap: Option<String>,
        pho: Option<PathBuf>,
        anim: Option<PathBuf>,
        arkit: Option<PathBuf>,
        fps: Option<f64>,
        duration: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let spec = AnimationSpec {
            inputs: Inputs {
                fap,
                pho,
                anim,
                arkit,
                ..Inputs::default()
            },
            fps,
            duration,
            ..AnimationSpec::default()
        };
        let context = context_of(&self.file.config);
        let (states, fps, notices) = py
            .detach(|| -> Result<_, String> {
                // No speech is made (no text is spoken), so nothing is written at the stem.
                let mut opened = spec
                    .open(
                        &context,
                        &self.registry,
                        &std::env::temp_dir().join("xface-speech"),
                    )
                    .map_err(|e| e.to_string())?;
                let fps = opened.sampler.timing().fps();
                let states = opened.sampler.states().map_err(|e| e.to_string())?;
                let mut notices = opened.notices;
                notices.extend(opened.sampler.notices());
                Ok((states, fps, notices))
            })
            .map_err(error)?;
        let take = arrays(py, &states)?;
        take.set_item("fps", fps)?;
        take.set_item("notices", notices)?;
        Ok(take)
    }

    /// The FAP values (and the head's turn) whose motion of the feature points comes closest
    /// to `target` (where face vertices `first…` are), as `xface fit` makes them.
    #[pyo3(signature = (target, first=0, rigid=true, map="standard", tikhonov=xface_host::fit::DEFAULT_TIKHONOV))]
    fn fit<'py>(
        &self,
        py: Python<'py>,
        target: PyReadonlyArray2<'py, f32>,
        first: u32,
        rigid: bool,
        map: &str,
        tikhonov: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let target = target.as_array();
        if target.ncols() != 3 {
            return Err(error(format!(
                "target: expected vertices × 3, found {} columns",
                target.ncols()
            )));
        }
        let positions: Vec<[f32; 3]> = target
            .rows()
            .into_iter()
            .map(|r| [r[0], r[1], r[2]])
            .collect();
        let map = match map {
            "standard" => FitMap::Standard,
            "face" => FitMap::Face,
            "dense" => FitMap::Dense,
            other => {
                return Err(error(format!(
                    "map: expected `standard`, `face` or `dense`, found `{other}`"
                )));
            }
        };
        let options = FitOptions {
            tikhonov,
            rigid,
            map,
            ..FitOptions::default()
        };
        let fit = py
            .detach(|| {
                let fitter = Fitter::new(&self.face, options).map_err(|e| e.to_string())?;
                let shape = TargetShape::Vertices { first, positions };
                fitter.fit(&shape).map_err(|e| e.to_string())
            })
            .map_err(error)?;
        let result = PyDict::new(py);
        let mut values = vec![f64::NAN; xface_host::plugin_api::FAP_COUNT];
        for (fap, value) in fit.faps.low_level() {
            values[fap.index()] = f64::from(value);
        }
        result.set_item("faps", PyArray1::from_vec(py, values))?;
        result.set_item("turn", (fit.turn.yaw, fit.turn.pitch, fit.turn.roll))?;
        result.set_item("translation", fit.translation)?;
        result.set_item("rms_residual", fit.rms_residual())?;
        let at_bounds: Vec<u8> = fit.at_bounds.iter().map(|f| f.number()).collect();
        result.set_item("at_bounds", at_bounds)?;
        Ok(result)
    }
}

impl Face {
    /// Deforms `states` into `flat` (frames × vertices × 3) with the GIL released.
    fn deform_into(&self, py: Python<'_>, states: &[FaceState], flat: &mut [f32]) -> PyResult<()> {
        let out: &mut [[f32; 3]] = flat.as_chunks_mut().0;
        py.detach(|| {
            let mut pose = self.pose.lock().unwrap_or_else(|p| p.into_inner());
            self.face.deform_frames(states, &mut pose, out)
        })
        .map_err(error)
    }
}

/// `values` as `count` rows of 3.
fn rows<T>(count: usize, values: Vec<T>) -> Array2<T> {
    Array2::from_shape_vec((count, 3), values).unwrap_or_else(|_| unreachable!("3 per row"))
}
