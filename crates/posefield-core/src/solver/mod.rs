//! The runtime: a [`Solver`] keeps the character's pose across steps; each step takes the
//! effector's target (and optionally the root's transform) in world space and moves the pose.
//!
//! ```
//! # use std::sync::Arc;
//! # use glam::DVec3;
//! # use posefield_core::{io::bvh, offline::{Builder, BuildSettings, SourceClip}};
//! # use posefield_core::solver::{Solver, SolverSettings};
//! # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/arm_yup_cm.bvh");
//! # let motion = bvh::read(path, &Default::default()).unwrap();
//! # let mut builder = Builder::new(BuildSettings::default(), motion.skeleton()).unwrap();
//! # builder.add(0, &motion, SourceClip { path: "a.bvh".into(), blake3: "00".repeat(32), frames: 3 }).unwrap();
//! let db = Arc::new(builder.finish().unwrap());
//! let mut solver = Solver::new(db, SolverSettings::default()).unwrap();
//! let hand = solver.effector_position();
//! let solution = solver.step(hand + DVec3::new(0.0, 10.0, 5.0), None).unwrap();
//! assert!(solution.residual_cm < 0.01);
//! ```

mod chain;
mod settings;

use std::sync::Arc;

use glam::{DQuat, DVec3};

pub use chain::{Chain, DlsParams, IkReport};
pub use settings::{Method, SolverSettings};

use crate::database::{Candidate, PoseDatabase};
use crate::error::{Error, Result};
use crate::field::attraction::pull;
use crate::field::importance::{arm_singularity, importance, ImportanceParams, Weighted};
use crate::field::FieldData;
use crate::offline::resolve_effector;
use crate::pose::{world_from_joints, Pose, Transform};
use crate::roles::Role;
use crate::skeleton::Skeleton;

/// Largest coordinate accepted for targets and roots, in rig units times this: far beyond any
/// scene, small enough that squares stay finite.
const HUGE: f64 = 1e7;

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Solution {
    /// IK iterations run.
    pub iterations: usize,
    /// Distance from the effector to the target after the step, cm.
    pub residual_cm: f64,
    /// The target was met (within 0.5 cm): false means valid but out of reach.
    pub reached: bool,
    /// Candidates that attracted the pose this step.
    pub candidates: usize,
}

/// Keeps the character's pose between steps and moves it toward targets.
pub struct Solver {
    db: Arc<PoseDatabase>,
    field: Arc<FieldData>,
    settings: SolverSettings,
    chain: Chain,
    /// The chain the apf IK runs on: `chain` with the spine joints above it, lightly weighted.
    reach_chain: Chain,
    /// True until the first step after a reset: that step may move as far as it needs.
    fresh: bool,
    /// Local rotations; the root and the joints above it stay at identity (root space).
    rotations: Vec<DQuat>,
    /// Local translations; zero for the root and above.
    translations: Vec<DVec3>,
    /// The neutral pose, in the same layout.
    neutral: Vec<DQuat>,
    world_from_root: Transform,
    default_root: Transform,
    /// Recent world targets, newest last, for the target's path.
    past_targets: std::collections::VecDeque<DVec3>,
    /// History lags in steps.
    lags: Vec<usize>,
    /// Upper-arm joint and the length from it to the effector (for the singularity measure).
    arm: Option<(usize, f64)>,
    scratch: Scratch,
}

#[derive(Default)]
struct Scratch {
    frames: Vec<Transform>,
    candidates: Vec<Candidate>,
    weights: Vec<Weighted>,
    shape: Vec<DVec3>,
    history: Vec<DVec3>,
}

impl Solver {
    /// A solver on `db`, starting at the neutral pose.
    pub fn new(db: Arc<PoseDatabase>, settings: SolverSettings) -> Result<Solver> {
        let shape_joints = db.skeleton().roles().upper_body_joints();
        let effector = effector_index(&db, &settings)?;
        let field = Arc::new(FieldData::new(&db, shape_joints, effector));
        Solver::with_field(db, field, settings)
    }

    /// A solver sharing derived field data with others on the same database.
    pub fn with_field(
        db: Arc<PoseDatabase>,
        field: Arc<FieldData>,
        settings: SolverSettings,
    ) -> Result<Solver> {
        settings.validate()?;
        let skeleton = db.skeleton().clone();
        let effector = db.effectors()[effector_index(&db, &settings)?];
        let chain = effector_chain(&skeleton, effector, settings.clavicle_weight)?;
        let reach_chain = spine_extended(&skeleton, &chain, settings.spine_ik_weight);
        let root = skeleton.roles().root;
        let above_or_root: Vec<bool> = (0..skeleton.len())
            .map(|j| !skeleton.is_ancestor(root, j) || j == root)
            .collect();
        let mut translations = skeleton.offsets().to_vec();
        // Stored rotations are f32: renormalise in f64 so the solver's rigid transforms are exact.
        let mut neutral: Vec<DQuat> = db
            .rotations(db.neutral())
            .iter()
            .map(|q| q.normalize())
            .collect();
        for j in 0..skeleton.len() {
            if above_or_root[j] {
                translations[j] = DVec3::ZERO;
                neutral[j] = DQuat::IDENTITY;
            }
        }
        let arm = upper_arm(&skeleton, effector).map(|u| {
            let reach: f64 = skeleton.chain(u, effector).map_or(0.0, |c| {
                c[1..].iter().map(|&j| skeleton.offsets()[j].length()).sum()
            });
            (u, reach)
        });
        let n = db.neutral();
        let up = skeleton.up().vector();
        let default_root = Transform::new(
            db.arrays().root_tilts[n].normalize(),
            up * db.arrays().root_heights[n],
        );
        let scratch = Scratch {
            frames: vec![Transform::IDENTITY; skeleton.len()],
            ..Default::default()
        };
        Ok(Solver {
            rotations: neutral.clone(),
            neutral,
            translations,
            world_from_root: default_root,
            default_root,
            past_targets: std::collections::VecDeque::new(),
            lags: Vec::new(),
            chain,
            reach_chain,
            fresh: true,
            arm,
            field,
            settings,
            db,
            scratch,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &SolverSettings {
        &self.settings
    }

    /// The database.
    pub fn database(&self) -> &Arc<PoseDatabase> {
        &self.db
    }

    /// The shared field data.
    pub fn field(&self) -> &Arc<FieldData> {
        &self.field
    }

    /// The effector chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// Back to the neutral pose (or `pose`, a pose of the database's rig) and the default root.
    pub fn reset(&mut self, pose: Option<&Pose>) -> Result<()> {
        self.world_from_root = self.default_root;
        self.past_targets.clear();
        self.fresh = true;
        self.rotations.clone_from(&self.neutral);
        if let Some(pose) = pose {
            if pose.len() != self.rotations.len() || !pose.is_valid() {
                return Err(Error::invalid(format!(
                    "reset pose must have {} joints of unit rotations and finite values",
                    self.rotations.len()
                )));
            }
            for &j in &self.field.moved {
                self.rotations[j] = pose.rotations[j].normalize();
            }
        }
        Ok(())
    }

    /// One time step toward `target` (world space, rig units); `root` (world_from_root) moves
    /// the character's root, which otherwise stays where it is.
    pub fn step(&mut self, target: DVec3, root: Option<Transform>) -> Result<Solution> {
        check_vector(target, "target")?;
        if let Some(root) = root {
            self.world_from_root = checked_root(root)?;
        }
        let local_target = self.world_from_root.inverse().point(target);
        self.remember(target);
        let mut solution = match self.settings.method {
            Method::Nearest => self.step_nearest(local_target),
            Method::Dls => self.step_dls(local_target),
            Method::Apf => self.step_apf(local_target),
        };
        solution.residual_cm =
            (self.effector_root_space() - local_target).length() * self.db.skeleton().cm_per_unit();
        solution.reached = solution.residual_cm <= 0.5;
        Ok(solution)
    }

    fn dls_params(&self) -> DlsParams {
        let cm = self.db.skeleton().cm_per_unit();
        DlsParams {
            damping: self.settings.damping_cm / cm,
            tolerance: self.settings.tolerance_cm / cm,
            max_iterations: self.settings.max_iterations,
            max_step: self.settings.max_ik_step_deg.to_radians(),
            max_travel: DlsParams::UNLIMITED,
            clamp_to_reach: false,
        }
    }

    fn step_nearest(&mut self, target: DVec3) -> Solution {
        let best = self.db.nearest(target);
        let stored = self.db.rotations(best.pose as usize);
        for &j in &self.field.moved {
            self.rotations[j] = stored[j].normalize();
        }
        Solution {
            candidates: 1,
            ..Default::default()
        }
    }

    fn step_dls(&mut self, target: DVec3) -> Solution {
        let base = self.forward_root_space(self.chain.base);
        let params = self.dls_params();
        let report = self
            .chain
            .solve(&base, &mut self.rotations, target, &params, |_| 1.0);
        Solution {
            iterations: report.iterations,
            ..Default::default()
        }
    }

    /// Keeps the world target and refreshes the path seen from the current root.
    fn remember(&mut self, target: DVec3) {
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
        self.past_targets.push_back(target);
        while self.past_targets.len() > keep {
            self.past_targets.pop_front();
        }
        let root_from_world = self.world_from_root.inverse();
        let newest = self.past_targets.len() - 1;
        self.scratch.history.clear();
        for &lag in &self.lags {
            let past = self.past_targets[newest.saturating_sub(lag)];
            self.scratch.history.push(root_from_world.point(past));
        }
    }

    fn step_apf(&mut self, target: DVec3) -> Solution {
        let cm = self.db.skeleton().cm_per_unit();
        let s = self.settings.clone();
        // Where the body is now: shape joints for closeness, the arm's extension for singularity.
        world_from_joints(
            self.db.skeleton().parents(),
            &self.rotations,
            &self.translations,
            &mut self.scratch.frames,
        );
        let frames = &self.scratch.frames;
        self.scratch.shape.clear();
        self.scratch.shape.extend(
            self.field
                .shape_joints
                .iter()
                .map(|&j| frames[j].translation),
        );
        let singularity = self.arm.map_or(0.0, |(upper, reach)| {
            let extension = (frames[self.chain.effector].translation - frames[upper].translation)
                .length()
                / reach;
            arm_singularity(extension)
        });
        self.retrieve(target);
        let params = ImportanceParams {
            radius: s.radius_cm / cm,
            pose_sigma: s.pose_sigma_cm / cm,
            history_sigma: s.history_sigma_cm / cm,
            singularity,
            top_k: s.top_k,
        };
        let history = Some(self.scratch.history.as_slice());
        importance(
            &self.scratch.candidates,
            &self.field,
            &self.scratch.shape,
            history,
            &params,
            &mut self.scratch.weights,
        );
        // The first step after a reset has no previous frame to stay smooth with: it goes all
        // the way to the blended candidates.
        let (rate, speed, chain_speed) = if std::mem::take(&mut self.fresh) {
            (1.0, f64::INFINITY, f64::INFINITY)
        } else {
            let rate = 1.0 - (-s.frame_time_s / s.field_time_constant_s).exp();
            (rate, s.max_field_speed_deg_s, s.max_chain_field_speed_deg_s)
        };
        let dt = s.frame_time_s;
        let in_chain = |j: usize| self.reach_chain.joints.contains(&j);
        let (max_body, max_chain) = ((speed * dt).to_radians(), (chain_speed * dt).to_radians());
        pull(
            &mut self.rotations,
            &self.field,
            &self.scratch.weights,
            rate,
            max_body,
            |j| !in_chain(j),
        );
        pull(
            &mut self.rotations,
            &self.field,
            &self.scratch.weights,
            rate,
            max_chain,
            in_chain,
        );
        let base = self.forward_root_space(self.reach_chain.base);
        let mut params = self.dls_params();
        // The spine only helps the arm, and slowly; out of reach the body stretches toward the
        // target rather than folding itself to chase it.
        params.clamp_to_reach = true;
        let spine = self.reach_chain.joints.len() - self.chain.joints.len();
        let spine_travel = (s.max_spine_ik_speed_deg_s * dt).to_radians();
        params.max_travel[..spine].fill(if chain_speed.is_finite() {
            spine_travel
        } else {
            f64::INFINITY
        });
        let (far, blend) = (s.ik_gain_far, s.ik_blend_cm / cm);
        let gain = |error: f64| 1.0 - (1.0 - far) * (error / blend).min(1.0);
        let report = self
            .reach_chain
            .solve(&base, &mut self.rotations, target, &params, gain);
        Solution {
            iterations: report.iterations,
            candidates: self.scratch.weights.len(),
            ..Default::default()
        }
    }

    /// Candidates around `target`; beyond the reach volume, the stored poses nearest it.
    fn retrieve(&mut self, target: DVec3) {
        let radius = self.settings.radius_cm / self.db.skeleton().cm_per_unit();
        self.db
            .candidates(target, radius, &mut self.scratch.candidates);
        if self.scratch.candidates.is_empty() {
            self.db
                .nearest_k(target, self.settings.top_k, &mut self.scratch.candidates);
        }
    }

    /// Root-space transform of joint `j` in the current pose.
    fn forward_root_space(&mut self, j: usize) -> Transform {
        world_from_joints(
            self.db.skeleton().parents(),
            &self.rotations,
            &self.translations,
            &mut self.scratch.frames,
        );
        self.scratch.frames[j]
    }

    fn effector_root_space(&mut self) -> DVec3 {
        let e = self.chain.effector;
        self.forward_root_space(e).translation
    }

    /// The effector's world position now.
    pub fn effector_position(&mut self) -> DVec3 {
        let p = self.effector_root_space();
        self.world_from_root.point(p)
    }

    /// The root's world transform now.
    pub fn root(&self) -> Transform {
        self.world_from_root
    }

    /// The candidates that attracted the pose in the last step, with their importance.
    pub fn weights(&self) -> &[Weighted] {
        &self.scratch.weights
    }

    /// Local rotations with the root and above at identity: the pose in the root's space.
    pub fn root_space_rotations(&self) -> &[DQuat] {
        &self.rotations
    }

    /// The current pose, with the root's local transform placing it in the world.
    pub fn pose(&self) -> Pose {
        let skeleton = self.db.skeleton();
        let root = skeleton.roles().root;
        let mut pose = Pose {
            rotations: self.rotations.clone(),
            translations: skeleton.offsets().to_vec(),
        };
        // Joints above the root keep their rest transform; the root's local transform is what
        // puts it at world_from_root under them.
        let mut above = vec![Transform::IDENTITY; skeleton.len()];
        world_from_joints(
            skeleton.parents(),
            &pose.rotations,
            &pose.translations,
            &mut above,
        );
        let parent = skeleton
            .parent(root)
            .map_or(Transform::IDENTITY, |p| above[p]);
        let local = parent.inverse().mul(&self.world_from_root);
        pose.rotations[root] = local.rotation.normalize();
        pose.translations[root] = local.translation;
        pose
    }
}

/// Which of the database's effectors the settings name (the first by default).
fn effector_index(db: &PoseDatabase, settings: &SolverSettings) -> Result<usize> {
    let skeleton = db.skeleton();
    let Some(name) = &settings.effector else {
        return Ok(0);
    };
    let joint = resolve_effector(skeleton, name)?;
    db.effectors()
        .iter()
        .position(|&e| e == joint)
        .ok_or_else(|| {
            let names: Vec<&str> = db.effectors().iter().map(|&j| skeleton.name(j)).collect();
            Error::invalid(format!(
                "effector '{}' is not in this database; its effectors are: {}",
                skeleton.name(joint),
                names.join(", ")
            ))
        })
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

fn checked_root(root: Transform) -> Result<Transform> {
    check_vector(root.translation, "root translation")?;
    let n = root.rotation.length();
    if !(root.rotation.is_finite() && n > 1e-6) {
        return Err(Error::invalid(format!(
            "root rotation must be a finite non-zero quaternion, got {}",
            root.rotation
        )));
    }
    Ok(Transform::new(root.rotation / n, root.translation))
}

/// `chain` with the spine joints above it (up to the root) prepended at `weight`; the chain itself
/// when the weight is 0 or there is no spine between.
fn spine_extended(skeleton: &Skeleton, chain: &Chain, weight: f64) -> Chain {
    let spine = &skeleton.roles().spine;
    let first = chain.joints[0];
    let above: Vec<usize> = spine
        .iter()
        .copied()
        .filter(|&s| skeleton.is_ancestor(s, first) && s != first)
        .collect();
    if weight <= 0.0 || above.is_empty() {
        return chain.clone();
    }
    let mut weights = vec![weight; above.len()];
    weights.extend_from_slice(&chain.weights);
    Chain::new(skeleton, above[0], chain.effector, &weights).unwrap_or_else(|| chain.clone())
}

/// The joint whose position, with the effector's, tells how straight the limb is.
fn upper_arm(skeleton: &Skeleton, effector: usize) -> Option<usize> {
    let roles = skeleton.roles();
    [crate::roles::Side::Left, crate::roles::Side::Right]
        .into_iter()
        .find_map(|side| {
            if roles.get(Role::Hand(side)) == Some(effector) {
                roles.get(Role::UpperArm(side))
            } else if roles.get(Role::Foot(side)) == Some(effector) {
                roles.get(Role::Thigh(side))
            } else {
                None
            }
        })
}

/// The IK chain of an effector: clavicle to hand for a hand, thigh to foot for a foot, the spine
/// and neck for the head, else the three joints above it.
fn effector_chain(skeleton: &Skeleton, effector: usize, clavicle_weight: f64) -> Result<Chain> {
    let roles = skeleton.roles();
    let root = roles.root;
    let mut first = None;
    let mut weights = vec![];
    for side in [crate::roles::Side::Left, crate::roles::Side::Right] {
        if roles.get(Role::Hand(side)) == Some(effector) {
            first = roles
                .get(Role::Shoulder(side))
                .or(roles.get(Role::UpperArm(side)));
            if roles.get(Role::Shoulder(side)).is_some() {
                weights = vec![clavicle_weight];
            }
        } else if roles.get(Role::Foot(side)) == Some(effector) {
            first = roles.get(Role::Thigh(side));
        }
    }
    if roles.head == Some(effector) {
        first = roles.spine.first().copied().or(roles.neck);
    }
    let first = first
        .filter(|&f| f != root && skeleton.is_ancestor(f, effector))
        .unwrap_or_else(|| {
            let mut j = effector;
            for _ in 0..3 {
                match skeleton.parent(j) {
                    Some(p) if p != root && skeleton.is_ancestor(root, p) => j = p,
                    _ => break,
                }
            }
            j
        });
    Chain::new(skeleton, first, effector, &weights).ok_or_else(|| {
        Error::Rig(format!(
            "effector '{}' has no joints above it to move",
            skeleton.name(effector)
        ))
    })
}
