//! The artificial potential field: candidate poses attract the character with a dynamically
//! adjusted importance.
//!
//! - [`importance`]: each candidate's weight, from how well its effector meets the target and how
//!   close it is to the current pose (with target satisfaction counting for more near arm
//!   singularities). Weights are continuous in the target and the pose, so candidates entering or
//!   leaving the neighbourhood never cause a jump.
//! - [`attraction`]: the pull of every joint toward the importance-weighted candidates, blending
//!   rotations in a fixed tangent chart (the neutral pose's), rate-limited per step.

pub mod attraction;
pub mod importance;
pub mod index;
mod rows;

pub use rows::{lanes, lanes_of, LaneRows, PoseRows};

use glam::{DQuat, DVec3};

use crate::character::{canonical_from_world, Character, Slot};
use crate::database::PoseDatabase;
use crate::grid::CellGrid;
use crate::limits::BodyLimits;
use crate::math;
use crate::pose::{world_from_joints, Transform};
use index::EffectorIndex;

/// The database's poses on one character, and what the field derives from them, once when a
/// solver is made (and shared by solvers of that character, database and effectors). Spaces and
/// units are the character body's: its root's space, rig units.
#[derive(Debug)]
pub struct FieldData {
    /// Joints the field moves: every body joint but the root (joint 0).
    pub moved: Vec<usize>,
    /// Every stored pose's body local rotations, `poses × body joints`.
    pub stored: PoseRows<DQuat>,
    /// The character's neutral pose (a stored pose's index): the database's, or for a character of
    /// another rig the library holds, of that rig's poses the one nearest their mean; where a body
    /// starts, how it stands, the chart's centre.
    pub neutral: usize,
    /// Chart centre of each joint: the neutral pose's rotation.
    pub reference: Vec<DQuat>,
    /// Chart coordinates `log(reference⁻¹ q)` of every stored pose (`body joints` per pose, in
    /// single precision: what the attraction blends, a row at a time).
    pub chart: LaneRows,
    /// Body joints whose root-space positions measure how close two poses are.
    pub shape_joints: Vec<usize>,
    /// What the importance compares of every stored pose, in single precision (root space, rig
    /// units, within metres of the root: to about 1e-5 cm): its shape joints' positions, then
    /// its effectors' recent paths (`effectors × lags`), each part in whole vectors
    /// (`lanes`).
    pub features: LaneRows,
    /// How many of a features row's vectors hold its shape (the rest its paths).
    pub shape_lanes: usize,
    /// Which of the database's effectors attract (indices into its effector list).
    pub effectors: Vec<usize>,
    /// Those effectors' positions in every stored pose, `poses × effectors`.
    pub positions: PoseRows<DVec3>,
    /// Those effectors' rotations in every stored pose (root space), `poses × effectors`:
    /// derived from the stored poses when the field is made, so every effector of the database
    /// has one.
    pub orientations: PoseRows<DQuat>,
    /// History lags, seconds.
    pub lags_s: Vec<f64>,
    /// Chart centre of the root's tilt: the neutral pose's.
    pub tilt_reference: DQuat,
    /// Chart coordinates of every stored pose's root tilt (the root in its heading frame).
    pub tilt_chart: Vec<DVec3>,
    /// Root height above the floor of every stored pose, rig units.
    pub root_heights: Vec<f64>,
    /// Stored poses by their first effector's position (one effector).
    pub grid: CellGrid,
    /// Stored poses by their effectors' positions, for several effectors at once.
    pub index: EffectorIndex,
    /// The joint limits the library shows, on this character.
    pub limits: BodyLimits,
    /// Whether the library holds clips read with this character's canonical conventions
    /// ([`Character::conventions`]): limits are learned in canonical orientations, whose twist
    /// conventions follow each rig's rest pose, so they hold a rig whose rest pose the library
    /// showed; on another they would hold its real poses out (a CMU character under
    /// Bandai-Namco's limits: every frame outside them), and a solver leaves them off there.
    pub limits_learned: bool,
}

impl FieldData {
    /// The field data of `db`'s poses on `character`, measuring pose closeness over the body
    /// joints of `shape_slots`, for the database's effectors at `effectors` (indices into its
    /// effector list).
    pub fn new(
        db: &PoseDatabase,
        character: &Character,
        shape_slots: &[Slot],
        effectors: &[usize],
        limit_margin: f64,
    ) -> FieldData {
        let body = character.body();
        let joints = body.skeleton().len();
        let shape_joints: Vec<usize> = shape_slots.iter().filter_map(|&s| body.slot(s)).collect();
        let effector_joints: Vec<usize> = effectors
            .iter()
            .map(|&e| body.slot(db.effectors()[e]).unwrap_or(0))
            .collect();
        let stored = retargeted(db, character);
        let model = body_frames(character, &stored);
        let at = |p: usize, j: usize| model[p * joints + j].translation;
        let neutral = neutral_of(db, character, |p| &model[p * joints..(p + 1) * joints]);
        let reference = stored[neutral * joints..(neutral + 1) * joints].to_vec();
        let chart: Vec<DVec3> = stored
            .chunks(joints)
            .flat_map(|pose| (0..joints).map(|j| math::log(reference[j].conjugate() * pose[j])))
            .collect();
        let (to_body, scale) = to_body_space(db, character);
        let mut history =
            Vec::with_capacity(db.len() * effectors.len() * db.header().settings.history_s.len());
        let mut positions = Vec::with_capacity(db.len() * effectors.len());
        let mut orientations = Vec::with_capacity(db.len() * effectors.len());
        let mut shape = Vec::with_capacity(db.len() * shape_joints.len());
        for p in 0..db.len() {
            for (&e, &j) in effectors.iter().zip(&effector_joints) {
                history.extend(
                    db.effector_history(p, e)
                        .iter()
                        .map(|&h| to_body * h * scale),
                );
                positions.push(at(p, j));
                orientations.push(model[p * joints + j].rotation);
            }
            shape.extend(shape_joints.iter().map(|&j| at(p, j)));
        }
        let (tilts, root_heights) = roots_of(db, character, scale);
        let tilt_reference = tilts[neutral];
        let first: Vec<DVec3> = positions
            .iter()
            .step_by(effectors.len().max(1))
            .copied()
            .collect();
        let m = effectors.len();
        let (s, h) = (shape_joints.len(), history.len() / db.len().max(1));
        let features =
            (0..db.len()).map(|p| vec![&shape[p * s..(p + 1) * s], &history[p * h..(p + 1) * h]]);
        FieldData {
            moved: (1..joints).collect(),
            chart: LaneRows::new(chart.chunks(joints).map(|c| vec![c])),
            neutral,
            reference,
            stored: PoseRows::new(stored, joints),
            features: LaneRows::new(features),
            shape_lanes: lanes_of(s),
            shape_joints,
            effectors: effectors.to_vec(),
            grid: CellGrid::of_points(&first, db.cell_size_cm() * scale),
            index: EffectorIndex::new(&positions, m),
            positions: PoseRows::new(positions, m),
            orientations: PoseRows::new(orientations, m),
            lags_s: db.header().settings.history_s.clone(),
            tilt_chart: tilts
                .iter()
                .map(|t| math::log(tilt_reference.conjugate() * *t))
                .collect(),
            tilt_reference,
            root_heights,
            limits: BodyLimits::new(character, &db.arrays().seen, limit_margin),
            limits_learned: limits_learned(db, character),
        }
    }
}

/// Whether the library holds clips read with `character`'s canonical conventions (or, in files
/// of before that do not record them, clips of its rig).
fn limits_learned(db: &PoseDatabase, character: &Character) -> bool {
    let (conventions, rig) = (character.conventions(), character.skeleton().rig_id());
    let header = db.header();
    header.sources.iter().any(|s| s.body == conventions) || header.rigs.iter().any(|r| r.rig == rig)
}

/// Every stored pose's body local rotations on `character`, `poses × body joints`.
fn retargeted(db: &PoseDatabase, character: &Character) -> Vec<DQuat> {
    let joints = character.body().skeleton().len();
    let mut out = vec![DQuat::IDENTITY; db.len() * joints];
    for (p, pose) in out.chunks_mut(joints).enumerate() {
        character.body_rotations(db.rotations(p), pose);
    }
    out
}

/// Every body joint's transform in the root's space for body rotations `stored`.
fn body_frames(character: &Character, stored: &[DQuat]) -> Vec<Transform> {
    let s = character.body().skeleton();
    let mut frames = vec![Transform::IDENTITY; s.len()];
    let mut out = Vec::with_capacity(stored.len());
    for pose in stored.chunks(s.len()) {
        world_from_joints(s.parents(), pose, s.offsets(), &mut frames);
        out.extend_from_slice(&frames);
    }
    out
}

/// From the database's space (character frame, cm at its body size) to the body's root space in
/// rig units: a rotation, and a scale.
fn to_body_space(db: &PoseDatabase, character: &Character) -> (DQuat, f64) {
    let scale = character.size_cm() / db.body_size_cm() / character.skeleton().cm_per_unit();
    (character.frame().conjugate(), scale)
}

/// Every stored pose's root in its heading frame on `character` (the frame's rotation in the
/// rig's world axes) and its height above the floor, rig units.
fn roots_of(db: &PoseDatabase, character: &Character, scale: f64) -> (Vec<DQuat>, Vec<f64>) {
    let world_from_canonical = canonical_from_world(character.skeleton().up()).conjugate();
    let tilts = db
        .arrays()
        .root_tilts
        .iter()
        .map(|t| (world_from_canonical * *t * character.frame()).normalize())
        .collect();
    let heights = db.arrays().root_heights.iter().map(|h| h * scale).collect();
    (tilts, heights)
}

/// The neutral pose of `character` on `db` (a stored pose's index): the database's, but for a
/// character of a rig the library holds beside its main one, of that rig's stored poses the one
/// nearest their mean shape (`frames` gives a stored pose's body joints in the character frame).
/// A library of mixed bodies then lets each rig's people start and stand as their own clips
/// show, rather than as the main rig's.
fn neutral_of<'a>(
    db: &PoseDatabase,
    character: &Character,
    frames: impl Fn(usize) -> &'a [Transform],
) -> usize {
    let header = db.header();
    let rig = character.skeleton().rig_id();
    if rig == header.skeleton.rig_id() {
        return db.neutral();
    }
    let own: Vec<usize> = (0..db.len())
        .filter(|&p| {
            let clip = db.arrays().origins[p][0] as usize;
            header.sources.get(clip).is_some_and(|s| s.rig == rig)
        })
        .collect();
    let Some(&first) = own.first() else {
        return db.neutral();
    };
    let shape = |p: usize| frames(p).iter().map(|t| t.translation);
    let mut mean = vec![DVec3::ZERO; frames(first).len()];
    for &p in &own {
        mean.iter_mut().zip(shape(p)).for_each(|(m, x)| *m += x);
    }
    mean.iter_mut().for_each(|m| *m /= own.len() as f64);
    let distance = |p: usize| {
        shape(p)
            .zip(&mean)
            .map(|(x, m)| x.distance_squared(*m))
            .sum::<f64>()
    };
    own.into_iter()
        .min_by(|&a, &b| distance(a).total_cmp(&distance(b)))
        .unwrap_or(db.neutral())
}
