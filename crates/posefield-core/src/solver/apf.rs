//! The `apf` step: retrieve the candidates near the targets, weigh them, pull every joint (and in
//! full-body mode the root) toward their blend, then let DLS meet the targets under joint speed
//! limits, the spine helping and planted feet holding.

use glam::DVec3;

use super::feet::FootContext;
use super::tasks::{self, RootFreedom, Task};
use super::{IkReport, Solution, Solver, SolverSettings, RADIUS_GROWTH};
use crate::field::attraction::{blended_root, pull, toward};
use crate::field::importance::{arm_singularity, importance, ImportanceParams};
use crate::pose::Transform;

impl Solver {
    pub(super) fn step_apf(&mut self, solve_root: bool) -> Solution {
        let s = ApfNumbers::of(&self.settings);
        let cm = self.db.skeleton().cm_per_unit();
        let dt = s.frame_time_s;
        let fresh = self.fresh;
        self.scratch.previous.clone_from(&self.rotations);
        // Where the body is now, in the root's space: shape joints for closeness, the arms'
        // extension for singularity.
        self.forward_root_space();
        let frames = &self.scratch.frames;
        self.scratch.shape.clear();
        self.scratch.shape.extend(
            self.field
                .shape_joints
                .iter()
                .map(|&j| frames[j].translation),
        );
        let singularity = self
            .limbs
            .iter()
            .zip(&self.effectors.joints)
            .filter_map(|(limb, &e)| {
                limb.map(|(base, reach)| {
                    (frames[e].translation - frames[base].translation).length() / reach
                })
            })
            .map(arm_singularity)
            .fold(0.0, f64::max);
        let targets = self.root_space_targets();
        let m = targets.len() as f64;
        let radius = s.radius_cm / cm * m.powf(RADIUS_GROWTH);
        self.retrieve(&targets, radius);
        let params = ImportanceParams {
            radius,
            pose_sigma: s.pose_sigma_cm / cm,
            history_sigma: s.history_sigma_cm / cm,
            singularity,
            top_k: s.top_k,
        };
        let history = Some(self.scratch.history.as_slice());
        importance(
            &self.scratch.candidates,
            &self.field,
            &self.scratch.shape,
            history,
            &params,
            &mut self.scratch.weights,
        );
        // The first step after a reset has no previous frame to stay smooth with: it goes all
        // the way to the blended candidates.
        let (rate, body_speed, chain_speed, spine_speed) = if fresh {
            (1.0, f64::INFINITY, f64::INFINITY, f64::INFINITY)
        } else {
            let rate = 1.0 - (-dt / s.field_time_constant_s).exp();
            (
                rate,
                s.max_field_speed_deg_s,
                s.max_chain_field_speed_deg_s,
                s.max_spine_ik_speed_deg_s,
            )
        };
        let (max_body, max_chain) = (
            (body_speed * dt).to_radians(),
            (chain_speed * dt).to_radians(),
        );
        let mask = &self.ik_mask;
        pull(
            &mut self.rotations,
            &self.field,
            &self.scratch.weights,
            rate,
            max_body,
            |j| !mask[j],
        );
        pull(
            &mut self.rotations,
            &self.field,
            &self.scratch.weights,
            rate,
            max_chain,
            |j| mask[j],
        );
        if solve_root {
            self.pull_root(rate, max_body);
        }
        let spine_travel = (spine_speed * dt).to_radians();
        let (far, blend) = (s.ik_gain_far, s.ik_blend_cm / cm);
        let candidates = self.scratch.weights.len();
        if let Some((arm, reach)) = self.single.take() {
            let base = self.forward_anchor_space(reach.base);
            let mut params = self.dls_params();
            // The spine only helps the arm, and slowly; out of reach the body stretches toward
            // the target rather than folding itself to chase it.
            params.clamp_to_reach = true;
            let spine = reach.joints.len() - arm.joints.len();
            let ik_travel = if fresh {
                f64::INFINITY
            } else {
                (s.max_ik_speed_deg_s * dt).to_radians()
            };
            for (k, &j) in reach.joints.iter().enumerate() {
                // The speed limit holds for the whole step, the field's share included.
                let used = crate::math::angle_between(self.scratch.previous[j], self.rotations[j]);
                let limit = if k < spine {
                    spine_travel.min(ik_travel)
                } else {
                    ik_travel
                };
                params.max_travel[k] = (limit - used).max(0.0);
            }
            let gain = |error: f64| 1.0 - (1.0 - far) * (error / blend).min(1.0);
            let target = self.scratch.local_targets[0];
            let mut report = reach.solve(&base, &mut self.rotations, target, &params, gain);
            if report.residual > self.settings.catch_up_cm / cm {
                // The speed limit cost more than a little accuracy: the target moves faster
                // than smooth motion allows. Meeting it matters more; the rest of the budget runs
                // unlimited.
                let hard = if fresh {
                    f64::INFINITY
                } else {
                    (s.max_joint_speed_deg_s * dt).to_radians()
                };
                for (k, &j) in reach.joints.iter().enumerate() {
                    let used =
                        crate::math::angle_between(self.scratch.previous[j], self.rotations[j]);
                    params.max_travel[k] = (hard - used).max(0.0);
                }
                params.max_iterations = params
                    .max_iterations
                    .saturating_sub(report.iterations)
                    .max(1);
                let more = reach.solve(&base, &mut self.rotations, target, &params, gain);
                report = IkReport {
                    iterations: report.iterations + more.iterations,
                    residual: more.residual,
                };
            }
            self.single = Some((arm, reach));
            return Solution {
                iterations: report.iterations,
                candidates,
                ..Default::default()
            };
        }
        let ik_travel = if fresh {
            f64::INFINITY
        } else {
            (s.max_ik_speed_deg_s * dt).to_radians()
        };
        let report = self.solve_apf_tasks(solve_root, spine_travel, ik_travel);
        Solution {
            iterations: report.iterations,
            candidates,
            ..Default::default()
        }
    }

    /// Pulls the root's height and tilt toward the candidates' (full-body mode).
    pub(super) fn pull_root(&mut self, rate: f64, max_angle: f64) {
        let Some((tilt, height)) = blended_root(&self.field, &self.scratch.weights) else {
            return;
        };
        let up = self.db.skeleton().up().vector();
        let current_height = self.root_in_anchor.translation.dot(up);
        let new_tilt = toward(self.root_in_anchor.rotation, tilt, rate, max_angle);
        let new_height = current_height + (height - current_height) * rate;
        self.root_in_anchor = Transform::new(
            new_tilt,
            up * new_height + (self.root_in_anchor.translation - up * current_height),
        );
    }

    /// The IK of several effectors (and planted feet, and the root in full-body mode).
    pub(super) fn solve_apf_tasks(
        &mut self,
        solve_root: bool,
        spine_travel: f64,
        ik_travel: f64,
    ) -> tasks::TaskReport {
        let mut tasks = self.effector_tasks();
        let mut targets = self.scratch.local_targets.clone();
        self.forward_anchor_space(0);
        let up = self.db.skeleton().up().vector();
        let anchor = self.anchor;
        let cm = self.db.skeleton().cm_per_unit();
        let step_distance = self.settings.step_distance_cm / cm;
        let dt = self.settings.frame_time_s;
        let speed = self.settings.step_speed_cm_s / cm;
        for foot in &mut self.feet {
            let frames = &self.scratch.frames;
            let context = FootContext {
                desired: anchor.point(frames[foot.chain.effector].translation),
                hip: anchor.point(frames[foot.chain.joints[0]].translation),
                up,
                step_distance,
                speed,
                dt,
            };
            tasks.push(Task {
                effector: foot.chain.effector,
                weight: self.settings.planted_foot_weight,
            });
            targets.push(anchor.inverse().point(foot.target(&context)));
        }
        let (mut joints, is_spine) = self.apf_joints.clone();
        let head_task = self
            .db
            .skeleton()
            .roles()
            .head
            .is_some_and(|h| self.effectors.joints.contains(&h));
        // The speed limit holds for the whole step: what the field has turned a joint already
        // is taken off what the IK may still turn it.
        for ((travel, spine), &j) in joints.travel.iter_mut().zip(is_spine).zip(&joints.joints) {
            let used = crate::math::angle_between(self.scratch.previous[j], self.rotations[j]);
            let limit = if spine && !head_task {
                spine_travel.min(ik_travel)
            } else {
                ik_travel
            };
            *travel = (limit - used).max(0.0);
        }
        // A slide moves an effector one unit per unit, a joint about a lever's length per radian:
        // the height weight is scaled by a reach squared so that the two compare whatever the
        // rig's units.
        let lever = 10.0 * self.error_step;
        let freedom = if solve_root {
            RootFreedom {
                height: self.settings.root_height_weight * lever * lever,
                tilt: self.settings.root_tilt_weight,
                heading: false,
            }
        } else {
            RootFreedom::default()
        };
        let params = self.task_params(self.error_step);
        let mut report = self.solve_tasks(&tasks, &targets, Some(&joints), freedom, &params);
        if report.residual > self.settings.catch_up_cm / cm {
            // As for one effector: past a small error, meeting the targets beats the speed limit.
            let hard = if self.fresh {
                f64::INFINITY
            } else {
                (self.settings.max_joint_speed_deg_s * dt).to_radians()
            };
            for (travel, &j) in joints.travel.iter_mut().zip(&joints.joints) {
                *travel = (hard
                    - crate::math::angle_between(self.scratch.previous[j], self.rotations[j]))
                .max(0.0);
            }
            let mut rest = params;
            rest.max_iterations = params
                .max_iterations
                .saturating_sub(report.iterations)
                .max(1);
            let more = self.solve_tasks(&tasks, &targets, Some(&joints), freedom, &rest);
            report = tasks::TaskReport {
                iterations: report.iterations + more.iterations,
                residual: more.residual,
            };
        }
        report
    }

    /// Candidates around the targets (root space); beyond the reach volume, the stored poses
    /// nearest them.
    pub(super) fn retrieve(&mut self, targets: &[DVec3], radius: f64) {
        let out = &mut self.scratch.candidates;
        if targets.len() == 1 && self.field.effectors[0] == 0 {
            self.db.candidates(targets[0], radius, out);
            if out.is_empty() {
                self.db.nearest_k(targets[0], self.settings.top_k, out);
            }
            return;
        }
        // Everything within `radius` of the nearest stored pose: the importance kernel's support.
        self.field
            .index
            .neighbourhood(targets, radius, 4 * self.settings.top_k.max(16), out);
    }
}

/// The settings a step reads, copied out so the step can borrow the solver mutably.
#[derive(Clone, Copy)]
struct ApfNumbers {
    frame_time_s: f64,
    radius_cm: f64,
    pose_sigma_cm: f64,
    history_sigma_cm: f64,
    top_k: usize,
    field_time_constant_s: f64,
    max_field_speed_deg_s: f64,
    max_chain_field_speed_deg_s: f64,
    max_spine_ik_speed_deg_s: f64,
    max_ik_speed_deg_s: f64,
    max_joint_speed_deg_s: f64,
    ik_gain_far: f64,
    ik_blend_cm: f64,
}

impl ApfNumbers {
    fn of(s: &SolverSettings) -> ApfNumbers {
        ApfNumbers {
            frame_time_s: s.frame_time_s,
            radius_cm: s.radius_cm,
            pose_sigma_cm: s.pose_sigma_cm,
            history_sigma_cm: s.history_sigma_cm,
            top_k: s.top_k,
            field_time_constant_s: s.field_time_constant_s,
            max_field_speed_deg_s: s.max_field_speed_deg_s,
            max_chain_field_speed_deg_s: s.max_chain_field_speed_deg_s,
            max_spine_ik_speed_deg_s: s.max_spine_ik_speed_deg_s,
            max_ik_speed_deg_s: s.max_ik_speed_deg_s,
            max_joint_speed_deg_s: s.max_joint_speed_deg_s,
            ik_gain_far: s.ik_gain_far,
            ik_blend_cm: s.ik_blend_cm,
        }
    }
}
