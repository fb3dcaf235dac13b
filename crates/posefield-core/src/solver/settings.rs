//! Solver settings: every field documented with its unit and default.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Which solver runs. All share the same interface and work budget.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Potential-field guided IK: candidates attract the whole body, DLS makes the effector meet
    /// the target.
    Apf,
    /// Classical damped least squares on the effector chain; the rest of the body stays at the
    /// neutral pose.
    Dls,
    /// The stored pose whose effector is nearest the target; no IK.
    Nearest,
}

impl Method {
    /// Parses "apf", "dls" or "nearest".
    pub fn parse(text: &str) -> Result<Method> {
        match text.trim().to_ascii_lowercase().as_str() {
            "apf" => Ok(Method::Apf),
            "dls" => Ok(Method::Dls),
            "nearest" => Ok(Method::Nearest),
            other => Err(Error::invalid(format!(
                "method '{other}' unknown; methods are: apf, dls, nearest"
            ))),
        }
    }

    /// "apf", "dls" or "nearest".
    pub fn name(self) -> &'static str {
        match self {
            Method::Apf => "apf",
            Method::Dls => "dls",
            Method::Nearest => "nearest",
        }
    }
}

/// How a [`Solver`](super::Solver) steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SolverSettings {
    /// The method. Default `apf`.
    pub method: Method,
    /// The effector (joint or role name, one of the database's effectors). Default: the
    /// database's first effector. Ignored when `effectors` is given.
    pub effector: Option<String>,
    /// Several effectors at once (joint or role names among the database's effectors); each
    /// step then takes one target per effector. Default: empty (just `effector`).
    pub effectors: Vec<String>,
    /// Weight of each of `effectors` (how much meeting its target matters relative to the
    /// others). Default: 1 each.
    pub effector_weights: Vec<f64>,
    /// Full-body mode: the root is solved (height and tilt, and heading unless given), pulled by
    /// the candidates, and feet that are not effectors stay planted until a step is needed.
    /// Default false.
    pub full_body: bool,
    /// Full body: weight of the root's height in the IK (lets a low reach crouch). Default 0.5.
    pub root_height_weight: f64,
    /// Full body: weight of the root's tilt in the IK (lets a far reach lean). Default 0.05.
    pub root_tilt_weight: f64,
    /// Full body: height of the floor along the up axis, cm. Default 0.
    pub floor_cm: f64,
    /// Full body: a planted foot steps when the hip has moved this far from it along the floor,
    /// cm. Default 25.
    pub step_distance_cm: f64,
    /// Full body: how fast a foot moves when it steps, cm/s. Default 150.
    pub step_speed_cm_s: f64,
    /// Full body: weight of keeping a planted foot in place, relative to the effectors.
    /// Default 1.
    pub planted_foot_weight: f64,
    /// IK iterations per step at most: the fixed work budget. Default 20.
    pub max_iterations: usize,
    /// IK stops when the effector is this close to the target, cm. Default 0.005.
    pub tolerance_cm: f64,
    /// DLS damping λ, cm. Default 1.5.
    pub damping_cm: f64,
    /// Largest rotation of one joint in one IK iteration, degrees. Default 20.
    pub max_ik_step_deg: f64,
    /// Candidates are the stored poses whose effector lies within this of the target (beyond the
    /// nearest one), cm. Default 8.
    pub radius_cm: f64,
    /// Pose closeness scale of the importance (RMS over the upper body), cm. Default 8.
    pub pose_sigma_cm: f64,
    /// Path closeness scale of the importance, cm: candidates whose effector came in the library
    /// by the path the target came by (over the database's history lags) weigh more. Default 5.
    pub history_sigma_cm: f64,
    /// At most this many candidates attract at once. Default 24.
    pub top_k: usize,
    /// Time constant of the field's pull, seconds: after this long the pose has covered 63% of the
    /// way to the blended candidates. Default 0.06.
    pub field_time_constant_s: f64,
    /// Largest joint rotation speed the field may cause, degrees per second. Default 360.
    pub max_field_speed_deg_s: f64,
    /// The IK step gain rises from `ik_gain_far` (error ≥ `ik_blend_cm`) to 1 (error 0): IK does
    /// not simply override the field while the effector is far. Default 0.35.
    pub ik_gain_far: f64,
    /// Error (cm) at and beyond which the IK step gain is `ik_gain_far`. Default 30.
    pub ik_blend_cm: f64,
    /// Weight of the clavicle in the arm's IK (the shoulder and elbow have 1). Default 0.3.
    pub clavicle_weight: f64,
    /// apf only: weight of the spine joints in the IK (0 keeps the IK on the arm). A small weight
    /// lets the torso lean in when the arm alone cannot reach. Default 0.1.
    pub spine_ik_weight: f64,
    /// apf only: largest rotation speed the IK may give the spine joints when they only help the
    /// arms, degrees per second. Default 120.
    pub max_spine_ik_speed_deg_s: f64,
    /// apf: largest rotation speed of any joint the IK moves, the field's pull included, degrees
    /// per second: a target moving faster than the body can follow smoothly is met a frame later
    /// rather than with a pop. Default 540.
    pub max_ik_speed_deg_s: f64,
    /// apf: when that speed limit leaves an effector farther than this from its target, cm, the
    /// limit is lifted for the rest of the step (meeting the target matters more). Default 0.25.
    pub catch_up_cm: f64,
    /// apf: the hard limit, even when catching up: no joint the IK moves turns faster, degrees
    /// per second. Default 600 (the evaluation protocol's pop speed).
    pub max_joint_speed_deg_s: f64,
    /// apf only: largest rotation speed the field may give the IK chain's joints, degrees per
    /// second (the IK moves them too; this keeps the sum smooth). Default 180.
    pub max_chain_field_speed_deg_s: f64,
    /// Seconds between steps (the clip's frame time in evaluations). Default 1/30.
    pub frame_time_s: f64,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            method: Method::Apf,
            effector: None,
            effectors: Vec::new(),
            effector_weights: Vec::new(),
            full_body: false,
            root_height_weight: 0.5,
            root_tilt_weight: 0.05,
            floor_cm: 0.0,
            step_distance_cm: 25.0,
            step_speed_cm_s: 150.0,
            planted_foot_weight: 1.0,
            max_iterations: 20,
            tolerance_cm: 0.005,
            damping_cm: 1.5,
            max_ik_step_deg: 20.0,
            radius_cm: 8.0,
            pose_sigma_cm: 8.0,
            history_sigma_cm: 5.0,
            top_k: 24,
            field_time_constant_s: 0.06,
            max_field_speed_deg_s: 360.0,
            ik_gain_far: 0.35,
            ik_blend_cm: 30.0,
            clavicle_weight: 0.3,
            spine_ik_weight: 0.1,
            max_chain_field_speed_deg_s: 180.0,
            max_spine_ik_speed_deg_s: 120.0,
            max_ik_speed_deg_s: 540.0,
            catch_up_cm: 0.25,
            max_joint_speed_deg_s: 600.0,
            frame_time_s: 1.0 / 30.0,
        }
    }
}

impl SolverSettings {
    /// Checks every range; the message names the setting.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("tolerance_cm", self.tolerance_cm),
            ("damping_cm", self.damping_cm),
            ("max_ik_step_deg", self.max_ik_step_deg),
            ("radius_cm", self.radius_cm),
            ("pose_sigma_cm", self.pose_sigma_cm),
            ("history_sigma_cm", self.history_sigma_cm),
            ("field_time_constant_s", self.field_time_constant_s),
            ("max_field_speed_deg_s", self.max_field_speed_deg_s),
            (
                "max_chain_field_speed_deg_s",
                self.max_chain_field_speed_deg_s,
            ),
            ("max_spine_ik_speed_deg_s", self.max_spine_ik_speed_deg_s),
            ("max_ik_speed_deg_s", self.max_ik_speed_deg_s),
            ("catch_up_cm", self.catch_up_cm),
            ("max_joint_speed_deg_s", self.max_joint_speed_deg_s),
            ("ik_blend_cm", self.ik_blend_cm),
            ("step_distance_cm", self.step_distance_cm),
            ("step_speed_cm_s", self.step_speed_cm_s),
            ("planted_foot_weight", self.planted_foot_weight),
            ("frame_time_s", self.frame_time_s),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(format!(
                    "setting {name} must be a positive number, got {v}"
                )));
            }
        }
        let unit = [
            ("ik_gain_far", self.ik_gain_far),
            ("clavicle_weight", self.clavicle_weight),
        ];
        for (name, v) in unit {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return Err(Error::invalid(format!(
                    "setting {name} must be in (0, 1], got {v}"
                )));
            }
        }
        if !(self.spine_ik_weight.is_finite() && (0.0..=1.0).contains(&self.spine_ik_weight)) {
            return Err(Error::invalid(format!(
                "setting spine_ik_weight must be in [0, 1], got {}",
                self.spine_ik_weight
            )));
        }
        let weights_ok = self
            .effector_weights
            .iter()
            .all(|w| w.is_finite() && *w > 0.0);
        if !weights_ok
            || (!self.effector_weights.is_empty()
                && self.effector_weights.len() != self.effectors.len())
        {
            return Err(Error::invalid(format!(
                "effector_weights must be positive, one per effector ({} effectors, {} weights)",
                self.effectors.len(),
                self.effector_weights.len()
            )));
        }
        for (name, v) in [
            ("root_height_weight", self.root_height_weight),
            ("root_tilt_weight", self.root_tilt_weight),
        ] {
            if !(v.is_finite() && (0.0..=10.0).contains(&v)) {
                return Err(Error::invalid(format!(
                    "setting {name} must be in [0, 10], got {v}"
                )));
            }
        }
        if !self.floor_cm.is_finite() {
            return Err(Error::invalid("setting floor_cm must be finite"));
        }
        if self.max_iterations == 0 || self.max_iterations > 10_000 || self.top_k == 0 {
            return Err(Error::invalid(
                "settings max_iterations (1..10000) and top_k (>= 1) are out of range",
            ));
        }
        Ok(())
    }
}
