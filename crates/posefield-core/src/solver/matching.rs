//! The match stage of a three-point body (a free root, full body, the head and both hands its
//! effectors, a database with a motion index): the body below the trackers is taken from the
//! library's clips. Each step the trackers' recent path is read into the index's features
//! (`tracking`), every few steps the index is searched for the library frame whose path and
//! predicted body fit them best, and the match plays its clip on from there: the root's place
//! and tilt below the head, its heading, and the legs, with the clip's own gait phase and
//! stride. A new match takes over only when it is clearly better, and its difference from the
//! old one dies away (inertialization: no pop). The IK then meets the trackers from that body.
//!
//! The clip's frame is kept in line with the head: the play's alignment (a turn about up and a
//! shift along the floor from the clip's tracker space into the user's) is pulled toward the one
//! that puts the clip's head where the user's is.

use glam::{DQuat, DVec3};

use super::feet::Footing;
use super::match_rig::Matcher;
use super::match_state::{Align, Body, MatchState, MatchView, Offsets};
use super::rig::Rig;
use super::state::State;
use crate::character::heading::reference_forward;
use crate::pose::Transform;
use crate::tracking::{
    body_at, body_yaw, head_at, wrapped, yaw_of, yaw_rotation, Calibration, Entry, Features,
    TrackerHistory, Trackers, LEFT_FOOT, LEG_SLOTS, RIGHT_FOOT,
};

/// Whether the match places the root (its place, height and heading below the head); else the
/// free root's own stages do, and the match gives the legs only (leave-one-subject-out on the
/// shared CMU takes that lost: lower body 42.1 / 25.4 / 37.7 cm against 41.1 / 23.2 / 32.0).
pub(super) const ROOT_FROM_MATCH: bool = true;

/// The index is searched every this many seconds (and whenever a clip ends).
const SEARCH_EVERY_S: f64 = 0.1;
/// A new match must cost less than this share of the playing one's.
const SWITCH_BELOW: f32 = 0.85;
/// Half-life of a switch's difference dying away, seconds.
const BLEND_HALF_LIFE_S: f64 = 0.1;
/// Time constant of the play's alignment's pull toward the head's, seconds.
const ALIGN_TIME_S: f64 = 0.25;

/// The trackers of this step, world space, at effector places `places` (head, right hand, left
/// hand): the head's rotation its goal, else its joint's now.
pub(super) fn trackers_now(
    rig: &Rig,
    places: [usize; 3],
    state: &State,
    targets: &[DVec3],
    goals: &[Option<(DQuat, f64)>],
) -> (Transform, [Transform; 2]) {
    let rotation = |k: usize| match goals.get(k).copied().flatten() {
        Some((q, _)) => q,
        None => {
            let j = rig.effectors.joints[k];
            state.transform_of(rig, state.world_from_root(), j).rotation
        }
    };
    let at = |k: usize| Transform::new(rotation(k), targets[k]);
    let [h, r, l] = places;
    (at(h), [at(r), at(l)])
}

/// The match stage (see the module's doc): places the root (anchor and root in it) from the
/// match and leaves the legs for [`set_legs`]. False where nothing matched (an empty index): the
/// step goes on as without one.
// A stage: kept out of line so that a profile tells the stages apart (one call a step).
#[inline(never)]
pub(super) fn place(
    rig: &Rig,
    m: &Matcher,
    state: &mut State,
    targets: &[DVec3],
    goals: &[Option<(DQuat, f64)>],
) -> bool {
    let dt = rig.settings.frame_time_s;
    let (head, hands) = trackers_now(rig, m.trackers, state, targets, goals);
    let mut ms = std::mem::take(&mut state.matching);
    let calibration = *ms.calibration.get_or_insert_with(|| {
        let heading = Calibration::heading(&rig.character, state.world_from_root().rotation);
        Calibration::of(m.space.rotation(head.rotation), heading)
    });
    let trackers = m.space.trackers(head, hands, &calibration);
    if ms.history.is_empty() {
        let header = &m.index.index().header;
        let window = (header.layout.window_s() * header.rate_hz).ceil() as usize + 4;
        // A reset history keeps its buffers: a step allocates nothing once grown.
        if ms.history.capacity() != window {
            ms.history = TrackerHistory::new(window);
        }
        ms.now_s = 0.0;
    } else {
        ms.now_s += dt;
    }
    let rate = m.index.index().header.rate_hz;
    // The history keeps index-rate samples, as the build's features read them.
    if ms
        .history
        .newest_time()
        .is_none_or(|t| ms.now_s - t >= 1.0 / rate - 1e-9)
    {
        ms.history.push(ms.now_s, trackers);
    }
    let frame = Features::at(&trackers, ms.yaw);
    ms.yaw = frame.yaw;
    advance(m, &mut ms, dt * rate);
    ms.since_search_s += dt;
    if ms.playing.is_none() || ms.since_search_s >= SEARCH_EVERY_S - 1e-9 {
        ms.since_search_s = 0.0;
        search(m, &mut ms, &frame);
    }
    let learned = state.heading.body_yaw.filter(|_| rig.heading.is_some());
    let body = play(m, &mut ms, &trackers, (&frame, learned), dt);
    if let (Some(body), true) = (&body, ROOT_FROM_MATCH) {
        put_root(rig, m, state, body);
    }
    if !ROOT_FROM_MATCH {
        ms.hang = 0.0;
    }
    ms.legs = body.map(|b| b.legs);
    state.matching = ms;
    body.is_some()
}

/// Plays on: the index frame advances by `frames`; past its clip's end, the play stops.
fn advance(m: &Matcher, ms: &mut MatchState, frames: f64) {
    if let Some((entry, at)) = ms.playing {
        let at = at + frames;
        let last = m.index.clip(entry).len().saturating_sub(1) as f64;
        ms.playing = (at <= last).then_some((entry, at));
    }
}

/// Searches the index for the trackers' path now; takes the match where it is clearly better
/// than the one playing.
fn search(m: &Matcher, ms: &mut MatchState, frame: &Features) {
    let header = &m.index.index().header;
    ms.raw.resize(header.layout.width(), 0.0);
    ms.query.resize(m.index.width(), 0.0);
    frame.write(&header.layout, &ms.history, ms.now_s, &mut ms.raw);
    m.index.query(&ms.raw, &mut ms.query);
    let Some((best, cost)) = m.index.nearest(&ms.query, &mut ms.offered) else {
        return;
    };
    let keep = ms.playing.map(|(entry, at)| {
        let here = Entry {
            frame: at.round() as u32,
            ..entry
        };
        (entry, m.index.cost(here, &ms.query))
    });
    let switch = match keep {
        None => true,
        Some((entry, now)) => {
            let near = entry.clip == best.clip
                && (ms.playing.map_or(0.0, |p| p.1) - best.frame as f64).abs() < 3.0;
            !near && cost < now * SWITCH_BELOW
        }
    };
    if switch {
        ms.playing = Some((best, best.frame as f64));
        ms.align = Align::default();
        ms.since_search_s = 0.0;
        ms.align_fresh();
    }
}

/// The body the play gives this step (with what is left of a switch's difference), its
/// alignment pulled toward the head's (the clip's head yaw onto the user's) or, given the
/// learned heading (`learned`, tracker space), toward the one turning the clip's body to it.
fn play(
    m: &Matcher,
    ms: &mut MatchState,
    trackers: &Trackers,
    (frame, learned): (&Features, Option<f64>),
    dt: f64,
) -> Option<Body> {
    let (entry, at) = ms.playing?;
    let clip = m.index.clip(entry);
    let (root, body_frame, legs) = body_at(clip, at);
    let f = (at.round() as usize).min(clip.len().saturating_sub(1));
    // The head between index frames as the root is (the nearest frame's would shake the body
    // at the index's rate under a faster headset).
    let (clip_head, clip_turn) = head_at(clip, at);
    let clip_yaw = yaw_of(clip_turn).unwrap_or(m.index.yaw(Entry {
        frame: f as u32,
        ..entry
    }));
    let fresh = ms.align.yaw.is_nan();
    let target = match learned {
        Some(y) => wrapped(y - body_yaw(body_frame).unwrap_or(clip_yaw)),
        None => wrapped(frame.yaw - clip_yaw),
    };
    // The turn is smoothed, the shift follows: the clip's head stays over the user's, the body
    // keeping its place below it whatever the turn.
    let yaw = match fresh {
        true => target,
        false => ms.align.yaw + wrapped(target - ms.align.yaw) * (1.0 - (-dt / ALIGN_TIME_S).exp()),
    };
    ms.align = Align::through(clip_head, trackers.head.0, yaw);
    let mut placed = ms.align.point(root);
    // The root hangs from the head: the user's head height, the clip's drop below it (the feet
    // stay on the floor: see `match_feet`).
    ms.hang = trackers.head.0.y - clip_head.y;
    placed.y = root.y + ms.hang;
    ms.contact = clip.contacts.get(f).copied().unwrap_or(0);
    let body = Body {
        root: placed,
        frame: (yaw_rotation(ms.align.yaw) * body_frame).normalize(),
        legs,
    };
    if fresh {
        if let Some(last) = ms.last {
            ms.offsets = Offsets {
                root: last.root + ms.offsets.root - body.root,
                frame: (ms.offsets.frame * last.frame * body.frame.conjugate()).normalize(),
                legs: std::array::from_fn(|k| {
                    (ms.offsets.legs[k] * last.legs[k] * body.legs[k].conjugate()).normalize()
                }),
            };
        }
    }
    let decay = (-dt * std::f64::consts::LN_2 / BLEND_HALF_LIFE_S).exp();
    let o = &mut ms.offsets;
    o.root *= decay;
    o.frame = DQuat::IDENTITY.slerp(o.frame, decay).normalize();
    for q in &mut o.legs {
        *q = DQuat::IDENTITY.slerp(*q, decay).normalize();
    }
    ms.last = Some(body);
    Some(Body {
        root: body.root + o.root,
        frame: (o.frame * body.frame).normalize(),
        legs: std::array::from_fn(|k| (o.legs[k] * body.legs[k]).normalize()),
    })
}

/// The state's anchor and root in it from the body's root (tracker space).
fn put_root(rig: &Rig, m: &Matcher, state: &mut State, body: &Body) {
    let rotation = (m.space.world_rotation(body.frame) * rig.character.frame()).normalize();
    let world_from_root = Transform::new(rotation, m.space.world_point(body.root));
    state.anchor = rig.ground_under(world_from_root);
    state.root_in_anchor = state.anchor.inverse().mul(&world_from_root);
}

/// Sets the leg joints' rotations to the match's leg slots (after the attraction, which pulls
/// the upper body only then).
// A stage: kept out of line so that a profile tells the stages apart (one call a step).
#[inline(never)]
pub(super) fn set_legs(rig: &Rig, m: &Matcher, state: &mut State, frames: &mut [Transform]) {
    let Some(legs) = state.matching.legs else {
        return;
    };
    let skeleton = rig.skeleton();
    let character = &rig.character;
    let from_character = character.frame().conjugate();
    let mut model = std::mem::take(&mut state.matching.model);
    model.clear();
    model.resize(skeleton.len(), DQuat::IDENTITY);
    let mut in_leg = std::mem::take(&mut state.matching.in_leg);
    in_leg.clear();
    in_leg.resize(skeleton.len(), false);
    for j in 1..skeleton.len() {
        let parent = skeleton.parent(j).map_or(DQuat::IDENTITY, |p| model[p]);
        let slot = m.legs.iter().position(|&s| s == Some(j));
        in_leg[j] = slot.is_some() || skeleton.parent(j).is_some_and(|p| in_leg[p]);
        match slot {
            Some(k) => {
                let rest = character.rest_orientation(LEG_SLOTS[k]);
                let wanted =
                    (from_character * legs[k] * rest.conjugate() * character.frame()).normalize();
                state.rotations[j] = (parent.conjugate() * wanted).normalize();
                model[j] = wanted;
            }
            None => {
                // A leg's other joints (twist bones, toes) as the neutral pose has them: the
                // field's blend of other bodies' would flicker there.
                if in_leg[j] {
                    state.rotations[j] = rig.neutral[j];
                }
                model[j] = (parent * state.rotations[j]).normalize();
            }
        }
    }
    state.matching.in_leg = in_leg;
    state.matching.model = model;
    // Where the clip puts the feet, before the reach moves the root.
    state.forward(rig, state.root_in_anchor, frames);
    let ms = &mut state.matching;
    let lift = m.space.world_point(DVec3::Y * ms.hang) - m.space.world_point(DVec3::ZERO);
    let step = (lift, ms.contact, rig.settings.frame_time_s);
    let joints = [m.foot_joints(0), m.foot_joints(1)];
    let units = m.space_units_per_cm();
    ms.feet.take(joints, units, &state.anchor, frames, step);
}

/// The footings of the rig's legs (anchor space, in the rig's leg order) where the match puts
/// them; false (and `out` untouched) where the state has no match this step.
pub(super) fn footings(rig: &Rig, state: &State, out: &mut Vec<Footing>) -> bool {
    let (Some(m), Some(_)) = (&rig.matcher, state.matching.legs) else {
        return false;
    };
    let anchor_from_world = state.anchor.inverse();
    let turn = anchor_from_world.rotation;
    let footing_of = |foot: usize| {
        let side = (0..2).find(|&s| m.foot_joints(s).0 == Some(foot))?;
        state.matching.feet.footing(side)
    };
    if rig
        .legs
        .iter()
        .any(|leg| footing_of(leg.chain.effector).is_none())
    {
        return false;
    }
    out.clear();
    out.extend(
        rig.legs
            .iter()
            .filter_map(|leg| footing_of(leg.chain.effector))
            .map(|world| Footing {
                position: anchor_from_world.point(world.position),
                foot: (turn * world.foot).normalize(),
                toe: (turn * world.toe).normalize(),
            }),
    );
    true
}

impl State {
    /// What the match stage played at the last step; None where the rig has no match stage
    /// (`motion_matching` off, no motion index, not a three-point body), the step did not
    /// match (no free root, an empty index) or no step was taken since a reset.
    pub fn matched(&self, rig: &Rig) -> Option<MatchView> {
        let m = rig.matcher.as_ref()?;
        let ms = &self.matching;
        ms.legs?;
        let ((entry, at), last) = (ms.playing?, ms.last?);
        let clip = m.index.clip(entry);
        let frame = (ms.offsets.frame * last.frame).normalize();
        let world_from_root = (m.space.world_rotation(frame) * rig.character.frame()).normalize();
        let heading = rig.character.heading(world_from_root);
        let up = rig.character.skeleton().up().vector();
        Some(MatchView {
            clip: entry.clip,
            source: clip.clip,
            frame: at,
            time_s: at / m.index.index().header.rate_hz,
            planted: [LEFT_FOOT, RIGHT_FOOT].map(|bit| ms.contact & bit != 0),
            heading,
            forward: (heading * reference_forward(up)).normalize(),
        })
    }
}
