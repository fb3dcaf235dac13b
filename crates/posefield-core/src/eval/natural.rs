//! Naturalness: how far a solved upper body is from the nearest real pose of a reference set of
//! clips (docs/evaluation.md).
//!
//! A pose is measured on one measuring character (the database's default character): its
//! canonical orientations (every bone's direction in the character frame) put on that
//! character's body, then the upper-body slots' positions (spine, chest, neck, head, both arms)
//! in model space (the character frame at the root), in centimetres. So clips of any rig and
//! proportions compare by how they hold their bones alone. "Nearest" is by the root of the
//! summed squared joint distances (a k-d tree finds it exactly); the figure is that pose's mean
//! per-joint distance.

use glam::{DQuat, DVec3};
use rayon::prelude::*;

use crate::character::{Character, Slot, SLOTS};
use crate::error::{Error, Result};
use crate::field::index::EffectorIndex;
use crate::motion::Motion;
use crate::pose::{transforms_into, Space, Transform};
use crate::skeleton::Skeleton;

/// Groups the reference's clips are split into for its own floor (leave one group out):
/// every clip against all the others up to this many clips.
pub const FLOOR_GROUPS: usize = 20;

/// The upper body of one skeleton as naturalness measures it.
#[derive(Clone, Debug)]
pub struct UpperBody {
    /// Per upper-body slot, the joint standing for it.
    joints: Vec<usize>,
    /// Centimetres at the common body size per rig unit.
    scale: f64,
}

impl UpperBody {
    /// `skeleton`'s upper body (the character's full rig or its compact body), scaled from the
    /// character's size to `body_size_cm`.
    pub fn new(skeleton: &Skeleton, character: &Character, body_size_cm: f64) -> UpperBody {
        UpperBody {
            joints: Slot::upper_body().map(|s| s.stand_in(skeleton)).collect(),
            scale: skeleton.cm_per_unit() * body_size_cm / character.size_cm(),
        }
    }

    /// Points per pose.
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Always false: every skeleton has an upper body of [`Slot::upper_body`]'s slots.
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// The points of a pose whose joints' model-space transforms are `model`.
    pub fn points(&self, model: &[Transform], out: &mut Vec<DVec3>) {
        out.extend(
            self.joints
                .iter()
                .map(|&j| model[j].translation * self.scale),
        );
    }

    /// The points of local rotations `rotations` of `skeleton` at its rest offsets (the root's
    /// own rotation and place do not matter in model space).
    pub fn points_of_rotations(
        &self,
        skeleton: &Skeleton,
        rotations: &[DQuat],
        scratch: &mut Vec<Transform>,
        out: &mut Vec<DVec3>,
    ) {
        scratch.resize(skeleton.len(), Transform::IDENTITY);
        transforms_into(
            skeleton,
            rotations,
            skeleton.offsets(),
            Space::Model,
            scratch,
        );
        self.points(scratch, out);
    }
}

/// Real poses to measure naturalness against.
pub struct PoseReference {
    /// The character every pose is measured on.
    measure: Character,
    upper: UpperBody,
    index: EffectorIndex,
    /// Every pose's points, pose-major.
    points: Vec<DVec3>,
    /// Each pose's floor group (its clip's, round robin).
    group: Vec<u32>,
    groups: usize,
    per_pose: usize,
}

impl std::fmt::Debug for PoseReference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "PoseReference({} poses, {} groups, measured on a body of {:.1} cm)",
            self.len(),
            self.groups,
            self.measure.size_cm()
        )
    }
}

impl PoseReference {
    /// The reference of `motions` (any rigs), every frame a pose, measured on `measure`.
    pub fn new(motions: &[Motion], measure: Character) -> Result<PoseReference> {
        let body = measure.body().skeleton();
        let upper = UpperBody::new(body, &measure, measure.size_cm());
        let per_clip: Vec<Vec<DVec3>> = motions
            .par_iter()
            .map(|m| clip_points(m, &measure, &upper))
            .collect::<Result<_>>()?;
        let per_pose = upper.len();
        let groups = motions.len().clamp(1, FLOOR_GROUPS);
        let group = per_clip
            .iter()
            .enumerate()
            .flat_map(|(c, p)| std::iter::repeat_n((c % groups) as u32, p.len() / per_pose))
            .collect();
        let points: Vec<DVec3> = per_clip.concat();
        Ok(PoseReference {
            index: EffectorIndex::new(&points, per_pose),
            measure,
            upper,
            points,
            group,
            groups,
            per_pose,
        })
    }

    /// Poses in the reference.
    pub fn len(&self) -> usize {
        self.group.len()
    }

    /// True when the reference holds no pose.
    pub fn is_empty(&self) -> bool {
        self.group.is_empty()
    }

    /// The measuring character's body size, cm.
    pub fn body_size_cm(&self) -> f64 {
        self.measure.size_cm()
    }

    /// Mean per-joint distance (cm) from `points` (one pose) to the nearest reference pose.
    pub fn distance_cm(&self, points: &[DVec3]) -> f64 {
        nearest_mean(&self.index, &self.points, self.per_pose, points)
    }

    /// Per frame, the distance of `character`'s compact body at local rotations `rotations`
    /// (`frames × body joints`, as a solver's tracks keep them) to the nearest reference pose.
    pub fn distances_of_body(&self, character: &Character, rotations: &[DQuat]) -> Vec<f64> {
        let joints = character.body().skeleton().len().max(1);
        rotations
            .par_chunks_exact(joints)
            .map_init(MeasureScratch::default, |scratch, frame| {
                let canonical = character.canonical_of_body(frame);
                self.distance_cm(scratch.points(self, &canonical))
            })
            .collect()
    }

    /// Per frame of `motion` (on its own rig), the distance to the nearest reference pose.
    pub fn distances_of_motion(&self, motion: &Motion) -> Result<Vec<f64>> {
        let points = clip_points(motion, &self.measure, &self.upper)?;
        Ok(points
            .par_chunks_exact(self.per_pose)
            .map(|pose| self.distance_cm(pose))
            .collect())
    }

    /// The reference's own floor: each pose's distance to the nearest pose of the other groups
    /// (the other clips, up to [`FLOOR_GROUPS`] clips), in reference order.
    pub fn floor_cm(&self) -> Result<Vec<f64>> {
        if self.groups < 2 {
            return Err(Error::invalid(
                "the reference's own floor needs at least two clips",
            ));
        }
        let mut floor = vec![0.0; self.len()];
        for g in 0..self.groups as u32 {
            let (inside, outside): (Vec<usize>, Vec<usize>) =
                (0..self.len()).partition(|&p| self.group[p] == g);
            let others: Vec<DVec3> = outside
                .iter()
                .flat_map(|&p| self.pose(p))
                .copied()
                .collect();
            let index = EffectorIndex::new(&others, self.per_pose);
            let found: Vec<f64> = inside
                .par_iter()
                .map(|&p| nearest_mean(&index, &others, self.per_pose, self.pose(p)))
                .collect();
            for (&p, d) in inside.iter().zip(found) {
                floor[p] = d;
            }
        }
        Ok(floor)
    }

    fn pose(&self, p: usize) -> &[DVec3] {
        &self.points[p * self.per_pose..(p + 1) * self.per_pose]
    }
}

/// What measuring one pose needs, kept between poses.
#[derive(Default)]
struct MeasureScratch {
    body: Vec<DQuat>,
    transforms: Vec<Transform>,
    points: Vec<DVec3>,
}

impl MeasureScratch {
    /// The points of canonical orientations `canonical` on the reference's measuring character.
    fn points(&mut self, reference: &PoseReference, canonical: &[DQuat; SLOTS]) -> &[DVec3] {
        let c = &reference.measure;
        let body = c.body().skeleton();
        self.body.resize(body.len(), DQuat::IDENTITY);
        c.body_rotations(canonical, &mut self.body);
        self.points.clear();
        reference.upper.points_of_rotations(
            body,
            &self.body,
            &mut self.transforms,
            &mut self.points,
        );
        &self.points
    }
}

/// Every frame's points of one clip (its own rig its character), measured on `measure`.
fn clip_points(motion: &Motion, measure: &Character, upper: &UpperBody) -> Result<Vec<DVec3>> {
    let own = Character::new(motion.skeleton().clone())?;
    let body = measure.body().skeleton();
    let mut scratch = (vec![DQuat::IDENTITY; body.len()], Vec::new());
    let mut out = Vec::with_capacity(motion.num_frames() * upper.len());
    for f in 0..motion.num_frames() {
        let canonical = own.canonical(motion.frame_rotations(f));
        measure.body_rotations(&canonical, &mut scratch.0);
        upper.points_of_rotations(body, &scratch.0, &mut scratch.1, &mut out);
    }
    Ok(out)
}

/// Mean per-joint distance from `query` to the pose of `points` nearest it (by summed squares).
fn nearest_mean(index: &EffectorIndex, points: &[DVec3], per_pose: usize, query: &[DVec3]) -> f64 {
    let Some(near) = index.nearest(query) else {
        return f64::NAN;
    };
    let at = near.pose as usize * per_pose;
    let pose = &points[at..at + per_pose];
    pose.iter()
        .zip(query)
        .map(|(a, b)| a.distance(*b))
        .sum::<f64>()
        / per_pose as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(name: &str) -> Motion {
        let path = format!("{}/../../tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
        crate::io::bvh::read(path, &Default::default()).unwrap()
    }

    fn own(motion: &Motion) -> Character {
        Character::new(motion.skeleton().clone()).unwrap()
    }

    #[test]
    fn a_reference_pose_is_at_distance_zero_and_the_floor_leaves_its_clip_out() {
        let motion = data("arm_yup_cm.bvh");
        let twice = [motion.clone(), motion.clone()];
        let reference = PoseReference::new(&twice, own(&motion)).unwrap();
        assert_eq!(reference.len(), 2 * motion.num_frames());
        let d = reference.distances_of_motion(&motion).unwrap();
        assert!(d.iter().all(|&x| x < 1e-9), "{d:?}");
        // The same clip twice: each pose's nearest outside its group is its copy.
        assert!(reference.floor_cm().unwrap().iter().all(|&d| d < 1e-9));
        let one = PoseReference::new(&twice[..1], own(&motion)).unwrap();
        assert!(one.floor_cm().is_err());
    }

    #[test]
    fn distance_is_the_mean_over_joints_of_the_nearest_pose() {
        let motion = data("arm_yup_cm.bvh");
        let reference = PoseReference::new(std::slice::from_ref(&motion), own(&motion)).unwrap();
        let mut pose = reference.pose(0).to_vec();
        pose[0] += DVec3::new(0.0, 0.0, 1.2);
        let n = pose.len() as f64;
        let nearest: f64 = (0..reference.len())
            .map(|p| {
                let d: Vec<f64> = reference
                    .pose(p)
                    .iter()
                    .zip(&pose)
                    .map(|(a, b)| a.distance(*b))
                    .collect();
                (
                    d.iter().map(|x| x * x).sum::<f64>(),
                    d.iter().sum::<f64>() / n,
                )
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap()
            .1;
        assert!((reference.distance_cm(&pose) - nearest).abs() < 1e-12);
    }

    #[test]
    fn a_clip_on_its_compact_body_and_on_another_rig_is_its_own_pose() {
        // (Not arm_zup_m.bvh: a frame of it stretches the spine, which a body at its rest
        // offsets cannot.)
        let cc = data("cc_base.bvh");
        for name in ["arm_yup_cm.bvh", "cc_base.bvh"] {
            let motion = data(name);
            let character = own(&motion);
            let reference = PoseReference::new(std::slice::from_ref(&motion), own(&cc)).unwrap();
            let joints = character.body().skeleton().len();
            let mut body = vec![DQuat::IDENTITY; joints * motion.num_frames()];
            for (f, out) in body.chunks_exact_mut(joints).enumerate() {
                let canonical = character.canonical(motion.frame_rotations(f));
                character.body_rotations(&canonical, out);
            }
            let d = reference.distances_of_body(&character, &body);
            assert_eq!(d.len(), motion.num_frames());
            assert!(d.iter().all(|&x| x < 1e-6), "{name}: {d:?}");
        }
    }
}
