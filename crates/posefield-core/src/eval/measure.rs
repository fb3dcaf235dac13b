//! The protocol's figures of one tracked clip, frame by frame: errors against the clip, the
//! motion's smoothness and the clip's own, and full-body figures (root, feet, floor).

use glam::DVec3;

use super::body::{BodyFigures, TrackedJoint};
use super::track::{motion_at, root_turn_deg};
use super::{ClipTrack, PLANTED_HEIGHT_CM, PLANTED_SPEED_CM_S, POP_DEG_PER_S, ROOT_FLIP_DEG};
use crate::math::angle_between;
use crate::motion::Motion;
use crate::pose::{world_from_joints, Transform};
use crate::roles::{Role, Side};
use crate::solver::Solver;

/// Which joints each figure looks at, as body joints (of the solver) and rig joints (of the
/// clip).
struct Joints {
    /// (body joint, rig joint) of the protocol's body joints, and of the upper body.
    body: Vec<(usize, usize)>,
    upper: Vec<(usize, usize)>,
    /// The body joints below the root whose rotation speed counts.
    speed: Vec<(usize, usize)>,
    /// The rig's effector joints.
    effectors: Vec<usize>,
    /// Per foot (left, right): (body joint, rig joint).
    feet: Vec<Option<(usize, usize)>>,
    /// The 22 body joints the trackers' papers measure (body joint, rig joint), and what each
    /// counts for.
    tracked: Vec<(usize, usize)>,
    tracked_kinds: Vec<TrackedJoint>,
}

impl Joints {
    fn of(solver: &Solver, motion: &Motion) -> Joints {
        let body = solver.character().body().full_joints();
        let of_rig = |j: usize| body.iter().position(|&k| k == j);
        let roles = motion.skeleton().roles();
        let pair = |joints: Vec<usize>| -> Vec<(usize, usize)> {
            joints
                .into_iter()
                .filter_map(|j| of_rig(j).map(|b| (b, j)))
                .collect()
        };
        let body_joints = pair(roles.body_joints());
        let hands = [Side::Left, Side::Right].map(|s| roles.get(Role::Hand(s)));
        let tracked: Vec<(usize, usize, TrackedJoint)> = roles
            .tracked_body()
            .into_iter()
            .filter_map(|(j, upper)| {
                let hand = hands.contains(&Some(j));
                of_rig(j).map(|b| (b, j, TrackedJoint { upper, hand }))
            })
            .collect();
        let speed = body_joints
            .iter()
            .copied()
            .filter(|&(_, j)| j != roles.root)
            .collect();
        Joints {
            upper: pair(roles.upper_body_joints()),
            body: body_joints,
            speed,
            effectors: solver.effector_joints(),
            feet: [Side::Left, Side::Right]
                .iter()
                .map(|&s| {
                    roles
                        .get(Role::Foot(s))
                        .and_then(|j| of_rig(j).map(|b| (b, j)))
                })
                .collect(),
            tracked: tracked.iter().map(|&(b, j, _)| (b, j)).collect(),
            tracked_kinds: tracked.iter().map(|t| t.2).collect(),
        }
    }
}

/// Fills every per-frame figure of `track` (whose rotations and roots the solve recorded).
pub(super) fn measure(
    track: &mut ClipTrack,
    solver: &Solver,
    motion: &Motion,
    world: &[Transform],
    floor: f64,
) {
    let joints = Joints::of(solver, motion);
    let skeleton = motion.skeleton();
    let n = skeleton.len();
    let body = solver.skeleton();
    let b = body.len();
    let root = skeleton.roles().root;
    let up = skeleton.up().vector();
    let cm = skeleton.cm_per_unit();
    let full_body = solver.rig().settings().full_body;
    let mut translations = body.offsets().to_vec();
    translations[0] = DVec3::ZERO;
    let mut solved = vec![Transform::IDENTITY; b];
    let lowest = super::clip_floor(motion);
    let mut previous_feet: Vec<Option<DVec3>> = vec![None; joints.feet.len()];
    let mut tracked = (Vec::new(), Vec::new());
    for f in 0..motion.num_frames() {
        world_from_joints(
            body.parents(),
            track.solved.pose(f),
            &translations,
            &mut solved,
        );
        let truth = &world[f * n..(f + 1) * n];
        let ours_root = track.solved.roots[f];
        errors(track, &joints, &solved, truth, ours_root, root, cm);
        for &(b, r) in &joints.tracked {
            tracked.0.push(ours_root.point(solved[b].translation));
            tracked.1.push(truth[r].translation);
        }
        track
            .root_error_cm
            .push((ours_root.translation - truth[root].translation).length() * cm);
        let (ours_heading, true_heading) = (
            solver.character().heading(ours_root.rotation),
            solver.character().heading(truth[root].rotation),
        );
        track
            .heading_error_deg
            .push(angle_between(ours_heading, true_heading).to_degrees());
        let below = solved
            .iter()
            .map(|t| (floor - ours_root.point(t.translation).dot(up)) * cm)
            .fold(0.0, f64::max);
        track.below_floor_cm.push(below);
        smoothness(track, &joints, motion, world, f, full_body);
        for (k, foot) in joints.feet.iter().enumerate() {
            let skate = foot.and_then(|(bf, rf)| {
                let ours = ours_root.point(solved[bf].translation);
                let planted =
                    f > 0 && planted(world, n, f, rf, up, lowest, motion.frame_time(), cm);
                let slide = previous_feet[k].filter(|_| planted).map(|before| {
                    let d = ours - before;
                    (d - up * d.dot(up)).length() * cm
                });
                previous_feet[k] = Some(ours);
                slide
            });
            track.solved.foot_skate_cm.push(skate.unwrap_or(f64::NAN));
        }
    }
    let fps = 1.0 / motion.frame_time();
    track.body = BodyFigures::of(&tracked.0, &tracked.1, &joints.tracked_kinds, fps, cm);
    limits(track, solver, motion);
}

/// The match's heading against the true root's at every frame (see
/// [`ClipTrack::match_heading_deg`]).
pub(super) fn match_headings(
    track: &mut ClipTrack,
    solver: &Solver,
    motion: &Motion,
    world: &[Transform],
) {
    let skeleton = motion.skeleton();
    let (n, root, up) = (
        skeleton.len(),
        skeleton.roles().root,
        skeleton.up().vector(),
    );
    let character = solver.character();
    track.match_heading_deg = (track.solved.matched.iter().enumerate())
        .map(|(f, view)| {
            let Some(view) = view else { return f64::NAN };
            let truth = character.heading(world[f * n + root].rotation);
            // The shorter way round: the turn's quaternion with w >= 0.
            let turn = (truth.conjugate() * view.heading).normalize();
            let turn = if turn.w < 0.0 { -turn } else { turn };
            let about_up = DVec3::new(turn.x, turn.y, turn.z).dot(up);
            (2.0 * about_up.atan2(turn.w)).to_degrees()
        })
        .collect();
}

/// How far each frame's solved body and the clip's own pose lie outside the learned limits.
fn limits(track: &mut ClipTrack, solver: &Solver, motion: &Motion) {
    let character = solver.character();
    let limits = &solver.field().limits;
    for f in 0..motion.num_frames() {
        let ours = limits.excess(track.solved.pose(f));
        let canonical = character.canonical(motion.frame_rotations(f));
        let theirs = limits.excess_of_canonical(&canonical);
        let excess = [ours, theirs].map(f64::to_degrees);
        track.solved.figures.limit_excess_deg.push(excess[0]);
        track.reference.limit_excess_deg.push(excess[1]);
    }
}

/// Effector errors and MPJPE of frame `truth` (world transforms of the clip's joints).
fn errors(
    track: &mut ClipTrack,
    joints: &Joints,
    solved: &[Transform],
    truth: &[Transform],
    ours_root: Transform,
    root: usize,
    cm: f64,
) {
    let of_rig = |j: usize| joints.body.iter().find(|&&(_, r)| r == j).map(|&(b, _)| b);
    for &e in &joints.effectors {
        let ours = of_rig(e).map_or(DVec3::ZERO, |b| ours_root.point(solved[b].translation));
        track
            .solved
            .effector_error_cm
            .push((ours - truth[e].translation).length() * cm);
    }
    let true_from_world = truth[root].inverse();
    let err = |&(b, r): &(usize, usize)| {
        (solved[b].translation - true_from_world.point(truth[r].translation)).length() * cm
    };
    let mean = |set: &[(usize, usize)]| set.iter().map(err).sum::<f64>() / set.len().max(1) as f64;
    track.mpjpe_cm.push(mean(&joints.body));
    track.mpjpe_upper_cm.push(mean(&joints.upper));
}

/// Rotation speed, pops, acceleration and root flips at frame `f`, ours and the clip's.
fn smoothness(
    track: &mut ClipTrack,
    joints: &Joints,
    motion: &Motion,
    world: &[Transform],
    f: usize,
    full_body: bool,
) {
    let n = motion.skeleton().len();
    let root = motion.skeleton().roles().root;
    let pop = POP_DEG_PER_S * motion.frame_time();
    let (solved, roots) = (&track.solved, &track.solved.roots);
    let ours = |g: usize| solved.pose(g);
    let theirs = |g: usize| motion.frame_rotations(g);
    let body = |pick: fn(&(usize, usize)) -> usize| joints.speed.iter().map(pick);
    let upper = |pick: fn(&(usize, usize)) -> usize| joints.upper.iter().map(pick);
    let (mut speed, accel) = motion_at(ours, f, body(|j| j.0), upper(|j| j.0));
    let (mut reference, reference_accel) = motion_at(theirs, f, body(|j| j.1), upper(|j| j.1));
    let our_turn = root_turn_deg(|g| roots[g].rotation, f);
    let true_turn = root_turn_deg(|g| world[g * n + root].rotation, f);
    if full_body && f > 0 {
        speed = f64::max(speed, our_turn);
        reference = f64::max(reference, true_turn);
    }
    let flip = our_turn > ROOT_FLIP_DEG && true_turn <= ROOT_FLIP_DEG;
    track.solved.root_flips.push(flip);
    track.solved.figures.push_motion(speed, accel, pop);
    track.reference.push_motion(reference, reference_accel, pop);
}

/// Whether the clip's foot `j` is planted at frame `f`: slow along the floor, near it.
#[allow(clippy::too_many_arguments)]
fn planted(
    world: &[Transform],
    n: usize,
    f: usize,
    j: usize,
    up: DVec3,
    lowest: f64,
    frame_time: f64,
    cm: f64,
) -> bool {
    let now = world[f * n + j].translation;
    let before = world[(f - 1) * n + j].translation;
    let d = now - before;
    (d - up * d.dot(up)).length() * cm <= PLANTED_SPEED_CM_S * frame_time
        && (now.dot(up) - lowest) * cm <= PLANTED_HEIGHT_CM
}
