//! Node transforms: translation, rotation and a uniform scale (what a skeleton can hold), from a
//! node's TRS properties or its matrix; non-uniform scale, shear and mirroring are errors.

use glam::{DMat3, DQuat, DVec3};

/// Rotate, scale uniformly, then translate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Similar {
    pub rotation: DQuat,
    pub scale: f64,
    pub translation: DVec3,
}

impl Similar {
    pub const IDENTITY: Similar = Similar {
        rotation: DQuat::IDENTITY,
        scale: 1.0,
        translation: DVec3::ZERO,
    };

    /// `self * other`: apply `other`, then `self`.
    pub fn mul(&self, other: &Similar) -> Similar {
        Similar {
            rotation: (self.rotation * other.rotation).normalize(),
            scale: self.scale * other.scale,
            translation: self.translation + self.rotation * (self.scale * other.translation),
        }
    }

    pub fn is_finite(&self) -> bool {
        self.rotation.is_finite() && self.scale.is_finite() && self.translation.is_finite()
    }
}

/// Relative tolerance for "uniform" scale and "orthogonal" axes: glTF files store f32.
const TOLERANCE: f64 = 1e-4;

/// A unit quaternion from `[x, y, z, w]`, or a message.
pub(crate) fn unit_quat(q: [f64; 4]) -> Result<DQuat, String> {
    let q = DQuat::from_xyzw(q[0], q[1], q[2], q[3]);
    let length = q.length();
    if !(length.is_finite() && length > 1e-12) {
        return Err("has a rotation that is not a unit quaternion".into());
    }
    let q = q / length;
    if q.is_finite() {
        Ok(q)
    } else {
        Err("has a rotation that is not finite".into())
    }
}

/// One uniform scale from three, or a message.
pub(crate) fn uniform(scale: [f64; 3]) -> Result<f64, String> {
    if !scale.iter().all(|s| s.is_finite()) {
        return Err("has a scale that is not finite".into());
    }
    let (lo, hi) = (
        scale[0].min(scale[1]).min(scale[2]),
        scale[0].max(scale[1]).max(scale[2]),
    );
    if lo <= 0.0 {
        let what = if hi <= 0.0 && lo < 0.0 {
            "a negative (mirroring)"
        } else {
            "a zero or negative"
        };
        return Err(format!("has {what} scale, which a skeleton cannot hold"));
    }
    if hi - lo > TOLERANCE * hi {
        return Err(format!(
            "has non-uniform scale ({}, {}, {}): non-uniform scale is not supported",
            scale[0], scale[1], scale[2]
        ));
    }
    Ok((scale[0] + scale[1] + scale[2]) / 3.0)
}

/// A column-major 4×4 matrix as a similarity transform, or a message.
pub(crate) fn from_matrix(m: &[f64; 16]) -> Result<Similar, String> {
    if !m.iter().all(|v| v.is_finite()) {
        return Err("has a matrix that is not finite".into());
    }
    if m[3].abs() > TOLERANCE
        || m[7].abs() > TOLERANCE
        || m[11].abs() > TOLERANCE
        || (m[15] - 1.0).abs() > TOLERANCE
    {
        return Err("has a matrix that is not an affine transform (last row not 0 0 0 1)".into());
    }
    let columns = [
        DVec3::new(m[0], m[1], m[2]),
        DVec3::new(m[4], m[5], m[6]),
        DVec3::new(m[8], m[9], m[10]),
    ];
    let lengths = columns.map(|c| c.length());
    let scale = uniform(lengths)?;
    let r = columns.map(|c| c / scale);
    let orthogonal = r[0]
        .dot(r[1])
        .abs()
        .max(r[0].dot(r[2]).abs())
        .max(r[1].dot(r[2]).abs());
    if orthogonal > TOLERANCE {
        return Err("has a matrix with shear, which is not supported".into());
    }
    let basis = DMat3::from_cols(r[0], r[1], r[2]);
    if basis.determinant() < 0.0 {
        return Err(
            "has a mirroring matrix (negative determinant), which a skeleton cannot hold".into(),
        );
    }
    let rotation = DQuat::from_mat3(&basis).normalize();
    if !rotation.is_finite() {
        return Err("has a matrix whose rotation is not finite".into());
    }
    Ok(Similar {
        rotation,
        scale,
        translation: DVec3::new(m[12], m[13], m[14]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn columns(m: glam::DMat4) -> [f64; 16] {
        m.to_cols_array()
    }

    #[test]
    fn matrices_decompose_into_rotation_uniform_scale_and_translation() {
        let q = DQuat::from_scaled_axis(DVec3::new(0.3, -1.2, 0.5));
        let t = DVec3::new(1.0, 2.0, 3.0);
        let m = glam::DMat4::from_scale_rotation_translation(DVec3::splat(0.01), q, t);
        let s = from_matrix(&columns(m)).unwrap();
        assert!(s.rotation.angle_between(q) < 1e-12);
        assert!((s.scale - 0.01).abs() < 1e-15 && (s.translation - t).length() < 1e-15);
    }

    #[test]
    fn what_a_skeleton_cannot_hold_is_an_error() {
        let stretch = glam::DMat4::from_scale(DVec3::new(1.0, 2.0, 1.0));
        assert!(from_matrix(&columns(stretch))
            .unwrap_err()
            .contains("non-uniform scale"));
        let mirror = glam::DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0));
        assert!(from_matrix(&columns(mirror))
            .unwrap_err()
            .contains("mirroring"));
        // Unit columns, but y leans towards x.
        let mut shear = glam::DMat4::IDENTITY;
        shear.y_axis = glam::DVec4::new(0.6, 0.8, 0.0, 0.0);
        assert!(from_matrix(&columns(shear)).unwrap_err().contains("shear"));
        let mut projective = columns(glam::DMat4::IDENTITY);
        projective[3] = 0.5;
        assert!(from_matrix(&projective).unwrap_err().contains("affine"));
        assert!(uniform([0.0, 0.0, 0.0]).is_err());
        assert!(unit_quat([0.0, 0.0, 0.0, 0.0]).is_err());
        assert!(unit_quat([1e300, 1e300, 0.0, 0.0]).is_err());
    }
}
