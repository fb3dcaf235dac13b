//! PoseDatabase and the offline builder for Python.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use numpy::{PyArray1, PyArrayDyn};
use posefield_core as core;
use posefield_core::io::library;
use posefield_core::offline::{BuildSettings, Builder};
use posefield_core::{archive, PoseDatabase};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

use crate::convert::{int_rows, vecs, NdArray};
use crate::errors::{IntoPy, InvalidInputError};
use crate::motion::{overrides, PyMotion, PyPose, PySkeleton};
use crate::settings::from_kwargs;

/// A read-only pose database: representative library poses in a grid of cells by effector
/// position in the character root's space.
#[pyclass(name = "PoseDatabase", module = "posefield._core", frozen)]
#[derive(Clone)]
pub struct PyPoseDatabase {
    pub inner: Arc<PoseDatabase>,
}

type IndicesAndDistances<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<f64>>);

fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

#[pymethods]
impl PyPoseDatabase {
    /// Reads a database file (checks version, checksum and shapes).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let db = py.detach(|| archive::load(&path)).py_err()?;
        Ok(PyPoseDatabase {
            inner: Arc::new(db),
        })
    }

    /// Writes the database atomically.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        // A Ctrl-C that came while Rust ran is raised here, before anything is written (left
        // pending, Python could raise it later inside a finalizer, which swallows it).
        py.check_signals()?;
        py.detach(|| {
            // What a build just freed goes back first: the file's header is a copy of its
            // source list, which for a large library is as big as any phase of the build.
            crate::memory::release_free_memory();
            archive::save(&self.inner, &path)
        })
        .py_err()
    }

    /// The rig.
    #[getter]
    fn skeleton(&self) -> PySkeleton {
        PySkeleton::of(self.inner.skeleton())
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Number of cells.
    #[getter]
    fn num_cells(&self) -> usize {
        self.inner.num_cells()
    }

    /// The effectors, as body joint (role) names: `right_hand`, `head`, ...; the first picks the
    /// cell.
    #[getter]
    fn effectors(&self) -> Vec<String> {
        self.inner.effectors().iter().map(|s| s.name()).collect()
    }

    /// The body joint (role) name an effector name means for this database's default character
    /// (a role name, or a joint name of its rig): `Hand_R` -> `right_hand`.
    fn effector_name(&self, name: &str) -> PyResult<String> {
        Ok(self.inner.character().effector_slot(name).py_err()?.name())
    }

    /// The body size every stored position is normalised to, cm (the default character's).
    #[getter]
    fn body_size_cm(&self) -> f64 {
        self.inner.body_size_cm()
    }

    /// The header as a dict: format version, settings, sources, neutral pose, frames.
    #[getter]
    fn header<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(self.inner.header())
            .map_err(|e| InvalidInputError::new_err(e.to_string()))?;
        json_to_py(py, &text)
    }

    /// The same database, recording where its library was read from (`header["library"]`: the
    /// drag evaluation's default reference of real poses).
    fn with_library(&self, inputs: Vec<String>) -> PyPoseDatabase {
        PyPoseDatabase {
            inner: Arc::new((*self.inner).clone().with_library(inputs)),
        }
    }

    /// Library clips the database was built from (the header's sources, without converting them).
    #[getter]
    fn num_clips(&self) -> usize {
        self.inner.header().sources.len()
    }

    /// Library frames that went into the build.
    #[getter]
    fn library_frames(&self) -> u64 {
        self.inner.header().frames
    }

    /// Cell edge, cm.
    #[getter]
    fn cell_size_cm(&self) -> f64 {
        self.inner.header().settings.cell_size_cm
    }

    /// Index of the neutral pose (the stored pose nearest the mean).
    #[getter]
    fn neutral(&self) -> usize {
        self.inner.neutral()
    }

    /// Stored pose `i`.
    fn pose(&self, i: usize) -> PyResult<PyPose> {
        if i >= self.inner.len() {
            return Err(InvalidInputError::new_err(format!(
                "pose {i} out of range for a database of {} poses",
                self.inner.len()
            )));
        }
        Ok(PyPose {
            inner: self.inner.pose(i),
            skeleton: std::sync::Arc::new(self.inner.skeleton().clone()),
        })
    }

    /// Effector positions of every pose in the character frame (x the character's left, y up,
    /// z forward; origin at its root), cm at the database's body size; shape (poses, effectors,
    /// 3).
    #[getter]
    fn effector_positions<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        let e = self.inner.effectors().len();
        vecs(
            py,
            &self.inner.arrays().effectors,
            &[self.inner.len(), e, 3],
        )
    }

    /// Every joint's position of every pose on the default character, in its character frame
    /// (origin at the root), rig units; shape (poses, joints, 3).
    #[getter]
    fn model_positions<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        let j = self.inner.skeleton().len();
        let db = &self.inner;
        let all: Vec<_> = py.detach(|| {
            (0..db.len())
                .into_par_iter()
                .flat_map_iter(|i| db.model_positions(i))
                .collect()
        });
        vecs(py, &all, &[self.inner.len(), j, 3])
    }

    /// Cell keys, shape (cells, 3): the first effector's position (character frame, cm) divided
    /// by the cell size, floored.
    #[getter]
    fn cell_keys<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<i64>>> {
        int_rows(py, &self.inner.arrays().cell_keys)
    }

    /// Poses per cell, shape (cells,).
    #[getter]
    fn cell_counts<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let s = &self.inner.arrays().cell_starts;
        PyArray1::from_vec(py, s.windows(2).map(|w| (w[1] - w[0]) as i64).collect())
    }

    /// Source (clip index into header["sources"], frame) of each pose, shape (poses, 2).
    #[getter]
    fn origins<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<i64>>> {
        int_rows(py, &self.inner.arrays().origins)
    }

    /// Every stored pose whose first effector lies within `radius_cm` of `target_cm` (character
    /// frame: x the character's left, y up, z forward, from its root; cm at the database's body
    /// size). Returns (pose indices, distances in cm).
    fn candidates<'py>(
        &self,
        py: Python<'py>,
        target_cm: [f64; 3],
        radius_cm: f64,
    ) -> PyResult<IndicesAndDistances<'py>> {
        if !(target_cm.iter().all(|v| v.is_finite()) && radius_cm.is_finite() && radius_cm >= 0.0) {
            return Err(InvalidInputError::new_err(
                "target must be finite and the radius a non-negative number of cm",
            ));
        }
        let mut found = Vec::new();
        self.inner
            .candidates(glam::DVec3::from_array(target_cm), radius_cm, &mut found);
        let idx = found.iter().map(|c| c.pose as i64).collect();
        let dist = found.iter().map(|c| c.distance).collect();
        Ok((PyArray1::from_vec(py, idx), PyArray1::from_vec(py, dist)))
    }

    /// The stored pose whose first effector is nearest `target_cm` (character frame, cm):
    /// (index, distance cm).
    fn nearest(&self, target_cm: [f64; 3]) -> PyResult<(usize, f64)> {
        if !target_cm.iter().all(|v| v.is_finite()) {
            return Err(InvalidInputError::new_err("target must be finite"));
        }
        let c = self.inner.nearest(glam::DVec3::from_array(target_cm));
        Ok((c.pose as usize, c.distance))
    }

    /// Bytes the runtime holds for this database.
    #[getter]
    fn memory_bytes(&self) -> usize {
        self.inner.memory_bytes()
    }

    fn __repr__(&self) -> String {
        format!(
            "PoseDatabase({} poses in {} cells, effectors {:?})",
            self.inner.len(),
            self.inner.num_cells(),
            self.effectors()
        )
    }
}

/// The offline build, fed clips in batches.
#[pyclass(name = "Builder", module = "posefield._core")]
pub struct PyBuilder {
    inner: Option<Builder>,
    /// Where each added clip is, and how it was read: the chosen frames are read back from it.
    files: BTreeMap<u32, (library::ClipFile, core::RigOverrides)>,
}

#[pymethods]
impl PyBuilder {
    /// A streaming build of clips of `skeleton`'s rig; keyword settings as in `BuildSettings`
    /// (see `build_settings_info()`), unknown names rejected.
    #[new]
    #[pyo3(signature = (skeleton, **settings))]
    fn new(skeleton: &PySkeleton, settings: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let settings: BuildSettings = from_kwargs(settings)?;
        Ok(PyBuilder {
            inner: Some(Builder::streaming(settings, &skeleton.inner).py_err()?),
            files: BTreeMap::new(),
        })
    }

    /// Reads, hashes and maps `paths` in parallel and adds them as clips `indices` (their
    /// positions in the sorted source list). Returns (label, error class name, message) for the
    /// clips that failed; those are not added.
    #[pyo3(signature = (paths, labels, indices, units = None, up = None, mapping = None))]
    fn add_files(
        &mut self,
        py: Python<'_>,
        paths: Vec<PathBuf>,
        labels: Vec<String>,
        indices: Vec<u32>,
        units: Option<&str>,
        up: Option<&str>,
        mapping: Option<PathBuf>,
    ) -> PyResult<Vec<(String, String, String)>> {
        let o = overrides(units, up, mapping)?;
        let builder = self
            .inner
            .as_mut()
            .ok_or_else(|| InvalidInputError::new_err("the build is already finished"))?;
        if paths.len() != labels.len() || paths.len() != indices.len() {
            return Err(InvalidInputError::new_err(
                "paths, labels and indices must have the same length",
            ));
        }
        // On a worker of the pool, like the reads: the reservoir then grows in memory the
        // read-back threads reuse once it is freed, rather than in an arena of its own.
        let failures: Vec<(String, String, String)> = py.detach(|| {
            rayon::scope(|_| {
                let mapped: Vec<_> = paths
                    .par_iter()
                    .zip(&labels)
                    .zip(&indices)
                    .map(|((path, label), &index)| {
                        let clip = library::ClipFile {
                            label: label.clone(),
                            path: path.clone(),
                        };
                        let (motion, source) = library::read_clip(&clip, &o)?;
                        let samples = builder.samples(index, &motion, &source)?;
                        let track = builder.track(index, &motion, &source)?;
                        let offsets = builder.offsets_of(&motion);
                        Ok::<_, core::Error>((index, source, offsets, (samples, track)))
                    })
                    .collect();
                let mut failures = Vec::new();
                for (result, label) in mapped.into_iter().zip(labels) {
                    match result {
                        Ok((index, source, offsets, (samples, track))) => {
                            let path = paths[indices.iter().position(|&i| i == index).unwrap_or(0)]
                                .clone();
                            self.files.insert(
                                index,
                                (
                                    library::ClipFile {
                                        label: source.path.clone(),
                                        path,
                                    },
                                    o.clone(),
                                ),
                            );
                            builder.add_samples(index, source, offsets, samples);
                            builder.add_track(index, track);
                        }
                        Err(e) => {
                            failures.push((label, error_class(&e).to_string(), e.to_string()))
                        }
                    }
                }
                failures
            })
        });
        // Ctrl-C between batches: raised here (see `save`).
        py.check_signals()?;
        Ok(failures)
    }

    /// Every build setting, as a dict (the defaults with the given ones merged in).
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let builder = self
            .inner
            .as_ref()
            .ok_or_else(|| InvalidInputError::new_err("the build is already finished"))?;
        crate::settings::to_dict(py, builder.settings())
    }

    /// (cells, poses held, frames seen) so far.
    #[getter]
    fn progress(&self) -> (usize, usize, u64) {
        self.inner.as_ref().map_or((0, 0, 0), Builder::progress)
    }

    /// k-means per cell and assembly; the builder cannot be used afterwards.
    fn finish(&mut self, py: Python<'_>) -> PyResult<PyPoseDatabase> {
        let builder = self
            .inner
            .take()
            .ok_or_else(|| InvalidInputError::new_err("the build is already finished"))?;
        let files = std::mem::take(&mut self.files);
        let reload = |clip: u32| {
            let (file, overrides) = files
                .get(&clip)
                .ok_or_else(|| core::Error::invalid(format!("clip {clip} was never added")))?;
            library::read_clip(file, overrides)
        };
        let db = py
            .detach(|| {
                rayon::scope(|_| {
                    let reduced = builder.reduce()?;
                    crate::memory::release_free_memory();
                    reduced.complete(reload)
                })
            })
            .py_err()?;
        py.check_signals()?;
        Ok(PyPoseDatabase {
            inner: Arc::new(db),
        })
    }
}

/// The Python exception class name for a core error.
fn error_class(e: &core::Error) -> &'static str {
    match e {
        core::Error::Bvh { .. } => "BvhError",
        core::Error::Gltf { .. } => "GltfError",
        core::Error::Io { .. } => "FileError",
        core::Error::Rig(_) => "RigError",
        core::Error::Database { .. } => "DatabaseError",
        core::Error::InvalidInput(_) | core::Error::WrongLength(_) => "InvalidInputError",
        core::Error::Mismatch(_) => "MismatchError",
    }
}

/// Every clip of the `.bvh`, `.glb` and `.gltf` files under `inputs` (folders recursively),
/// sorted: (label, path) pairs; a glTF file of several animations gives `file.glb#k` labels. Paths come
/// back as `str`, not `pathlib.Path`: a library of many thousand clips would otherwise hold a
/// kilobyte of Python objects per clip for the whole build.
#[pyfunction]
pub fn find_clips(inputs: Vec<PathBuf>) -> PyResult<Vec<(String, std::ffi::OsString)>> {
    Ok(library::find_clips(&inputs)
        .py_err()?
        .into_iter()
        .map(|c| (c.label, c.path.into_os_string()))
        .collect())
}

/// The clips `find_clips` listed, read in parallel: (motion, blake3 as the database records it)
/// for each (label, path), `file.glb#k` read as animation k. The first error (in input order)
/// is raised.
#[pyfunction]
#[pyo3(signature = (clips, units = None, up = None, mapping = None))]
pub fn read_library_clips(
    py: Python<'_>,
    clips: Vec<(String, PathBuf)>,
    units: Option<&str>,
    up: Option<&str>,
    mapping: Option<PathBuf>,
) -> PyResult<Vec<(PyMotion, String)>> {
    let o = overrides(units, up, mapping)?;
    let read: Vec<_> = py.detach(|| {
        clips
            .into_par_iter()
            .map(|(label, path)| library::read_clip(&library::ClipFile { label, path }, &o))
            .collect()
    });
    read.into_iter()
        .map(|r| {
            r.map(|(inner, source)| (PyMotion { inner }, source.blake3))
                .py_err()
        })
        .collect()
}

/// Rig id of each file from its hierarchy alone, in parallel: (rig id or None, error or None).
#[pyfunction]
pub fn survey_rigs(py: Python<'_>, paths: Vec<PathBuf>) -> Vec<(Option<String>, Option<String>)> {
    py.detach(|| {
        paths
            .par_iter()
            .map(|p| match core::io::read_hierarchy(p) {
                Ok(h) => (Some(h.rig_id()), None),
                Err(e) => (None, Some(e.to_string())),
            })
            .collect()
    })
}

/// blake3 of a file's bytes, hex.
#[pyfunction]
pub fn hash_file(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    py.detach(|| library::hash_file(&path)).py_err()
}
