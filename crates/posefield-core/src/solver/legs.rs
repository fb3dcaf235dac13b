//! Legs that carry the body in full-body mode (feet that are not effectors): each is placed
//! exactly by two-bone IK, the knee in the plane the field's pose bends it in (so knees go the
//! way the library's do), the foot and toe at the orientations their footing holds (a planted
//! sole stays on the floor, its toes where they were). Then nothing of the body may go below the
//! floor: a knee that would is lifted by raising the root.

use glam::{DQuat, DVec3};

use super::context::{Step, Work};
use super::feet::{choose_steps, FootContext, Footing};
use super::frame::StepFrame;
use super::rig::Rig;
use super::speed::hold_travel;
use super::state::State;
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

/// The free feet's footings this step (anchor space): each foot's controller advanced, steps
/// started where the body has moved away.
/// Into `out` (the contexts and the steps started in `work`'s buffers).
pub(super) fn footings(step: &Step, state: &mut State, work: &mut Work, out: &mut Vec<Footing>) {
    let rig = step.rig;
    state.forward(rig, state.root_in_anchor, &mut work.frames);
    let anchor = state.anchor;
    let Work {
        frames,
        feet: contexts,
        steps: starts,
        ..
    } = work;
    contexts.clear();
    contexts.extend((0..rig.legs.len()).map(|k| foot_context(step, state, frames, k, anchor)));
    choose_steps(&rig.legs, &state.feet, contexts, starts);
    out.clear();
    let feet = state
        .feet
        .iter_mut()
        .zip(contexts.iter())
        .zip(starts.iter());
    for ((foot, c), _) in feet.filter(|(_, &start)| start) {
        foot.start_step(c);
    }
    let feet = state.feet.iter_mut().zip(&rig.legs).zip(contexts.iter());
    out.extend(feet.map(|((foot, leg), c)| foot.footing(leg, c)));
    for footing in out.iter_mut() {
        *footing = to_anchor(state, *footing);
    }
}

/// What foot `k`'s controller needs (world space), from the current state's anchor-space
/// `frames`.
fn foot_context(
    step: &Step,
    state: &State,
    frames: &[Transform],
    k: usize,
    anchor: Transform,
) -> FootContext {
    let (rig, settings) = (step.rig, step.settings);
    let cm = rig.cm();
    let stance = rig.stance[k];
    let leg = &rig.legs[k].chain;
    FootContext {
        stance: Footing {
            position: anchor.point(stance.position),
            foot: (anchor.rotation * stance.foot).normalize(),
            toe: (anchor.rotation * stance.toe).normalize(),
        },
        velocity: state.ground_velocity,
        hip: anchor.point(frames[leg.joints[0]].translation),
        up: rig.up(),
        step_distance: settings.step_distance_cm / cm,
        speed: settings.step_speed_cm_s / cm,
        dt: rig.settings.frame_time_s,
    }
}

/// Places every free leg on its footing (anchor space) by two-bone IK, no leg joint turning
/// faster than the step's hard speed limit allows, but for a planted foot's sole: it holds its
/// orientation on the floor whatever the leg above it does.
pub(super) fn place_legs(
    step: &Step,
    state: &mut State,
    frame: &StepFrame,
    work: &mut Work,
    footings: &[Footing],
) {
    let (rig, max_turn) = (step.rig, step.budget.hard);
    for (k, footing) in footings.iter().enumerate() {
        state.forward(rig, state.root_in_anchor, &mut work.frames);
        place_leg(step, state, work, k, footing);
        let (leg, foot) = (&rig.legs[k], &state.feet[k]);
        let sole = foot
            .stepping()
            .then_some([leg.chain.effector])
            .into_iter()
            .flatten();
        let toe = leg.toe.filter(|_| foot.stepping());
        let joints = leg.chain.joints.iter().copied().chain(sole).chain(toe);
        hold_travel(&mut state.rotations, &frame.previous, joints, max_turn);
        lift_toe(rig, state, work, k);
    }
}

/// Pitches foot `k` up about its ankle where its toe would be below the floor (a foot that lags
/// its footing, or swings low).
fn lift_toe(rig: &Rig, state: &mut State, work: &mut Work, k: usize) {
    let Some(toe) = rig.legs[k].toe else {
        return;
    };
    let foot = rig.legs[k].chain.effector;
    state.forward(rig, state.root_in_anchor, &mut work.frames);
    let frames = &work.frames;
    let up = rig.up();
    let clearance = TOE_CLEARANCE_CM / rig.cm();
    let (ankle, toe_at) = (frames[foot].translation, frames[toe].translation);
    let bone = toe_at - ankle;
    let low = clearance - toe_at.dot(up);
    if low <= 0.0 || bone.length() < 1e-9 || ankle.dot(up) <= clearance {
        return;
    }
    // The toe on the sphere of its bone about the ankle, at the floor's clearance, heading the
    // way it heads now: the turn about the ankle.
    let length = bone.length();
    let along = bone - up * bone.dot(up);
    if along.length() < 1e-9 * length {
        return;
    }
    let rise = ((clearance - ankle.dot(up)) / length).clamp(-1.0, 1.0);
    let lifted = along.normalize() * (1.0 - rise * rise).sqrt() * length + up * rise * length;
    let turn = arc(bone, lifted);
    let foot_world = (turn * frames[foot].rotation).normalize();
    let shin = rig
        .skeleton()
        .parent(foot)
        .map_or(DQuat::IDENTITY, |p| frames[p].rotation);
    state.rotations[foot] = (shin.conjugate() * foot_world).normalize();
}

/// Places leg `k` on `footing` (anchor space) by two-bone IK, its knee where the pose bends it
/// (`work.frames` the pose's forward kinematics in the anchor's space).
pub(super) fn place_leg(
    step: &Step,
    state: &mut State,
    work: &mut Work,
    k: usize,
    footing: &Footing,
) {
    let rig = step.rig;
    let skeleton = rig.skeleton();
    let leg = &rig.legs[k].chain;
    let (foot, toe) = (leg.effector, rig.legs[k].toe);
    let frames = &work.frames;
    let (thigh, shin) = (leg.joints[0], *leg.joints.last().unwrap_or(&leg.joints[0]));
    let (hip, knee, ankle) = (
        frames[thigh].translation,
        frames[shin].translation,
        frames[foot].translation,
    );
    let (upper, lower) = ((knee - hip).length(), (ankle - knee).length());
    // The knee bends where the field's pose bends it; a nearly straight leg, whose bend has no
    // direction, toward the body's forward (a stable pole: no flip of the knee's plane).
    let forward = state.root_in_anchor.rotation * (rig.character.frame().conjugate() * DVec3::Z);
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
        let knee = Knee {
            thigh,
            shin,
            shin_world,
            bone: new_knee - hip,
        };
        twist_within_limits(step, state, work, knee, thigh_world)
    } else {
        thigh_world
    };
    state.rotations[thigh] = (parent.conjugate() * thigh_world).normalize();
    if shin != thigh {
        state.rotations[shin] = (thigh_world.conjugate() * shin_world).normalize();
    }
    state.rotations[foot] = (shin_world.conjugate() * footing.foot).normalize();
    if let Some(toe) = toe {
        state.rotations[toe] = (footing.foot.conjugate() * footing.toe).normalize();
    }
}

/// A knee placed by the two-bone IK: the thigh and shin joints, the shin's world rotation and
/// the thigh's bone (anchor space).
struct Knee {
    thigh: usize,
    shin: usize,
    shin_world: DQuat,
    bone: DVec3,
}

/// The thigh's world rotation turned about its own bone (the knee stays where it is, the shin
/// keeps its world rotation) by the least angle that puts the hip and the knee within their
/// learned limits, or nearest them: a knee bends about its own hinge, not sideways (the two-bone
/// IK fixes where the knee is, not how the thigh is twisted).
fn twist_within_limits(
    step: &Step,
    state: &State,
    work: &mut Work,
    knee: Knee,
    thigh_world: DQuat,
) -> DQuat {
    let Some(axis) = knee.bone.try_normalize().filter(|_| step.limits().on()) else {
        return thigh_world;
    };
    // The body's local rotations with the thigh turned to `q` and the shin keeping its world
    // rotation.
    let parent = step
        .rig
        .skeleton()
        .parent(knee.thigh)
        .map_or(DQuat::IDENTITY, |p| work.frames[p].rotation);
    let local = &mut work.model;
    local.clone_from(&state.rotations);
    let limits = &step.rig.field.limits;
    let mut excess = |q: DQuat| {
        local[knee.thigh] = parent.conjugate() * q;
        local[knee.shin] = q.conjugate() * knee.shin_world;
        limits.excess_of_joints(local, |j| j == knee.thigh || j == knee.shin)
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
    best.1
}

/// Lowers the root a little where a planted foot's leg could not reach it (root height along
/// up, the tilt kept); a foot that would need more lets go and steps (both feet may then be in
/// the air, as in a run). Returns how far the root went down.
pub(super) fn keep_feet_in_reach(
    step: &Step,
    state: &mut State,
    work: &mut Work,
    footings: &mut [Footing],
) -> f64 {
    let rig = step.rig;
    state.forward(rig, state.root_in_anchor, &mut work.frames);
    let up = rig.up();
    let mut lower: f64 = 0.0;
    // The legs that let go (a body has few: a bit each).
    let mut release: u64 = 0;
    for (k, ((foot, leg), footing)) in state
        .feet
        .iter()
        .zip(&rig.legs)
        .zip(footings.iter())
        .enumerate()
    {
        if foot.stepping() {
            continue;
        }
        let hip = work.frames[leg.chain.joints[0]].translation;
        let reach = MAX_EXTENSION * leg.chain.reach;
        // |hip + up·dh − ankle| ≤ reach holds for dh up to −b + √(b² − c).
        let offset = hip - footing.position;
        let (b, c) = (offset.dot(up), offset.length_squared() - reach * reach);
        let needed = if b * b - c >= 0.0 {
            b - (b * b - c).sqrt()
        } else {
            f64::INFINITY
        };
        if needed > MAX_DROP * leg.chain.reach && k < 64 {
            release |= 1 << k;
        } else {
            lower = lower.max(needed);
        }
    }
    for k in (0..rig.legs.len()).filter(|&k| k < 64 && release & (1 << k) != 0) {
        let context = foot_context(step, state, &work.frames, k, state.anchor);
        state.feet[k].start_step(&context);
        let world = state.feet[k].footing(&rig.legs[k], &context);
        footings[k] = to_anchor(state, world);
    }
    if lower > 0.0 {
        state.root_in_anchor.translation -= up * lower;
    }
    lower.max(0.0)
}

/// A world footing in anchor space.
fn to_anchor(state: &State, world: Footing) -> Footing {
    let from_world = state.anchor.inverse();
    Footing {
        position: from_world.point(world.position),
        foot: (from_world.rotation * world.foot).normalize(),
        toe: (from_world.rotation * world.toe).normalize(),
    }
}

/// Raises the root until no knee is below the floor (the clearance above it), placing the legs
/// again each time; returns how far it went up (anchor space).
pub(super) fn keep_knees_above_floor(
    step: &Step,
    state: &mut State,
    frame: &StepFrame,
    work: &mut Work,
    footings: &[Footing],
) -> f64 {
    let rig = step.rig;
    let up = rig.up();
    let clearance = KNEE_CLEARANCE_CM / rig.cm();
    let mut raised = 0.0;
    for _ in 0..FLOOR_PASSES {
        state.forward(rig, state.root_in_anchor, &mut work.frames);
        let frames = &work.frames;
        let lowest = rig
            .legs
            .iter()
            .map(|leg| {
                frames[*leg.chain.joints.last().unwrap_or(&leg.chain.joints[0])]
                    .translation
                    .dot(up)
            })
            .fold(f64::INFINITY, f64::min);
        let deficit = clearance - lowest;
        if deficit.is_nan() || deficit <= 1e-9 {
            break;
        }
        state.root_in_anchor.translation += up * deficit;
        raised += deficit;
        place_legs(step, state, frame, work, footings);
    }
    raised
}
