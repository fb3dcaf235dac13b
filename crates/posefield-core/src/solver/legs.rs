//! Legs that carry the body in full-body mode (feet that are not effectors): each is placed
//! exactly by two-bone IK, the knee in the plane the field's pose bends it in (so knees go the
//! way the library's do), the foot and toe at the orientations their footing holds (a planted
//! sole stays on the floor, its toes where they were). Then nothing of the body may go below the
//! floor: a knee that would is lifted by raising the root.

use glam::{DQuat, DVec3};

use super::feet::{choose_steps, FootContext, Footing};
use super::speed::hold_travel;
use super::Solver;
use crate::pose::Transform;

/// How close to straight a leg may get (a fully straight leg has no knee direction).
const MAX_EXTENSION: f64 = 0.995;
/// A knee stays at least this high above the floor, cm.
const KNEE_CLEARANCE_CM: f64 = 2.0;
/// The root comes down at most this share of a leg's length in one step to keep a planted foot
/// in reach; beyond it the foot steps.
const MAX_DROP: f64 = 0.03;
/// A toe joint stays at least this high above the floor, cm (about its own half-thickness).
const TOE_CLEARANCE_CM: f64 = 0.5;
/// How far in front of the knee (as a share of the leg's length) the point lies that its bend
/// turns toward.
const KNEE_POLE: f64 = 0.15;
/// The thigh's twist about its bone is searched in steps of this (degrees), this many each way,
/// for a knee within its limits.
const TWIST_STEP_DEG: f64 = 7.5;
const TWIST_STEPS: usize = 12;
/// Corrections of the root for the knees at most, per step.
const FLOOR_PASSES: usize = 3;

/// The rotation taking direction `a` to direction `b` by the shortest arc (identity for a zero
/// vector).
fn arc(a: DVec3, b: DVec3) -> DQuat {
    if a.length_squared() < 1e-24 || b.length_squared() < 1e-24 {
        return DQuat::IDENTITY;
    }
    DQuat::from_rotation_arc(a.normalize(), b.normalize())
}

/// Where a knee goes for a hip at `hip`, an ankle target `ankle`, bones `upper` and `lower`
/// long, bending toward `toward` (a point on the side the knee should be).
pub fn knee_position(hip: DVec3, ankle: DVec3, upper: f64, lower: f64, toward: DVec3) -> DVec3 {
    let reach = (ankle - hip).length();
    let d = reach.clamp(
        (upper - lower).abs() + 1e-6,
        MAX_EXTENSION * (upper + lower),
    );
    let u = if reach > 1e-9 {
        (ankle - hip) / reach
    } else {
        DVec3::Y
    };
    let side = toward - hip;
    let mut v = side - u * side.dot(u);
    if v.length() < 1e-9 {
        v = u.any_orthonormal_vector();
    }
    let v = v.normalize();
    let a = (upper * upper - lower * lower + d * d) / (2.0 * d);
    let h = (upper * upper - a * a).max(0.0).sqrt();
    hip + u * a + v * h
}

impl Solver {
    /// Each free foot now (full-body mode): its ankle's world position, and whether it is planted
    /// (not stepping).
    pub fn feet_now(&mut self) -> Vec<(DVec3, bool)> {
        let world_from_root = self.root();
        let saved = (self.anchor, self.root_in_anchor);
        (self.anchor, self.root_in_anchor) = (Transform::IDENTITY, world_from_root);
        self.forward_anchor_space(0);
        (self.anchor, self.root_in_anchor) = saved;
        self.feet
            .iter()
            .map(|f| {
                let at = self.scratch.frames[f.chain.effector].translation;
                (at, f.planted_at().is_some())
            })
            .collect()
    }

    /// The free feet's footings this step (anchor space): each foot's controller advanced, steps
    /// started where the body has moved away.
    pub(super) fn footings(&mut self) -> Vec<Footing> {
        self.forward_anchor_space(0);
        let anchor = self.anchor;
        let contexts: Vec<FootContext> = (0..self.feet.len())
            .map(|k| self.foot_context(k, anchor))
            .collect();
        let starts = choose_steps(&self.feet, &contexts);
        let mut world = Vec::with_capacity(self.feet.len());
        for ((foot, c), start) in self.feet.iter_mut().zip(&contexts).zip(starts) {
            if start {
                foot.start_step(c);
            }
            world.push(foot.footing(c));
        }
        world.into_iter().map(|w| self.to_anchor(w)).collect()
    }

    /// What foot `k`'s controller needs (world space), from the current state in
    /// `scratch.frames` (anchor space).
    fn foot_context(&self, k: usize, anchor: Transform) -> FootContext {
        let cm = self.skeleton().cm_per_unit();
        let stance = self.stance[k];
        let leg = &self.feet[k].chain;
        FootContext {
            stance: Footing {
                position: anchor.point(stance.position),
                foot: (anchor.rotation * stance.foot).normalize(),
                toe: (anchor.rotation * stance.toe).normalize(),
            },
            velocity: self.ground_velocity,
            hip: anchor.point(self.scratch.frames[leg.joints[0]].translation),
            up: self.skeleton().up().vector(),
            step_distance: self.settings.step_distance_cm / cm,
            speed: self.settings.step_speed_cm_s / cm,
            dt: self.settings.frame_time_s,
        }
    }

    /// Places every free leg on its footing (anchor space) by two-bone IK, no leg joint turning
    /// faster than the hard speed limit `max_turn` (radians this step) allows, but for a planted
    /// foot's sole: it holds its orientation on the floor whatever the leg above it does.
    pub(super) fn place_legs(&mut self, footings: &[Footing], max_turn: f64) {
        for (k, footing) in footings.iter().enumerate() {
            self.forward_anchor_space(0);
            self.place_leg(k, footing);
            let leg = &self.feet[k];
            let sole = leg
                .stepping()
                .then_some([leg.chain.effector])
                .into_iter()
                .flatten();
            let toe = leg.toe.filter(|_| leg.stepping());
            let joints = leg.chain.joints.iter().copied().chain(sole).chain(toe);
            hold_travel(
                &mut self.rotations,
                &self.scratch.previous,
                joints,
                max_turn,
            );
            self.lift_toe(k);
        }
    }

    /// Pitches foot `k` up about its ankle where its toe would be below the floor (a foot that
    /// lags its footing, or swings low).
    fn lift_toe(&mut self, k: usize) {
        let Some(toe) = self.feet[k].toe else {
            return;
        };
        let foot = self.feet[k].chain.effector;
        self.forward_anchor_space(0);
        let up = self.skeleton().up().vector();
        let clearance = TOE_CLEARANCE_CM / self.skeleton().cm_per_unit();
        let (ankle, toe_at) = (
            self.scratch.frames[foot].translation,
            self.scratch.frames[toe].translation,
        );
        let bone = toe_at - ankle;
        let low = clearance - toe_at.dot(up);
        if low <= 0.0 || bone.length() < 1e-9 || ankle.dot(up) <= clearance {
            return;
        }
        // The toe on the sphere of its bone about the ankle, at the floor's clearance, heading
        // the way it heads now: the turn about the ankle.
        let length = bone.length();
        let along = bone - up * bone.dot(up);
        if along.length() < 1e-9 * length {
            return;
        }
        let rise = ((clearance - ankle.dot(up)) / length).clamp(-1.0, 1.0);
        let lifted = along.normalize() * (1.0 - rise * rise).sqrt() * length + up * rise * length;
        let turn = arc(bone, lifted);
        let foot_world = (turn * self.scratch.frames[foot].rotation).normalize();
        let shin = self
            .skeleton()
            .parent(foot)
            .map_or(DQuat::IDENTITY, |p| self.scratch.frames[p].rotation);
        self.rotations[foot] = (shin.conjugate() * foot_world).normalize();
    }

    fn place_leg(&mut self, k: usize, footing: &Footing) {
        let skeleton = self.character.body().skeleton();
        let leg = &self.feet[k].chain;
        let (foot, toe) = (leg.effector, self.feet[k].toe);
        let frames = &self.scratch.frames;
        let (thigh, shin) = (leg.joints[0], *leg.joints.last().unwrap_or(&leg.joints[0]));
        let (hip, knee, ankle) = (
            frames[thigh].translation,
            frames[shin].translation,
            frames[foot].translation,
        );
        let (upper, lower) = ((knee - hip).length(), (ankle - knee).length());
        // The knee bends where the field's pose bends it; a nearly straight leg, whose bend has
        // no direction, toward the body's forward (a stable pole: no flip of the knee's plane).
        let forward =
            self.root_in_anchor.rotation * (self.character.frame().conjugate() * DVec3::Z);
        let pole = knee + forward * (KNEE_POLE * (upper + lower));
        let new_knee = knee_position(hip, footing.position, upper, lower, pole);
        let turn_thigh = arc(knee - hip, new_knee - hip);
        let thigh_world = (turn_thigh * frames[thigh].rotation).normalize();
        let turn_shin = arc(turn_thigh * (ankle - knee), footing.position - new_knee);
        let shin_world = (turn_shin * turn_thigh * frames[shin].rotation).normalize();
        let parent = skeleton
            .parent(thigh)
            .map_or(DQuat::IDENTITY, |p| frames[p].rotation);
        let thigh_world = if shin != thigh {
            self.twist_within_limits(thigh, shin, thigh_world, shin_world, new_knee - hip)
        } else {
            thigh_world
        };
        self.rotations[thigh] = (parent.conjugate() * thigh_world).normalize();
        if shin != thigh {
            self.rotations[shin] = (thigh_world.conjugate() * shin_world).normalize();
        }
        self.rotations[foot] = (shin_world.conjugate() * footing.foot).normalize();
        if let Some(toe) = toe {
            self.rotations[toe] = (footing.foot.conjugate() * footing.toe).normalize();
        }
    }

    /// The thigh's world rotation turned about its own bone (`bone`, anchor space: the knee
    /// stays where it is, the shin keeps `shin_world`) by the least angle that puts the hip and
    /// the knee within their learned limits, or nearest them: a knee bends about its own hinge,
    /// not sideways (the two-bone IK fixes where the knee is, not how the thigh is twisted).
    fn twist_within_limits(
        &mut self,
        thigh: usize,
        shin: usize,
        thigh_world: DQuat,
        shin_world: DQuat,
        bone: DVec3,
    ) -> DQuat {
        let Some(axis) = bone.try_normalize().filter(|_| self.limits_on()) else {
            return thigh_world;
        };
        let root = self.root_in_anchor.rotation.conjugate();
        let mut model = std::mem::take(&mut self.scratch.model);
        model.clear();
        model.extend(self.scratch.frames.iter().map(|f| root * f.rotation));
        model[shin] = root * shin_world;
        let limits = &self.field.limits;
        let mut excess = |q: DQuat| {
            model[thigh] = root * q;
            limits.excess_of_joints(&model, &[thigh, shin])
        };
        let mut best = (excess(thigh_world), thigh_world);
        for k in 1..=TWIST_STEPS {
            if best.0 <= 0.0 {
                break;
            }
            for sign in [1.0, -1.0] {
                let angle = sign * k as f64 * TWIST_STEP_DEG.to_radians();
                let q = (DQuat::from_axis_angle(axis, angle) * thigh_world).normalize();
                let e = excess(q);
                if e < best.0 {
                    best = (e, q);
                }
            }
        }
        self.scratch.model = model;
        best.1
    }

    /// Lowers the root a little where a planted foot's leg could not reach it (root height along
    /// up, the tilt kept); a foot that would need more lets go and steps (both feet may then be in
    /// the air, as in a run). Returns how far the root went down.
    pub(super) fn keep_feet_in_reach(&mut self, footings: &mut [Footing]) -> f64 {
        self.forward_anchor_space(0);
        let up = self.skeleton().up().vector();
        let mut lower: f64 = 0.0;
        let mut release = Vec::new();
        for (k, (foot, footing)) in self.feet.iter().zip(footings.iter()).enumerate() {
            if foot.stepping() {
                continue;
            }
            let hip = self.scratch.frames[foot.chain.joints[0]].translation;
            let reach = MAX_EXTENSION * foot.chain.reach;
            // |hip + up·dh − ankle| ≤ reach holds for dh up to −b + √(b² − c).
            let offset = hip - footing.position;
            let (b, c) = (offset.dot(up), offset.length_squared() - reach * reach);
            let needed = if b * b - c >= 0.0 {
                b - (b * b - c).sqrt()
            } else {
                f64::INFINITY
            };
            if needed > MAX_DROP * foot.chain.reach {
                release.push(k);
            } else {
                lower = lower.max(needed);
            }
        }
        for k in release {
            let anchor = self.anchor;
            let context = self.foot_context(k, anchor);
            self.feet[k].start_step(&context);
            let world = self.feet[k].footing(&context);
            footings[k] = self.to_anchor(world);
        }
        if lower > 0.0 {
            self.root_in_anchor.translation -= up * lower;
        }
        lower.max(0.0)
    }

    /// A world footing in anchor space.
    fn to_anchor(&self, world: Footing) -> Footing {
        let from_world = self.anchor.inverse();
        Footing {
            position: from_world.point(world.position),
            foot: (from_world.rotation * world.foot).normalize(),
            toe: (from_world.rotation * world.toe).normalize(),
        }
    }

    /// Raises the root until no knee is below the floor (the clearance above it), placing the legs
    /// again each time; returns how far it went up (anchor space).
    pub(super) fn keep_knees_above_floor(&mut self, footings: &[Footing], max_turn: f64) -> f64 {
        let up = self.skeleton().up().vector();
        let clearance = KNEE_CLEARANCE_CM / self.skeleton().cm_per_unit();
        let mut raised = 0.0;
        for _ in 0..FLOOR_PASSES {
            self.forward_anchor_space(0);
            let lowest = self
                .feet
                .iter()
                .map(|f| {
                    self.scratch.frames[*f.chain.joints.last().unwrap_or(&f.chain.joints[0])]
                        .translation
                        .dot(up)
                })
                .fold(f64::INFINITY, f64::min);
            let deficit = clearance - lowest;
            if deficit.is_nan() || deficit <= 1e-9 {
                break;
            }
            self.root_in_anchor.translation += up * deficit;
            raised += deficit;
            self.place_legs(footings, max_turn);
        }
        raised
    }
}
