//! Damped least squares for several effectors at once, optionally moving the root.
//!
//! Every task is an effector position, optionally with its orientation; every IK joint a ball joint (a root-space angular velocity
//! `ω` moves an effector below it by `ω × r`). The stacked Jacobian is never formed: with
//! `r_tk` from joint `k` to effector `t`, block `(t, s)` of `J W Jᵀ` is
//! `Σ_k w_k ((r_tk · r_sk) I − r_sk r_tkᵀ)`, the solve is one `3m × 3m` Cholesky for `m`
//! effectors, and joint `k` turns by `ω_k = w_k Σ_t r_tk × y_t`. In full-body mode the root
//! is a joint too (a ball joint for tilt, optionally turning about the up axis, and a slide along
//! up for height), so a hand reaching low makes the hips come down while planted feet hold.
//!
//! An orientation goal adds three rows `s I` (every joint above the effector, and the effector
//! itself, turns it by its own angular velocity; `s` the weighted orientation lever): its blocks
//! with a position row are `-s [r]×` and `s [r]×`, with another orientation row `s s' I`, and the
//! joints' updates gain `s y_o`.

use glam::{DMat3, DQuat, DVec3};

use super::chain::{cross_matrix, TRAVEL_SPENT};
use super::{IkParams, IkReport, OrientationGoal, ORIENTATION_TOLERANCE};
use crate::math;
use crate::pose::Transform;
use crate::skeleton::Skeleton;

/// One effector to move onto a target.
#[derive(Clone, Debug)]
pub struct Task {
    /// The effector joint.
    pub effector: usize,
    /// Importance of meeting this target relative to the others.
    pub weight: f64,
    /// The effector's orientation to meet too, if any (the effector joint must then be one of
    /// the solve's joints to turn the effector on its own).
    pub orientation: Option<OrientationGoal>,
}

impl Task {
    /// A position task.
    pub fn at(effector: usize, weight: f64) -> Task {
        Task {
            effector,
            weight,
            orientation: None,
        }
    }
}

/// Which root motions the IK may use (full-body mode).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RootFreedom {
    /// Weight of sliding the root along the up axis (0: the height is fixed).
    pub height: f64,
    /// Weight of tilting the root (0: the tilt is fixed).
    pub tilt: f64,
    /// Also turn about the up axis (heading): this share of the tilt's step (0: the heading
    /// is fixed).
    pub heading: f64,
}

/// The joints moved for a set of tasks, with their weights.
#[derive(Debug, Default)]
pub struct TaskJoints {
    /// Joints the IK may rotate, parents first.
    pub joints: Vec<usize>,
    /// Weight of each (higher moves more).
    pub weights: Vec<f64>,
}

/// Cloned field by field, so that `clone_from` reuses the buffers (a step sets them each time).
impl Clone for TaskJoints {
    fn clone(&self) -> Self {
        TaskJoints {
            joints: self.joints.clone(),
            weights: self.weights.clone(),
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.joints.clone_from(&source.joints);
        self.weights.clone_from(&source.weights);
    }
}

/// The pose a solve moves: local rotations and translations, and the root's transform in the
/// solve's space (the root's own space when the root is fixed, a heading frame in full-body mode).
pub struct Body<'a> {
    /// The skeleton.
    pub skeleton: &'a Skeleton,
    /// Joints below the root, parents first (the only ones forward kinematics visits).
    pub below_root: &'a [usize],
    /// Local rotations, all joints.
    pub rotations: &'a mut [DQuat],
    /// Local translations, all joints.
    pub translations: &'a [DVec3],
    /// The root in the solve's space.
    pub root: &'a mut Transform,
}

impl Body<'_> {
    /// Transforms of the root and the joints below it, in the solve's space.
    pub fn forward(&self, frames: &mut [Transform]) {
        let root = self.skeleton.roles().root;
        frames[root] = *self.root;
        for &j in self.below_root {
            if let Some(p) = self.skeleton.parent(j) {
                frames[j] = frames[p].mul(&Transform::new(self.rotations[j], self.translations[j]));
            }
        }
    }
}

/// Scratch buffers reused across solves.
#[derive(Default)]
pub struct TaskScratch {
    frames: Vec<Transform>,
    a: Vec<f64>,
    e: Vec<f64>,
    /// The solve's solution of an iteration.
    y: Vec<f64>,
    start: Vec<DQuat>,
    /// Each joint's weight this iteration (0 once its travel is spent).
    weights: Vec<f64>,
    /// Which joints move which task's effector (task-major: `tasks × joints`).
    affects: Vec<bool>,
    /// The orientation goals (task, goal).
    turns: Vec<(usize, OrientationGoal)>,
    /// A ball joint's weighted levers per task (None for the tasks it does not move).
    levers: Vec<Option<DVec3>>,
    /// The solved task forces of an iteration, row-weighted.
    forces: Vec<DVec3>,
}

/// What a stacked solve is asked: the tasks and their targets (the solve's space), the joints
/// that move and how far each may turn over the whole solve (radians), the root's freedom, the
/// up axis and the DLS parameters.
#[derive(Clone, Copy)]
pub struct Problem<'a> {
    /// The effectors to move (with their orientation goals, if any).
    pub tasks: &'a [Task],
    /// One target per task.
    pub targets: &'a [DVec3],
    /// The joints the IK may rotate.
    pub joints: &'a TaskJoints,
    /// `travel[k]` bounds how far joint `k` of `joints` may turn.
    pub travel: &'a [f64],
    /// Which root motions the IK may use.
    pub freedom: RootFreedom,
    /// The up axis (the root's slide, the heading's axis).
    pub up: DVec3,
    /// How the DLS runs.
    pub params: &'a IkParams,
}

/// Solves `problem` on `body`. Each iteration: the effectors' errors, the normal matrix
/// `J W Jᵀ + λ² I`, one Cholesky solve, the joints' and the root's updates.
pub fn solve(body: &mut Body, problem: Problem, scratch: &mut TaskScratch) -> IkReport {
    scratch.prepare(body, problem);
    let TaskScratch {
        frames,
        a,
        e,
        y,
        start,
        weights,
        affects,
        turns,
        levers,
        forces,
    } = scratch;
    let solve = Stacked {
        p: problem,
        affects,
        joints: problem.joints.joints.len(),
        turns,
        lever: problem.params.orientation_lever(),
    };
    let params = problem.params;
    let n = solve.rows();
    a.resize(n * n, 0.0);
    e.resize(n, 0.0);
    let mut report = IkReport::default();
    loop {
        body.forward(frames);
        report.residual = solve.errors(frames, e);
        report.angle = solve.turn_errors(frames, e);
        let met = report.residual <= params.tolerance && report.angle <= ORIENTATION_TOLERANCE;
        if met || report.iterations >= params.max_iterations {
            return report;
        }
        report.iterations += 1;
        solve.free_weights(body, start, weights);
        let root = body.skeleton.roles().root;
        solve.normal_matrix(frames, root, weights, levers, a);
        y.clone_from(e);
        if !cholesky_solve(a, n, y) {
            return report;
        }
        solve.update(body, frames, (start, weights), y, forces);
    }
}

impl TaskScratch {
    /// The buffers for `problem` on `body`: the frames, the joints' rotations at the start,
    /// which joints move which task, the orientation goals.
    fn prepare(&mut self, body: &Body, problem: Problem) {
        let (tasks, joints) = (problem.tasks, &problem.joints.joints);
        self.frames.resize(body.skeleton.len(), Transform::IDENTITY);
        self.start.clear();
        self.start.extend(joints.iter().map(|&j| body.rotations[j]));
        self.affects.clear();
        for t in tasks {
            let moves = |&j: &usize| body.skeleton.is_ancestor(j, t.effector);
            self.affects.extend(joints.iter().map(moves));
        }
        self.turns.clear();
        let goals = tasks.iter().enumerate();
        self.turns
            .extend(goals.filter_map(|(t, task)| task.orientation.map(|o| (t, o))));
    }
}

/// One stacked solve: its problem and what is derived from it once.
struct Stacked<'a> {
    p: Problem<'a>,
    /// Which joints move which task (task-major: `tasks × joints`).
    affects: &'a [bool],
    /// How many joints.
    joints: usize,
    /// The orientation goals (task, goal): their rows follow the positions', in this order.
    turns: &'a [(usize, OrientationGoal)],
    /// The orientation lever (see [`IkParams::orientation_lever`]).
    lever: f64,
}

impl Stacked<'_> {
    /// Rows of the stacked system: three per task's position, then three per orientation goal.
    fn rows(&self) -> usize {
        3 * (self.p.tasks.len() + self.turns.len())
    }

    /// Each task's error, clamped to the largest correction and task-weighted, into `e`; returns
    /// the largest unclamped error.
    fn errors(&self, frames: &[Transform], e: &mut [f64]) -> f64 {
        let mut residual: f64 = 0.0;
        for (t, task) in self.p.tasks.iter().enumerate() {
            let error = self.p.targets[t] - frames[task.effector].translation;
            residual = residual.max(error.length());
            let step = math::clamp_length(error, self.p.params.max_error_step) * task.weight.sqrt();
            e[3 * t..3 * t + 3].copy_from_slice(&step.to_array());
        }
        residual
    }

    /// Each orientation goal's error, clamped to the largest turn and weighted, into its rows of
    /// `e`; returns the largest unclamped error (radians).
    fn turn_errors(&self, frames: &[Transform], e: &mut [f64]) -> f64 {
        let first = 3 * self.p.tasks.len();
        let mut largest: f64 = 0.0;
        for (i, (t, goal)) in self.turns.iter().enumerate() {
            let error = goal.error(frames[self.p.tasks[*t].effector].rotation);
            largest = largest.max(error.length());
            let row = self.p.params.clamp_turn(error) * self.turn_scale(i);
            e[first + 3 * i..first + 3 * i + 3].copy_from_slice(&row.to_array());
        }
        largest
    }

    /// The orientation rows' scale of goal `i`: the lever, weighted by the task's and the goal's
    /// weights.
    fn turn_scale(&self, i: usize) -> f64 {
        let (t, goal) = &self.turns[i];
        self.lever * (self.p.tasks[*t].weight * goal.weight).sqrt()
    }

    fn lever(&self, frames: &[Transform], t: usize, origin: DVec3) -> DVec3 {
        frames[self.p.tasks[t].effector].translation - origin
    }

    /// Each joint's weight this iteration into `out`: its own, or 0 once it has turned as far as
    /// its travel allows (the joints that can still move take the step).
    fn free_weights(&self, body: &Body, start: &[DQuat], out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.p.joints.joints.iter().enumerate().map(|(k, &j)| {
            let allowed = self.p.travel[k];
            let free = allowed == f64::INFINITY
                || allowed - math::angle_between(start[k], body.rotations[j]) > TRAVEL_SPENT;
            if free {
                self.p.joints.weights[k]
            } else {
                0.0
            }
        }));
    }

    /// `J W Jᵀ + λ² I` into `a`, task-weighted: rows of task t scaled by sqrt(weight_t).
    fn normal_matrix(
        &self,
        frames: &[Transform],
        root: usize,
        weights: &[f64],
        levers: &mut Vec<Option<DVec3>>,
        a: &mut [f64],
    ) {
        let n3 = self.rows();
        a.fill(0.0);
        let lambda2 = self.p.params.damping * self.p.params.damping;
        for i in 0..n3 {
            a[i * n3 + i] = lambda2;
        }
        for (k, &j) in self.p.joints.joints.iter().enumerate() {
            let weight = weights[k];
            let moves = |t| self.moves(t, k);
            self.add_ball(frames, frames[j].translation, weight, &moves, (levers, a));
        }
        if self.p.freedom.tilt > 0.0 {
            let origin = frames[root].translation;
            self.add_ball(frames, origin, self.p.freedom.tilt, &|_| true, (levers, a));
        }
        if self.p.freedom.height > 0.0 {
            self.add_slide(a);
        }
    }

    /// Whether joint `k` moves task `t`'s effector.
    fn moves(&self, t: usize, k: usize) -> bool {
        self.affects[t * self.joints + k]
    }

    /// A ball joint at `origin` moving the tasks `affects_t` selects (its weighted levers into
    /// `r`, the matrix `a`).
    fn add_ball(
        &self,
        frames: &[Transform],
        origin: DVec3,
        weight: f64,
        affects_t: &dyn Fn(usize) -> bool,
        (r, a): (&mut Vec<Option<DVec3>>, &mut [f64]),
    ) {
        let n3 = self.rows();
        // Weighted levers of the tasks the joint moves (None for the others).
        r.clear();
        r.extend((0..self.p.tasks.len()).map(|t| {
            affects_t(t).then(|| self.lever(frames, t, origin) * self.p.tasks[t].weight.sqrt())
        }));
        for (t, rt) in r.iter().enumerate() {
            for (s, rs) in r.iter().enumerate() {
                if let (Some(rt), Some(rs)) = (rt, rs) {
                    add_block(a, n3, t, s, weight, *rt, *rs);
                }
            }
        }
        if !self.turns.is_empty() {
            self.add_turn_blocks(r, weight, affects_t, a);
        }
    }

    /// The orientation rows' blocks of a ball joint whose weighted levers are `r` (None for the
    /// tasks it does not move): with every position row and with every orientation row.
    fn add_turn_blocks(
        &self,
        r: &[Option<DVec3>],
        weight: f64,
        affects_t: &dyn Fn(usize) -> bool,
        a: &mut [f64],
    ) {
        let m = self.p.tasks.len();
        let n3 = self.rows();
        for (i, &(t, _)) in self.turns.iter().enumerate() {
            if !affects_t(t) {
                continue;
            }
            let s = self.turn_scale(i);
            for (u, ru) in r.iter().enumerate() {
                if let Some(ru) = ru {
                    // Rows of position u against orientation i: -s [r_u]×, and its transpose.
                    let block = cross_matrix(*ru) * (-s * weight);
                    put_block(a, n3, u, m + i, block);
                    put_block(a, n3, m + i, u, block.transpose());
                }
            }
            for (k, &(v, _)) in self.turns.iter().enumerate() {
                if affects_t(v) {
                    let block = DMat3::from_diagonal(DVec3::splat(weight * s * self.turn_scale(k)));
                    put_block(a, n3, m + i, m + k, block);
                }
            }
        }
    }

    /// A slide along up moves every effector by up: block (t, s) += w up upᵀ.
    fn add_slide(&self, a: &mut [f64]) {
        let (m, up) = (self.p.tasks.len(), self.p.up);
        let n3 = self.rows();
        for t in 0..m {
            for s in 0..m {
                let wt = (self.p.tasks[t].weight * self.p.tasks[s].weight).sqrt()
                    * self.p.freedom.height;
                for r in 0..3 {
                    for c in 0..3 {
                        a[(3 * t + r) * n3 + 3 * s + c] += wt * up[r] * up[c];
                    }
                }
            }
        }
    }

    /// The angular velocity of a ball joint at `origin` for the solved task forces `ys`.
    /// (`ys`: the position rows' forces, then the orientation rows', each scaled by its rows'
    /// weights.)
    fn omega_at(
        &self,
        frames: &[Transform],
        ys: &[DVec3],
        origin: DVec3,
        affects_t: &dyn Fn(usize) -> bool,
    ) -> DVec3 {
        let m = self.p.tasks.len();
        let moves = (0..m)
            .filter(|&t| affects_t(t))
            .map(|t| self.lever(frames, t, origin).cross(ys[t]))
            .sum::<DVec3>();
        let turns = self
            .turns
            .iter()
            .enumerate()
            .filter(|(_, &(t, _))| affects_t(t))
            .map(|(i, _)| ys[m + i])
            .sum::<DVec3>();
        moves + turns
    }

    /// Moves the root and the joints by the solution `y` (all from this iteration's frames, so
    /// the order does not matter), each joint within its travel limit.
    fn update(
        &self,
        body: &mut Body,
        frames: &[Transform],
        (start, weights): (&[DQuat], &[f64]),
        y: &[f64],
        ys: &mut Vec<DVec3>,
    ) {
        let m = self.p.tasks.len();
        let row = |i: usize| DVec3::new(y[3 * i], y[3 * i + 1], y[3 * i + 2]);
        ys.clear();
        ys.extend((0..m).map(|t| row(t) * self.p.tasks[t].weight.sqrt()));
        ys.extend((0..self.turns.len()).map(|i| row(m + i) * self.turn_scale(i)));
        let new_root = self.moved_root(body, frames, ys);
        for (k, &j) in self.p.joints.joints.iter().enumerate() {
            let omega = self.omega_at(frames, ys, frames[j].translation, &|t| self.moves(t, k));
            let omega = self.p.params.clamp_turn(omega * weights[k]);
            let parent = body
                .skeleton
                .parent(j)
                .map_or(Transform::IDENTITY, |p| frames[p]);
            let local = parent.rotation.conjugate() * omega;
            let turned = (math::exp(local) * body.rotations[j]).normalize();
            body.rotations[j] = math::turn_at_most(start[k], turned, self.p.travel[k]);
        }
        *body.root = new_root;
    }

    fn moved_root(&self, body: &Body, frames: &[Transform], ys: &[DVec3]) -> Transform {
        let (up, freedom) = (self.p.up, self.p.freedom);
        let mut new_root = *body.root;
        if freedom.tilt > 0.0 {
            let origin = frames[body.skeleton.roles().root].translation;
            let mut omega = self.omega_at(frames, ys, origin, &|_| true) * freedom.tilt;
            omega -= up * (omega.dot(up) * (1.0 - freedom.heading));
            new_root.rotation =
                (math::exp(self.p.params.clamp_turn(omega)) * new_root.rotation).normalize();
        }
        if freedom.height > 0.0 {
            let slide: f64 = ys[..self.p.tasks.len()]
                .iter()
                .map(|y| y.dot(up))
                .sum::<f64>()
                * freedom.height;
            let limit = self.p.params.max_error_step;
            new_root.translation += up * slide.clamp(-limit, limit);
        }
        new_root
    }
}

/// `a[t, s] += w ((rt · rs) I − rs rtᵀ)`, the 3×3 block of tasks t and s.
#[inline]
fn add_block(a: &mut [f64], n3: usize, t: usize, s: usize, w: f64, rt: DVec3, rs: DVec3) {
    let dot = rt.dot(rs);
    let (rt, rs) = (rt.to_array(), rs.to_array());
    for r in 0..3 {
        for c in 0..3 {
            let identity = if r == c { dot } else { 0.0 };
            a[(3 * t + r) * n3 + 3 * s + c] += w * (identity - rs[r] * rt[c]);
        }
    }
}

/// `a[t, s] += block`, the 3×3 block of row groups t and s.
fn put_block(a: &mut [f64], n3: usize, t: usize, s: usize, block: DMat3) {
    for c in 0..3 {
        let col = block.col(c);
        for r in 0..3 {
            a[(3 * t + r) * n3 + 3 * s + c] += col[r];
        }
    }
}

/// Solves `a x = b` in place (`b` becomes `x`) for a symmetric positive-definite `a` (n × n,
/// row-major; overwritten). False when `a` is not positive definite. Written here rather than
/// taken from nalgebra: the matrix is at most 15 × 15 and solved every IK iteration in a reused
/// buffer, where a general decomposition would allocate each time.
pub fn cholesky_solve(a: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut v = a[i * n + j];
            for k in 0..j {
                v -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = v / d;
        }
    }
    for i in 0..n {
        let mut v = b[i];
        for k in 0..i {
            v -= a[i * n + k] * b[k];
        }
        b[i] = v / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut v = b[i];
        for k in i + 1..n {
            v -= a[k * n + i] * b[k];
        }
        b[i] = v / a[i * n + i];
    }
    b.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves() {
        // a = [[4, 2, 0], [2, 3, 1], [0, 1, 2]], x = [1, -1, 2] -> b = a x.
        let mut a = vec![4.0, 2.0, 0.0, 2.0, 3.0, 1.0, 0.0, 1.0, 2.0];
        let mut b = vec![2.0, 1.0, 3.0];
        assert!(cholesky_solve(&mut a, 3, &mut b));
        for (x, want) in b.iter().zip([1.0, -1.0, 2.0]) {
            assert!((x - want).abs() < 1e-12, "{b:?}");
        }
        let mut singular = vec![1.0, 1.0, 1.0, 1.0];
        assert!(!cholesky_solve(&mut singular, 2, &mut [1.0, 2.0]));
    }

    #[test]
    fn a_stacked_orientation_task_is_met_with_its_position() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/data/arm_yup_cm.bvh"
        );
        let motion = crate::io::bvh::read(path, &Default::default()).unwrap();
        let skeleton = motion.skeleton().clone();
        let n = skeleton.len();
        let joint = |name: &str| skeleton.joint(name).unwrap();
        let hand = joint("RightHand");
        let chain = skeleton.chain(joint("RightShoulder"), hand).unwrap();
        // The goals of another pose of the arm: reachable, position and rotation together.
        let mut rotations = vec![DQuat::IDENTITY; n];
        let translations = skeleton.offsets().to_vec();
        let mut root = Transform::IDENTITY;
        let below: Vec<usize> = (0..n).filter(|&j| j != 0).collect();
        let mut other = rotations.clone();
        for (k, &j) in chain.iter().enumerate() {
            let axis = DVec3::new(0.3, 1.0, 0.5 * k as f64).normalize();
            other[j] = DQuat::from_axis_angle(axis, 0.3 + 0.1 * k as f64);
        }
        let mut frames = vec![Transform::IDENTITY; n];
        crate::pose::world_from_joints(skeleton.parents(), &other, &translations, &mut frames);
        let (target, want) = (frames[hand].translation, frames[hand].rotation);
        let task = Task {
            orientation: Some(OrientationGoal {
                rotation: want,
                weight: 1.0,
            }),
            ..Task::at(hand, 1.0)
        };
        let joints = TaskJoints {
            joints: chain.clone(),
            weights: vec![1.0; chain.len()],
        };
        let params = IkParams {
            damping: 1.0,
            tolerance: 1e-4,
            max_iterations: 200,
            max_step: 0.3,
            max_error_step: 5.0,
            clamp_to_reach: false,
        };
        let mut body = Body {
            skeleton: &skeleton,
            below_root: &below,
            rotations: &mut rotations,
            translations: &translations,
            root: &mut root,
        };
        let travel = vec![f64::INFINITY; chain.len()];
        let mut scratch = TaskScratch::default();
        let problem = Problem {
            tasks: &[task],
            targets: &[target],
            joints: &joints,
            travel: &travel,
            freedom: RootFreedom::default(),
            up: DVec3::Y,
            params: &params,
        };
        let report = solve(&mut body, problem, &mut scratch);
        assert!(report.residual < 1e-4 && report.angle < 1e-3, "{report:?}");
        body.forward(&mut frames);
        assert!((frames[hand].translation - target).length() < 1e-4);
        assert!(math::angle_between(frames[hand].rotation, want) < 1e-3);
    }
}
