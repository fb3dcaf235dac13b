//! The settle stage, a step's first: the root input applied to the character (a given root, a
//! ground frame), and the targets remembered (the history whose recent paths the importance
//! compares). A free root's anchor is then carried by the head (`free_root::carry_anchor`).

use glam::DVec3;

use super::rig::Rig;
use super::root::RootInput;
use super::settings::{Method, StepSettings};
use super::speed::TargetMotion;
use super::state::State;
use crate::pose::Transform;

/// What of the root a step solves, once its input is applied.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Placed {
    /// Full body: the root's height and tilt...
    pub(super) solve_root: bool,
    /// ... and the anchor (heading and ground point) too.
    pub(super) free_anchor: bool,
}

/// Applies the step's root input (checked and normalised already) to `state`.
pub(super) fn place_root(
    rig: &Rig,
    settings: &StepSettings,
    state: &mut State,
    root: RootInput,
) -> Placed {
    let full_body = rig.settings.full_body;
    let free_anchor = matches!(root, RootInput::Keep) && settings.free_root && full_body;
    let solve_root = match root {
        RootInput::Keep => full_body,
        RootInput::Given(world_from_root) => {
            state.anchor = world_from_root;
            state.root_in_anchor = Transform::IDENTITY;
            false
        }
        RootInput::Ground(ground) => {
            if full_body {
                state.track_ground(ground.translation, rig.settings.frame_time_s);
                state.anchor = ground;
                true
            } else {
                state.anchor = ground.mul(&rig.standing);
                state.root_in_anchor = Transform::IDENTITY;
                false
            }
        }
    };
    Placed {
        solve_root,
        free_anchor,
    }
}

/// Keeps the world targets in the character's history and, for apf, their recent paths seen
/// from the current root into `history`.
pub(super) fn remember(
    rig: &Rig,
    settings: &StepSettings,
    state: &mut State,
    targets: &[DVec3],
    history: &mut Vec<DVec3>,
) {
    let keep = rig.lags.iter().copied().max().unwrap_or(0) + 1;
    let n = targets.len().max(1);
    let past = &mut state.past_targets;
    if past.is_empty() {
        past.reserve_exact(keep * n);
    }
    while past.len() >= keep * n {
        past.drain(..n);
    }
    past.extend(targets);
    history.clear();
    if !matches!(settings.method, Method::Apf) {
        // Only apf's importance reads the paths (the targets themselves are kept for all).
        return;
    }
    let root_from_world = state.world_from_root().inverse();
    let past = &state.past_targets;
    let newest = (past.len() / n).saturating_sub(1);
    for e in 0..targets.len() {
        for &lag in &rig.lags {
            let p = past[newest.saturating_sub(lag) * n + e];
            history.push(root_from_world.point(p));
        }
    }
}

/// How the targets moved since the last step (cm; nothing before there was one). Where the
/// root is the match's (`root_matched`), its clip's own rise and fall carry the body: the
/// targets' rise is not counted (the root keeps a body's speed between clips).
pub(super) fn target_motion(rig: &Rig, state: &State, root_matched: bool) -> TargetMotion {
    let n = rig.effectors.joints.len().max(1);
    let past = &state.past_targets;
    if past.len() < 2 * n {
        return TargetMotion::default();
    }
    let newest = past.len() - n;
    let up = rig.up();
    let mut moved = TargetMotion::default();
    for e in 0..n {
        let d = past[newest + e] - past[newest - n + e];
        moved.fastest_cm = moved.fastest_cm.max(d.length() * rig.cm());
        moved.rise_cm = moved.rise_cm.max(d.dot(up).abs() * rig.cm());
    }
    if root_matched {
        moved.rise_cm = 0.0;
    }
    moved
}
