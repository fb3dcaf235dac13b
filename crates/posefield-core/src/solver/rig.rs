//! The rig: what every character of one database, character and shared settings reads and none
//! changes: the database retargeted onto the character (the field data), the effectors and the
//! chains that move them, the neutral pose and default root, the gaze, the legs. Built once; a
//! lone [`Solver`](super::Solver) holds one, a [`SolverBatch`](super::SolverBatch) one for all
//! of its characters.

use std::sync::Arc;

use glam::{DQuat, DVec3};

use super::feet::{Footing, Leg};
use super::gaze::Gaze;
use super::ik::chain::Chain;
use super::ik::tasks::TaskJoints;
use super::ik::IkParams;
use super::match_rig::{HeadingRig, Matcher};
use super::root;
use super::settings::{RigSettings, StepSettings};
use super::setup::{self, ApfJoints, ArmReach, Effectors, SingleChain};
use crate::character::{Character, Slot};
use crate::database::PoseDatabase;
use crate::error::{Error, Result};
use crate::field::FieldData;
use crate::pose::{world_from_joints, Transform};
use crate::roles::LimbPart;
use crate::settings::Settings;
use crate::skeleton::Skeleton;

/// The importance kernel's radius grows with the number of effectors `m` as `m^RADIUS_GROWTH`
/// (distances between concatenated positions grow like `sqrt(m)` for unrelated poses; matching
/// several effectors at once earns a tighter kernel than that).
const RADIUS_GROWTH: f64 = 0.25;

/// A stance puts each foot this share of its hip's sideways offset further out.
const STANCE_OUTWARD: f64 = 0.2;

/// What every character of a database, character and shared settings reads (see the module's
/// doc). Spaces and units are the character body's (joint 0 its root), rig units.
#[derive(Debug)]
pub struct Rig {
    pub(super) db: Arc<PoseDatabase>,
    pub(super) character: Arc<Character>,
    pub(super) field: Arc<FieldData>,
    /// The settings the rig was made with (what decided it).
    pub(super) settings: RigSettings,
    pub(super) effectors: Effectors,
    /// One effector, root not solved: the fast path (arm chain, and the spine-extended one).
    pub(super) single: Option<SingleChain>,
    /// Several effectors or full body: the IK joints of the apf and dls solves.
    pub(super) apf_joints: ApfJoints,
    pub(super) dls_joints: TaskJoints,
    /// Full body: the feet that are not effectors, and where each stands in the neutral pose
    /// (heading frame).
    pub(super) legs: Vec<Leg>,
    pub(super) stance: Vec<Footing>,
    /// The lowest root height of the stored poses (rig units): full body comes no lower.
    pub(super) lowest_root: f64,
    /// Full body: each effector's mean position over the stored poses (root space): where a
    /// body faces its targets from.
    pub(super) reach_centre: Vec<DVec3>,
    /// Joints the apf IK moves (their field pull is slower: the IK moves them too).
    pub(super) ik_mask: Vec<bool>,
    /// How far one IK iteration moves an effector at most (a tenth of the longest reach).
    pub(super) error_step: f64,
    /// Local translations of the body; zero for the root.
    pub(super) translations: Vec<DVec3>,
    /// The joints below the root, parents first (every body joint but joint 0).
    pub(super) below_root: Vec<usize>,
    /// The neutral pose's local rotations (the stored pose nearest the mean).
    pub(super) neutral: Vec<DQuat>,
    /// The root a character starts from: `world_from_anchor`, `anchor_from_root`.
    pub(super) default_anchor: Transform,
    pub(super) default_root_in_anchor: Transform,
    /// The neutral pose's root in its heading frame.
    pub(super) standing: Transform,
    /// Per effector, its arm's base and reach (hands only), for the singularity measure.
    pub(super) arm_reach: Vec<Option<ArmReach>>,
    /// The look-at joint and what turns it (None when the body has no head).
    pub(super) gaze: Option<Gaze>,
    /// The recent-path lags of the field, in steps.
    pub(super) lags: Vec<usize>,
    /// The head is one of the effectors (the spine then carries it, not only helps the arms).
    pub(super) head_is_effector: bool,
    /// The match stage's parts (a three-point body over a database with a motion index).
    pub(super) matcher: Option<Matcher>,
    /// The learned heading's parts (a three-point body over a database with a heading model,
    /// `learned_heading` on).
    pub(super) heading: Option<HeadingRig>,
}

impl Rig {
    /// The rig of `db` on `character` under `settings`: the database's poses are retargeted
    /// onto the character here, once.
    pub fn new(
        db: Arc<PoseDatabase>,
        character: Arc<Character>,
        settings: &RigSettings,
    ) -> Result<Rig> {
        let field = Arc::new(Rig::field_data(&db, &character, settings)?);
        Rig::with_field(db, character, field, settings)
    }

    /// The field data a rig with these settings derives.
    pub fn field_data(
        db: &PoseDatabase,
        character: &Character,
        settings: &RigSettings,
    ) -> Result<FieldData> {
        settings.validate()?;
        let effectors = setup::effectors(db, character, settings)?;
        let feet = |s: &Slot| matches!(s, Slot::Limb(LimbPart::Foot, _));
        let slots: Vec<Slot> = effectors.slots.iter().map(|&i| db.effectors()[i]).collect();
        // Closeness over the upper body for hand tasks; over the whole body once legs matter.
        let legs = settings.full_body || slots.iter().any(feet);
        let shape: Vec<Slot> = if legs {
            Slot::body().collect()
        } else {
            Slot::upper_body().collect()
        };
        let margin = settings.limit_margin_deg.to_radians();
        Ok(FieldData::new(
            db,
            character,
            &shape,
            &effectors.slots,
            margin,
        ))
    }

    /// A rig on field data derived for the same database, character and effectors.
    pub fn with_field(
        db: Arc<PoseDatabase>,
        character: Arc<Character>,
        field: Arc<FieldData>,
        settings: &RigSettings,
    ) -> Result<Rig> {
        settings.validate()?;
        let effectors = setup::effectors(&db, &character, settings)?;
        if field.effectors != effectors.slots
            || field.reference.len() != character.body().skeleton().len()
        {
            return Err(Error::invalid(
                "field data derived for other effectors or another character",
            ));
        }
        let skeleton = character.body().skeleton();
        let ik = IkSetup::new(skeleton, &effectors, settings)?;
        let mut translations = skeleton.offsets().to_vec();
        translations[0] = DVec3::ZERO;
        let neutral = field.stored.row(field.neutral).to_vec();
        let up = skeleton.up().vector();
        let standing =
            root::root_in_ground(field.tilt_reference, field.root_heights[field.neutral], up);
        let (default_anchor, default_root_in_anchor) = default_root(standing, skeleton, settings);
        let head = skeleton.roles().head;
        let rig = Rig {
            matcher: Matcher::of(settings, &db, &character, &effectors.joints),
            heading: HeadingRig::of(settings, &db, &character, &effectors.joints),
            gaze: Gaze::of(&character, &neutral, settings)?,
            arm_reach: effectors
                .joints
                .iter()
                .map(|&e| ArmReach::of(skeleton, e))
                .collect(),
            stance: stance(skeleton, &neutral, standing, &ik.legs),
            lowest_root: field
                .root_heights
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
            reach_centre: match settings.full_body {
                true => reach_centre(&field),
                false => Vec::new(),
            },
            lags: lags(&field, settings.frame_time_s),
            head_is_effector: head.is_some_and(|h| effectors.joints.contains(&h)),
            single: ik.single,
            apf_joints: ik.apf_joints,
            dls_joints: ik.dls_joints,
            legs: ik.legs,
            ik_mask: ik.ik_mask,
            error_step: ik.error_step,
            below_root: (1..skeleton.len()).collect(),
            translations,
            neutral,
            default_anchor,
            default_root_in_anchor,
            standing,
            effectors,
            field,
            settings: settings.clone(),
            character,
            db,
        };
        Ok(rig)
    }

    /// The database.
    pub fn database(&self) -> &Arc<PoseDatabase> {
        &self.db
    }

    /// The character the rig animates.
    pub fn character(&self) -> &Arc<Character> {
        &self.character
    }

    /// The skeleton a step moves: the character's compact body (joint 0 its root).
    pub fn skeleton(&self) -> &Skeleton {
        self.character.body().skeleton()
    }

    /// The shared field data.
    pub fn field(&self) -> &Arc<FieldData> {
        &self.field
    }

    /// The settings the rig was made with.
    pub fn settings(&self) -> &RigSettings {
        &self.settings
    }

    /// The effector joints (of the body), in target order.
    pub fn effectors(&self) -> &[usize] {
        &self.effectors.joints
    }

    /// The effector joints of the character's rig, in target order.
    pub fn effector_joints(&self) -> Vec<usize> {
        let full = self.character.body().full_joints();
        self.effectors.joints.iter().map(|&j| full[j]).collect()
    }

    /// The heading frame under `world_from_root` (what
    /// [`RootInput::Ground`](super::RootInput::Ground) takes): its point dropped onto this rig's
    /// floor, turned to the character's heading.
    pub fn ground_under(&self, world_from_root: Transform) -> Transform {
        let up = self.up();
        let floor = self.settings.floor_cm / self.cm();
        let p = world_from_root.translation;
        let heading = self.character.heading(world_from_root.rotation);
        Transform::new(heading, p - up * (p.dot(up) - floor))
    }

    /// The look-at joint and its forward axis (None when the body has no head).
    pub fn gaze(&self) -> Option<&Gaze> {
        self.gaze.as_ref()
    }

    /// The up axis.
    pub(super) fn up(&self) -> DVec3 {
        self.skeleton().up().vector()
    }

    /// Centimetres per rig unit.
    pub(super) fn cm(&self) -> f64 {
        self.skeleton().cm_per_unit()
    }

    /// The IK's parameters under `settings`, in rig units; the largest correction per iteration
    /// a tenth of the longest effector chain's reach.
    pub(super) fn ik_params(&self, settings: &StepSettings) -> IkParams {
        let cm = self.cm();
        IkParams {
            damping: settings.damping_cm / cm,
            tolerance: settings.tolerance_cm / cm,
            max_iterations: settings.max_iterations,
            max_step: settings.max_ik_step_deg.to_radians(),
            max_error_step: self.error_step,
            clamp_to_reach: false,
        }
    }

    /// The importance kernel's radius (rig units) for `effectors` targets.
    pub(super) fn kernel_radius(&self, settings: &StepSettings, effectors: usize) -> f64 {
        settings.radius_cm / self.cm() * (effectors as f64).powf(RADIUS_GROWTH)
    }

    /// Whether a character under `settings` keeps its body within the learned limits: the
    /// `limits` setting, on a character of a rig the library showed.
    pub fn limits_on(&self, settings: &StepSettings) -> bool {
        settings.limits && self.field.limits_learned
    }

    /// The IK chain of the first effector (without spine help).
    pub fn chain(&self) -> Chain {
        self.single
            .as_ref()
            .map(|single| single.arm.clone())
            .unwrap_or_else(|| {
                setup::effector_chain(
                    self.skeleton(),
                    self.effectors.joints[0],
                    self.settings.clavicle_weight,
                )
                .expect("checked at construction")
            })
    }
}

/// Each effector's mean position over the stored poses (root space).
fn reach_centre(field: &FieldData) -> Vec<DVec3> {
    let all = field.positions.flat();
    let m = field.effectors.len().max(1);
    let poses = (all.len() / m).max(1) as f64;
    (0..field.effectors.len())
        .map(|e| all.iter().skip(e).step_by(m).sum::<DVec3>() / poses)
        .collect()
}

/// The history lags of `field` in steps of `frame_time_s`.
fn lags(field: &FieldData, frame_time_s: f64) -> Vec<usize> {
    field
        .lags_s
        .iter()
        .map(|&s| ((s / frame_time_s).round() as usize).max(1))
        .collect()
}

/// The chains, joints and weights the IK moves.
struct IkSetup {
    single: Option<SingleChain>,
    apf_joints: ApfJoints,
    dls_joints: TaskJoints,
    legs: Vec<Leg>,
    ik_mask: Vec<bool>,
    error_step: f64,
}

impl IkSetup {
    fn new(skeleton: &Skeleton, effectors: &Effectors, settings: &RigSettings) -> Result<IkSetup> {
        let chains: Vec<Chain> = effectors
            .joints
            .iter()
            .map(|&e| setup::effector_chain(skeleton, e, settings.clavicle_weight))
            .collect::<Result<_>>()?;
        let extended: Vec<Chain> = chains
            .iter()
            .map(|c| setup::spine_extended(skeleton, c, settings.spine_ik_weight))
            .collect();
        // Free feet are carried by their own legs' IK after the upper body's (see legs.rs).
        let legs: Vec<Leg> = if settings.full_body {
            setup::free_feet(skeleton, &effectors.joints)
                .into_iter()
                .map(|(chain, toe)| Leg { chain, toe })
                .collect()
        } else {
            Vec::new()
        };
        let apf_joints = setup::union_joints(skeleton, &extended);
        let dls_joints = setup::union_joints(skeleton, &chains).task;
        let single = (effectors.joints.len() == 1 && !settings.full_body).then(|| SingleChain {
            arm: chains[0].clone(),
            reach: extended[0].clone(),
        });
        let ik_joints: &[usize] = match &single {
            Some(single) => &single.reach.joints,
            None => &apf_joints.task.joints,
        };
        // The legs the feet's IK carries count as IK joints too: the field turns them as slowly.
        let ik_mask = (0..skeleton.len())
            .map(|j| ik_joints.contains(&j) || legs.iter().any(|leg| leg.holds(j)))
            .collect();
        let error_step = 0.1 * chains.iter().map(|c| c.reach).fold(1e-9, f64::max);
        Ok(IkSetup {
            single,
            apf_joints,
            dls_joints,
            legs,
            ik_mask,
            error_step,
        })
    }
}

/// Where each free foot stands (anchor space, the body standing at `standing`): under its hip,
/// a little outward, at the neutral pose's ankle height, the foot turned as in the neutral pose.
/// The footing a step goes to, turned and moved with the body.
fn stance(
    skeleton: &Skeleton,
    neutral: &[DQuat],
    standing: Transform,
    legs: &[Leg],
) -> Vec<Footing> {
    let mut frames = vec![Transform::IDENTITY; skeleton.len()];
    let mut translations = skeleton.offsets().to_vec();
    translations[0] = DVec3::ZERO;
    world_from_joints(skeleton.parents(), neutral, &translations, &mut frames);
    let at = |j: usize| standing.mul(&frames[j]);
    let up = skeleton.up().vector();
    let centre = standing.translation - up * standing.translation.dot(up);
    legs.iter()
        .map(|leg| {
            let (hip, foot) = (at(leg.chain.joints[0]), at(leg.chain.effector));
            let under_hip = hip.translation - up * hip.translation.dot(up);
            let outward = (under_hip - centre) * STANCE_OUTWARD;
            Footing {
                position: under_hip + outward + up * foot.translation.dot(up),
                foot: foot.rotation,
                toe: leg.toe.map_or(foot.rotation, |t| at(t).rotation),
            }
        })
        .collect()
}

/// The anchor and the root in it a character starts from: standing at the neutral pose's height
/// and tilt on the floor (full-body mode solves them from there), or that root given.
fn default_root(
    standing: Transform,
    skeleton: &Skeleton,
    settings: &RigSettings,
) -> (Transform, Transform) {
    let up = skeleton.up().vector();
    let floor = Transform::new(
        DQuat::IDENTITY,
        up * settings.floor_cm / skeleton.cm_per_unit(),
    );
    if settings.full_body {
        (floor, standing)
    } else {
        (floor.mul(&standing), Transform::IDENTITY)
    }
}
