//! The learned joint limits in a step ([`crate::limits`]): after the IK, the body is projected
//! into its limits; where that moved an effector off its target, the IK goes on from there under
//! the limits, and the step's last projection leaves every joint within them whatever the
//! targets ask.

use super::ik::IkReport;
use super::Solver;

impl Solver {
    /// Whether this solver keeps the body within the learned limits: the `limits` setting, on a
    /// character of a rig the library showed ([`FieldData::limits_learned`](crate::field::FieldData)).
    pub fn limits_on(&self) -> bool {
        self.settings.limits && self.field.limits_learned
    }

    /// Moves every body joint into its learned limits (when the limits are on); true when one
    /// moved.
    pub(super) fn enforce_limits(&mut self) -> bool {
        if !self.limits_on() {
            return false;
        }
        let skeleton = self.character.body().skeleton();
        let model = &mut self.scratch.model;
        // A free foot's leg is placed by its own IK on the footing, the sole on the floor: the
        // contact and the floor win over the limits there (projecting the hip or knee would slide
        // the planted foot, the ankle or toe tip it into the floor).
        let feet = &self.feet;
        let leg = |j: usize| {
            feet.iter()
                .any(|f| f.chain.joints.contains(&j) || f.chain.effector == j || f.toe == Some(j))
        };
        let free = |j: usize| j != 0 && !leg(j);
        self.field
            .limits
            .project(skeleton, &mut self.rotations, model, free)
    }

    /// Moves `joints` (and no other) into their learned limits, when the limits are on; true
    /// when one moved. For a stage that turns only those (the look-at's neck and head).
    pub(super) fn enforce_limits_of(&mut self, joints: &[usize]) -> bool {
        if !self.limits_on() {
            return false;
        }
        let skeleton = self.character.body().skeleton();
        let model = &mut self.scratch.model;
        self.field
            .limits
            .project(skeleton, &mut self.rotations, model, |j| {
                joints.contains(&j)
            })
    }

    /// `solve` (`iterations` at most), then the limits: where the IK's result lies outside
    /// them, it is projected onto them and the IK goes on one iteration at a time, each projected
    /// again (a projected descent that slides along the limits), `iterations` more at most.
    pub(super) fn solve_within_limits(
        &mut self,
        iterations: usize,
        mut solve: impl FnMut(&mut Solver, usize) -> IkReport,
    ) -> IkReport {
        let mut report = solve(self, iterations);
        for _ in 0..iterations {
            if !self.enforce_limits() {
                return report;
            }
            report = report.then(solve(self, 1));
        }
        self.enforce_limits();
        report
    }

    /// How far (degrees) the worst body joint lies outside its learned limits now (0 inside),
    /// whether the limits are on or not.
    pub fn limit_excess_deg(&mut self) -> f64 {
        let skeleton = self.character.body().skeleton();
        let model = &mut self.scratch.model;
        self.field
            .limits
            .excess(skeleton, &self.rotations, model)
            .to_degrees()
    }
}
