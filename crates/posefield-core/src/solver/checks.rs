//! The checks every input of a step shares: a finite point within reach of the origin, a
//! usable transform, an array of the length a call needs.

use glam::DVec3;

use crate::error::{Error, Result};
use crate::pose::Transform;

/// Largest coordinate accepted for targets and roots (rig units): far beyond any scene, small
/// enough that squares stay finite.
const HUGE: f64 = 1e7;

/// A wrong length: "what: given given, expected expected".
pub(super) fn wrong_length(what: &str, given: usize, expected: &str) -> Error {
    Error::WrongLength(format!("{what}: {given} given, {expected} expected"))
}

/// Checks `v` is finite and within [`HUGE`] of the origin; the message names `what`.
pub(super) fn check_vector(v: DVec3, what: &str) -> Result<()> {
    if !v.is_finite() {
        return Err(Error::invalid(format!("{what} must be finite, got {v}")));
    }
    if v.abs().max_element() > HUGE {
        return Err(Error::invalid(format!(
            "{what} is too far from the origin ({v}); coordinates must stay within {HUGE:e}"
        )));
    }
    Ok(())
}

/// `t` checked (a finite translation, a finite non-zero rotation), its rotation normalised.
pub(super) fn checked_transform(t: Transform, what: &str) -> Result<Transform> {
    check_vector(t.translation, &format!("{what} translation"))?;
    let n = t.rotation.length();
    if !(t.rotation.is_finite() && n > 1e-6) {
        return Err(Error::invalid(format!(
            "{what} rotation must be a finite non-zero quaternion, got {}",
            t.rotation
        )));
    }
    Ok(Transform::new(t.rotation / n, t.translation))
}
