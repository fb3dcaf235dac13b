//! Full body with a free root (`free_root`): where the character stands on the floor and which
//! way it faces are solved each step, not given.
//!
//! The candidates say it. Each stored pose holds its effectors' positions in its root's space
//! and its root's tilt and height over the floor, so its effectors' places in its *heading
//! frame* (the root's ground point, turned to its heading) are known. The heading frame that
//! puts the weighted candidates' effectors where the targets are is a weighted 2-D Procrustes
//! fit on the floor: one rotation about up and one shift along the floor, in closed form from
//! pooled sums (so it moves as smoothly as the candidates' weights do). The rotation's fit also
//! counts the root's own ground point staying put, so that one target alone turns the body
//! toward it (a single point fixes no rotation) and a target beyond reach shifts it, a step at a
//! time, toward the target.
//!
//! The anchor then moves a fraction of the way to that fit (time constants), no faster than a
//! body turns and walks, and where the fit asks for about a half turn (a target straight behind,
//! where either way is as good) it keeps turning the way it last turned: hysteresis, no flip.
//! Feet stay planted in the world while the anchor moves; they step when it has moved or turned
//! away from them (`feet.rs`).

use std::f64::consts::PI;

use glam::{DQuat, DVec3};

use super::frame::StepFrame;
use super::heading;
use super::rig::Rig;
use super::root::root_in_ground;
use super::state::State;
use crate::field::importance::Weighted;
use crate::math;
use crate::pose::Transform;
use crate::tracking::wrapped;

/// Weight of the root's own ground point in the heading fit, relative to all the effectors'.
const ROOT_PRIOR: f64 = 0.25;
/// Weight, in the heading fit, of the effectors' mean stored places (the middle of their reach)
/// meeting the targets, relative to the candidates': a body turns to face what it reaches for,
/// rather than reaching behind itself. Divided by the effectors' number squared: several
/// effectors fix the heading better on their own.
const FACE_WEIGHT: f64 = 0.15;
/// Time constant of the heading's pull toward the fit, seconds.
const HEADING_TIME_S: f64 = 0.12;
/// Time constant of the ground point's pull toward the fit, seconds.
const PLACE_TIME_S: f64 = 0.12;
/// The heading turns no faster than this, degrees per second.
const TURN_SPEED_DEG_S: f64 = 300.0;
/// The ground point moves no faster than this along the floor, cm per second (a run).
const WALK_SPEED_CM_S: f64 = 500.0;
/// Within this of a half turn the fit's turning direction is ambiguous, degrees: the body keeps
/// turning the way it turned last.
const AMBIGUOUS_DEG: f64 = 35.0;
/// A head lower than this share of its standing height carries no body along (a bend, not a
/// walk); at and above `CARRY_FULL` of it, all of its motion along the floor does.
const CARRY_FROM: f64 = 0.8;
/// See [`CARRY_FROM`].
const CARRY_FULL: f64 = 0.9;
/// A head moving along the floor faster than this (cm/s) starts to turn the body toward its
/// way (a walk heads where it goes), fully at `WALK_HEADS_FULL_CM_S`.
const WALK_HEADS_CM_S: f64 = 30.0;
/// See [`WALK_HEADS_CM_S`].
const WALK_HEADS_FULL_CM_S: f64 = 60.0;
/// Only a way within this of the body's forward turns it (a side step or a step back does
/// not), degrees.
const WALK_HEADS_WITHIN_DEG: f64 = 70.0;
/// Time constant of that turn, seconds.
const WALK_TURN_S: f64 = 0.2;
/// The head's velocity along the floor is measured over this long (at most the target history
/// the solver keeps), seconds.
const VELOCITY_WINDOW_S: f64 = 0.3;
/// A turn slower than this (degrees per step) does not change the remembered direction.
const TURN_MEMORY_DEG: f64 = 0.05;

/// Where the candidates put the heading frame, in the current anchor's space: a turn about up
/// (radians) and a shift along the floor (rig units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnchorFit {
    /// Turn about up, in `(-π, π]`.
    pub yaw: f64,
    /// Shift along the floor.
    pub shift: DVec3,
}

/// Weighted point pairs on the floor (2-D coordinates along `axes`): the sums a Procrustes fit
/// needs, pooled.
#[derive(Clone, Copy, Debug, Default)]
pub struct FloorSums {
    weight: f64,
    from: [f64; 2],
    to: [f64; 2],
    dot: f64,
    cross: f64,
}

impl FloorSums {
    /// Adds the pair `from -> to` (2-D) with weight `w`.
    pub fn add(&mut self, from: [f64; 2], to: [f64; 2], w: f64) {
        self.weight += w;
        for k in 0..2 {
            self.from[k] += w * from[k];
            self.to[k] += w * to[k];
        }
        self.dot += w * (from[0] * to[0] + from[1] * to[1]);
        self.cross += w * (from[0] * to[1] - from[1] * to[0]);
    }

    /// The rotation (radians) best taking the `from` points to the `to` points about their
    /// centroids, with `prior` more weight on the origin mapping to itself; None when the points
    /// fix no rotation.
    pub fn rotation(&self, prior: f64) -> Option<f64> {
        let total = self.weight + prior;
        if total.is_nan() || total <= 0.0 {
            return None;
        }
        let (p, a) = (self.from, self.to);
        let dot = self.dot - (p[0] * a[0] + p[1] * a[1]) / total;
        let cross = self.cross - (p[0] * a[1] - p[1] * a[0]) / total;
        let scale = self.weight.max(1e-300);
        (dot.hypot(cross) > 1e-12 * scale).then(|| cross.atan2(dot))
    }

    /// The shift taking the `from` centroid, turned by `yaw`, onto the `to` centroid (2-D).
    pub fn shift(&self, yaw: f64) -> Option<[f64; 2]> {
        if self.weight.is_nan() || self.weight <= 0.0 {
            return None;
        }
        let (p, a) = (
            self.from.map(|v| v / self.weight),
            self.to.map(|v| v / self.weight),
        );
        let (s, c) = yaw.sin_cos();
        Some([a[0] - (c * p[0] - s * p[1]), a[1] - (s * p[0] + c * p[1])])
    }
}

/// Two floor axes for `up`: `x`, and `y = up × x` (a positive turn about up takes `x` to `y`).
pub fn floor_axes(up: DVec3) -> (DVec3, DVec3) {
    let x = up.any_orthonormal_vector();
    (x, up.cross(x))
}

/// `turn` taken the way the body last turned (`last`: -1, 0 or 1) where it is within the
/// ambiguous band of a half turn.
pub fn with_hysteresis(turn: f64, last: f64) -> f64 {
    let band = PI - AMBIGUOUS_DEG.to_radians();
    if turn.abs() > band && last != 0.0 && turn.signum() != last {
        turn + 2.0 * PI * last
    } else {
        turn
    }
}

/// Carries the anchor along the floor with the head's motion since the last step (the targets'
/// centroid's without a head effector), as far as the head stays about its standing height: a
/// head moving along the floor upright is a body walking, where the candidates alone cannot
/// tell a step from a reach (any root where some stored pose meets the targets fits them).
/// Before retrieval, so the candidates are sought from the carried root.
// A stage: kept out of line so that a profile tells the stages apart (one call a step).
#[inline(never)]
pub(super) fn carry_anchor(rig: &Rig, state: &mut State) {
    let dt = rig.settings.frame_time_s;
    // The recent targets, frame-major (`frames × effectors`), oldest first.
    let m = rig.effectors.joints.len().max(1);
    let n = state.past_targets.len() / m;
    if n < 2 {
        return;
    }
    let up = rig.up();
    let head = rig.skeleton().roles().head;
    let k = head.and_then(|h| rig.effectors.joints.iter().position(|&j| j == h));
    let past = &state.past_targets;
    let at = |f: usize| match k {
        Some(k) => past[f * m + k],
        None => (0..m).map(|e| past[f * m + e]).sum::<DVec3>() / m as f64,
    };
    let (before, now) = (at(n - 2), at(n - 1));
    let gate = match k {
        Some(k) => {
            let neutral = rig.field.positions.row(rig.field.neutral)[k];
            let tall = rig.standing.point(neutral).dot(up);
            let height = (now - state.anchor.translation).dot(up);
            ((height / tall.max(1e-9) - CARRY_FROM) / (CARRY_FULL - CARRY_FROM)).clamp(0.0, 1.0)
        }
        None => 1.0,
    };
    let mut moved = (now - before) * gate;
    moved -= up * moved.dot(up);
    let most = WALK_SPEED_CM_S * dt / rig.cm();
    let back = ((VELOCITY_WINDOW_S / dt).round() as usize).clamp(1, n - 1);
    let oldest = at(n - 1 - back);
    let seconds = back as f64 * dt;
    state.anchor.translation += math::clamp_length(moved, most);
    head_where_walking(rig, state, (now - oldest) / seconds, gate);
}

/// Turns the anchor toward `velocity` (world, along the floor) where the body walks that way:
/// fast enough, upright (`gate`), about forward.
fn head_where_walking(rig: &Rig, state: &mut State, velocity: DVec3, gate: f64) {
    let up = rig.up();
    let flat = velocity - up * velocity.dot(up);
    let speed = flat.length() * rig.cm();
    let weight = gate
        * ((speed - WALK_HEADS_CM_S) / (WALK_HEADS_FULL_CM_S - WALK_HEADS_CM_S)).clamp(0.0, 1.0);
    if weight <= 0.0 {
        return;
    }
    let body = state.root_in_anchor.rotation * (rig.character.frame().conjugate() * DVec3::Z);
    let forward = state.anchor.rotation * (body - up * body.dot(up));
    if forward.length() < 1e-9 {
        return;
    }
    let angle = forward.cross(flat).dot(up).atan2(forward.dot(flat));
    if angle.abs() > WALK_HEADS_WITHIN_DEG.to_radians() {
        return;
    }
    let dt = rig.settings.frame_time_s;
    let turn = angle * weight * (1.0 - (-dt / WALK_TURN_S).exp());
    state.anchor.rotation = (DQuat::from_axis_angle(up, turn) * state.anchor.rotation).normalize();
}

/// Where the weighted candidates put the heading frame (see the module's doc), from the step's
/// targets in anchor space; None without candidates.
pub(super) fn anchor_fit(rig: &Rig, frame: &StepFrame, weights: &[Weighted]) -> Option<AnchorFit> {
    if weights.is_empty() {
        return None;
    }
    let field = &rig.field;
    let (x, y) = floor_axes(rig.up());
    let flat = |v: DVec3| [v.dot(x), v.dot(y)];
    let m = rig.effectors.joints.len();
    let effector_weights = &rig.effectors.weights;
    let share: f64 = effector_weights.iter().sum::<f64>().max(1e-12);
    let mut sums = FloorSums::default();
    for w in weights {
        let p = w.pose as usize;
        let tilt = field.tilt_reference * math::exp(field.tilt_chart[p]);
        let heading_from_root = root_in_ground(tilt, field.root_heights[p], rig.up());
        let stored = field.positions.row(p);
        for e in 0..m {
            let we = w.weight * effector_weights[e] / share;
            let at = heading_from_root.point(stored[e]);
            sums.add(flat(at), flat(frame.targets[e]), we);
        }
    }
    let mut facing = sums;
    for (e, centre) in rig.reach_centre.iter().enumerate() {
        let we = FACE_WEIGHT / (m * m) as f64 * sums.weight * effector_weights[e] / share;
        facing.add(
            flat(rig.standing.point(*centre)),
            flat(frame.targets[e]),
            we,
        );
    }
    let yaw = facing.rotation(ROOT_PRIOR * sums.weight)?;
    let [sx, sy] = sums.shift(yaw)?;
    Some(AnchorFit {
        yaw,
        shift: x * sx + y * sy,
    })
}

/// Moves the anchor part of the way toward the candidates' fit, within a body's turning and
/// walking speed, and the step's anchor-space targets with it.
// A stage: kept out of line so that a profile tells the stages apart (one call a step).
#[inline(never)]
pub(super) fn follow_anchor(
    rig: &Rig,
    state: &mut State,
    frame: &mut StepFrame,
    weights: &[Weighted],
) {
    let dt = rig.settings.frame_time_s;
    let Some(fit) = anchor_fit(rig, frame, weights) else {
        state.track_ground(state.anchor.translation, dt);
        return;
    };
    let up = rig.up();
    let yaw = with_hysteresis(fit.yaw, state.turn_sign);
    let most_turn = TURN_SPEED_DEG_S.to_radians() * dt;
    let turn = (yaw * (1.0 - (-dt / HEADING_TIME_S).exp())).clamp(-most_turn, most_turn);
    if turn.abs() > TURN_MEMORY_DEG.to_radians() {
        state.turn_sign = turn.signum();
    }
    let mut shift = fit.shift * (1.0 - (-dt / PLACE_TIME_S).exp());
    shift -= up * shift.dot(up);
    let shift = math::clamp_length(shift, WALK_SPEED_CM_S * dt / rig.cm());
    let moved = Transform::new(DQuat::from_axis_angle(up, turn), shift);
    state.anchor = state.anchor.mul(&moved);
    let back = moved.inverse();
    for t in &mut frame.targets {
        *t = back.point(*t);
    }
    state.track_ground(state.anchor.translation, dt);
}

/// Turns the free anchor (about its own point, along with the step's anchor-space targets) so
/// that the body faces the learned heading.
pub(super) fn turn_anchor(rig: &Rig, state: &mut State, frame: &mut StepFrame) {
    let Some(h) = &rig.heading else { return };
    let (Some(wanted), Some(now)) = (state.heading.body_yaw, heading::current_yaw(rig, h, state))
    else {
        return;
    };
    let turn = wrapped(wanted - now);
    let moved = Transform::new(DQuat::from_axis_angle(rig.up(), turn), DVec3::ZERO);
    state.anchor = state.anchor.mul(&moved);
    let back = moved.inverse();
    for t in &mut frame.targets {
        *t = back.point(*t);
    }
}

/// Where the reach turned a free root about up (catching up with a spin its heading trails),
/// the turn moves into the anchor, so that the feet step round with the body, and into the
/// learned heading, so that the next step starts from it rather than turning back: the world
/// pose stays as the reach left it.
pub(super) fn keep_turn(rig: &Rig, state: &mut State, frame: &StepFrame) {
    let up = rig.up();
    let change = state.root_in_anchor.rotation * frame.previous_root.rotation.conjugate();
    let (axis, angle) = change.to_axis_angle();
    let turn = wrapped(angle * axis.dot(up));
    if turn.abs() < 1e-9 {
        return;
    }
    let moved = Transform::new(DQuat::from_axis_angle(up, turn), DVec3::ZERO);
    state.anchor = state.anchor.mul(&moved);
    state.root_in_anchor = moved.inverse().mul(&state.root_in_anchor);
    if let Some(h) = &rig.heading {
        if let (Some(_), Some(now)) = (state.heading.body_yaw, heading::current_yaw(rig, h, state))
        {
            state.heading.body_yaw = Some(now);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn turned(p: [f64; 2], yaw: f64, by: [f64; 2]) -> [f64; 2] {
        let (s, c) = yaw.sin_cos();
        [c * p[0] - s * p[1] + by[0], s * p[0] + c * p[1] + by[1]]
    }

    #[test]
    fn procrustes_recovers_a_rigid_floor_motion() {
        let points = [[0.3, 0.1], [-0.2, 0.4], [0.05, -0.3]];
        for yaw in [-3.0, -1.2, 0.0, 0.7, 2.9] {
            let mut sums = FloorSums::default();
            for (k, p) in points.iter().enumerate() {
                sums.add(*p, turned(*p, yaw, [0.5, -0.25]), 1.0 + k as f64);
            }
            let got = sums.rotation(0.0).unwrap();
            assert!((got - yaw).abs() < 1e-9, "{got} vs {yaw}");
            let shift = sums.shift(got).unwrap();
            assert!((shift[0] - 0.5).abs() < 1e-9 && (shift[1] + 0.25).abs() < 1e-9);
        }
    }

    #[test]
    fn one_point_with_the_prior_turns_toward_it() {
        // A stored hand ahead (+x); the target to the left (+y): a quarter turn, the root kept.
        let mut sums = FloorSums::default();
        sums.add([0.5, 0.0], [0.0, 0.5], 1.0);
        assert!(
            sums.rotation(0.0).is_none(),
            "one point fixes no rotation alone"
        );
        let yaw = sums.rotation(0.25).unwrap();
        assert!((yaw - PI / 2.0).abs() < 1e-9, "{yaw}");
        let shift = sums.shift(yaw).unwrap();
        assert!(shift[0].abs() < 1e-9 && shift[1].abs() < 1e-9, "{shift:?}");
        // Beyond reach: the same direction, twice as far: the body shifts toward it.
        let mut far = FloorSums::default();
        far.add([0.5, 0.0], [0.0, 1.0], 1.0);
        let yaw = far.rotation(0.25).unwrap();
        assert!((yaw - PI / 2.0).abs() < 1e-9);
        let shift = far.shift(yaw).unwrap();
        assert!(
            shift[0].abs() < 1e-9 && (shift[1] - 0.5).abs() < 1e-9,
            "{shift:?}"
        );
    }

    #[test]
    fn a_half_turn_keeps_the_last_direction() {
        let almost = PI - 0.1;
        assert_eq!(with_hysteresis(-almost, 1.0), -almost + 2.0 * PI);
        assert_eq!(with_hysteresis(almost, -1.0), almost - 2.0 * PI);
        assert_eq!(with_hysteresis(almost, 1.0), almost);
        assert_eq!(
            with_hysteresis(-0.5, 1.0),
            -0.5,
            "outside the band: the fit's own way"
        );
        assert_eq!(with_hysteresis(-almost, 0.0), -almost);
    }

    #[test]
    fn floor_axes_turn_positively_about_up() {
        for up in [DVec3::Y, DVec3::Z] {
            let (x, y) = floor_axes(up);
            let turned = DQuat::from_axis_angle(up, PI / 2.0) * x;
            assert!((turned - y).length() < 1e-12);
            assert!(x.dot(up).abs() < 1e-12 && y.dot(up).abs() < 1e-12);
        }
    }
}
