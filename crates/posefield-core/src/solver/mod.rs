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
//! only, made under the [`RigSettings`]), one character's [`State`] and its [`StepSettings`];
//! a step ([`step()`]) is a pipeline of stages over them, read top to bottom in `step.rs`:
//! retrieve the candidates near the targets, weigh them ([`Weighted`]), attract every joint
//! (and, in full-body mode, the root's height and tilt) toward their blend, reach (DLS makes
//! the effectors meet their targets within the learned limits, the spine helping a little),
//! carry the body on its legs. [`Solver`] and [`SolverBatch`] own a rig and one or many states
//! and step them through [`step()`]; any caller may do the same (the bindings do).

mod aims;
mod attract;
mod batch;
mod carry;
mod checks;
mod context;
mod feet;
mod frame;
mod free_root;
mod gaze;
mod heading;
pub mod ik;
mod input;
mod legs;
mod look_at;
mod match_rig;
mod match_state;
mod matching;
mod reach;
mod retrieve;
mod rig;
mod root;
mod settings;
mod settle;
mod setup;
mod speed;
mod state;
mod step;
mod within_limits;

use std::sync::Arc;

use glam::{DQuat, DVec3};

pub use aims::Aims;
pub use batch::{FlatBatch, SolverBatch, MAX_CHARACTERS, MAX_THREADS};
pub use context::{Scratch, Solution};
pub use gaze::{no_gaze, Gaze};
pub use ik::chain::Chain;
pub use ik::{IkParams, IkReport, OrientationGoal};
pub use input::{FlatRoot, FlatStep, StepInput};
pub use match_state::MatchView;
pub use rig::Rig;
pub use root::RootInput;
pub use settings::{Method, RigSettings, SolverSettings, StepSettings};
pub use state::State;
pub use step::step;

pub use crate::field::importance::Weighted;
pub use crate::field::FieldData;

use crate::character::Character;
use crate::database::PoseDatabase;
use crate::error::Result;
use crate::pose::{Pose, Transform};
use crate::settings::Settings;
use crate::skeleton::Skeleton;

/// Keeps one character's pose between steps and moves it toward targets: a [`Rig`], the
/// character's [`State`] and settings, and its step's scratch and input buffers.
pub struct Solver {
    rig: Arc<Rig>,
    settings: StepSettings,
    state: State,
    scratch: Scratch,
    input: StepInput,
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
        settings.validate()?;
        let rig = Arc::new(Rig::new(db, character, &settings.rig)?);
        Solver::on_rig(rig, settings.step)
    }

    /// A solver on a rig shared with others, with its own step settings.
    pub fn on_rig(rig: Arc<Rig>, settings: StepSettings) -> Result<Solver> {
        settings.validate()?;
        settings.check_on(rig.settings())?;
        Ok(Solver {
            state: State::new(&rig),
            rig,
            settings,
            scratch: Scratch::default(),
            input: StepInput::default(),
        })
    }

    /// The rig.
    pub fn rig(&self) -> &Arc<Rig> {
        &self.rig
    }

    /// The character's state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The step settings (the character's own).
    pub fn step_settings(&self) -> &StepSettings {
        &self.settings
    }

    /// Every setting: the rig's and the character's.
    pub fn settings(&self) -> SolverSettings {
        SolverSettings {
            rig: self.rig.settings().clone(),
            step: self.settings.clone(),
        }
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

    /// Back to the neutral pose (or `pose`, a pose of the character's rig) at `root`, as
    /// [`State::reset`] says.
    pub fn reset_at(&mut self, pose: Option<&Pose>, root: Option<Transform>) -> Result<()> {
        self.state.reset(&self.rig, pose, root)
    }

    /// Back to the neutral pose (or `pose`, a pose of the character's rig) and the default root.
    pub fn reset(&mut self, pose: Option<&Pose>) -> Result<()> {
        self.state.reset(&self.rig, pose, None)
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
        let effectors = self.rig.effectors().len();
        self.input.set(effectors, targets, aims, root)?;
        self.step_input()
    }

    /// One time step as `flat` asks (see [`FlatStep`]). An error changes nothing.
    pub fn step_flat(&mut self, flat: &FlatStep) -> Result<Solution> {
        self.input.read(self.rig.effectors().len(), flat)?;
        self.step_input()
    }

    /// One time step as `input` asks.
    pub fn step_with(&mut self, input: &StepInput) -> Result<Solution> {
        step(
            &self.rig,
            &self.settings,
            &mut self.state,
            &mut self.scratch,
            input,
        )
    }

    fn step_input(&mut self) -> Result<Solution> {
        let (rig, settings) = (&self.rig, &self.settings);
        step(
            rig,
            settings,
            &mut self.state,
            &mut self.scratch,
            &self.input,
        )
    }

    /// Every effector's distance to its target after the last step, cm.
    pub fn residuals_cm(&self) -> &[f64] {
        self.state.residuals_cm()
    }

    /// The first effector's world position now.
    pub fn effector_position(&self) -> DVec3 {
        self.effector_positions()[0]
    }

    /// Every effector's world position now.
    pub fn effector_positions(&self) -> Vec<DVec3> {
        self.state.effector_positions(&self.rig)
    }

    /// Every effector's world rotation now (what an orientation goal asks of it).
    pub fn effector_rotations(&self) -> Vec<DQuat> {
        self.state.effector_rotations(&self.rig)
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
        self.scratch.weights()
    }

    /// The body's local rotations (the root, joint 0, at identity): the pose in the root's space.
    pub fn root_space_rotations(&self) -> &[DQuat] {
        self.state.rotations()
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
        self.state.feet_now(&self.rig)
    }

    /// How far (degrees) the worst body joint lies outside its learned limits now (0 inside),
    /// whether the limits are on or not.
    pub fn limit_excess_deg(&self) -> f64 {
        self.state.limit_excess_deg(&self.rig)
    }
}
