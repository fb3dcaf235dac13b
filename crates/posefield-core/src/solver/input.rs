//! What one step is asked ([`StepInput`]): a target per effector, the aims, what the root does.
//! Every front end (a [`Solver`](super::Solver), a [`SolverBatch`](super::SolverBatch), the
//! Python bindings, the C ABI) builds it here, from typed values or from flat arrays, so each
//! length and value is checked once, with one message, before anything moves.

use glam::{DQuat, DVec3};

use super::aims::Aims;
use super::checks::{check_vector, checked_transform, wrong_length};
use super::root::RootInput;
use crate::error::{Error, Result};
use crate::pose::Transform;

/// One step's inputs (world space, rig units), checked: one finite target per effector,
/// well-formed aims, a usable root. Its buffers are reused from step to step.
///
/// ```
/// # use posefield_core::solver::{FlatRoot, FlatStep, StepInput};
/// let mut input = StepInput::default();
/// let flat = FlatStep { targets: &[0.0, 100.0, 20.0], ..FlatStep::default() };
/// input.read(1, &flat).unwrap();
/// assert_eq!(input.targets().len(), 1);
/// let nan = FlatStep { targets: &[f64::NAN, 0.0, 0.0], ..FlatStep::default() };
/// assert!(input.read(1, &nan).unwrap_err().to_string().contains("finite"));
/// let short = FlatStep { targets: &[0.0; 3], root: FlatRoot::Given(&[0.0; 6]), ..FlatStep::default() };
/// assert!(input.read(1, &short).unwrap_err().to_string().contains("root: 6 given"));
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepInput {
    targets: Vec<DVec3>,
    aims: Aims,
    root: RootInput,
}

/// A step as flat arrays, as bindings hold it (world space, rig units).
#[derive(Clone, Copy, Debug)]
pub struct FlatStep<'a> {
    /// 3 numbers (x, y, z) per effector.
    pub targets: &'a [f64],
    /// 4 numbers (x, y, z, w) per effector, each its world rotation (an effector's 4 zeros: no
    /// goal for it), or none.
    pub orientations: &'a [f64],
    /// How much meeting an orientation matters against the position (1: as much).
    pub orientation_weight: f64,
    /// A world point the look-at joint faces (3 numbers), or none.
    pub look_at: &'a [f64],
    /// What the root does.
    pub root: FlatRoot<'a>,
}

impl Default for FlatStep<'_> {
    fn default() -> Self {
        FlatStep {
            targets: &[],
            orientations: &[],
            orientation_weight: 1.0,
            look_at: &[],
            root: FlatRoot::Keep,
        }
    }
}

/// What a step does with the root, as flat arrays: a transform is 7 numbers (x, y, z, qx, qy,
/// qz, qw).
#[derive(Clone, Copy, Debug, Default)]
pub enum FlatRoot<'a> {
    /// See [`RootInput::Keep`].
    #[default]
    Keep,
    /// See [`RootInput::Given`].
    Given(&'a [f64]),
    /// See [`RootInput::Ground`].
    Ground(&'a [f64]),
}

impl StepInput {
    /// A step toward `targets` meeting `aims`, the root as `root` says; checked for
    /// `effectors` effectors.
    pub fn new(
        effectors: usize,
        targets: &[DVec3],
        aims: &Aims,
        root: RootInput,
    ) -> Result<StepInput> {
        let mut input = StepInput::default();
        input.set(effectors, targets, aims, root)?;
        Ok(input)
    }

    /// [`StepInput::new`] into this one's buffers. An error leaves the input unusable until it
    /// is set again.
    pub fn set(
        &mut self,
        effectors: usize,
        targets: &[DVec3],
        aims: &Aims,
        root: RootInput,
    ) -> Result<()> {
        check_targets(targets, effectors)?;
        aims.check(effectors)?;
        self.root = checked_root(root)?;
        self.targets.clear();
        self.targets.extend_from_slice(targets);
        self.aims.orientations.clone_from(&aims.orientations);
        self.aims.look_at = aims.look_at;
        Ok(())
    }

    /// The step `flat` holds, for `effectors` effectors, into this one's buffers (no allocation
    /// once they have grown): every length and value checked.
    pub fn read(&mut self, effectors: usize, flat: &FlatStep) -> Result<()> {
        let expected = 3 * effectors;
        if flat.targets.len() != expected {
            return Err(wrong_length(
                "targets",
                flat.targets.len(),
                &format!("{expected} (x, y, z for each of {effectors} effector(s))"),
            ));
        }
        let w = flat.orientation_weight;
        check_weight(w)?;
        self.targets.clear();
        self.targets
            .extend(flat.targets.chunks_exact(3).map(DVec3::from_slice));
        check_targets(&self.targets, effectors)?;
        read_orientations(flat.orientations, effectors, w, &mut self.aims.orientations)?;
        self.aims.look_at = match flat.look_at.len() {
            0 => None,
            3 => Some(DVec3::from_slice(flat.look_at)),
            n => return Err(wrong_length("look_at", n, "3 (x, y, z) or 0 for none")),
        };
        self.aims.check(effectors)?;
        self.root = checked_root(flat_root(flat.root)?)?;
        Ok(())
    }

    /// The targets, one per effector.
    pub fn targets(&self) -> &[DVec3] {
        &self.targets
    }

    /// The aims.
    pub fn aims(&self) -> &Aims {
        &self.aims
    }

    /// What the root does (a transform given is normalised).
    pub fn root(&self) -> RootInput {
        self.root
    }

    /// The same step with the root as `root` says (checked).
    pub fn with_root(&mut self, root: RootInput) -> Result<()> {
        self.root = checked_root(root)?;
        Ok(())
    }
}

/// Checks an orientation weight: finite and non-negative, whether or not a goal is given.
pub(super) fn check_weight(w: f64) -> Result<()> {
    if w.is_finite() && w >= 0.0 {
        return Ok(());
    }
    Err(Error::invalid(format!(
        "orientation_weight must be finite and non-negative, got {w}"
    )))
}

fn check_targets(targets: &[DVec3], effectors: usize) -> Result<()> {
    if targets.len() != effectors {
        return Err(Error::invalid(format!(
            "{} targets given for {effectors} effectors",
            targets.len(),
        )));
    }
    targets.iter().try_for_each(|t| check_vector(*t, "target"))
}

/// Orientation goals from 4 numbers per effector (an effector's 4 zeros: none), or none.
fn read_orientations(
    values: &[f64],
    effectors: usize,
    weight: f64,
    out: &mut Vec<Option<(DQuat, f64)>>,
) -> Result<()> {
    out.clear();
    if values.is_empty() {
        return Ok(());
    }
    if values.len() != 4 * effectors {
        return Err(wrong_length(
            "orientations",
            values.len(),
            &format!(
                "{} (x, y, z, w for each of {effectors} effector(s)) or 0 for none",
                4 * effectors
            ),
        ));
    }
    out.extend(values.chunks_exact(4).map(|q| {
        let none = q.iter().all(|&v| v == 0.0);
        (!none).then(|| (DQuat::from_xyzw(q[0], q[1], q[2], q[3]), weight))
    }));
    Ok(())
}

fn flat_root(root: FlatRoot) -> Result<RootInput> {
    let seven = |values: &[f64]| match values.len() {
        7 => Ok(Transform::new(
            DQuat::from_xyzw(values[3], values[4], values[5], values[6]),
            DVec3::new(values[0], values[1], values[2]),
        )),
        n => Err(wrong_length("root", n, "7 (x, y, z, qx, qy, qz, qw)")),
    };
    Ok(match root {
        FlatRoot::Keep => RootInput::Keep,
        FlatRoot::Given(values) => RootInput::Given(seven(values)?),
        FlatRoot::Ground(values) => RootInput::Ground(seven(values)?),
    })
}

/// The root input with its transform checked and normalised.
fn checked_root(root: RootInput) -> Result<RootInput> {
    Ok(match root {
        RootInput::Keep => RootInput::Keep,
        RootInput::Given(t) => RootInput::Given(checked_transform(t, "root")?),
        RootInput::Ground(t) => RootInput::Ground(checked_transform(t, "ground")?),
    })
}
