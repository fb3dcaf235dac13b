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
//! One step of `apf`: retrieve the candidates near the targets (the grid's cells for one
//! effector, a k-d tree over all of them for several); weigh them ([`Weighted`]); pull every
//! joint (and, in full-body mode, the root's height and tilt) toward their blend; then DLS makes
//! the effectors meet their targets, the spine helping a little and planted feet holding.

mod aims;
mod apf;
mod baselines;
mod batch;
mod construct;
mod feet;
mod free_root;
pub mod ik;
mod legs;
mod look_at;
mod root;
mod settings;
mod setup;
mod speed;
mod within_limits;

use std::collections::VecDeque;
use std::sync::Arc;

use glam::{DQuat, DVec3};

pub use aims::Aims;
pub use batch::{SolverBatch, MAX_CHARACTERS, MAX_THREADS, SHARED_SETTINGS};
pub use ik::chain::Chain;
pub use ik::{IkParams, IkReport, OrientationGoal};
pub use look_at::{no_gaze, Gaze};

pub use crate::field::importance::Weighted;
pub use crate::field::FieldData;
pub use root::RootInput;
pub use settings::{Method, SolverSettings};

use crate::character::Character;
use crate::database::{Candidate, PoseDatabase};
use crate::error::{Error, Result};
use crate::pose::{Pose, Transform};
use crate::skeleton::Skeleton;
use feet::Foot;
use ik::tasks::{self, Body, RootFreedom, Task, TaskJoints, TaskScratch};
use setup::{ApfJoints, ArmReach, Effectors, SingleChain};

/// The importance kernel's radius grows with the number of effectors `m` as `m^RADIUS_GROWTH`
/// (distances between concatenated positions grow like `sqrt(m)` for unrelated poses; matching
/// several effectors at once earns a tighter kernel than that).
const RADIUS_GROWTH: f64 = 0.25;

/// Time constant of the ground point's smoothed velocity, seconds.
const GROUND_VELOCITY_S: f64 = 0.1;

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

/// Keeps the character's pose between steps and moves it toward targets.
pub struct Solver {
    db: Arc<PoseDatabase>,
    character: Arc<Character>,
    field: Arc<FieldData>,
    settings: SolverSettings,
    effectors: Effectors,
    /// One effector, root not solved: the fast path (arm chain, and the spine-extended one);
    /// read only, shared by the solvers of a batch.
    single: Option<Arc<SingleChain>>,
    /// Several effectors or full body: the IK joints of the apf and dls solves.
    apf_joints: ApfJoints,
    dls_joints: TaskJoints,
    feet: Vec<Foot>,
    /// Where each free foot stands in the neutral pose, in the heading frame.
    stance: Vec<feet::Footing>,
    /// The lowest root height of the stored poses (rig units): full body comes no lower.
    lowest_root: f64,
    /// How fast the given ground point moves (world units per second, smoothed): where a step
    /// lands ahead of a walking body.
    ground_velocity: DVec3,
    last_ground: Option<DVec3>,
    /// Free root: this step solves the anchor (heading and ground point) too.
    free_anchor: bool,
    /// Free root: which way the heading last turned (-1, 0, 1), for the half-turn hysteresis.
    turn_sign: f64,
    /// Free root: each effector's mean position over the stored poses (root space): where a body
    /// faces its targets from.
    reach_centre: Vec<DVec3>,
    /// Joints the apf IK moves (their field pull is slower: the IK moves them too).
    ik_mask: Arc<[bool]>,
    /// How far one IK iteration moves an effector at most (a tenth of the longest reach).
    error_step: f64,
    /// Local rotations; the root and the joints above it stay at identity.
    rotations: Vec<DQuat>,
    /// Local translations; zero for the root and above. This and the other `Arc`s: read only,
    /// shared by the solvers of a batch.
    translations: Arc<[DVec3]>,
    neutral: Arc<[DQuat]>,
    below_root: Arc<[usize]>,
    /// `world_from_anchor` and `anchor_from_root` (see [`root`]).
    anchor: Transform,
    root_in_anchor: Transform,
    default_anchor: Transform,
    default_root_in_anchor: Transform,
    /// Per effector, its arm's base and reach (hands only), for the singularity measure.
    arm_reach: Vec<Option<ArmReach>>,
    /// The look-at joint and what turns it (None when the body has no head).
    gaze: Option<Arc<Gaze>>,
    fresh: bool,
    /// The field's targets, low-passed (the first stage of the attraction's two).
    smoothed: Vec<DQuat>,
    /// The recent targets, oldest first, one entry per effector per step (flat: no allocation
    /// per entry).
    past_targets: VecDeque<DVec3>,
    lags: Vec<usize>,
    residuals_cm: Vec<f64>,
    scratch: Scratch,
}

#[derive(Default)]
struct Scratch {
    frames: Vec<Transform>,
    candidates: Vec<Candidate>,
    weights: Vec<Weighted>,
    shape: Vec<DVec3>,
    history: Vec<DVec3>,
    local_targets: Vec<DVec3>,
    /// The step's orientation goals per effector, anchor space (empty for none).
    goals: Vec<Option<OrientationGoal>>,
    /// The effectors with an orientation goal this step, and (several effectors) the stacked
    /// solve's joints (apf's or dls's) with them added: what it moves then.
    turning: Vec<usize>,
    turning_joints: TaskJoints,
    /// The step's look-at point, anchor space.
    look: Option<DVec3>,
    /// The rotations at the start of the step.
    previous: Vec<DQuat>,
    /// The root in the anchor at the start of the step.
    previous_root: Transform,
    /// How far each IK joint may still turn this step.
    travel: Vec<f64>,
    /// The step's stacked tasks and their targets (anchor space).
    stack: (Vec<Task>, Vec<DVec3>),
    tasks: TaskScratch,
    /// The candidates' blend per joint.
    blend: Vec<DQuat>,
    /// The body joints' root-space rotations (the limits' scratch).
    model: Vec<DQuat>,
}

impl Solver {
    /// The settings.
    pub fn settings(&self) -> &SolverSettings {
        &self.settings
    }

    /// The database.
    pub fn database(&self) -> &Arc<PoseDatabase> {
        &self.db
    }

    /// The character the solver animates.
    pub fn character(&self) -> &Arc<Character> {
        &self.character
    }

    /// The skeleton the solver moves: the character's compact body (joint 0 its root).
    pub fn skeleton(&self) -> &Skeleton {
        self.character.body().skeleton()
    }

    /// The shared field data.
    pub fn field(&self) -> &Arc<FieldData> {
        &self.field
    }

    /// The look-at joint and its forward axis (None when the body has no head).
    pub fn gaze(&self) -> Option<&Gaze> {
        self.gaze.as_deref()
    }

    /// The effector joints (of the body), in target order.
    pub fn effectors(&self) -> &[usize] {
        &self.effectors.joints
    }

    /// The effector joints of the character's rig, in target order.
    pub fn effector_joints(&self) -> Vec<usize> {
        let full = self.character.body().full_joints();
        self.effectors.joints.iter().map(|&j| full[j]).collect()
    }

    /// The IK chain of the first effector (without spine help).
    pub fn chain(&self) -> Chain {
        let s = self.skeleton();
        self.single
            .as_ref()
            .map(|single| single.arm.clone())
            .unwrap_or_else(|| {
                setup::effector_chain(s, self.effectors.joints[0], self.settings.clavicle_weight)
                    .expect("checked at construction")
            })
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
            self.anchor = root;
            return Ok(());
        }
        self.anchor = self.ground_under(root);
        self.root_in_anchor = self.anchor.inverse().mul(&root);
        Ok(())
    }

    /// Back to the neutral pose (or `pose`, a pose of the character's rig) and the default root.
    pub fn reset(&mut self, pose: Option<&Pose>) -> Result<()> {
        let joints = self.character.skeleton().len();
        if let Some(pose) = pose {
            if pose.len() != joints || !pose.is_valid() {
                return Err(Error::invalid(format!(
                    "reset pose must have {joints} joints of unit rotations and finite values"
                )));
            }
        }
        self.anchor = self.default_anchor;
        self.root_in_anchor = self.default_root_in_anchor;
        self.past_targets.clear();
        self.fresh = true;
        self.rotations.clear();
        self.rotations.extend_from_slice(&self.neutral);
        self.feet.iter_mut().for_each(Foot::reset);
        self.ground_velocity = DVec3::ZERO;
        self.last_ground = None;
        self.turn_sign = 0.0;
        if let Some(pose) = pose {
            let full = self.character.body().full_joints();
            for &j in &self.field.moved {
                self.rotations[j] = pose.rotations[full[j]].normalize();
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
    /// `aims` too: effector orientations, a point to look at.
    pub fn step_aimed(
        &mut self,
        targets: &[DVec3],
        aims: &Aims,
        root: RootInput,
    ) -> Result<Solution> {
        if targets.len() != self.effectors.joints.len() {
            return Err(Error::invalid(format!(
                "{} targets given for {} effectors",
                targets.len(),
                self.effectors.joints.len()
            )));
        }
        for t in targets {
            check_vector(*t, "target")?;
        }
        aims.check(targets.len())?;
        if let Some(point) = aims.look_at {
            self.look_at_error_deg(point)?;
        }
        let solve_root = self.settle_root(root)?;
        self.remember(targets);
        if self.free_anchor {
            self.carry_anchor();
        }
        let anchor_from_world = self.anchor.inverse();
        self.scratch.local_targets.clear();
        self.scratch
            .local_targets
            .extend(targets.iter().map(|&t| anchor_from_world.point(t)));
        self.settle_goals(aims);
        self.scratch.look = aims.look_at.map(|p| anchor_from_world.point(p));
        self.scratch.previous.clone_from(&self.rotations);
        let budget = speed::SpeedBudget::new(&self.settings, self.fresh);
        if let (Some(point), Method::Dls) = (self.scratch.look, self.settings.method) {
            self.look_with_chest(point, &budget);
        }
        let mut solution = match self.settings.method {
            Method::Nearest => self.step_nearest(),
            Method::Dls => self.step_dls(),
            Method::Apf => self.step_apf(&budget, solve_root),
        };
        if let Some(point) = self.scratch.look {
            self.look_with_neck(point, &budget);
        }
        self.fresh = false;
        self.measure(targets, &mut solution);
        solution.orientation_error_deg = self.orientation_error_deg();
        if let Some(point) = aims.look_at {
            solution.look_at_error_deg = self.look_at_error_deg(point)?;
        }
        Ok(solution)
    }

    /// Applies the step's root input; true when the root is to be solved this step.
    fn settle_root(&mut self, root: RootInput) -> Result<bool> {
        self.free_anchor =
            matches!(root, RootInput::Keep) && self.settings.free_root && self.settings.full_body;
        match root {
            RootInput::Keep => Ok(self.settings.full_body),
            RootInput::Given(world_from_root) => {
                self.anchor = checked_transform(world_from_root, "root")?;
                self.root_in_anchor = Transform::IDENTITY;
                Ok(false)
            }
            RootInput::Ground(world_from_ground) => {
                let ground = checked_transform(world_from_ground, "ground")?;
                if self.settings.full_body {
                    self.track_ground(ground.translation);
                    self.anchor = ground;
                    Ok(true)
                } else {
                    self.anchor = ground.mul(&self.standing_root());
                    self.root_in_anchor = Transform::IDENTITY;
                    Ok(false)
                }
            }
        }
    }

    /// Follows how fast the given ground point moves (a tenth of a second's smoothing).
    fn track_ground(&mut self, at: DVec3) {
        let dt = self.settings.frame_time_s;
        if let Some(last) = self.last_ground {
            let rate = 1.0 - (-dt / GROUND_VELOCITY_S).exp();
            self.ground_velocity += ((at - last) / dt - self.ground_velocity) * rate;
        }
        self.last_ground = Some(at);
    }

    /// The neutral pose's root in its heading frame.
    fn standing_root(&self) -> Transform {
        let up = self.skeleton().up().vector();
        let height = self.field.root_heights[self.db.neutral()];
        root::root_in_ground(self.field.tilt_reference, height, up)
    }

    /// Keeps the world targets and refreshes their recent paths seen from the current root.
    fn remember(&mut self, targets: &[DVec3]) {
        if self.lags.is_empty() {
            let dt = self.settings.frame_time_s;
            self.lags = self
                .field
                .lags_s
                .iter()
                .map(|&s| ((s / dt).round() as usize).max(1))
                .collect();
        }
        let keep = self.lags.iter().copied().max().unwrap_or(0) + 1;
        let n = targets.len().max(1);
        if self.past_targets.is_empty() {
            self.past_targets.reserve_exact(keep * n);
        }
        while self.past_targets.len() >= keep * n {
            self.past_targets.drain(..n);
        }
        self.past_targets.extend(targets);
        self.scratch.history.clear();
        if !matches!(self.settings.method, Method::Apf) {
            // Only apf's importance reads the paths (the targets themselves are kept for all).
            return;
        }
        let root_from_world = self.world_from_root().inverse();
        let newest = (self.past_targets.len() / n).saturating_sub(1);
        for e in 0..targets.len() {
            for &lag in &self.lags {
                let past = self.past_targets[newest.saturating_sub(lag) * n + e];
                self.scratch.history.push(root_from_world.point(past));
            }
        }
    }

    /// The IK's parameters from the settings, in rig units; the largest correction per iteration
    /// a tenth of the longest effector chain's reach.
    fn ik_params(&self) -> IkParams {
        let cm = self.skeleton().cm_per_unit();
        IkParams {
            damping: self.settings.damping_cm / cm,
            tolerance: self.settings.tolerance_cm / cm,
            max_iterations: self.settings.max_iterations,
            max_step: self.settings.max_ik_step_deg.to_radians(),
            max_error_step: self.error_step,
            clamp_to_reach: false,
        }
    }

    /// Targets in the root's space (for retrieval), from the anchor-space ones.
    fn root_space_targets(&self) -> Vec<DVec3> {
        let root_from_anchor = self.root_in_anchor.inverse();
        self.scratch
            .local_targets
            .iter()
            .map(|&t| root_from_anchor.point(t))
            .collect()
    }

    fn effector_tasks(&self) -> Vec<Task> {
        self.effectors
            .joints
            .iter()
            .zip(&self.effectors.weights)
            .enumerate()
            .map(|(k, (&effector, &weight))| Task {
                orientation: self.goal(k),
                ..Task::at(effector, weight)
            })
            .collect()
    }

    /// The multi-effector IK on the current state, `joints` within `travel`.
    fn solve_tasks(
        &mut self,
        tasks: &[Task],
        targets: &[DVec3],
        joints: &TaskJoints,
        travel: &[f64],
        freedom: RootFreedom,
        params: &IkParams,
    ) -> IkReport {
        let up = self.skeleton().up().vector();
        let mut body = Body {
            skeleton: self.character.body().skeleton(),
            below_root: &self.below_root,
            rotations: &mut self.rotations,
            translations: &self.translations,
            root: &mut self.root_in_anchor,
        };
        let problem = tasks::Problem {
            tasks,
            targets,
            joints,
            travel,
            freedom,
            up,
            params,
        };
        tasks::solve(&mut body, problem, &mut self.scratch.tasks)
    }

    /// Anchor-space transforms of the root and below into `scratch.frames`; returns joint `j`'s.
    fn forward_anchor_space(&mut self, j: usize) -> Transform {
        let mut frames = std::mem::take(&mut self.scratch.frames);
        BodyView { s: self }.forward(&mut frames);
        let t = frames[j];
        self.scratch.frames = frames;
        t
    }

    /// Joint `j`'s anchor-space transform, by forward kinematics along its path from the root only
    /// (the same bits as [`Solver::forward_anchor_space`]'s; `scratch.frames` left as it is).
    fn anchor_space_transform(&mut self, j: usize) -> Transform {
        self.transform_from_root(self.root_in_anchor, j)
    }

    /// Joint `j`'s transform when the root's is `root` (forward kinematics along its path only).
    fn transform_from_root(&mut self, root: Transform, j: usize) -> Transform {
        let s = self.skeleton();
        let root_joint = s.roles().root;
        let rotations = &self.rotations;
        crate::pose::transform_below(
            s.parents(),
            rotations,
            &self.translations,
            root_joint,
            root,
            j,
        )
        .unwrap_or_else(|| {
            let saved = (self.anchor, self.root_in_anchor);
            self.root_in_anchor = root;
            let t = self.forward_anchor_space(j);
            (self.anchor, self.root_in_anchor) = saved;
            t
        })
    }

    /// Root-space transforms (the root at identity) into `scratch.frames`.
    fn forward_root_space(&mut self) {
        let root = self.root_in_anchor;
        self.root_in_anchor = Transform::IDENTITY;
        self.forward_anchor_space(0);
        self.root_in_anchor = root;
    }

    /// Residuals of every effector, and the summary.
    fn measure(&mut self, targets: &[DVec3], solution: &mut Solution) {
        let world_from_root = self.world_from_root();
        let cm = self.skeleton().cm_per_unit();
        for (k, t) in targets.iter().enumerate() {
            let e = self.effectors.joints[k];
            let at = self.transform_from_root(world_from_root, e).translation;
            self.residuals_cm[k] = (at - *t).length() * cm;
        }
        solution.residual_cm = self.residuals_cm.iter().copied().fold(0.0, f64::max);
        solution.reached = solution.residual_cm <= 0.5;
    }

    /// Every effector's distance to its target after the last step, cm.
    pub fn residuals_cm(&self) -> &[f64] {
        &self.residuals_cm
    }

    /// The first effector's world position now.
    pub fn effector_position(&mut self) -> DVec3 {
        self.effector_positions()[0]
    }

    /// Every effector's world position now.
    pub fn effector_positions(&mut self) -> Vec<DVec3> {
        self.effector_transforms()
            .iter()
            .map(|t| t.translation)
            .collect()
    }

    /// Every effector's world rotation now (what an orientation goal asks of it).
    pub fn effector_rotations(&mut self) -> Vec<DQuat> {
        self.effector_transforms()
            .iter()
            .map(|t| t.rotation)
            .collect()
    }

    fn effector_transforms(&mut self) -> Vec<Transform> {
        let world_from_root = self.world_from_root();
        (0..self.effectors.joints.len())
            .map(|k| self.transform_from_root(world_from_root, self.effectors.joints[k]))
            .collect()
    }

    /// The root's world transform now.
    pub fn root(&self) -> Transform {
        self.world_from_root()
    }

    /// The character frame's world transform now (`x` the character's left, `y` up, `z`
    /// forward, at the root).
    pub fn world_from_character(&self) -> Transform {
        self.character.world_from_character(self.world_from_root())
    }

    /// Where the solver's effectors are in every stored pose, in the root's space (rig units):
    /// the reach volume the database shows, `poses × effectors`.
    pub fn stored_effector_positions(&self) -> &[DVec3] {
        self.field.positions.flat()
    }

    fn world_from_root(&self) -> Transform {
        self.anchor.mul(&self.root_in_anchor)
    }

    /// Every joint's world position (the character's rig) in stored pose `p`, the root where it is
    /// now: a candidate drawn where the character stands.
    pub fn stored_pose_positions(&self, p: usize) -> Vec<DVec3> {
        let (rotations, translations) = self
            .character
            .full_pose(self.field.stored.row(p), self.world_from_root());
        let skeleton = self.character.skeleton();
        let mut frames = vec![Transform::IDENTITY; skeleton.len()];
        crate::pose::world_from_joints(skeleton.parents(), &rotations, &translations, &mut frames);
        frames.iter().map(|t| t.translation).collect()
    }

    /// The candidates that attracted the pose in the last step, with their importance.
    pub fn weights(&self) -> &[Weighted] {
        &self.scratch.weights
    }

    /// The body's local rotations (the root, joint 0, at identity): the pose in the root's space.
    pub fn root_space_rotations(&self) -> &[DQuat] {
        &self.rotations
    }

    /// The current pose of the character's whole rig: the body's joints as solved, the root at
    /// its place in the world, fingers and the like at the character's own pose, twist helpers a
    /// share of their limb's twist.
    pub fn pose(&self) -> Pose {
        let (rotations, translations) = self
            .character
            .full_pose(&self.rotations, self.world_from_root());
        Pose {
            rotations,
            translations,
        }
    }
}

/// Forward kinematics over the solver's current state (a view that borrows only what it reads).
struct BodyView<'a> {
    s: &'a Solver,
}

impl BodyView<'_> {
    fn forward(&self, frames: &mut [Transform]) {
        let s = self.s;
        let skeleton = s.skeleton();
        let root = skeleton.roles().root;
        frames[root] = s.root_in_anchor;
        for &j in s.below_root.iter() {
            if let Some(p) = skeleton.parent(j) {
                frames[j] = frames[p].mul(&Transform::new(s.rotations[j], s.translations[j]));
            }
        }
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
