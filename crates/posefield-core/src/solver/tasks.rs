//! Damped least squares for several effectors at once, optionally moving the root.
//!
//! Every task is an effector position; every IK joint a ball joint (a root-space angular velocity
//! `ω` moves an effector below it by `ω × r`). The stacked Jacobian is never formed: with
//! `r_tk` from joint `k` to effector `t`, block `(t, s)` of `J W Jᵀ` is
//! `Σ_k w_k ((r_tk · r_sk) I − r_sk r_tkᵀ)`, the solve is one `3m × 3m` Cholesky for `m`
//! effectors, and joint `k` turns by `ω_k = w_k Σ_t r_tk × y_t`. In full-body mode the root
//! is a joint too (a ball joint for tilt, optionally turning about the up axis, and a slide along
//! up for height), so a hand reaching low makes the hips come down while planted feet hold.

use glam::{DQuat, DVec3};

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
}

/// Which root motions the IK may use (full-body mode).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RootFreedom {
    /// Weight of sliding the root along the up axis (0: the height is fixed).
    pub height: f64,
    /// Weight of tilting the root (0: the tilt is fixed).
    pub tilt: f64,
    /// Also turn about the up axis (heading), with the tilt's weight.
    pub heading: bool,
}

/// The joints moved for a set of tasks, with their weights.
#[derive(Clone, Debug)]
pub struct TaskJoints {
    /// Joints the IK may rotate, parents first.
    pub joints: Vec<usize>,
    /// Weight of each (higher moves more).
    pub weights: Vec<f64>,
    /// Largest rotation of each over one solve, radians (`INFINITY`: no limit).
    pub travel: Vec<f64>,
}

/// How a solve runs (lengths in rig units).
#[derive(Clone, Copy, Debug)]
pub struct TaskParams {
    /// Damping λ.
    pub damping: f64,
    /// Every effector within this of its target ends the solve.
    pub tolerance: f64,
    /// Iterations at most.
    pub max_iterations: usize,
    /// Largest joint rotation per iteration, radians.
    pub max_step: f64,
    /// Largest effector correction per iteration.
    pub max_error_step: f64,
}

/// What a solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TaskReport {
    /// Iterations run.
    pub iterations: usize,
    /// Largest effector-to-target distance at the end.
    pub residual: f64,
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
    start: Vec<DQuat>,
}

/// Solves `tasks` (targets in the solve's space) by moving `joints` and the root's `freedom`.
#[allow(clippy::too_many_arguments)]
pub fn solve(
    body: &mut Body,
    tasks: &[Task],
    targets: &[DVec3],
    joints: &TaskJoints,
    freedom: RootFreedom,
    up: DVec3,
    params: &TaskParams,
    scratch: &mut TaskScratch,
) -> TaskReport {
    let m = tasks.len();
    let n3 = 3 * m;
    scratch
        .frames
        .resize(body.skeleton.len(), Transform::IDENTITY);
    scratch.a.resize(n3 * n3, 0.0);
    scratch.e.resize(n3, 0.0);
    scratch.start.clear();
    scratch
        .start
        .extend(joints.joints.iter().map(|&j| body.rotations[j]));
    let root = body.skeleton.roles().root;
    let affects: Vec<Vec<bool>> = tasks
        .iter()
        .map(|t| {
            joints
                .joints
                .iter()
                .map(|&j| body.skeleton.is_ancestor(j, t.effector))
                .collect()
        })
        .collect();
    let mut report = TaskReport::default();
    let lambda2 = params.damping * params.damping;
    loop {
        body.forward(&mut scratch.frames);
        let frames = &scratch.frames;
        report.residual = 0.0;
        for (t, task) in tasks.iter().enumerate() {
            let error = targets[t] - frames[task.effector].translation;
            report.residual = report.residual.max(error.length());
            let step = if error.length() > params.max_error_step {
                error * (params.max_error_step / error.length())
            } else {
                error
            };
            let step = step * task.weight.sqrt();
            scratch.e[3 * t..3 * t + 3].copy_from_slice(&step.to_array());
        }
        if report.residual <= params.tolerance || report.iterations >= params.max_iterations {
            return report;
        }
        report.iterations += 1;
        // J W Jᵀ + λ² I, task-weighted: rows of task t scaled by sqrt(weight_t).
        let a = &mut scratch.a;
        a.fill(0.0);
        for i in 0..n3 {
            a[i * n3 + i] = lambda2;
        }
        let lever = |t: usize, origin: DVec3| frames[tasks[t].effector].translation - origin;
        // Weighted levers of the tasks a ball joint at `origin` moves (None for the others).
        let levers = |origin: DVec3, affects_t: &dyn Fn(usize) -> bool| -> Vec<Option<DVec3>> {
            (0..m)
                .map(|t| affects_t(t).then(|| lever(t, origin) * tasks[t].weight.sqrt()))
                .collect()
        };
        let add_ball =
            |origin: DVec3, weight: f64, affects_t: &dyn Fn(usize) -> bool, a: &mut [f64]| {
                let r = levers(origin, affects_t);
                for (t, rt) in r.iter().enumerate() {
                    for (s, rs) in r.iter().enumerate() {
                        if let (Some(rt), Some(rs)) = (rt, rs) {
                            add_block(a, n3, t, s, weight, *rt, *rs);
                        }
                    }
                }
            };
        for (k, &j) in joints.joints.iter().enumerate() {
            add_ball(
                frames[j].translation,
                joints.weights[k],
                &|t| affects[t][k],
                a,
            );
        }
        let root_origin = frames[root].translation;
        if freedom.tilt > 0.0 {
            add_ball(root_origin, freedom.tilt, &|_| true, a);
        }
        if freedom.height > 0.0 {
            // A slide along up moves every effector by up: block (t, s) += w up upᵀ.
            for t in 0..m {
                for s in 0..m {
                    let wt = (tasks[t].weight * tasks[s].weight).sqrt() * freedom.height;
                    for r in 0..3 {
                        for c in 0..3 {
                            a[(3 * t + r) * n3 + 3 * s + c] += wt * up[r] * up[c];
                        }
                    }
                }
            }
        }
        let mut y = scratch.e.clone();
        if !cholesky_solve(a, n3, &mut y) {
            return report;
        }
        let ys: Vec<DVec3> = (0..m)
            .map(|t| DVec3::new(y[3 * t], y[3 * t + 1], y[3 * t + 2]) * tasks[t].weight.sqrt())
            .collect();
        let omega_at = |origin: DVec3, affects_t: &dyn Fn(usize) -> bool| {
            (0..m)
                .filter(|&t| affects_t(t))
                .map(|t| lever(t, origin).cross(ys[t]))
                .sum::<DVec3>()
        };
        let clamp = |omega: DVec3| {
            let angle = omega.length();
            if angle > params.max_step {
                omega * (params.max_step / angle)
            } else {
                omega
            }
        };
        // Root first (its update changes nothing the joint updates read: all use this
        // iteration's frames).
        let mut new_root = *body.root;
        if freedom.tilt > 0.0 {
            let mut omega = omega_at(root_origin, &|_| true) * freedom.tilt;
            if !freedom.heading {
                omega -= up * omega.dot(up);
            }
            new_root.rotation = (math::exp(clamp(omega)) * new_root.rotation).normalize();
        }
        if freedom.height > 0.0 {
            let slide: f64 = (0..m).map(|t| ys[t].dot(up)).sum::<f64>() * freedom.height;
            new_root.translation += up * slide.clamp(-params.max_error_step, params.max_error_step);
        }
        for (k, &j) in joints.joints.iter().enumerate() {
            let omega =
                clamp(omega_at(frames[j].translation, &|t| affects[t][k]) * joints.weights[k]);
            let parent = body
                .skeleton
                .parent(j)
                .map_or(Transform::IDENTITY, |p| frames[p]);
            let local = parent.rotation.conjugate() * omega;
            let turned = (math::exp(local) * body.rotations[j]).normalize();
            let travelled = math::angle_between(scratch.start[k], turned);
            body.rotations[j] = if travelled > joints.travel[k] {
                scratch.start[k]
                    .slerp(turned, joints.travel[k] / travelled)
                    .normalize()
            } else {
                turned
            };
        }
        *body.root = new_root;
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

/// Solves `a x = b` in place (`b` becomes `x`) for a symmetric positive-definite `a` (n × n,
/// row-major; overwritten). False when `a` is not positive definite.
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
}
