//! The learned joint limits in a step ([`crate::limits`]), as a projector the IK is given: after
//! a solve the body is projected into its limits; where that moved an effector off its target,
//! the IK goes on from there under the limits, and the step's last projection leaves every
//! joint within them whatever the targets ask.

use glam::DQuat;

use super::feet::Leg;
use super::ik::IkReport;
use super::rig::Rig;
use super::settings::StepSettings;
use super::state::State;
use crate::limits::BodyLimits;

/// The limits a step holds the body within (none when they are off).
#[derive(Clone, Copy)]
pub(super) struct Projector<'a> {
    limits: Option<&'a BodyLimits>,
    /// The free feet's legs: placed by their own IK on their footings (see `project`).
    legs: &'a [Leg],
    /// [`YIELD_CM`] in rig units.
    yield_above: f64,
}

impl<'a> Projector<'a> {
    /// The limits of `rig` under `settings` (see [`Rig::limits_on`]).
    pub(super) fn of(rig: &'a Rig, settings: &StepSettings) -> Projector<'a> {
        Projector {
            limits: rig.limits_on(settings).then_some(&rig.field.limits),
            legs: &rig.legs,
            yield_above: YIELD_CM / rig.cm(),
        }
    }

    /// Whether the limits hold.
    pub(super) fn on(&self) -> bool {
        self.limits.is_some()
    }

    /// Moves every body joint into its learned limits (but the legs of free feet); true when one
    /// moved.
    pub(super) fn project(&self, rotations: &mut [DQuat]) -> bool {
        self.project_moved(rotations, None)
    }

    /// [`Projector::project`] of the joints `moved` names (every joint for `None`).
    fn project_moved(&self, rotations: &mut [DQuat], moved: Option<Moved>) -> bool {
        let Some(limits) = self.limits else {
            return false;
        };
        // A free foot's leg is placed by its own IK on the footing, the sole on the floor: the
        // contact and the floor win over the limits there (projecting the hip or knee would slide
        // the planted foot, the ankle or toe tip it into the floor).
        let legs = self.legs;
        let placed = |j: usize| j == 0 || legs.iter().any(|leg| leg.holds(j));
        match moved {
            Some(m) => {
                let joints = m.joints.iter().chain(m.turning).copied();
                limits.project_joints(rotations, joints, placed)
            }
            None => limits.project(rotations, |j| !placed(j)),
        }
    }

    /// Moves `joints` (and no other) into their learned limits; true when one moved. For a
    /// stage that turns only those (the look-at's neck and head).
    pub(super) fn project_joints(&self, joints: &[usize], rotations: &mut [DQuat]) -> bool {
        let Some(limits) = self.limits else {
            return false;
        };
        limits.project(rotations, |j| joints.contains(&j))
    }

    /// `solve` (`iterations` at most), then the limits: where the IK's result lies outside
    /// them, it is projected onto them and the IK goes on one iteration at a time, each projected
    /// again (a projected descent that slides along the limits), `iterations` more at most.
    /// Where that still leaves an effector farther than [`YIELD_CM`] (or [`YIELD_ANGLE`]) from
    /// its goal and the IK, going on from there without the limits, meets it, the limits yield
    /// (a person the library never saw reaches where its actors did not; the excursion is the
    /// least the IK needs); beyond a chain's reach, or where the free IK misses too, they hold,
    /// and the body stretches as it would.
    /// `solve(state, n)` runs `n` iterations on the character's pose, moving the joints of
    /// `moved` (the only ones projected but on the first round when others moved too); `kept`
    /// holds the pose while the free IK tries.
    pub(super) fn solve(
        &self,
        state: &mut State,
        (iterations, moved): (usize, Moved),
        kept: &mut Vec<DQuat>,
        mut solve: impl FnMut(&mut State, usize) -> IkReport,
    ) -> IkReport {
        let mut report = solve(state, iterations);
        if !self.on() {
            return report;
        }
        let mut rounds = 0;
        let first = (!moved.others && !state.yielded).then_some(moved);
        state.yielded = false;
        while self.project_moved(
            &mut state.rotations,
            if rounds == 0 { first } else { Some(moved) },
        ) {
            // Out of rounds, the last projection stands: where it left the effector is measured.
            let n = usize::from(rounds < iterations);
            report = report.then(solve(state, n));
            rounds += 1;
            if n == 0 {
                break;
            }
        }
        let missed = report.residual > self.yield_above || report.angle > YIELD_ANGLE;
        if !missed || report.beyond_reach {
            return report;
        }
        kept.clone_from(&state.rotations);
        let kept_root = state.root_in_anchor;
        let free = solve(state, iterations);
        // Only to meet it: a goal the free IK misses too (a target inside the body, an
        // orientation no arm turns to) is no reach a body makes.
        let met = free.residual <= self.yield_above && free.angle <= YIELD_ANGLE;
        if met {
            state.yielded = true;
            return report.then(free);
        }
        state.rotations.clone_from(kept);
        state.root_in_anchor = kept_root;
        report
    }
}

/// The joints a solve moves (its own, and the effectors that turn for their orientation goals),
/// and whether any other may have moved since the body was last within its limits (the field's
/// pull, a reset): then the first projection checks every joint; the later ones check only
/// those (a slot's rotation relative to its parent reads no other joint's).
#[derive(Clone, Copy)]
pub(super) struct Moved<'a> {
    pub(super) joints: &'a [usize],
    pub(super) turning: &'a [usize],
    pub(super) others: bool,
}

/// The limits yield where they hold an effector farther than this from its target, cm...
pub(super) const YIELD_CM: f64 = 0.5;
/// ... or turned farther than this from its orientation goal, radians (2°).
pub(super) const YIELD_ANGLE: f64 = 2.0 * std::f64::consts::PI / 180.0;
