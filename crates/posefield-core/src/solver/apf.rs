//! The `apf` step, as its stages: the targets in the root's space, the candidates near them,
//! their importance, the field's attraction, then the IK that meets the targets under the joint
//! speed limits (the spine helping, planted feet holding).

use glam::{DQuat, DVec3};

use super::ik::chain::ChainGoal;
use super::ik::tasks::RootFreedom;
use super::ik::{IkParams, IkReport};
use super::speed::SpeedBudget;
use super::{Solution, Solver, RADIUS_GROWTH};
use crate::field::attraction::{blend_into, blended_root, pull, smooth, toward};
use crate::field::importance::{arm_singularity, importance, ImportanceParams};
use crate::math::angle_between;
use crate::pose::Transform;

/// Which IK a step runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reach {
    /// One effector, the root given: its chain, extended by the spine.
    Single,
    /// Several effectors, or the root solved: one stacked solve.
    Stacked(RootMode),
}

/// What of the root a stacked solve moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RootMode {
    /// The root is given.
    Fixed,
    /// Full body: its height and tilt.
    Free,
    /// Full body, the height settled (by the legs or the floor): the tilt only.
    Tilt,
}

impl Solver {
    pub(super) fn step_apf(&mut self, budget: &SpeedBudget, solve_root: bool) -> Solution {
        // `scratch.previous` holds the rotations at the step's start (see `step_aimed`).
        self.scratch.previous_root = self.root_in_anchor;
        let targets = self.root_space_targets();
        let radius = self.kernel_radius(targets.len());
        self.retrieve(&targets, radius);
        self.weigh(radius);
        if self.free_anchor {
            self.follow_anchor();
        }
        self.attract(budget, solve_root);
        if let Some(point) = self.scratch.look {
            self.look_with_chest(point, budget);
        }
        let reach = match self.single {
            Some(_) => Reach::Single,
            None => {
                self.stack_tasks();
                Reach::Stacked(if solve_root {
                    RootMode::Free
                } else {
                    RootMode::Fixed
                })
            }
        };
        let mut report = self.reach(budget, reach);
        // The reach ended within the joint limits (see `solve_limited`).
        if solve_root && !self.feet.is_empty() {
            report = self.carry_body(budget, report);
        }
        Solution {
            iterations: report.iterations,
            candidates: self.scratch.weights.len(),
            ..Default::default()
        }
    }

    /// The importance kernel's radius (rig units) for `effectors` targets.
    fn kernel_radius(&self, effectors: usize) -> f64 {
        let cm = self.skeleton().cm_per_unit();
        self.settings.radius_cm / cm * (effectors as f64).powf(RADIUS_GROWTH)
    }

    /// Candidates around the targets (root space); beyond the reach volume, the stored poses
    /// nearest them.
    pub(super) fn retrieve(&mut self, targets: &[DVec3], radius: f64) {
        let out = &mut self.scratch.candidates;
        if targets.len() == 1 {
            self.field.grid.within(targets[0], radius, out);
            if out.is_empty() {
                self.field
                    .grid
                    .nearest_k(targets[0], self.settings.top_k, out);
            }
            return;
        }
        // Everything within `radius` of the nearest stored pose: the importance kernel's support.
        self.field
            .index
            .neighbourhood(targets, radius, 4 * self.settings.top_k.max(16), out);
    }

    /// The candidates' importance, from where the body is now (root space): its shape for
    /// closeness, the arms' extension for the singularity measure, the targets' recent path.
    fn weigh(&mut self, radius: f64) {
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
            .arm_reach
            .iter()
            .zip(&self.effectors.joints)
            .filter_map(|(arm, &e)| arm.map(|arm| arm.extension(frames, e)))
            .map(arm_singularity)
            .fold(0.0, f64::max);
        let cm = self.skeleton().cm_per_unit();
        let params = ImportanceParams {
            radius,
            pose_sigma: self.settings.pose_sigma_cm / cm,
            history_sigma: self.settings.history_sigma_cm / cm,
            history_widen: self.settings.history_widen,
            singularity,
            orientation_sigma: self.settings.orientation_sigma_deg.to_radians(),
            top_k: self.settings.top_k,
        };
        let goals = self.root_space_goals();
        importance(
            &self.scratch.candidates,
            &self.field,
            &self.scratch.shape,
            Some(self.scratch.history.as_slice()),
            &goals,
            &params,
            &mut self.scratch.weights,
        );
    }

    /// The field's pull: every joint (and in full-body mode the root's height and tilt) a
    /// fraction of the way toward the candidates' blend, the IK's joints more slowly.
    fn attract(&mut self, budget: &SpeedBudget, solve_root: bool) {
        if !self.scratch.weights.is_empty() {
            self.field_targets(budget);
            let mask = &self.ik_mask;
            // An effector given an orientation keeps its own joint's rotation: the goal, not
            // the candidates, says how it turns.
            let aimed = &self.scratch.turning;
            let targets = &self.smoothed;
            let (rotations, field) = (&mut self.rotations, &self.field);
            pull(rotations, targets, field, budget.rate, budget.field, |j| {
                !mask[j] && !aimed.contains(&j)
            });
            pull(
                rotations,
                targets,
                field,
                budget.rate,
                budget.chain_field,
                |j| mask[j],
            );
        }
        if solve_root {
            self.pull_root(budget.root_rate, budget.field);
        }
    }

    /// The rotations the field pulls toward this step, into `smoothed`: the candidates' blend
    /// low-passed (the first of the attraction's two stages; the blend itself on a fresh
    /// solver's first step).
    fn field_targets(&mut self, budget: &SpeedBudget) {
        let blend = &mut self.scratch.blend;
        blend.resize(self.rotations.len(), DQuat::IDENTITY);
        blend_into(&self.field, &self.scratch.weights, blend);
        if self.fresh || self.smoothed.len() != blend.len() {
            self.smoothed.clone_from(blend);
            return;
        }
        smooth(&mut self.smoothed, blend, &self.field, budget.smoothing);
    }

    /// Pulls the root's height and tilt toward the candidates' (full-body mode).
    pub(super) fn pull_root(&mut self, rate: f64, max_angle: f64) {
        let Some((tilt, height)) = blended_root(&self.field, &self.scratch.weights) else {
            return;
        };
        let up = self.skeleton().up().vector();
        let current_height = self.root_in_anchor.translation.dot(up);
        let new_tilt = toward(self.root_in_anchor.rotation, tilt, rate, max_angle);
        let new_height = current_height + (height - current_height) * rate;
        self.root_in_anchor = Transform::new(
            new_tilt,
            up * new_height + (self.root_in_anchor.translation - up * current_height),
        );
    }

    /// The IK under the speed budget: the soft limits first; when they cost more than
    /// `catch_up_cm` of accuracy (the target moves faster than smooth motion allows), the rest of
    /// the iterations run under the hard limit only: meeting the target matters more.
    fn reach(&mut self, budget: &SpeedBudget, reach: Reach) -> IkReport {
        let max_iterations = self.settings.max_iterations;
        let report = self.solve_limited(budget, reach, false, max_iterations);
        let cm = self.skeleton().cm_per_unit();
        if report.residual <= self.settings.catch_up_cm / cm {
            return report;
        }
        let rest = max_iterations.saturating_sub(report.iterations).max(1);
        report.then(self.solve_limited(budget, reach, true, rest))
    }

    /// One IK solve within the joint limits, each round's travel from where the body is then
    /// (under the soft speed limits, or the `hard` one).
    fn solve_limited(
        &mut self,
        budget: &SpeedBudget,
        reach: Reach,
        hard: bool,
        iterations: usize,
    ) -> IkReport {
        self.solve_within_limits(iterations, |s, n| {
            s.fill_travel(budget, reach, hard);
            s.solve_reach(reach, n)
        })
    }

    /// The travel left to each IK joint this step into `scratch.travel`: under the soft limits
    /// (the spine slower when it only helps), or the hard one.
    fn fill_travel(&mut self, budget: &SpeedBudget, reach: Reach, hard: bool) {
        // The single chain's spine joints come first; the stacked solve marks its own. The spine
        // only helps the arms, unless it carries the head.
        let (joints, single_spine) = match (reach, &self.single) {
            (Reach::Single, Some(single)) => {
                let spine = single.reach.joints.len() - single.arm.joints.len();
                (single.reach.joints.as_slice(), Some(spine))
            }
            _ => (self.apf_joints.task.joints.as_slice(), None),
        };
        let helps = !self.head_is_effector();
        let marked = &self.apf_joints.spine;
        let helping = |k: usize| match single_spine {
            Some(spine) => k < spine,
            None => marked[k] && helps,
        };
        let limit = |k: usize| {
            if hard {
                budget.hard
            } else {
                budget.soft_limit(helping(k))
            }
        };
        let mut travel = std::mem::take(&mut self.scratch.travel);
        SpeedBudget::travel_left(
            joints,
            limit,
            &self.scratch.previous,
            &self.rotations,
            &mut travel,
        );
        // An effector given an orientation turns its own joint too, under the hard limit.
        let previous = &self.scratch.previous;
        let left =
            |e: usize| (budget.hard - angle_between(previous[e], self.rotations[e])).max(0.0);
        travel.extend(self.turning_outside(joints).map(left));
        self.scratch.travel = travel;
    }

    pub(super) fn head_is_effector(&self) -> bool {
        let head = self.skeleton().roles().head;
        head.is_some_and(|h| self.effectors.joints.contains(&h))
    }

    /// One IK solve of `iterations` at most from the current state, within `scratch.travel`.
    fn solve_reach(&mut self, reach: Reach, iterations: usize) -> IkReport {
        let mut params = self.ik_params();
        params.max_iterations = iterations;
        match reach {
            Reach::Single => self.solve_single(params),
            Reach::Stacked(root) => self.solve_stacked(root, params),
        }
    }

    /// One effector: the spine-extended chain, whose IK gain rises as the error shrinks (the
    /// paper's dynamic IK weight). Out of reach the body stretches toward the target rather than
    /// folding itself to chase it.
    fn solve_single(&mut self, mut params: IkParams) -> IkReport {
        let Some(single) = self.single.take() else {
            return IkReport::default();
        };
        let base = self.anchor_space_transform(single.reach.base);
        params.clamp_to_reach = true;
        params.max_error_step = single.reach.error_step();
        let cm = self.skeleton().cm_per_unit();
        let (far, blend) = (self.settings.ik_gain_far, self.settings.ik_blend_cm / cm);
        let gain = |error: f64| 1.0 - (1.0 - far) * (error / blend).min(1.0);
        let goal = ChainGoal {
            position: self.scratch.local_targets[0],
            orientation: self.goal(0),
        };
        let travel = &self.scratch.travel;
        let report = single
            .reach
            .solve(&base, &mut self.rotations, goal, &params, travel, gain);
        self.single = Some(single);
        report
    }

    /// Several effectors (and planted feet, and the root in full-body mode): one stacked solve
    /// of the step's tasks ([`Solver::stack_tasks`]).
    fn solve_stacked(&mut self, root: RootMode, params: IkParams) -> IkReport {
        // A slide moves an effector one unit per unit, a joint about a lever's length per radian:
        // the height weight is scaled by a reach squared so that the two compare whatever the
        // rig's units.
        let lever = 10.0 * self.error_step;
        let freedom = match root {
            RootMode::Fixed => RootFreedom::default(),
            RootMode::Free | RootMode::Tilt => RootFreedom {
                height: if root == RootMode::Free {
                    self.settings.root_height_weight * lever * lever
                } else {
                    0.0
                },
                tilt: self.settings.root_tilt_weight,
                heading: false,
            },
        };
        let tasks = std::mem::take(&mut self.scratch.stack.0);
        let targets = std::mem::take(&mut self.scratch.stack.1);
        // With orientation goals, the joints with the effectors that turn (set once a step).
        let turning = !self.scratch.turning.is_empty();
        let joints = match turning {
            true => std::mem::take(&mut self.scratch.turning_joints),
            false => std::mem::take(&mut self.apf_joints.task),
        };
        let travel = std::mem::take(&mut self.scratch.travel);
        let report = self.solve_tasks(&tasks, &targets, &joints, &travel, freedom, &params);
        match turning {
            true => self.scratch.turning_joints = joints,
            false => self.apf_joints.task = joints,
        }
        self.scratch.travel = travel;
        self.scratch.stack = (tasks, targets);
        if root != RootMode::Fixed {
            self.limit_root_speed();
        }
        report
    }

    /// Full body: the root no lower than the library's deepest crouch goes (a body does not sit
    /// on its heels to reach); returns how far it went up.
    fn keep_root_above_crouch(&mut self) -> f64 {
        let up = self.skeleton().up().vector();
        let height = self.root_in_anchor.translation.dot(up);
        let lift = (self.lowest_root - height).max(0.0);
        self.root_in_anchor.translation += up * lift;
        lift
    }

    /// Full body: the root moves no faster than a body does (its height, and its tilt within the
    /// hard joint speed limit), whatever the IK asked of it this step.
    fn limit_root_speed(&mut self) {
        if self.fresh {
            return;
        }
        let dt = self.settings.frame_time_s;
        let cm = self.skeleton().cm_per_unit();
        let (from, to) = (self.scratch.previous_root, self.root_in_anchor);
        let moved = to.translation - from.translation;
        let most = ROOT_SPEED_CM_S * dt / cm;
        if moved.length() > most {
            self.root_in_anchor.translation = from.translation + moved * (most / moved.length());
        }
        let turn = (self.settings.max_joint_speed_deg_s * dt).to_radians();
        self.root_in_anchor.rotation = crate::math::turn_at_most(from.rotation, to.rotation, turn);
    }

    /// The step's stacked tasks and targets into `scratch.stack`, once per step: the effectors'
    /// (in full-body mode, no effector below the floor).
    fn stack_tasks(&mut self) {
        let (mut tasks, mut targets) = std::mem::take(&mut self.scratch.stack);
        tasks.clear();
        tasks.extend(self.effector_tasks());
        targets.clear();
        targets.extend_from_slice(&self.scratch.local_targets);
        if self.settings.full_body {
            let up = self.skeleton().up().vector();
            let lowest = FLOOR_MARGIN_CM / self.skeleton().cm_per_unit();
            for t in &mut targets {
                *t += up * (lowest - t.dot(up)).max(0.0);
            }
        }
        self.scratch.stack = (tasks, targets);
    }

    /// Full body, after the upper body's solve: the free feet step or stay, the root comes down
    /// where a planted foot could not be reached and up where a knee would go below the floor
    /// (the upper body then solved again with the root's height settled), and the legs are placed
    /// on their footings.
    fn carry_body(&mut self, budget: &SpeedBudget, report: IkReport) -> IkReport {
        let mut footings = self.footings();
        let mut report = report;
        let lowered = self.keep_feet_in_reach(&mut footings);
        let lifted = self.keep_root_above_crouch();
        self.place_legs(&footings, budget.hard);
        let raised = self.keep_knees_above_floor(&footings, budget.hard) + lifted;
        if lowered > 0.0 || raised > 0.0 {
            let reach = Reach::Stacked(RootMode::Tilt);
            report = self.reach(budget, reach);
            self.place_legs(&footings, budget.hard);
        }
        if self.push_above_floor() {
            report = self.reach(budget, Reach::Stacked(RootMode::Tilt));
            self.stack_tasks();
            self.place_legs(&footings, budget.hard);
        }
        // Every solve ended within the limits (the legs placed since are exempt); where that
        // last projection took a joint below the floor (a hand far out at it), the body stands
        // that much higher.
        let lift = self.below_floor().iter().map(|b| b.1).fold(0.0, f64::max);
        if lift > 0.0 {
            let up = self.skeleton().up().vector();
            self.root_in_anchor.translation += up * lift;
            self.place_legs(&footings, budget.hard);
        }
        report
    }

    /// The IK joints and effectors below the floor now, with how far below (rig units).
    fn below_floor(&mut self) -> Vec<(usize, f64)> {
        self.forward_anchor_space(0);
        let up = self.skeleton().up().vector();
        let floor = FLOOR_MARGIN_CM / self.skeleton().cm_per_unit();
        let frames = &self.scratch.frames;
        self.apf_joints
            .task
            .joints
            .iter()
            .chain(&self.effectors.joints)
            .map(|&j| (j, floor - frames[j].translation.dot(up)))
            .filter(|&(_, depth)| depth > 0.0)
            .collect()
    }

    /// Where an IK joint (an elbow reaching low, far) went below the floor: a task per such joint
    /// holding it on the floor joins the step's tasks (an active set), for one more solve. True
    /// when there are any.
    fn push_above_floor(&mut self) -> bool {
        let below = self.below_floor();
        if below.is_empty() {
            return false;
        }
        let up = self.skeleton().up().vector();
        let (tasks, targets) = &mut self.scratch.stack;
        // Each joint's target is where it is, raised by as much as it is below the floor (an
        // effector's own target raised likewise): the solve lifts it clear.
        for (j, depth) in below {
            if let Some(at) = tasks.iter().position(|t| t.effector == j) {
                targets[at] += up * depth;
            } else {
                let p = self.scratch.frames[j].translation;
                tasks.push(crate::solver::ik::tasks::Task::at(j, 1.0));
                targets.push(p + up * (2.0 * depth));
            }
        }
        true
    }
}

/// Full body: the root's height changes no faster than this, cm/s (a quick crouch or rise).
const ROOT_SPEED_CM_S: f64 = 150.0;

/// Full body: effector targets stay at least this far above the floor, cm.
const FLOOR_MARGIN_CM: f64 = 1.0;
