//! Solver and the evaluation inner loop for Python.

use std::sync::Arc;

use glam::{DQuat, DVec3};
use numpy::{PyArray1, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use posefield_core::pose::Transform;
use posefield_core::solver::{Aims, FlatRoot, FlatStep, Method, RootInput, Solver, SolverSettings};
use posefield_core::Motion;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{points, quats, vecs, NdArray};
use crate::errors::{IntoPy, InvalidInputError};
use crate::motion::{PyMotion, PyPose, PySkeleton};
use crate::settings::{from_kwargs, to_dict};

/// Settings from keyword arguments (names as in `SolverSettings`), unknown names rejected.
pub(crate) fn settings(
    method: &str,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<SolverSettings> {
    let mut s: SolverSettings = from_kwargs(kwargs)?;
    s.step.method = Method::parse(method).py_err()?;
    Ok(s)
}

/// Any array-like (list, tuple, numpy array of any shape) as flat f64 values.
pub(crate) fn flat(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    Ok(shaped(value, what)?.0)
}

/// Any array-like as flat f64 values (row-major) and its shape.
pub(crate) fn shaped(value: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let np = value.py().import("numpy")?;
    let array = np
        .call_method1("asarray", (value, "float64"))
        .map_err(|_| InvalidInputError::new_err(format!("{what} must be numbers")))?;
    let array: PyReadonlyArrayDyn<'_, f64> = array.extract()?;
    let shape = array.shape().to_vec();
    let values = match array.as_slice() {
        Ok(contiguous) => contiguous.to_vec(),
        Err(_) => array.as_array().iter().copied().collect(),
    };
    Ok((values, shape))
}

fn root_from(root: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Transform>> {
    let Some(root) = root.filter(|r| !r.is_none()) else {
        return Ok(None);
    };
    let values = flat(root, "root")?;
    match values.len() {
        7 => Ok(Some(Transform::new(
            DQuat::from_xyzw(values[3], values[4], values[5], values[6]),
            DVec3::new(values[0], values[1], values[2]),
        ))),
        16 => {
            // A 4x4 matrix, row-major (numpy's layout): rotation in the upper 3x3, translation in
            // the last column.
            let m =
                glam::DMat4::from_cols_array(&values.try_into().unwrap_or([0.0; 16])).transpose();
            let (_, rotation, translation) = m.to_scale_rotation_translation();
            Ok(Some(Transform::new(rotation, translation)))
        }
        n => Err(InvalidInputError::new_err(format!(
            "root must be 7 numbers (x, y, z, qx, qy, qz, qw) or a 4x4 matrix, got {n} values"
        ))),
    }
}

pub fn seven(t: Transform) -> [f64; 7] {
    let (p, q) = (t.translation, t.rotation);
    [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
}

pub(crate) fn transform7(c: &[f64]) -> Transform {
    Transform::new(
        DQuat::from_xyzw(c[3], c[4], c[5], c[6]),
        DVec3::new(c[0], c[1], c[2]),
    )
}

/// A step's targets as flat numbers (3 per effector: the step checks how many).
fn targets_of(target: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    // Fast path for what a step is usually given: three numbers in a list, tuple or 1-D array.
    if let Ok(v) = target.extract::<[f64; 3]>() {
        return Ok(v.to_vec());
    }
    flat(target, "target")
}

/// Orientation goals as the core's flat step takes them: 4 numbers per effector, 4 zeros for
/// an effector without a goal; none for no goals.
fn flat_orientations(goals: &[Option<(DQuat, f64)>]) -> Vec<f64> {
    let four = |g: &Option<(DQuat, f64)>| g.map_or([0.0; 4], |(q, _)| q.to_array());
    goals.iter().flat_map(four).collect()
}

/// One orientation from 4 numbers (x, y, z, w) or a 3x3 rotation matrix (row-major).
fn orientation_from(values: &[f64], what: &str) -> PyResult<DQuat> {
    match values.len() {
        // Four zeros would read as no goal in the core's flat step: say what they are.
        4 if values.iter().all(|&v| v == 0.0) => Err(InvalidInputError::new_err(format!(
            "{what} must be a finite unit quaternion (x, y, z, w), got (0, 0, 0, 0)"
        ))),
        4 => Ok(DQuat::from_xyzw(values[0], values[1], values[2], values[3])),
        9 => {
            let rows = glam::DMat3::from_cols_slice(values).transpose();
            let gram = rows.transpose() * rows;
            let off = (gram - glam::DMat3::IDENTITY).to_cols_array();
            if !values.iter().all(|v| v.is_finite())
                || off.iter().any(|v| v.abs() > 1e-3)
                || rows.determinant() <= 0.0
            {
                return Err(InvalidInputError::new_err(format!(
                    "{what} must be a rotation matrix (orthonormal, determinant 1)"
                )));
            }
            Ok(DQuat::from_mat3(&rows))
        }
        n => Err(InvalidInputError::new_err(format!(
            "{what} must be a quaternion (x, y, z, w) or a 3x3 matrix, got {n} numbers"
        ))),
    }
}

/// The step's orientation goals: for one effector a quaternion or matrix; for several a
/// sequence with one per effector (None where it has none). Each weighs `weight`.
fn orientations_from(
    value: Option<&Bound<'_, PyAny>>,
    effectors: usize,
    weight: f64,
) -> PyResult<Vec<Option<(DQuat, f64)>>> {
    let Some(value) = value.filter(|v| !v.is_none()) else {
        return Ok(Vec::new());
    };
    if effectors == 1 {
        let q = orientation_from(&flat(value, "orientation")?, "orientation")?;
        return Ok(vec![Some((q, weight))]);
    }
    let items: Vec<Bound<'_, PyAny>> = value
        .try_iter()
        .map_err(|_| InvalidInputError::new_err("orientation must be one entry per effector"))?
        .collect::<PyResult<_>>()?;
    if items.len() != effectors {
        return Err(InvalidInputError::new_err(format!(
            "orientation must have one entry per effector ({effectors}), got {}",
            items.len()
        )));
    }
    items
        .iter()
        .enumerate()
        .map(|(k, item)| {
            if item.is_none() {
                return Ok(None);
            }
            let what = format!("orientation {k}");
            Ok(Some((
                orientation_from(&flat(item, &what)?, &what)?,
                weight,
            )))
        })
        .collect()
}

/// Look-at points for `frames` frames: none, one for all (3 numbers), or one per frame.
fn look_points(value: Option<&Bound<'_, PyAny>>, frames: usize) -> PyResult<Vec<DVec3>> {
    let Some(value) = value.filter(|v| !v.is_none()) else {
        return Ok(Vec::new());
    };
    let v = flat(value, "look_at")?;
    if v.len() != 3 && v.len() != 3 * frames {
        return Err(InvalidInputError::new_err(format!(
            "look_at must be a point (3 numbers) or one per frame ({frames}, 3), got {} numbers",
            v.len()
        )));
    }
    Ok(points(&v))
}

/// What one step did.
#[pyclass(name = "StepReport", module = "posefield._core", frozen, get_all)]
#[derive(Clone, Copy)]
pub struct StepReport {
    /// IK iterations run.
    iterations: usize,
    /// Largest distance from an effector to its target after the step, cm.
    residual_cm: f64,
    /// Every target was met (within 0.5 cm); false means valid but out of reach.
    reached: bool,
    /// Candidates that attracted the pose this step.
    candidates: usize,
    /// Largest angle between an effector and its orientation goal after the step, degrees (0
    /// without goals).
    orientation_error_deg: f64,
    /// Angle between the gaze and the look-at point after the step, degrees (0 without one).
    look_at_error_deg: f64,
}

impl From<posefield_core::solver::Solution> for StepReport {
    fn from(s: posefield_core::solver::Solution) -> Self {
        StepReport {
            iterations: s.iterations,
            residual_cm: s.residual_cm,
            reached: s.reached,
            candidates: s.candidates,
            orientation_error_deg: s.orientation_error_deg,
            look_at_error_deg: s.look_at_error_deg,
        }
    }
}

#[pymethods]
impl StepReport {
    fn __repr__(&self) -> String {
        format!(
            "StepReport(iterations={}, residual_cm={:.4}, reached={}, candidates={}, \
             orientation_error_deg={:.4}, look_at_error_deg={:.4})",
            self.iterations,
            self.residual_cm,
            if self.reached { "True" } else { "False" },
            self.candidates,
            self.orientation_error_deg,
            self.look_at_error_deg
        )
    }
}

/// Potential-field guided IK that keeps its state across steps.
#[pyclass(name = "Solver", module = "posefield._core")]
pub struct PySolver {
    inner: Solver,
    skeleton: Arc<posefield_core::Skeleton>,
    last: Option<posefield_core::solver::Solution>,
}

#[pymethods]
impl PySolver {
    /// A solver on `db`; `method` is "apf", "dls" or "nearest"; `character` the skeleton to
    /// animate (a `Skeleton`, a `Motion` whose first frame gives the fingers and face their pose,
    /// or a path to a BVH file; default the database's own character): the database is
    /// retargeted onto it here, once. Keyword settings as in `SolverSettings` (e.g.
    /// `max_iterations=20`, `radius_cm=15`). `db` may be a `Rig` instead: the solver shares it
    /// (no retargeting, no `character`), and its keyword settings are the character's own.
    #[new]
    #[pyo3(signature = (db, method = "apf", character = None, **kwargs))]
    fn new(
        py: Python<'_>,
        db: &Bound<'_, PyAny>,
        method: &str,
        character: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let inner = match crate::rig::DatabaseOrRig::of(db, character)? {
            crate::rig::DatabaseOrRig::Rig(rig) => {
                let s = crate::rig::step_settings_on(&rig, method, kwargs)?;
                Solver::on_rig(rig, s).py_err()?
            }
            crate::rig::DatabaseOrRig::Database(db) => {
                let s = settings(method, kwargs)?;
                let character = crate::character::character_from(py, &db, character)?;
                py.detach(|| Solver::with_character(db, character, s))
                    .py_err()?
            }
        };
        let skeleton = Arc::new(inner.character().skeleton().clone());
        Ok(PySolver {
            inner,
            skeleton,
            last: None,
        })
    }

    /// The character the solver animates.
    #[getter]
    fn character(&self) -> PySkeleton {
        PySkeleton::of(self.inner.character().skeleton())
    }

    /// The settings as a dict.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_dict(py, &self.inner.settings())
    }

    /// Back to the neutral pose (or `pose`'s joint rotations) at `root`, the root's world
    /// transform as for `step` (default: the default root; `pose`'s own root placement is not
    /// taken): a step that keeps the root keeps this one, and `effector_positions` and
    /// `effector_rotations` are those of the body there. In full-body mode the root's point on
    /// the floor and heading become its ground.
    #[pyo3(signature = (pose = None, root = None))]
    fn reset(&mut self, pose: Option<&PyPose>, root: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let root = root_from(root)?;
        self.last = None;
        self.inner.reset_at(pose.map(|p| &p.inner), root).py_err()
    }

    /// One time step toward `target` (world, rig units): 3 numbers for one effector, or an
    /// (effectors, 3) array for several. Keywords only (`root` stays second, as it always
    /// was): `orientation`: the effector's world rotation as a
    /// quaternion (x, y, z, w) or a 3x3 matrix (for several effectors one per effector, None
    /// where it has none), met with `orientation_weight` (1: as much as the position).
    /// `look_at`: a world point the head faces. `root`: the root's world transform as
    /// (x, y, z, qx, qy, qz, qw) or a 4x4 matrix; by default the root stays (in full-body mode:
    /// it is solved). `ground` (full body): the root's point on the floor and its heading, as
    /// (x, y, z, qx, qy, qz, qw); height and tilt are then solved. Returns the pose.
    #[pyo3(signature = (target, root = None, ground = None, *, orientation = None, look_at = None, orientation_weight = 1.0))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        target: &Bound<'_, PyAny>,
        root: Option<&Bound<'_, PyAny>>,
        ground: Option<&Bound<'_, PyAny>>,
        orientation: Option<&Bound<'_, PyAny>>,
        look_at: Option<&Bound<'_, PyAny>>,
        orientation_weight: f64,
    ) -> PyResult<PyPose> {
        let e = self.inner.effectors().len();
        let targets = targets_of(target)?;
        let orientations = flat_orientations(&orientations_from(orientation, e, 1.0)?);
        let look_at = match look_at.filter(|p| !p.is_none()) {
            Some(p) => flat(p, "look_at")?,
            None => Vec::new(),
        };
        let (root, ground) = (root_from(root)?.map(seven), root_from(ground)?.map(seven));
        let root = match (&root, &ground) {
            (Some(_), Some(_)) => {
                return Err(InvalidInputError::new_err("give root or ground, not both"))
            }
            (Some(r), None) => FlatRoot::Given(r),
            (None, Some(g)) => FlatRoot::Ground(g),
            (None, None) => FlatRoot::Keep,
        };
        let step = FlatStep {
            targets: &targets,
            orientations: &orientations,
            orientation_weight,
            look_at: &look_at,
            root,
        };
        let solution = py.detach(|| self.inner.step_flat(&step)).py_err()?;
        self.last = Some(solution);
        Ok(PyPose {
            inner: self.inner.pose(),
            skeleton: self.skeleton.clone(),
        })
    }

    /// Steps through `targets` — (frames, 3) for one effector, (frames, effectors, 3) for
    /// several — with `roots` (frames, 7) if given, the head looking at `look_at` (a world point,
    /// or one per frame) if given; returns a motion at `frame_time` (default the settings' frame
    /// time).
    #[pyo3(signature = (targets, roots = None, frame_time = None, look_at = None))]
    fn follow(
        &mut self,
        py: Python<'_>,
        targets: &Bound<'_, PyAny>,
        roots: Option<&Bound<'_, PyAny>>,
        frame_time: Option<f64>,
        look_at: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyMotion> {
        let e = self.inner.effectors().len();
        let values = flat(targets, "targets")?;
        if values.len() % (3 * e) != 0 || values.iter().any(|v| !v.is_finite()) {
            return Err(InvalidInputError::new_err(format!(
                "targets must have shape (frames, {e}, 3) for {e} effector(s) and be finite"
            )));
        }
        let targets = points(&values);
        let frames = targets.len() / e;
        let roots: Option<Vec<Transform>> = match roots.filter(|r| !r.is_none()) {
            Some(r) => {
                let values = flat(r, "roots")?;
                if values.len() != 7 * frames {
                    return Err(InvalidInputError::new_err(
                        "roots must have shape (frames, 7): x, y, z, qx, qy, qz, qw",
                    ));
                }
                Some(values.chunks_exact(7).map(transform7).collect())
            }
            None => None,
        };
        let looks = look_points(look_at, frames)?;
        let frame_time = frame_time.unwrap_or(self.inner.rig().settings().frame_time_s);
        let inner = &mut self.inner;
        let motion = py.detach(|| -> posefield_core::Result<Motion> {
            let mut poses = Vec::with_capacity(frames);
            let mut aims = Aims::default();
            for f in 0..frames {
                let input = roots
                    .as_ref()
                    .map_or(RootInput::Keep, |r| RootInput::Given(r[f]));
                aims.look_at = looks.get(f).or(looks.first()).copied();
                inner.step_aimed(&targets[f * e..(f + 1) * e], &aims, input)?;
                poses.push(inner.pose());
            }
            Motion::from_poses(inner.character().skeleton().clone(), frame_time, &poses)
        });
        Ok(PyMotion {
            inner: motion.py_err()?,
        })
    }

    /// The effector joints' names (of the character's rig), in target order.
    #[getter]
    fn effectors(&self) -> Vec<String> {
        crate::rig::effector_names(self.inner.rig())
    }

    /// Whether the body is kept within the learned limits: the `limits` setting, on a character
    /// of a rig the database's library holds (on another rig they stay off).
    #[getter]
    fn limits_on(&self) -> bool {
        self.inner.limits_on()
    }

    /// Every effector's distance to its target after the last step, cm.
    #[getter]
    fn residuals_cm(&self) -> Vec<f64> {
        self.inner.residuals_cm().to_vec()
    }

    /// Every effector's world position now, (effectors, 3).
    #[getter]
    fn effector_positions<'py>(&mut self, py: Python<'py>) -> NdArray<'py> {
        let p = self.inner.effector_positions();
        vecs(py, &p, &[p.len(), 3])
    }

    /// Every effector's world rotation now, (effectors, 4) quaternions (x, y, z, w).
    #[getter]
    fn effector_rotations<'py>(&mut self, py: Python<'py>) -> NdArray<'py> {
        let q = self.inner.effector_rotations();
        quats(py, &q, &[q.len(), 4])
    }

    /// The look-at joint's name (of the character's rig) and its forward axis in the joint's
    /// own frame; None when the character has no head.
    #[getter]
    fn gaze(&self) -> Option<(String, [f64; 3])> {
        let gaze = self.inner.gaze()?;
        let joint = self.inner.character().body().full_joints()[gaze.joint];
        let name = self.inner.character().skeleton().name(joint).to_string();
        Some((name, gaze.axis.to_array()))
    }

    /// The current pose.
    #[getter]
    fn pose(&self) -> PyPose {
        PyPose {
            inner: self.inner.pose(),
            skeleton: self.skeleton.clone(),
        }
    }

    /// The effector's world position now.
    #[getter]
    fn effector_position(&mut self) -> [f64; 3] {
        self.inner.effector_position().to_array()
    }

    /// The (first) effector joint's name (of the character's rig).
    #[getter]
    fn effector(&self) -> String {
        let joint = self.inner.effector_joints()[0];
        self.inner.character().skeleton().name(joint).to_string()
    }

    /// The root's world transform now: (x, y, z, qx, qy, qz, qw).
    #[getter]
    fn root(&self) -> [f64; 7] {
        seven(self.inner.root())
    }

    /// The character frame's world transform now (x the character's left, y up, z forward, at
    /// the root): (x, y, z, qx, qy, qz, qw).
    #[getter]
    fn character_frame(&self) -> [f64; 7] {
        seven(self.inner.world_from_character())
    }

    /// The effectors' positions in every stored pose, in the world with the root where it is
    /// now (rig units): the reach volume the database shows, shape (poses, effectors, 3).
    #[getter]
    fn reach_volume<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        let root = self.inner.root();
        let e = self.inner.effectors().len();
        let world: Vec<DVec3> = self
            .inner
            .stored_effector_positions()
            .iter()
            .map(|&p| root.point(p))
            .collect();
        crate::convert::vecs(py, &world, &[world.len() / e.max(1), e, 3])
    }

    /// What the match stage played at the last step (`motion_matching` on a three-point body
    /// with a free root over a database with a motion index), else None.
    #[getter]
    fn matched(&self) -> Option<crate::matching::PyMatchView> {
        let view = self.inner.state().matched(self.inner.rig())?;
        Some(crate::matching::PyMatchView::of(
            &view,
            self.inner.database(),
        ))
    }

    /// What the last step did (None before any step).
    #[getter]
    fn last_step(&self) -> Option<StepReport> {
        self.last.map(StepReport::from)
    }

    /// The current candidates' poses on the character, every joint's world position with the root
    /// where it is now: shape (candidates, joints, 3).
    #[getter]
    fn candidate_positions<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        let weights = self.inner.weights();
        let joints = self.inner.character().skeleton().len();
        let all: Vec<DVec3> = weights
            .iter()
            .flat_map(|w| self.inner.stored_pose_positions(w.pose as usize))
            .collect();
        crate::convert::vecs(py, &all, &[weights.len(), joints, 3])
    }

    /// The current candidates and their importance: (pose indices, weights).
    #[getter]
    fn candidates<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<f64>>) {
        let w = self.inner.weights();
        (
            PyArray1::from_vec(py, w.iter().map(|w| w.pose as i64).collect()),
            PyArray1::from_vec(py, w.iter().map(|w| w.weight).collect()),
        )
    }
}
