//! Putting a solver together: the character (the database's own, or any other: the database is
//! retargeted onto it once, here), its effectors, chains and joint weights, the field data, and
//! the neutral pose and default root it starts from.

use std::collections::VecDeque;
use std::sync::Arc;

use glam::{DQuat, DVec3};

use super::feet::{Foot, Footing};
use super::ik::chain::Chain;
use super::ik::tasks::TaskJoints;
use super::look_at::Gaze;
use super::setup::{self, ApfJoints, ArmReach, Effectors, SingleChain};
use super::{root, Scratch, Solver, SolverSettings};
use crate::character::{Character, Slot};
use crate::database::PoseDatabase;
use crate::error::{Error, Result};
use crate::field::FieldData;
use crate::pose::{world_from_joints, Transform};
use crate::roles::LimbPart;
use crate::settings::Settings;
use crate::skeleton::Skeleton;

impl Solver {
    /// A solver on `db` animating its default character, starting at the neutral pose.
    pub fn new(db: Arc<PoseDatabase>, settings: SolverSettings) -> Result<Solver> {
        let character = Arc::new(db.character().clone());
        Solver::with_character(db, character, settings)
    }

    /// A solver on `db` animating `character` (any rig with the database's effectors): the
    /// database's poses are retargeted onto it once, here.
    pub fn with_character(
        db: Arc<PoseDatabase>,
        character: Arc<Character>,
        settings: SolverSettings,
    ) -> Result<Solver> {
        let field = Arc::new(Solver::field_data(&db, &character, &settings)?);
        Solver::with_field(db, character, field, settings)
    }

    /// The field data a solver with these settings derives (shareable between solvers of the same
    /// database, character and effectors).
    pub fn field_data(
        db: &PoseDatabase,
        character: &Character,
        settings: &SolverSettings,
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

    /// A solver sharing derived field data with others on the same database, character and
    /// effectors.
    pub fn with_field(
        db: Arc<PoseDatabase>,
        character: Arc<Character>,
        field: Arc<FieldData>,
        settings: SolverSettings,
    ) -> Result<Solver> {
        settings.validate()?;
        let effectors = setup::effectors(&db, &character, &settings)?;
        if field.effectors != effectors.slots
            || field.reference.len() != character.body().skeleton().len()
        {
            return Err(Error::invalid(
                "field data derived for other effectors or another character",
            ));
        }
        let skeleton = character.body().skeleton();
        let ik = IkSetup::new(skeleton, &effectors, &settings)?;
        let n = skeleton.len();
        let mut translations = skeleton.offsets().to_vec();
        translations[0] = DVec3::ZERO;
        let neutral = field.stored.row(db.neutral()).to_vec();
        let gaze = Gaze::of(&character, &neutral, &settings)?.map(Arc::new);
        let arm_reach = effectors
            .joints
            .iter()
            .map(|&e| ArmReach::of(skeleton, e))
            .collect();
        let (default_anchor, default_root_in_anchor) =
            default_root(&db, &field, skeleton, &settings);
        let up = skeleton.up().vector();
        let standing =
            root::root_in_ground(field.tilt_reference, field.root_heights[db.neutral()], up);
        let stance = stance(skeleton, &neutral, standing, &ik.feet);
        Ok(Solver {
            rotations: neutral.clone(),
            neutral: neutral.into(),
            translations: translations.into(),
            below_root: (1..n).collect(),
            anchor: default_anchor,
            root_in_anchor: default_root_in_anchor,
            default_anchor,
            default_root_in_anchor,
            fresh: true,
            smoothed: Vec::new(),
            past_targets: VecDeque::new(),
            lags: Vec::new(),
            residuals_cm: vec![0.0; effectors.joints.len()],
            scratch: Scratch {
                frames: vec![Transform::IDENTITY; n],
                ..Default::default()
            },
            single: ik.single.map(Arc::new),
            apf_joints: ik.apf_joints,
            dls_joints: ik.dls_joints,
            feet: ik.feet,
            stance,
            lowest_root: field
                .root_heights
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
            ground_velocity: DVec3::ZERO,
            last_ground: None,
            free_anchor: false,
            turn_sign: 0.0,
            reach_centre: match settings.full_body && settings.free_root {
                true => super::free_root::reach_centre(&field),
                false => Vec::new(),
            },
            ik_mask: ik.ik_mask.into(),
            error_step: ik.error_step,
            arm_reach,
            gaze,
            effectors,
            field,
            settings,
            character,
            db,
        })
    }
}

/// The chains, joints and weights the IK moves.
struct IkSetup {
    single: Option<SingleChain>,
    apf_joints: ApfJoints,
    dls_joints: TaskJoints,
    feet: Vec<Foot>,
    ik_mask: Vec<bool>,
    error_step: f64,
}

impl IkSetup {
    fn new(
        skeleton: &Skeleton,
        effectors: &Effectors,
        settings: &SolverSettings,
    ) -> Result<IkSetup> {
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
        let feet: Vec<Foot> = if settings.full_body {
            setup::free_feet(skeleton, &effectors.joints)
                .into_iter()
                .map(|(chain, toe)| Foot::new(chain, toe))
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
        let legs: Vec<usize> = feet
            .iter()
            .flat_map(|f| {
                f.chain
                    .joints
                    .iter()
                    .copied()
                    .chain([f.chain.effector])
                    .chain(f.toe)
            })
            .collect();
        let ik_mask = (0..skeleton.len())
            .map(|j| ik_joints.contains(&j) || legs.contains(&j))
            .collect();
        let error_step = 0.1 * chains.iter().map(|c| c.reach).fold(1e-9, f64::max);
        Ok(IkSetup {
            single,
            apf_joints,
            dls_joints,
            feet,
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
    feet: &[Foot],
) -> Vec<Footing> {
    let mut frames = vec![Transform::IDENTITY; skeleton.len()];
    let mut translations = skeleton.offsets().to_vec();
    translations[0] = DVec3::ZERO;
    world_from_joints(skeleton.parents(), neutral, &translations, &mut frames);
    let at = |j: usize| standing.mul(&frames[j]);
    let up = skeleton.up().vector();
    let centre = standing.translation - up * standing.translation.dot(up);
    feet.iter()
        .map(|f| {
            let (hip, foot) = (at(f.chain.joints[0]), at(f.chain.effector));
            let under_hip = hip.translation - up * hip.translation.dot(up);
            let outward = (under_hip - centre) * STANCE_OUTWARD;
            Footing {
                position: under_hip + outward + up * foot.translation.dot(up),
                foot: foot.rotation,
                toe: f.toe.map_or(foot.rotation, |t| at(t).rotation),
            }
        })
        .collect()
}

/// A stance puts each foot this share of its hip's sideways offset further out.
const STANCE_OUTWARD: f64 = 0.2;

/// The anchor and the root in it a solver starts from: standing at the neutral pose's height and
/// tilt on the floor (full-body mode solves them from there), or that root given.
fn default_root(
    db: &PoseDatabase,
    field: &FieldData,
    skeleton: &Skeleton,
    settings: &SolverSettings,
) -> (Transform, Transform) {
    let up = skeleton.up().vector();
    let standing = root::root_in_ground(field.tilt_reference, field.root_heights[db.neutral()], up);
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
