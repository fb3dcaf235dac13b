//! Putting a solver together: resolving effectors, chains and joint weights, deriving the field
//! data, and the neutral pose and default root it starts from.

use std::collections::VecDeque;
use std::sync::Arc;

use glam::{DQuat, DVec3};

use super::feet::Foot;
use super::ik::chain::Chain;
use super::setup::{self, ArmReach, Effectors, SingleChain};
use super::{root, Scratch, Solver, SolverSettings};
use crate::database::PoseDatabase;
use crate::error::{Error, Result};
use crate::field::FieldData;
use crate::pose::Transform;
use crate::settings::Settings;

impl Solver {
    /// A solver on `db`, starting at the neutral pose.
    pub fn new(db: Arc<PoseDatabase>, settings: SolverSettings) -> Result<Solver> {
        settings.validate()?;
        let effectors = setup::effectors(&db, &settings)?;
        let field = Arc::new(Self::field_for(&db, &settings, &effectors));
        Solver::with_field(db, field, settings)
    }

    /// The field data a solver with these settings derives (shareable between solvers).
    pub fn field_data(db: &PoseDatabase, settings: &SolverSettings) -> Result<FieldData> {
        let effectors = setup::effectors(db, settings)?;
        Ok(Self::field_for(db, settings, &effectors))
    }

    fn field_for(db: &PoseDatabase, settings: &SolverSettings, effectors: &Effectors) -> FieldData {
        let roles = db.skeleton().roles();
        // Closeness over the upper body for hand tasks; over the whole body once legs matter.
        let legs = settings.full_body
            || effectors.joints.iter().any(|&e| {
                roles
                    .role_of(e)
                    .is_some_and(|r| matches!(r, crate::Role::Foot(_)))
            });
        let shape = if legs {
            roles
                .body_joints()
                .into_iter()
                .filter(|&j| j != roles.root)
                .collect()
        } else {
            roles.upper_body_joints()
        };
        FieldData::new(db, shape, &effectors.slots)
    }

    /// A solver sharing derived field data with others on the same database and effectors.
    pub fn with_field(
        db: Arc<PoseDatabase>,
        field: Arc<FieldData>,
        settings: SolverSettings,
    ) -> Result<Solver> {
        settings.validate()?;
        let skeleton = db.skeleton().clone();
        let effectors = setup::effectors(&db, &settings)?;
        if field.effectors != effectors.slots {
            return Err(Error::invalid("field data derived for other effectors"));
        }
        let chains: Vec<Chain> = effectors
            .joints
            .iter()
            .map(|&e| setup::effector_chain(&skeleton, e, settings.clavicle_weight))
            .collect::<Result<_>>()?;
        let extended: Vec<Chain> = chains
            .iter()
            .map(|c| setup::spine_extended(&skeleton, c, settings.spine_ik_weight))
            .collect();
        let feet: Vec<Foot> = if settings.full_body {
            setup::free_feet(&skeleton, &effectors.joints)
                .into_iter()
                .map(Foot::new)
                .collect()
        } else {
            Vec::new()
        };
        let mut apf_chains = extended.clone();
        apf_chains.extend(feet.iter().map(|f| f.chain.clone()));
        let apf_joints = setup::union_joints(&skeleton, &apf_chains);
        let dls_joints = setup::union_joints(&skeleton, &chains).task;
        let single = (effectors.joints.len() == 1 && !settings.full_body).then(|| SingleChain {
            arm: chains[0].clone(),
            reach: extended[0].clone(),
        });
        let ik_joints: &[usize] = match &single {
            Some(single) => &single.reach.joints,
            None => &apf_joints.task.joints,
        };
        let ik_mask = (0..skeleton.len())
            .map(|j| ik_joints.contains(&j))
            .collect();
        let error_step = 0.1 * chains.iter().map(|c| c.reach).fold(1e-9, f64::max);
        let root = skeleton.roles().root;
        let below_root: Vec<usize> = (0..skeleton.len())
            .filter(|&j| j != root && skeleton.is_ancestor(root, j))
            .collect();
        let mut translations = skeleton.offsets().to_vec();
        let mut neutral: Vec<DQuat> = db
            .rotations(db.neutral())
            .iter()
            .map(|q| q.normalize())
            .collect();
        for j in 0..skeleton.len() {
            if !below_root.contains(&j) {
                translations[j] = DVec3::ZERO;
                neutral[j] = DQuat::IDENTITY;
            }
        }
        let arm_reach = effectors
            .joints
            .iter()
            .map(|&e| ArmReach::of(&skeleton, e))
            .collect();
        let n = db.neutral();
        let up = skeleton.up().vector();
        let standing =
            root::root_in_ground(db.arrays().root_tilts[n], db.arrays().root_heights[n], up);
        let floor = Transform::new(
            DQuat::IDENTITY,
            up * settings.floor_cm / skeleton.cm_per_unit(),
        );
        let (default_anchor, default_root_in_anchor) = if settings.full_body {
            (floor, standing)
        } else {
            (floor.mul(&standing), Transform::IDENTITY)
        };
        let e = effectors.joints.len();
        Ok(Solver {
            rotations: neutral.clone(),
            neutral,
            translations,
            below_root,
            anchor: default_anchor,
            root_in_anchor: default_root_in_anchor,
            default_anchor,
            default_root_in_anchor,
            fresh: true,
            past_targets: VecDeque::new(),
            lags: Vec::new(),
            residuals_cm: vec![0.0; e],
            scratch: Scratch {
                frames: vec![Transform::IDENTITY; skeleton.len()],
                ..Default::default()
            },
            single,
            apf_joints,
            dls_joints,
            feet,
            ik_mask,
            error_step,
            arm_reach,
            effectors,
            field,
            settings,
            db,
        })
    }
}
