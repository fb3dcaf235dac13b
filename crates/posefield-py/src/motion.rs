//! Skeleton, Pose and Motion for Python.

use std::path::PathBuf;

use numpy::{PyArray1, PyReadonlyArrayDyn};
use posefield_core as core;
use posefield_core::io::{bvh, gltf};
use posefield_core::{RigOverrides, Role, Space, Units, UpAxis};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use rayon::prelude::*;

use crate::convert::{quats, to_quats, to_vecs, vecs, NdArray};
use crate::errors::{IntoPy, InvalidInputError};

pub fn parse_space(space: &str) -> PyResult<Space> {
    Space::parse(space).py_err()
}

/// Rig overrides from the keyword arguments of `load_motion`.
pub fn overrides(
    units: Option<&str>,
    up: Option<&str>,
    mapping: Option<PathBuf>,
) -> PyResult<RigOverrides> {
    let mut o = match mapping {
        Some(path) => {
            let text = std::fs::read_to_string(&path)
                .map_err(|e| core::Error::io(&path, e))
                .py_err()?;
            RigOverrides::from_json(&text, &path.display().to_string()).py_err()?
        }
        None => RigOverrides::default(),
    };
    if let Some(u) = units {
        o.units = Some(Units::parse(u).py_err()?);
    }
    if let Some(u) = up {
        o.up = Some(UpAxis::parse(u).py_err()?);
    }
    Ok(o)
}

/// A frozen joint hierarchy with its units, up axis and roles.
#[pyclass(name = "Skeleton", module = "posefield._core", frozen)]
#[derive(Clone)]
pub struct PySkeleton {
    pub inner: core::Skeleton,
}

impl PySkeleton {
    /// The Python object of (a copy of) `skeleton`.
    pub fn of(skeleton: &core::Skeleton) -> PySkeleton {
        PySkeleton {
            inner: skeleton.clone(),
        }
    }
}

#[pymethods]
impl PySkeleton {
    /// Joint names, in index order (parents before children).
    #[getter]
    fn names(&self) -> Vec<String> {
        self.inner.names().to_vec()
    }

    /// Parent index per joint (-1 for a top joint).
    #[getter]
    fn parents<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let p: Vec<i64> = self
            .inner
            .parents()
            .iter()
            .map(|p| p.map_or(-1, |p| p as i64))
            .collect();
        PyArray1::from_vec(py, p)
    }

    /// Rest offsets in parent space, rig units, shape (joints, 3).
    #[getter]
    fn offsets<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        vecs(py, self.inner.offsets(), &[self.inner.len(), 3])
    }

    /// "cm", "m", "inches" or "mm".
    #[getter]
    fn units(&self) -> &'static str {
        self.inner.units().name()
    }

    /// Centimetres per rig unit.
    #[getter]
    fn cm_per_unit(&self) -> f64 {
        self.inner.cm_per_unit()
    }

    /// "y" or "z".
    #[getter]
    fn up(&self) -> &'static str {
        self.inner.up().name()
    }

    /// Role name to joint name; "spine" maps to the list of spine joints.
    #[getter]
    fn roles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let roles = self.inner.roles();
        for (role, j) in roles.assigned() {
            if role != Role::Spine {
                d.set_item(role.name(), self.inner.name(j))?;
            }
        }
        let spine: Vec<&str> = roles.spine.iter().map(|&j| self.inner.name(j)).collect();
        d.set_item("spine", spine)?;
        Ok(d)
    }

    /// Names of the helper bones (twist, share, roll, end bones).
    #[getter]
    fn helpers(&self) -> Vec<String> {
        self.inner
            .roles()
            .helpers
            .iter()
            .map(|&j| self.inner.name(j).to_string())
            .collect()
    }

    /// Index of the character root (hips).
    #[getter]
    fn root(&self) -> usize {
        self.inner.roles().root
    }

    /// Indices of the body joints (roles but toes), as the evaluation protocol counts them.
    #[getter]
    fn body_joints(&self) -> Vec<usize> {
        self.inner.roles().body_joints()
    }

    /// Indices of the upper-body joints (spine and above).
    #[getter]
    fn upper_body_joints(&self) -> Vec<usize> {
        self.inner.roles().upper_body_joints()
    }

    /// A short fingerprint of the joint names and hierarchy.
    #[getter]
    fn rig_id(&self) -> String {
        self.inner.rig_id()
    }

    /// Index of a joint by name, or of the joint playing a role (`"right_hand"`).
    fn joint(&self, name: &str) -> PyResult<usize> {
        if let Some(j) = self.inner.find(name) {
            return Ok(j);
        }
        match Role::parse(name).and_then(|r| self.inner.roles().get(r)) {
            Some(j) => Ok(j),
            None => self.inner.joint(name).py_err(),
        }
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Skeleton({} joints, units={}, up={}, root={})",
            self.inner.len(),
            self.inner.units().name(),
            self.inner.up().name(),
            self.inner.name(self.inner.roles().root)
        )
    }
}

/// Local rotations and translations of every joint of one skeleton.
#[pyclass(name = "Pose", module = "posefield._core")]
#[derive(Clone)]
pub struct PyPose {
    pub inner: core::Pose,
    /// Shared: a pose per solver step must not copy the skeleton.
    pub skeleton: std::sync::Arc<core::Skeleton>,
}

#[pymethods]
impl PyPose {
    /// Local rotations, shape (joints, 4), quaternions x, y, z, w.
    #[getter]
    fn rotations<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        quats(py, &self.inner.rotations, &[self.inner.len(), 4])
    }

    /// Local translations, shape (joints, 3), rig units.
    #[getter]
    fn translations<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        vecs(py, &self.inner.translations, &[self.inner.len(), 3])
    }

    /// The skeleton this pose belongs to.
    #[getter]
    fn skeleton(&self) -> PySkeleton {
        PySkeleton::of(&self.skeleton)
    }

    /// Joint positions in `space` ("world", "model" or "local"), shape (joints, 3).
    #[pyo3(signature = (space = "world"))]
    fn positions<'py>(&self, py: Python<'py>, space: &str) -> NdArray<'py> {
        let p = self.inner.positions(&self.skeleton, parse_space(space)?);
        vecs(py, &p, &[p.len(), 3])
    }

    /// Joint rotations in `space`, shape (joints, 4).
    #[pyo3(signature = (space = "world"))]
    fn orientations<'py>(&self, py: Python<'py>, space: &str) -> NdArray<'py> {
        let t = self.inner.transforms(&self.skeleton, parse_space(space)?);
        let q: Vec<_> = t.iter().map(|t| t.rotation).collect();
        quats(py, &q, &[q.len(), 4])
    }

    fn __repr__(&self) -> String {
        format!("Pose({} joints)", self.inner.len())
    }
}

/// One clip: a skeleton and its poses at a fixed frame rate.
#[pyclass(name = "Motion", module = "posefield._core", frozen)]
#[derive(Clone)]
pub struct PyMotion {
    pub inner: core::Motion,
}

#[pymethods]
impl PyMotion {
    /// A motion from arrays: rotations (frames, joints, 4) and translations (frames, joints, 3).
    #[new]
    #[pyo3(signature = (skeleton, rotations, translations, frame_time = 1.0 / 30.0))]
    fn new(
        skeleton: &PySkeleton,
        rotations: PyReadonlyArrayDyn<'_, f64>,
        translations: PyReadonlyArrayDyn<'_, f64>,
        frame_time: f64,
    ) -> PyResult<Self> {
        let (r, _) = to_quats(&rotations, "rotations")?;
        let (t, _) = to_vecs(&translations, "translations")?;
        let inner = core::Motion::new(skeleton.inner.clone(), frame_time, r, t).py_err()?;
        Ok(PyMotion { inner })
    }

    /// The skeleton.
    #[getter]
    fn skeleton(&self) -> PySkeleton {
        PySkeleton::of(self.inner.skeleton())
    }

    /// Seconds per frame.
    #[getter]
    fn frame_time(&self) -> f64 {
        self.inner.frame_time()
    }

    /// Frames per second.
    #[getter]
    fn frame_rate(&self) -> f64 {
        self.inner.frame_rate()
    }

    /// Number of frames.
    #[getter]
    fn num_frames(&self) -> usize {
        self.inner.num_frames()
    }

    fn __len__(&self) -> usize {
        self.inner.num_frames()
    }

    /// Local rotations, shape (frames, joints, 4), quaternions x, y, z, w.
    #[getter]
    fn rotations<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        quats(py, self.inner.rotations(), &self.shape(4))
    }

    /// Local translations, shape (frames, joints, 3), rig units.
    #[getter]
    fn translations<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        vecs(py, self.inner.translations(), &self.shape(3))
    }

    /// Joint positions in `space` ("world", "model" or "local"), shape (frames, joints, 3).
    #[pyo3(signature = (space = "world"))]
    fn positions<'py>(&self, py: Python<'py>, space: &str) -> NdArray<'py> {
        let space = parse_space(space)?;
        let p = py.detach(|| self.inner.positions(space));
        vecs(py, &p, &self.shape(3))
    }

    /// Joint rotations in `space`, shape (frames, joints, 4).
    #[pyo3(signature = (space = "world"))]
    fn orientations<'py>(&self, py: Python<'py>, space: &str) -> NdArray<'py> {
        let space = parse_space(space)?;
        let q: Vec<_> = py.detach(|| {
            self.inner
                .transforms(space)
                .iter()
                .map(|t| t.rotation)
                .collect()
        });
        quats(py, &q, &self.shape(4))
    }

    /// World positions, shape (frames, joints, 3).
    fn world_positions<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        self.positions(py, "world")
    }

    /// Positions in the character root's space, shape (frames, joints, 3).
    fn model_positions<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        self.positions(py, "model")
    }

    /// World rotations, shape (frames, joints, 4).
    fn world_rotations<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        self.orientations(py, "world")
    }

    /// Rotations in the character root's space, shape (frames, joints, 4).
    fn model_rotations<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        self.orientations(py, "model")
    }

    /// The pose at frame `frame`.
    fn pose(&self, frame: usize) -> PyResult<PyPose> {
        if frame >= self.inner.num_frames() {
            return Err(InvalidInputError::new_err(format!(
                "frame {frame} out of range for a motion of {} frames",
                self.inner.num_frames()
            )));
        }
        Ok(PyPose {
            inner: self.inner.pose(frame),
            skeleton: std::sync::Arc::new(self.inner.skeleton().clone()),
        })
    }

    /// Frames `start..end` as a motion of their own.
    fn slice(&self, start: usize, end: usize) -> PyResult<PyMotion> {
        Ok(PyMotion {
            inner: self.inner.slice(start, end).py_err()?,
        })
    }

    /// Standing height of the character in centimetres.
    #[getter]
    fn height_cm(&self) -> Option<f64> {
        bvh::height_cm(&self.inner)
    }

    /// Writes the motion as a BVH file (atomically: complete or not at all).
    fn save_bvh(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| bvh::save(&self.inner, &path)).py_err()
    }

    /// The motion as BVH text.
    fn to_bvh(&self) -> String {
        bvh::to_string(&self.inner)
    }

    /// Writes the motion as binary glTF (atomically), in metres and +Y up.
    fn save_gltf(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| gltf::write(&self.inner, &path)).py_err()
    }

    /// The motion as binary glTF bytes.
    fn to_glb<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let bytes = py.detach(|| gltf::to_glb(&self.inner)).py_err()?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// Writes the motion in the format the extension names (`.bvh` or `.glb`), atomically.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| core::io::save(&self.inner, &path)).py_err()
    }

    fn __repr__(&self) -> String {
        format!(
            "Motion({} frames at {:.3} fps, {} joints)",
            self.inner.num_frames(),
            self.inner.frame_rate(),
            self.inner.skeleton().len()
        )
    }
}

impl PyMotion {
    fn shape(&self, width: usize) -> [usize; 3] {
        [self.inner.num_frames(), self.inner.skeleton().len(), width]
    }
}

/// Reads a BVH or glTF file (`.glb`, `.gltf`: its first clip). `units` ("cm", "m", "inches"),
/// `up` ("y", "z") and a role `mapping` file override what is detected.
#[pyfunction]
#[pyo3(signature = (path, units = None, up = None, mapping = None))]
pub fn load_motion(
    py: Python<'_>,
    path: PathBuf,
    units: Option<&str>,
    up: Option<&str>,
    mapping: Option<PathBuf>,
) -> PyResult<PyMotion> {
    let o = overrides(units, up, mapping)?;
    let inner = py.detach(|| core::io::read_motion(&path, &o)).py_err()?;
    Ok(PyMotion { inner })
}

/// Every clip of a motion file: one for BVH, one per animation for glTF (in the file's order;
/// a rigged glTF file without animation gives its bind pose).
#[pyfunction]
#[pyo3(signature = (path, units = None, up = None, mapping = None))]
pub fn load_clips(
    py: Python<'_>,
    path: PathBuf,
    units: Option<&str>,
    up: Option<&str>,
    mapping: Option<PathBuf>,
) -> PyResult<Vec<PyMotion>> {
    let o = overrides(units, up, mapping)?;
    let clips = py.detach(|| core::io::read_clips(&path, &o)).py_err()?;
    Ok(clips.into_iter().map(|inner| PyMotion { inner }).collect())
}

/// Reads many BVH or glTF files (the first clip of each) in parallel; the first error (in
/// input order) is raised.
#[pyfunction]
#[pyo3(signature = (paths, units = None, up = None, mapping = None))]
pub fn load_motions(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    units: Option<&str>,
    up: Option<&str>,
    mapping: Option<PathBuf>,
) -> PyResult<Vec<PyMotion>> {
    let o = overrides(units, up, mapping)?;
    let motions: Vec<_> = py.detach(|| {
        paths
            .par_iter()
            .map(|p| core::io::read_motion(p, &o))
            .collect()
    });
    motions
        .into_iter()
        .map(|m| m.map(|inner| PyMotion { inner }).py_err())
        .collect()
}

/// Parses BVH text (for tests and tools); `name` labels errors.
#[pyfunction]
#[pyo3(signature = (text, name = "<text>", units = None, up = None))]
pub fn parse_bvh(
    text: &str,
    name: &str,
    units: Option<&str>,
    up: Option<&str>,
) -> PyResult<PyMotion> {
    let o = overrides(units, up, None)?;
    Ok(PyMotion {
        inner: bvh::parse(text.as_bytes(), name, &o).py_err()?,
    })
}
