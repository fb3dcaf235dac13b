//! The runtime: a [`Solver`] keeps the character's pose across steps; each step takes the
//! effectors' targets (and optionally the root) in world space and moves the pose.
//!
//! ```
//! # use std::sync::Arc;
//! # use glam::DVec3;
//! # use posefield_core::{io::bvh, offline::{Builder, BuildSettings, SourceClip}};
//! # use posefield_core::solver::{Solver, SolverSettings};
//! # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/arm_yup_cm.bvh");
//! # let motion = bvh::read(path, &Default::default()).unwrap();
//! # let mut builder = Builder::new(BuildSettings::default(), motion.skeleton()).unwrap();
//! # builder.add(0, &motion, SourceClip::of("a.bvh", "00".repeat(32), &motion)).unwrap();
//! let db = Arc::new(builder.finish().unwrap());
//! let mut solver = Solver::new(db, SolverSettings::default()).unwrap();
//! let hand = solver.effector_position();
//! let solution = solver.step(hand + DVec3::new(0.0, 10.0, 5.0), None).unwrap();
//! assert!(solution.residual_cm < 0.01);
//! ```
//!
//! A solver is a [`Rig`] (what every character of a database and character shares, read
//! only), one character's [`State`] and its settings; a step is a pipeline of stages over them,
//! read top to bottom in `step.rs`: retrieve the candidates near the targets, weigh them
//! ([`Weighted`]), attract every joint (and, in full-body mode, the root's height and tilt)
//! toward their blend, reach (DLS makes the effectors meet their targets within the learned
//! limits, the spine helping a little), carry the body on its legs.

mod aims;
mod attract;
mod batch;
mod carry;
mod feet;
mod frame;
mod free_root;
pub mod ik;
mod legs;
mod look_at;
mod reach;
mod retrieve;
mod rig;
mod root;
mod settings;
mod setup;
mod speed;
mod state;
mod step;
mod within_limits;

use std::sync::Arc;

use glam::{DQuat, DVec3};

pub use aims::Aims;
pub use batch::{SolverBatch, MAX_CHARACTERS, MAX_THREADS, SHARED_SETTINGS};
pub use ik::chain::Chain;
pub use ik::{IkParams, IkReport, OrientationGoal};
pub use look_at::{no_gaze, Gaze};
pub use rig::Rig;
pub use state::State;

pub use crate::field::importance::Weighted;
pub use crate::field::FieldData;
pub use root::RootInput;
pub use settings::{Method, SolverSettings};

use crate::character::Character;
use crate::database::PoseDatabase;
use crate::error::{Error, Result};
use crate::pose::{Pose, Transform};
use crate::settings::Settings;
use crate::skeleton::Skeleton;
use step::Scratch;

/// Largest coordinate accepted for targets and roots (rig units): far beyond any scene, small
/// enough that squares stay finite.
const HUGE: f64 = 1e7;

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Solution {
    /// IK iterations run.
    pub iterations: usize,
    /// Largest distance from an effector to its target after the step, cm.
    pub residual_cm: f64,
    /// Every target was met (within 0.5 cm): false means valid but out of reach.
    pub reached: bool,
    /// Candidates that attracted the pose this step.
    pub candidates: usize,
    /// Largest angle between an effector's rotation and its orientation goal after the step,
    /// degrees (0 without goals).
    pub orientation_error_deg: f64,
    /// Angle between the look-at joint's forward axis and the direction to the look-at point
    /// after the step, degrees (0 without one).
    pub look_at_error_deg: f64,
}

/// Keeps one character's pose between steps and moves it toward targets: a [`Rig`], the
/// character's [`State`] and settings, and its step's scratch.
pub struct Solver {
    rig: Arc<Rig>,
    settings: SolverSettings,
    state: State,
    scratch: Scratch,
}

impl Solver {
    /// A solver on `db` animating its default character, starting at the neutral pose.
    pub fn new(db: Arc<PoseDatabase>, settings: SolverSettings) -> Result<Solver> {
        let character = Arc::new(db.character().clone());
        Solver::with_character(db, character, settings)
    }

    /// A solver on `db` animating `character` (any rig with the database's effectors): the
    /// database's poses are retargeted onto it once, here.
    pub fn with_character(
        db: Arc<PoseDatabase>,
        character: Arc<Character>,
        settings: SolverSettings,
    ) -> Result<Solver> {
        let rig = Arc::new(Rig::new(db, character, &settings)?);
        Solver::on_rig(rig, settings)
    }

    /// A solver on a rig shared with others; `settings` must agree with the rig's on the
    /// [`SHARED_SETTINGS`].
    pub fn on_rig(rig: Arc<Rig>, settings: SolverSettings) -> Result<Solver> {
        settings.validate()?;
        batch::check_shared(rig.settings(), &settings)?;
        Ok(Solver {
            state: State::new(&rig),
            rig,
            settings,
            scratch: Scratch::default(),
        })
    }

    /// The rig.
    pub fn rig(&self) -> &Arc<Rig> {
        &self.rig
    }

    /// The settings.
    pub fn settings(&self) -> &SolverSettings {
        &self.settings
    }

    /// The database.
    pub fn database(&self) -> &Arc<PoseDatabase> {
        self.rig.database()
    }

    /// The character the solver animates.
    pub fn character(&self) -> &Arc<Character> {
        self.rig.character()
    }

    /// The skeleton the solver moves: the character's compact body (joint 0 its root).
    pub fn skeleton(&self) -> &Skeleton {
        self.rig.skeleton()
    }

    /// The shared field data.
    pub fn field(&self) -> &Arc<FieldData> {
        self.rig.field()
    }

    /// The look-at joint and its forward axis (None when the body has no head).
    pub fn gaze(&self) -> Option<&Gaze> {
        self.rig.gaze()
    }

    /// The effector joints (of the body), in target order.
    pub fn effectors(&self) -> &[usize] {
        self.rig.effectors()
    }

    /// The effector joints of the character's rig, in target order.
    pub fn effector_joints(&self) -> Vec<usize> {
        self.rig.effector_joints()
    }

    /// The IK chain of the first effector (without spine help).
    pub fn chain(&self) -> Chain {
        self.rig.chain()
    }

    /// Whether this solver keeps the body within the learned limits: the `limits` setting, on a
    /// character of a rig the library showed ([`FieldData::limits_learned`]).
    pub fn limits_on(&self) -> bool {
        self.rig.limits_on(&self.settings)
    }

    /// Back to the neutral pose (or `pose`, a pose of the character's rig) at `root`
    /// (`world_from_root`; `None`: the default root): as if the last step had left it there, so
    /// that a step keeping the root keeps this one. In full-body mode the root's point on the
    /// floor and heading become the ground frame, its height and tilt the root above it.
    pub fn reset_at(&mut self, pose: Option<&Pose>, root: Option<Transform>) -> Result<()> {
        let root = root.map(|r| checked_transform(r, "root")).transpose()?;
        self.reset(pose)?;
        let Some(root) = root else {
            return Ok(());
        };
        if !self.settings.full_body {
            self.state.anchor = root;
            return Ok(());
        }
        self.state.anchor = self.rig.ground_under(root);
        self.state.root_in_anchor = self.state.anchor.inverse().mul(&root);
        Ok(())
    }

    /// Back to the neutral pose (or `pose`, a pose of the character's rig) and the default root.
    pub fn reset(&mut self, pose: Option<&Pose>) -> Result<()> {
        let joints = self.character().skeleton().len();
        if let Some(pose) = pose {
            if pose.len() != joints || !pose.is_valid() {
                return Err(Error::invalid(format!(
                    "reset pose must have {joints} joints of unit rotations and finite values"
                )));
            }
        }
        self.state.reset(&self.rig);
        if let Some(pose) = pose {
            let full = self.rig.character.body().full_joints();
            for &j in &self.rig.field.moved {
                self.state.rotations[j] = pose.rotations[full[j]].normalize();
            }
        }
        Ok(())
    }

    /// One time step toward `target` (the first effector's, world space, rig units); `root`
    /// (`world_from_root`) moves the character's root, which otherwise stays where it is.
    pub fn step(&mut self, target: DVec3, root: Option<Transform>) -> Result<Solution> {
        self.step_many(&[target], root.map_or(RootInput::Keep, RootInput::Given))
    }

    /// One time step toward one target per effector (world space, rig units).
    pub fn step_many(&mut self, targets: &[DVec3], root: RootInput) -> Result<Solution> {
        self.step_aimed(targets, &Aims::default(), root)
    }

    /// One time step toward one target per effector (world space, rig units), meeting the
    /// `aims` too: effector orientations, a point to look at. An error changes nothing.
    pub fn step_aimed(
        &mut self,
        targets: &[DVec3],
        aims: &Aims,
        root: RootInput,
    ) -> Result<Solution> {
        let (rig, settings) = (&self.rig, &self.settings);
        step::step(
            rig,
            settings,
            &mut self.state,
            &mut self.scratch,
            targets,
            aims,
            root,
        )
    }

    /// Every effector's distance to its target after the last step, cm.
    pub fn residuals_cm(&self) -> &[f64] {
        &self.state.residuals_cm
    }

    /// The first effector's world position now.
    pub fn effector_position(&self) -> DVec3 {
        self.effector_positions()[0]
    }

    /// Every effector's world position now.
    pub fn effector_positions(&self) -> Vec<DVec3> {
        let all = self.state.effector_transforms(&self.rig);
        all.iter().map(|t| t.translation).collect()
    }

    /// Every effector's world rotation now (what an orientation goal asks of it).
    pub fn effector_rotations(&self) -> Vec<DQuat> {
        let all = self.state.effector_transforms(&self.rig);
        all.iter().map(|t| t.rotation).collect()
    }

    /// The root's world transform now.
    pub fn root(&self) -> Transform {
        self.state.world_from_root()
    }

    /// The heading frame under `world_from_root` (what [`RootInput::Ground`] takes).
    pub fn ground_under(&self, world_from_root: Transform) -> Transform {
        self.rig.ground_under(world_from_root)
    }

    /// The character frame's world transform now (`x` the character's left, `y` up, `z`
    /// forward, at the root).
    pub fn world_from_character(&self) -> Transform {
        self.character().world_from_character(self.root())
    }

    /// Where the solver's effectors are in every stored pose, in the root's space (rig units):
    /// the reach volume the database shows, `poses × effectors`.
    pub fn stored_effector_positions(&self) -> &[DVec3] {
        self.rig.field.positions.flat()
    }

    /// Every joint's world position (the character's rig) in stored pose `p`, the root where it is
    /// now: a candidate drawn where the character stands.
    pub fn stored_pose_positions(&self, p: usize) -> Vec<DVec3> {
        let (rotations, translations) = self
            .character()
            .full_pose(self.rig.field.stored.row(p), self.root());
        let skeleton = self.character().skeleton();
        let mut frames = vec![Transform::IDENTITY; skeleton.len()];
        crate::pose::world_from_joints(skeleton.parents(), &rotations, &translations, &mut frames);
        frames.iter().map(|t| t.translation).collect()
    }

    /// The candidates that attracted the pose in the last step, with their importance.
    pub fn weights(&self) -> &[Weighted] {
        &self.scratch.work.weights
    }

    /// The body's local rotations (the root, joint 0, at identity): the pose in the root's space.
    pub fn root_space_rotations(&self) -> &[DQuat] {
        &self.state.rotations
    }

    /// The current pose of the character's whole rig: the body's joints as solved, the root at
    /// its place in the world, fingers and the like at the character's own pose, twist helpers a
    /// share of their limb's twist.
    pub fn pose(&self) -> Pose {
        self.state.pose(&self.rig)
    }

    /// Each free foot now (full-body mode): its ankle's world position, and whether it is planted
    /// (not stepping).
    pub fn feet_now(&self) -> Vec<(DVec3, bool)> {
        legs::feet_now(&self.rig, &self.state)
    }

    /// How far (degrees) the worst body joint lies outside its learned limits now (0 inside),
    /// whether the limits are on or not.
    pub fn limit_excess_deg(&self) -> f64 {
        self.rig
            .field
            .limits
            .excess(&self.state.rotations)
            .to_degrees()
    }
}

fn check_vector(v: DVec3, what: &str) -> Result<()> {
    if !v.is_finite() {
        return Err(Error::invalid(format!("{what} must be finite, got {v}")));
    }
    if v.abs().max_element() > HUGE {
        return Err(Error::invalid(format!(
            "{what} is too far from the origin ({v}); coordinates must stay within {HUGE:e}"
        )));
    }
    Ok(())
}

fn checked_transform(t: Transform, what: &str) -> Result<Transform> {
    check_vector(t.translation, &format!("{what} translation"))?;
    let n = t.rotation.length();
    if !(t.rotation.is_finite() && n > 1e-6) {
        return Err(Error::invalid(format!(
            "{what} rotation must be a finite non-zero quaternion, got {}",
            t.rotation
        )));
    }
    Ok(Transform::new(t.rotation / n, t.translation))
}
