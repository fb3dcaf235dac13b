//! Solver settings, split by who owns them: [`RigSettings`], which every character of a rig
//! shares (they decide the rig: its effectors and their chains, the body's frame of motion, the
//! gaze, the floor, the limits' margin), and [`StepSettings`], each character's own (how it
//! steps). [`SolverSettings`] holds the two side by side as front ends take them: one flat
//! namespace of names (Python keywords, `--flags`, the ABI's JSON). Every field is documented
//! with its unit and default.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::error::{list_choices, Error, Result};
use crate::settings::{define_settings, SettingInfo, Settings};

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
    /// Every method, in the order reports list them.
    pub const ALL: [Method; 3] = [Method::Apf, Method::Dls, Method::Nearest];

    /// Parses "apf", "dls" or "nearest".
    pub fn parse(text: &str) -> Result<Method> {
        let lower = text.trim().to_ascii_lowercase();
        Method::ALL
            .into_iter()
            .find(|m| m.name() == lower)
            .ok_or_else(|| {
                Error::invalid(format!(
                    "method '{lower}' unknown; methods are: {}",
                    list_choices(Method::ALL.map(Method::name))
                ))
            })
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

define_settings! {
    /// What every character of one rig shares: they decide the [`Rig`](super::Rig) (its field
    /// data, chains, default root, target history and gaze), so a character cannot have its own.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    #[serde(default)]
    pub struct RigSettings {
        /// The effector (joint or role name, one of the database's effectors); default the database's first. Ignored when effectors is given.
        effector: Option<String> = None, "";
        /// Several effectors at once (joint or role names among the database's effectors); each step then takes one target per effector.
        effectors: Vec<String> = Vec::new(), "";
        /// Weight of each of effectors (how much meeting its target matters relative to the others); default 1 each.
        effector_weights: Vec<f64> = Vec::new(), "";
        /// Full-body mode: the root is solved (height and tilt; heading and floor position too with free_root), pulled by the candidates, and feet that are not effectors stay planted until a step is needed.
        full_body: bool = false, "";
        /// Full body with the head and both hands as effectors and a free root: the legs (and where the clip's feet stand) come from the database's motion index, the library clip whose trackers' recent path fits best played on. Off by default: on people outside the library it loses to the stepping legs (see the README).
        motion_matching: bool = false, "";
        /// Full body with the head and both hands as effectors, a free root and the head's orientation given (a headset's): the root faces the database's learned heading (a ridge regression of the body's heading relative to the head's on the trackers' last second, fitted at build time; databases built before it have none and keep the old heading), smoothed, in the stepping path and as the match's alignment. On by default: leaving one CMU subject out it cuts the stepping body's pooled MPJPE from 17.3 to 16.0 cm (see the README).
        learned_heading: bool = true, "";
        /// Full body: height of the floor along the up axis.
        floor_cm: f64 = 0.0, "cm", Finite;
        /// Weight of the clavicle in the arm's IK (the shoulder and elbow have 1).
        clavicle_weight: f64 = 0.3, "", Share;
        /// apf: weight of the spine joints in the IK (0 keeps the IK on the arm); a small weight lets the torso lean in when the arm alone cannot reach.
        spine_ik_weight: f64 = 0.05, "", Fraction;
        /// Seconds between steps (the clip's frame time in evaluations).
        frame_time_s: f64 = 1.0 / 30.0, "s", Positive;
        /// The joint (or role) whose forward axis a step's look-at point turns; default the head.
        look_at_joint: Option<String> = None, "";
        /// The look-at joint's forward axis in its own frame (x, y, z); default the character's forward direction in that joint's frame in the rest pose.
        look_at_axis: Vec<f64> = Vec::new(), "";
        /// The learned limits are widened by this much beyond what the library shows (its swing cells and twist bins are 5 degrees wide): people the library never saw reach a little beyond its actors (20 keeps 99.8% of the frames of CMU subjects outside a library within them, left and right pooled).
        limit_margin_deg: f64 = 20.0, "deg", NonNegative;
    }
}

define_settings! {
    /// How one character steps: what each character of a rig may have its own of.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    #[serde(default)]
    pub struct StepSettings {
        /// The method: apf, dls or nearest.
        method: Method = Method::Apf, "";
        /// Full body: a step given no root solves the root's heading and its point on the floor too (toward where the candidates put them, at a body's turning and walking speed), instead of keeping them.
        free_root: bool = false, "";
        /// Full body: weight of the root's height in the IK (lets a low reach crouch).
        root_height_weight: f64 = 0.1, "", Weight;
        /// Full body: weight of the root's tilt in the IK (lets a far reach lean).
        root_tilt_weight: f64 = 0.05, "", Weight;
        /// Full body: time constant of the root's pull toward the candidates' height and tilt (slower than the joints': a body's weight moves slowly).
        root_time_constant_s: f64 = 0.5, "s", Positive;
        /// Full body: a planted foot steps when the hip has moved this far from it along the floor.
        step_distance_cm: f64 = 25.0, "cm", Positive;
        /// Full body: how fast a foot moves when it steps (at least; faster under a fast body, so that a run's feet keep up with it).
        step_speed_cm_s: f64 = 150.0, "cm/s", Positive;
        /// Full body: weight of keeping a planted foot in place, relative to the effectors.
        planted_foot_weight: f64 = 1.0, "", Positive;
        /// IK iterations per step at most: the fixed work budget.
        max_iterations: usize = 20, "";
        /// IK stops when the effector is this close to the target.
        tolerance_cm: f64 = 0.005, "cm", Positive;
        /// DLS damping λ.
        damping_cm: f64 = 1.5, "cm", Positive;
        /// Largest rotation of one joint in one IK iteration.
        max_ik_step_deg: f64 = 20.0, "deg", Positive;
        /// Candidates are the stored poses whose effector lies within this of the target (beyond the nearest one).
        radius_cm: f64 = 8.0, "cm", Positive;
        /// Pose closeness scale of the importance (RMS over the upper body).
        pose_sigma_cm: f64 = 6.0, "cm", Positive;
        /// Path closeness scale of the importance: candidates whose effector came by the path the target came by weigh more.
        history_sigma_cm: f64 = 4.0, "cm", Positive;
        /// A target path unlike every stored one (a user's drag rather than a person's motion) widens the path scale to this many times the best candidate's path distance (0 keeps it fixed).
        history_widen: f64 = 2.0, "", NonNegative;
        /// At most this many candidates attract at once.
        top_k: usize = 24, "";
        /// Time constant of the field's pull: after this long the pose has covered 63% of the way to the (smoothed) blend of the candidates.
        field_time_constant_s: f64 = 0.04, "s", Positive;
        /// Time constant of the low-pass on the candidates' blend before the pull (0 for none): two cascaded stages keep the pose's velocity continuous when candidates change.
        field_smoothing_s: f64 = 0.04, "s", NonNegative;
        /// Largest joint rotation speed the field may cause.
        max_field_speed_deg_s: f64 = 360.0, "deg/s", Positive;
        /// The IK step gain rises from this (error at or beyond ik_blend_cm) to 1 (error 0): IK does not simply override the field while the effector is far.
        ik_gain_far: f64 = 0.35, "", Share;
        /// Error at and beyond which the IK step gain is ik_gain_far.
        ik_blend_cm: f64 = 30.0, "cm", Positive;
        /// apf: largest rotation speed the field may give the IK chain's joints (the IK moves them too; this keeps the sum smooth).
        max_chain_field_speed_deg_s: f64 = 180.0, "deg/s", Positive;
        /// apf: largest rotation speed the IK may give the spine joints when they only help the arms.
        max_spine_ik_speed_deg_s: f64 = 400.0, "deg/s", Positive;
        /// apf: largest rotation speed of any joint the IK moves, the field's pull included: a target moving faster than smooth motion allows is met a frame later rather than with a pop.
        max_ik_speed_deg_s: f64 = 540.0, "deg/s", Positive;
        /// apf: when that speed limit leaves an effector farther than this from its target, the limit is lifted for the rest of the step.
        catch_up_cm: f64 = 0.25, "cm", Positive;
        /// apf: the hard limit, even when catching up: no joint the IK moves turns faster (the evaluation protocol's pop speed), but in a step where a target jumped (moved faster than 20 m/s: a tracker lost and found again), which is met at once.
        max_joint_speed_deg_s: f64 = 600.0, "deg/s", Positive;
        /// Orientation closeness scale of the importance: a candidate whose effector is turned this far from a step's orientation goal weighs e^-1/2 of one that matches it.
        orientation_sigma_deg: f64 = 20.0, "deg", Positive;
        /// Look-at: within this angle of the body's gaze the neck and head turn; beyond it the chest helps, up to its limits.
        look_at_cone_deg: f64 = 70.0, "deg", Positive;
        /// Every method keeps each body joint's rotation (relative to its parent's) within the range the library shows (learned at build time), on a character of a rig the library holds (another rig's canonical twists differ, so there they stay off); false turns the limits off, for comparison.
        limits: bool = true, "";
    }
}

/// Every solver setting: the rig's and the character's, as one flat set of names.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolverSettings {
    /// What every character of the rig shares.
    #[serde(flatten)]
    pub rig: RigSettings,
    /// The character's own.
    #[serde(flatten)]
    pub step: StepSettings,
}

/// Every solver setting's description: the rig's, then the character's.
const ALL: [SettingInfo; RigSettings::INFO.len() + StepSettings::INFO.len()] =
    crate::settings::concat(RigSettings::INFO, StepSettings::INFO);

impl Settings for SolverSettings {
    const KIND: &'static str = "solver";
    const FIELDS: &'static [SettingInfo] = &ALL;

    fn validate(&self) -> Result<()> {
        self.rig.validate()?;
        self.step.validate()?;
        self.step.check_on(&self.rig)
    }
}

impl Settings for RigSettings {
    const KIND: &'static str = "solver";
    const FIELDS: &'static [SettingInfo] = Self::INFO;

    fn validate(&self) -> Result<()> {
        self.check_ranges()?;
        self.check_effector_weights()
    }
}

impl Settings for StepSettings {
    const KIND: &'static str = "solver";
    const FIELDS: &'static [SettingInfo] = Self::INFO;

    fn validate(&self) -> Result<()> {
        self.check_ranges()?;
        if self.max_iterations == 0 || self.max_iterations > 10_000 || self.top_k == 0 {
            return Err(Error::invalid(
                "settings max_iterations (1..10000) and top_k (>= 1) are out of range",
            ));
        }
        Ok(())
    }
}

impl SolverSettings {
    /// The settings of `method`, every other at its default.
    pub fn of(method: Method) -> SolverSettings {
        let mut settings = SolverSettings::default();
        settings.step.method = method;
        settings
    }
}

impl RigSettings {
    /// Whether `name` is a setting every character of a rig shares.
    pub fn shares(name: &str) -> bool {
        RigSettings::INFO.iter().any(|f| f.name == name)
    }

    /// A rig's settings: `given` (a JSON object of setting names to values) merged into the
    /// defaults. A setting each character has of its own is refused, naming it, then `goes`
    /// (where a caller gives it instead), then the rig's settings.
    pub fn merged_refusing_own(given: &Map<String, Value>, goes: &str) -> Result<RigSettings> {
        let own = |name: &str| StepSettings::INFO.iter().any(|f| f.name == name);
        let misplaced: Vec<&str> = given
            .keys()
            .map(String::as_str)
            .filter(|k| own(k))
            .collect();
        if !misplaced.is_empty() {
            let rig: Vec<&str> = RigSettings::INFO.iter().map(|f| f.name).collect();
            return Err(Error::invalid(format!(
                "{} each character's own{goes}; a rig's settings are: {}",
                match misplaced.len() {
                    1 => format!("setting {} is", misplaced[0]),
                    _ => format!("settings {} are", misplaced.join(", ")),
                },
                rig.join(", ")
            )));
        }
        RigSettings::merged(given)
    }

    fn check_effector_weights(&self) -> Result<()> {
        let positive = self
            .effector_weights
            .iter()
            .all(|w| w.is_finite() && *w > 0.0);
        let one_each =
            self.effector_weights.is_empty() || self.effector_weights.len() == self.effectors.len();
        if positive && one_each {
            return Ok(());
        }
        Err(Error::invalid(format!(
            "effector_weights must be positive, one per effector ({} effectors, {} weights)",
            self.effectors.len(),
            self.effector_weights.len()
        )))
    }
}

impl StepSettings {
    /// Checks these settings suit a character of a rig made with `rig`.
    pub fn check_on(&self, rig: &RigSettings) -> Result<()> {
        if self.free_root && !rig.full_body {
            return Err(Error::invalid("setting free_root needs full_body"));
        }
        Ok(())
    }

    /// These settings with `given` (a JSON object of setting names to values) merged in, for
    /// one character of a rig made with `rig`: a setting every character shares is refused,
    /// naming it.
    pub fn merged_for(
        &self,
        rig: &RigSettings,
        given: &Map<String, Value>,
    ) -> Result<StepSettings> {
        let names = RigSettings::INFO.iter().map(|f| f.name);
        let shared: Vec<&str> = names.filter(|name| given.contains_key(*name)).collect();
        if !shared.is_empty() {
            return Err(Error::invalid(format!(
                "{} cannot change per character (every character of a rig shares {}); make \
                 another rig for other values",
                list_choices(shared),
                list_choices(RigSettings::INFO.iter().map(|f| f.name))
            )));
        }
        let merged = SolverSettings::merged_onto(
            &SolverSettings {
                rig: rig.clone(),
                step: self.clone(),
            },
            given,
        )?;
        Ok(merged.step)
    }
}
