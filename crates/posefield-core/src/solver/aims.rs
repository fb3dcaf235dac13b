//! What a step may ask beyond the effectors' positions: an orientation per effector and a point
//! to look at. Checked here; the step frame carries them into the spaces its stages read.

use glam::{DQuat, DVec3};

use super::checks::check_vector;
use crate::error::{Error, Result};

/// How far from 1 a given orientation quaternion's length may be.
const UNIT_TOLERANCE: f64 = 1e-3;

/// A step's aims beyond the effectors' positions (world space).
///
/// ```
/// # use glam::{DQuat, DVec3};
/// # use posefield_core::solver::Aims;
/// let aims = Aims {
///     orientations: vec![Some((DQuat::IDENTITY, 1.0))],
///     look_at: Some(DVec3::new(0.0, 160.0, 100.0)),
/// };
/// assert!(aims.has_orientations());
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Aims {
    /// Per effector (in target order; empty for none), the rotation its joint should have in
    /// the world and the weight of meeting it (1: as much as its position).
    pub orientations: Vec<Option<(DQuat, f64)>>,
    /// A point the look-at joint's forward axis should face.
    pub look_at: Option<DVec3>,
}

impl Aims {
    /// Some effector has an orientation to meet.
    pub fn has_orientations(&self) -> bool {
        self.orientations.iter().any(Option::is_some)
    }

    /// Checks the aims for `effectors` effectors: unit, finite quaternions, finite
    /// non-negative weights, a finite look-at point.
    pub fn check(&self, effectors: usize) -> Result<()> {
        if !self.orientations.is_empty() && self.orientations.len() != effectors {
            return Err(Error::invalid(format!(
                "{} orientations given for {effectors} effectors (give one per effector, None \
                 where it has none)",
                self.orientations.len()
            )));
        }
        for (k, (q, weight)) in self.orientations.iter().flatten().enumerate() {
            if !q.is_finite() || (q.length() - 1.0).abs() > UNIT_TOLERANCE {
                return Err(Error::invalid(format!(
                    "orientation {k} must be a finite unit quaternion (x, y, z, w), got {q} of \
                     length {:.6}",
                    q.length()
                )));
            }
            if !(weight.is_finite() && *weight >= 0.0) {
                return Err(Error::invalid(format!(
                    "orientation {k}'s weight must be finite and non-negative, got {weight}"
                )));
            }
        }
        if let Some(p) = self.look_at {
            check_vector(p, "look-at point")?;
        }
        Ok(())
    }
}
