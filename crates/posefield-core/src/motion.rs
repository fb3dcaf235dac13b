//! A motion: one clip of poses of one skeleton at a fixed frame rate, stored as flat
//! frame-major arrays (`frames × joints`).

use glam::{DQuat, DVec3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::pose::{transforms_into, Pose, Space, Transform};
use crate::skeleton::Skeleton;

/// One clip: a skeleton and its poses at a fixed frame rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    skeleton: Skeleton,
    frame_time: f64,
    rotations: Vec<DQuat>,
    translations: Vec<DVec3>,
}

impl Motion {
    /// A motion from frame-major arrays of local rotations and translations.
    pub fn new(
        skeleton: Skeleton,
        frame_time: f64,
        rotations: Vec<DQuat>,
        translations: Vec<DVec3>,
    ) -> Result<Motion> {
        let joints = skeleton.len();
        if rotations.len() != translations.len() || rotations.len() % joints != 0 {
            return Err(Error::invalid(format!(
                "motion arrays do not fit the skeleton: {} rotations and {} translations for {} joints",
                rotations.len(),
                translations.len(),
                joints
            )));
        }
        if !(frame_time.is_finite() && frame_time > 0.0) {
            return Err(Error::invalid(format!(
                "frame time must be a positive number of seconds, got {frame_time}"
            )));
        }
        Ok(Motion {
            skeleton,
            frame_time,
            rotations,
            translations,
        })
    }

    /// A motion made of `poses`.
    pub fn from_poses(skeleton: Skeleton, frame_time: f64, poses: &[Pose]) -> Result<Motion> {
        let rotations = poses
            .iter()
            .flat_map(|p| p.rotations.iter().copied())
            .collect();
        let translations = poses
            .iter()
            .flat_map(|p| p.translations.iter().copied())
            .collect();
        Motion::new(skeleton, frame_time, rotations, translations)
    }

    /// The skeleton.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The same motion with another interpretation of its skeleton (units, up axis, roles).
    pub fn with_skeleton(mut self, skeleton: Skeleton) -> Result<Motion> {
        if !skeleton.same_rig(&self.skeleton) {
            return Err(Error::Mismatch("the new skeleton is another rig".into()));
        }
        self.skeleton = skeleton;
        Ok(self)
    }

    /// Seconds per frame.
    pub fn frame_time(&self) -> f64 {
        self.frame_time
    }

    /// Frames per second.
    pub fn frame_rate(&self) -> f64 {
        1.0 / self.frame_time
    }

    /// Number of frames.
    pub fn num_frames(&self) -> usize {
        self.rotations.len() / self.skeleton.len()
    }

    /// Local rotations, frame-major.
    pub fn rotations(&self) -> &[DQuat] {
        &self.rotations
    }

    /// Local translations, frame-major.
    pub fn translations(&self) -> &[DVec3] {
        &self.translations
    }

    /// Local rotations of frame `f`.
    pub fn frame_rotations(&self, f: usize) -> &[DQuat] {
        let j = self.skeleton.len();
        &self.rotations[f * j..(f + 1) * j]
    }

    /// Local translations of frame `f`.
    pub fn frame_translations(&self, f: usize) -> &[DVec3] {
        let j = self.skeleton.len();
        &self.translations[f * j..(f + 1) * j]
    }

    /// The pose at frame `f`.
    pub fn pose(&self, f: usize) -> Pose {
        Pose {
            rotations: self.frame_rotations(f).to_vec(),
            translations: self.frame_translations(f).to_vec(),
        }
    }

    /// Joint transforms of every frame in `space`, frame-major, computed in parallel.
    pub fn transforms(&self, space: Space) -> Vec<Transform> {
        let joints = self.skeleton.len();
        let mut out = vec![Transform::IDENTITY; self.rotations.len()];
        out.par_chunks_mut(joints)
            .zip(self.rotations.par_chunks(joints))
            .zip(self.translations.par_chunks(joints))
            .for_each(|((out, rotations), translations)| {
                transforms_into(&self.skeleton, rotations, translations, space, out);
            });
        out
    }

    /// Joint positions of every frame in `space`, frame-major.
    pub fn positions(&self, space: Space) -> Vec<DVec3> {
        self.transforms(space)
            .into_iter()
            .map(|t| t.translation)
            .collect()
    }

    /// The frames `start..end` as a motion of their own.
    pub fn slice(&self, start: usize, end: usize) -> Result<Motion> {
        let n = self.num_frames();
        if start > end || end > n {
            return Err(Error::invalid(format!(
                "frames {start}..{end} out of range for a motion of {n} frames"
            )));
        }
        let j = self.skeleton.len();
        Motion::new(
            self.skeleton.clone(),
            self.frame_time,
            self.rotations[start * j..end * j].to_vec(),
            self.translations[start * j..end * j].to_vec(),
        )
    }
}
