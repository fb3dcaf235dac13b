//! The baselines the evaluation compares against: `nearest` (the stored pose whose effectors are
//! nearest the targets, no IK) and `dls` (classical damped least squares on the effector chains,
//! the rest of the body at the neutral pose).

use super::ik::chain::ChainGoal;
use super::ik::tasks::RootFreedom;
use super::ik::IkParams;
use super::{Solution, Solver};

impl Solver {
    pub(super) fn step_nearest(&mut self) -> Solution {
        let targets = self.root_space_targets();
        let Some(best) = self.field.index.nearest(&targets) else {
            return Solution::default();
        };
        let stored = self.field.stored.row(best.pose as usize);
        for &j in &self.field.moved {
            self.rotations[j] = stored[j].normalize();
        }
        // Stored poses are inside the limits they taught, to rounding.
        self.enforce_limits();
        Solution {
            candidates: 1,
            ..Default::default()
        }
    }

    pub(super) fn step_dls(&mut self) -> Solution {
        if let Some(single) = self.single.take() {
            let arm = &single.arm;
            let base = self.anchor_space_transform(arm.base);
            let mut params = self.ik_params();
            params.max_error_step = arm.error_step();
            let goal = ChainGoal {
                position: self.scratch.local_targets[0],
                orientation: self.goal(0),
            };
            let report = self.solve_within_limits(params.max_iterations, |s, n| {
                let params = IkParams {
                    max_iterations: n,
                    ..params
                };
                arm.solve(&base, &mut s.rotations, goal, &params, &[], |_| 1.0)
            });
            self.single = Some(single);
            return Solution {
                iterations: report.iterations,
                ..Default::default()
            };
        }
        let tasks = self.effector_tasks();
        let targets = self.scratch.local_targets.clone();
        let params = self.ik_params();
        // The chains' joints, with the effectors that turn for their orientations (set once a
        // step, see `settle_goals`).
        let turning = !self.scratch.turning.is_empty();
        let joints = match turning {
            true => std::mem::take(&mut self.scratch.turning_joints),
            false => std::mem::take(&mut self.dls_joints),
        };
        let unlimited = vec![f64::INFINITY; joints.joints.len()];
        let freedom = RootFreedom::default();
        let report = self.solve_within_limits(params.max_iterations, |s, n| {
            let params = IkParams {
                max_iterations: n,
                ..params
            };
            s.solve_tasks(&tasks, &targets, &joints, &unlimited, freedom, &params)
        });
        match turning {
            true => self.scratch.turning_joints = joints,
            false => self.dls_joints = joints,
        }
        Solution {
            iterations: report.iterations,
            ..Default::default()
        }
    }
}
