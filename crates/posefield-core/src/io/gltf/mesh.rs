//! A simple body so that any glTF viewer shows a figure: an octahedral shape along each bone
//! (joint to child joint, or to its end site), rigidly skinned to the joint, flat shaded.

use glam::DVec3;

/// Triangles of the body, in bind-pose world space, three vertices each.
#[derive(Default)]
pub(crate) struct Body {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    /// The joint each vertex follows.
    pub joints: Vec<u16>,
}

/// Bones shorter than this (metres) get no shape: they would be degenerate triangles.
const SHORTEST: f64 = 1e-4;

impl Body {
    /// Adds a bone from `head` to `tail`, following joint `joint`.
    pub fn bone(&mut self, joint: u16, head: DVec3, tail: DVec3) {
        let axis = tail - head;
        let length = axis.length();
        if !(length.is_finite() && length > SHORTEST) {
            return;
        }
        let along = axis / length;
        let (a, b) = along.any_orthonormal_pair();
        let width = 0.1 * length;
        let middle = head + 0.2 * axis;
        let ring = [a, b, -a, -b].map(|d| middle + width * d);
        for i in 0..4 {
            let (r0, r1) = (ring[i], ring[(i + 1) % 4]);
            self.triangle(joint, [head, r0, r1], middle);
            self.triangle(joint, [tail, r1, r0], middle);
        }
    }

    /// One flat triangle, wound counter-clockwise seen from outside (away from `inside`).
    fn triangle(&mut self, joint: u16, mut corners: [DVec3; 3], inside: DVec3) {
        let mut normal = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
        if normal.dot(corners[0] - inside) < 0.0 {
            corners.swap(1, 2);
            normal = -normal;
        }
        let normal = normal.normalize_or_zero();
        if normal == DVec3::ZERO {
            return;
        }
        for c in corners {
            self.positions.push(c.as_vec3().to_array());
            self.normals.push(normal.as_vec3().to_array());
            self.joints.push(joint);
        }
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.positions.len()
    }
}
