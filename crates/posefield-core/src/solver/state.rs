//! One character's state: what a step leaves for the next (its pose, where it stands, the
//! field's smoothed pull, the recent targets, its feet), and the forward kinematics that reads
//! it. Nothing here is shared: a crowd holds one per character.

use std::collections::VecDeque;

use glam::{DQuat, DVec3};

use super::checks::{checked_transform, wrong_length};
use super::feet::Foot;
use super::match_state::{HeadingState, MatchState};
use super::rig::Rig;
use crate::error::{Error, Result};
use crate::pose::{transform_below, transforms_into, Pose, Space, Transform};

/// Time constant of the ground point's smoothed velocity, seconds.
const GROUND_VELOCITY_S: f64 = 0.1;

/// One character's state between steps: made from a [`Rig`] and stepped on it (see
/// [`step`](super::step)); everything here reads the rig it was made from.
#[derive(Clone, Debug)]
pub struct State {
    /// The body's local rotations; the root (joint 0) at identity.
    pub(super) rotations: Vec<DQuat>,
    /// `world_from_anchor` and `anchor_from_root` (see [`super::root`]).
    pub(super) anchor: Transform,
    pub(super) root_in_anchor: Transform,
    /// No step since the last reset.
    pub(super) fresh: bool,
    /// The limits yielded in a solve since the body was last checked whole: a joint the next
    /// solve does not move (a hand turned for a goal since dropped) may lie outside them.
    pub(super) yielded: bool,
    /// The field's targets, low-passed (the first stage of the attraction's two).
    pub(super) smoothed: Vec<DQuat>,
    /// The recent targets, oldest first, one entry per effector per step (flat: no allocation
    /// per entry).
    pub(super) past_targets: VecDeque<DVec3>,
    /// Full body: each free foot, planted or stepping (the rig's legs, in order).
    pub(super) feet: Vec<Foot>,
    /// How fast the ground point moves (world units per second, smoothed): where a step lands
    /// ahead of a walking body.
    pub(super) ground_velocity: DVec3,
    pub(super) last_ground: Option<DVec3>,
    /// Free root: which way the heading last turned (-1, 0, 1), for the half-turn hysteresis.
    pub(super) turn_sign: f64,
    /// Every effector's distance to its target after the last step, cm.
    pub(super) residuals_cm: Vec<f64>,
    /// The match stage's play (see `matching.rs`).
    pub(super) matching: MatchState,
    /// The learned heading (see `heading.rs`).
    pub(super) heading: HeadingState,
}

impl State {
    /// A character of `rig` at its neutral pose and default root.
    pub fn new(rig: &Rig) -> State {
        State {
            rotations: rig.neutral.clone(),
            anchor: rig.default_anchor,
            root_in_anchor: rig.default_root_in_anchor,
            fresh: true,
            yielded: false,
            smoothed: Vec::new(),
            past_targets: VecDeque::new(),
            feet: vec![Foot::default(); rig.legs.len()],
            ground_velocity: DVec3::ZERO,
            last_ground: None,
            turn_sign: 0.0,
            residuals_cm: vec![0.0; rig.effectors.joints.len()],
            matching: Default::default(),
            heading: Default::default(),
        }
    }

    /// Back to the neutral pose (or `pose`, a pose of the character's rig) at `root`
    /// (`world_from_root`; `None`: the default root): as if the last step had left it there, so
    /// that a step keeping the root keeps this one. In full-body mode the root's point on the
    /// floor and heading become the ground frame, its height and tilt the root above it. An
    /// error changes nothing.
    pub fn reset(&mut self, rig: &Rig, pose: Option<&Pose>, root: Option<Transform>) -> Result<()> {
        let root = root.map(|r| checked_transform(r, "root")).transpose()?;
        let joints = rig.character.skeleton().len();
        if let Some(pose) = pose {
            if pose.len() != joints || !pose.is_valid() {
                return Err(Error::invalid(format!(
                    "reset pose must have {joints} joints of unit rotations and finite values"
                )));
            }
        }
        self.restart(rig);
        if let Some(pose) = pose {
            let full = rig.character.body().full_joints();
            for &j in &rig.field.moved {
                self.rotations[j] = pose.rotations[full[j]].normalize();
            }
        }
        let Some(root) = root else {
            return Ok(());
        };
        if !rig.settings.full_body {
            self.anchor = root;
            return Ok(());
        }
        self.anchor = rig.ground_under(root);
        self.root_in_anchor = self.anchor.inverse().mul(&root);
        Ok(())
    }

    /// The motion index's clip and frame the match stage plays (None: no match stage, or no
    /// match yet).
    pub fn playing(&self) -> Option<(crate::tracking::Entry, f64)> {
        self.matching.playing()
    }

    /// Back to the neutral pose and the default root, as if no step had been taken (the
    /// residuals of the last step kept).
    pub(super) fn restart(&mut self, rig: &Rig) {
        self.anchor = rig.default_anchor;
        self.root_in_anchor = rig.default_root_in_anchor;
        self.past_targets.clear();
        self.fresh = true;
        self.rotations.clear();
        self.rotations.extend_from_slice(&rig.neutral);
        self.feet.iter_mut().for_each(Foot::reset);
        self.ground_velocity = DVec3::ZERO;
        self.last_ground = None;
        self.turn_sign = 0.0;
        self.matching.clear();
        self.heading.clear();
    }

    /// The body's local rotations (the root, joint 0, at identity): the pose in the root's
    /// space.
    pub fn rotations(&self) -> &[DQuat] {
        &self.rotations
    }

    /// Every effector's distance to its target after the last step, cm.
    pub fn residuals_cm(&self) -> &[f64] {
        &self.residuals_cm
    }

    /// Every effector's world position now.
    pub fn effector_positions(&self, rig: &Rig) -> Vec<DVec3> {
        let all = self.effector_transforms(rig);
        all.iter().map(|t| t.translation).collect()
    }

    /// Every effector's world rotation now (what an orientation goal asks of it).
    pub fn effector_rotations(&self, rig: &Rig) -> Vec<DQuat> {
        let all = self.effector_transforms(rig);
        all.iter().map(|t| t.rotation).collect()
    }

    /// Each free foot now (full-body mode): its ankle's world position, and whether it is
    /// planted (not stepping).
    pub fn feet_now(&self, rig: &Rig) -> Vec<(DVec3, bool)> {
        let mut frames = vec![Transform::IDENTITY; rig.skeleton().len()];
        self.forward(rig, self.world_from_root(), &mut frames);
        let feet = rig.legs.iter().zip(&self.feet);
        feet.map(|(leg, foot)| {
            (
                frames[leg.chain.effector].translation,
                foot.planted_at().is_some(),
            )
        })
        .collect()
    }

    /// How far (degrees) the worst body joint lies outside its learned limits now (0 inside),
    /// whether the limits are on or not.
    pub fn limit_excess_deg(&self, rig: &Rig) -> f64 {
        rig.field.limits.excess(&self.rotations).to_degrees()
    }

    /// The root's world transform.
    pub fn world_from_root(&self) -> Transform {
        self.anchor.mul(&self.root_in_anchor)
    }

    /// Follows how fast the given ground point moves (a tenth of a second's smoothing).
    pub(super) fn track_ground(&mut self, at: DVec3, dt: f64) {
        if let Some(last) = self.last_ground {
            let rate = 1.0 - (-dt / GROUND_VELOCITY_S).exp();
            self.ground_velocity += ((at - last) / dt - self.ground_velocity) * rate;
        }
        self.last_ground = Some(at);
    }

    /// The body's transforms with the root at `root`, into `frames` (one per body joint).
    pub(super) fn forward(&self, rig: &Rig, root: Transform, frames: &mut [Transform]) {
        let skeleton = rig.skeleton();
        frames[skeleton.roles().root] = root;
        for j in 1..skeleton.len() {
            if let Some(p) = skeleton.parent(j) {
                frames[j] = frames[p].mul(&Transform::new(self.rotations[j], rig.translations[j]));
            }
        }
    }

    /// Joint `j`'s transform with the root at `root` (forward kinematics along its path only;
    /// the same bits as [`State::forward`]'s).
    pub(super) fn transform_of(&self, rig: &Rig, root: Transform, j: usize) -> Transform {
        let s = rig.skeleton();
        transform_below(
            s.parents(),
            &self.rotations,
            &rig.translations,
            s.roles().root,
            root,
            j,
        )
        .unwrap_or_else(|| {
            let mut frames = vec![Transform::IDENTITY; s.len()];
            self.forward(rig, root, &mut frames);
            frames[j]
        })
    }

    /// Joint `j`'s transform in the anchor's space.
    pub(super) fn in_anchor(&self, rig: &Rig, j: usize) -> Transform {
        self.transform_of(rig, self.root_in_anchor, j)
    }

    /// Every effector's world transform now.
    pub fn effector_transforms(&self, rig: &Rig) -> Vec<Transform> {
        let mut out = vec![Transform::IDENTITY; rig.effectors.joints.len()];
        self.fill_effector_transforms(rig, &mut out);
        out
    }

    /// [`State::effector_transforms`] into the caller's buffer (one per effector): no
    /// allocation.
    pub fn effector_transforms_into(&self, rig: &Rig, out: &mut [Transform]) -> Result<()> {
        let effectors = rig.effectors.joints.len();
        if out.len() != effectors {
            let expected = format!("{effectors} (one per effector)");
            return Err(wrong_length("effector transforms", out.len(), &expected));
        }
        self.fill_effector_transforms(rig, out);
        Ok(())
    }

    fn fill_effector_transforms(&self, rig: &Rig, out: &mut [Transform]) {
        let world_from_root = self.world_from_root();
        for (o, &e) in out.iter_mut().zip(&rig.effectors.joints) {
            *o = self.transform_of(rig, world_from_root, e);
        }
    }

    /// The pose of the character's whole rig: the body's joints as solved, the root at its
    /// place in the world, fingers and the like at the character's own pose, twist helpers a
    /// share of their limb's twist.
    pub fn pose(&self, rig: &Rig) -> Pose {
        let (rotations, translations) = rig
            .character
            .full_pose(&self.rotations, self.world_from_root());
        Pose {
            rotations,
            translations,
        }
    }

    /// [`State::pose`] into the caller's buffers: local rotations and translations, one per
    /// joint of the character's rig each (no allocation).
    pub fn pose_into(
        &self,
        rig: &Rig,
        rotations: &mut [DQuat],
        translations: &mut [DVec3],
    ) -> Result<()> {
        let joints = rig.character.skeleton().len();
        for (what, len) in [
            ("rotations", rotations.len()),
            ("translations", translations.len()),
        ] {
            if len != joints {
                return Err(wrong_length(
                    what,
                    len,
                    &format!("{joints} (one per joint)"),
                ));
            }
        }
        rig.character.full_pose_into(
            &self.rotations,
            self.world_from_root(),
            rotations,
            translations,
        );
        Ok(())
    }

    /// The joint transforms of the character's whole rig in `space` (as
    /// [`Pose::transforms`] of [`State::pose`]) into `out` (one per joint), with the pose's
    /// rotations and translations in `pose` (one per joint each): no allocation.
    pub fn transforms_into(
        &self,
        rig: &Rig,
        space: Space,
        pose: (&mut [DQuat], &mut [DVec3]),
        out: &mut [Transform],
    ) -> Result<()> {
        let joints = rig.character.skeleton().len();
        if out.len() != joints {
            return Err(wrong_length(
                "transforms",
                out.len(),
                &format!("{joints} (one per joint)"),
            ));
        }
        let (rotations, translations) = pose;
        self.pose_into(rig, rotations, translations)?;
        transforms_into(
            rig.character.skeleton(),
            rotations,
            translations,
            space,
            out,
        );
        Ok(())
    }
}
