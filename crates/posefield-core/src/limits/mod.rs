//! Joint limits learned from a library: for every body slot, the rotations relative to its parent
//! slot that the library's poses show, as a swing region and a twist interval.
//!
//! A slot's relative rotation is `Q = O_parent⁻¹ O_slot` of the canonical orientations (the
//! character frame for the slots hanging from the root), so limits learned on one rig hold on
//! any: they say which way each bone may point from its parent bone, not how a rig's joint axes
//! lie. `Q` splits into a swing, which takes the slot's bone axis `y` to `Q·y`, and a twist about
//! that axis.
//!
//! The database stores what was seen: the swing directions' cells on a cube map and the twist
//! angles' bins ([`SeenRanges`], a few kilobytes, built from the stored poses at build time). The
//! solver turns that into [`JointLimits`]: per slot, a star-shaped region of directions around
//! the seen directions' mean (the largest swing seen in each of [`SECTORS`] directions around it,
//! widened by a margin) and the shortest circular interval holding every twist seen (widened
//! likewise). Checking and projecting a rotation is a handful of operations.

mod body;

use glam::{DQuat, DVec3};

pub use body::BodyLimits;

use crate::character::{Slot, SLOTS};

/// Cells along each cube-map face edge (swing directions).
pub const FACE_CELLS: usize = 16;
/// Swing cells per slot.
pub const SWING_CELLS: usize = 6 * FACE_CELLS * FACE_CELLS;
/// Twist bins per slot (5° each).
pub const TWIST_BINS: usize = 72;
/// Bytes of one slot's seen ranges: the swing bitset, then the twist bitset.
pub const SLOT_BYTES: usize = SWING_CELLS / 8 + TWIST_BINS / 8;
/// Azimuth sectors of a swing region.
pub const SECTORS: usize = 32;
/// A joint farther than this outside its limits (degrees) violates them, in the evaluation's
/// figures: rounding and the solver's last re-solve aside.
pub const VIOLATION_DEG: f64 = 0.05;
/// A rotation this close to a limit (radians) is inside it: a projected one lands on it.
const INSIDE: f64 = 1e-9;

/// What the library shows of each slot's relative rotation: bitsets of swing cells and twist
/// bins, `SLOTS × SLOT_BYTES`. Seeing is a union, so ranges merge in any order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SeenRanges {
    bytes: Vec<u8>,
}

impl Default for SeenRanges {
    fn default() -> Self {
        SeenRanges {
            bytes: vec![0; SLOTS * SLOT_BYTES],
        }
    }
}

impl SeenRanges {
    /// Ranges from their stored bytes (`None` if the length is wrong).
    pub fn from_bytes(bytes: Vec<u8>) -> Option<SeenRanges> {
        (bytes.len() == SLOTS * SLOT_BYTES).then_some(SeenRanges { bytes })
    }

    /// The stored bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// Records one pose's canonical orientations.
    pub fn observe(&mut self, canonical: &[DQuat; SLOTS]) {
        for slot in Slot::ALL {
            let (direction, twist) = swing_twist(relative(canonical, slot));
            let s = slot.index() * SLOT_BYTES;
            set_bit(&mut self.bytes[s..], swing_cell(direction));
            set_bit(&mut self.bytes[s + SWING_CELLS / 8..], twist_bin(twist));
        }
    }

    /// These ranges and their mirror image (left and right swapped, every rotation reflected
    /// across the body's middle plane): what one side of a body shows, the other can do. People
    /// the library never saw reach with either hand; the library's actors used one more.
    pub fn with_mirror(&self) -> SeenRanges {
        let mut out = self.clone();
        for slot in Slot::ALL {
            let (swing, twist) = self.slot(slot.index());
            let m = slot.mirrored().index() * SLOT_BYTES;
            for i in (0..SWING_CELLS).filter(|&i| bit(swing, i)) {
                let d = cell_centre(i);
                set_bit(&mut out.bytes[m..], swing_cell(DVec3::new(-d.x, d.y, d.z)));
            }
            for b in (0..TWIST_BINS).filter(|&b| bit(twist, b)) {
                // Reflection reverses the sense of a turn about the bone: bin b of twist t holds
                // -t in bin TWIST_BINS - 1 - b (the bins' edges are symmetric about 0).
                set_bit(&mut out.bytes[m + SWING_CELLS / 8..], TWIST_BINS - 1 - b);
            }
        }
        out
    }

    fn slot(&self, s: usize) -> (&[u8], &[u8]) {
        let bytes = &self.bytes[s * SLOT_BYTES..(s + 1) * SLOT_BYTES];
        bytes.split_at(SWING_CELLS / 8)
    }
}

/// A slot's rotation relative to its parent slot's (to the character frame for the spine and
/// the thighs).
pub fn relative(canonical: &[DQuat; SLOTS], slot: Slot) -> DQuat {
    let own = canonical[slot.index()];
    match slot.parent() {
        Some(p) => canonical[p.index()].conjugate() * own,
        None => own,
    }
}

/// The swing direction `q·y` and the twist angle about `y` (radians, in (-π, π]) of `q = swing ·
/// twist`.
pub fn swing_twist(q: DQuat) -> (DVec3, f64) {
    let direction = q * DVec3::Y;
    let twist = arc(DVec3::Y, direction).conjugate() * q;
    // q and -q are one rotation: the half angle's cosine taken non-negative keeps the twist in
    // (-π, π].
    let (y, w) = if twist.w < 0.0 {
        (-twist.y, -twist.w)
    } else {
        (twist.y, twist.w)
    };
    (direction, 2.0 * y.atan2(w))
}

/// The rotation of swing direction `direction` and twist `twist` about `y`.
pub fn from_swing_twist(direction: DVec3, twist: f64) -> DQuat {
    (arc(DVec3::Y, direction) * DQuat::from_rotation_y(twist)).normalize()
}

fn arc(a: DVec3, b: DVec3) -> DQuat {
    DQuat::from_rotation_arc(a.normalize(), b.normalize())
}

fn set_bit(bits: &mut [u8], i: usize) {
    bits[i / 8] |= 1 << (i % 8);
}

fn bit(bits: &[u8], i: usize) -> bool {
    bits[i / 8] & (1 << (i % 8)) != 0
}

/// The cube-map cell of a direction.
fn swing_cell(d: DVec3) -> usize {
    let a = d.abs();
    let (axis, major) = if a.x >= a.y && a.x >= a.z {
        (0, d.x)
    } else if a.y >= a.z {
        (1, d.y)
    } else {
        (2, d.z)
    };
    let (u, v) = match axis {
        0 => (d.y, d.z),
        1 => (d.z, d.x),
        _ => (d.x, d.y),
    };
    let face = 2 * axis + usize::from(major < 0.0);
    let scale = major.abs().max(1e-300);
    let cell =
        |c: f64| (((c / scale + 1.0) * 0.5 * FACE_CELLS as f64) as usize).min(FACE_CELLS - 1);
    (face * FACE_CELLS + cell(u)) * FACE_CELLS + cell(v)
}

/// The direction at the middle of cube-map cell `i`.
fn cell_centre(i: usize) -> DVec3 {
    let (face, rest) = (i / (FACE_CELLS * FACE_CELLS), i % (FACE_CELLS * FACE_CELLS));
    let at = |k: usize| (k as f64 + 0.5) / FACE_CELLS as f64 * 2.0 - 1.0;
    let (u, v) = (at(rest / FACE_CELLS), at(rest % FACE_CELLS));
    let sign = if face % 2 == 0 { 1.0 } else { -1.0 };
    let d = match face / 2 {
        0 => DVec3::new(sign, u, v),
        1 => DVec3::new(v, sign, u),
        _ => DVec3::new(u, v, sign),
    };
    d.normalize()
}

/// The largest angle from a cell's middle to its corners, radians.
fn cell_radius() -> f64 {
    // At a face's middle a cell is widest in angle: half its diagonal there.
    let half = 1.0 / FACE_CELLS as f64;
    (half * std::f64::consts::SQRT_2).atan()
}

fn twist_bin(twist: f64) -> usize {
    let t = (twist + std::f64::consts::PI) / std::f64::consts::TAU;
    ((t * TWIST_BINS as f64) as usize).min(TWIST_BINS - 1)
}

/// One slot's limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlotLimit {
    /// The middle of the swing region and two directions square to it (azimuth axes).
    centre: DVec3,
    e1: DVec3,
    e2: DVec3,
    /// The largest swing from the middle per azimuth sector, radians.
    reach: [f64; SECTORS],
    /// The twist interval: its middle and half width, radians (half width π: any twist).
    twist_mid: f64,
    twist_half: f64,
    /// For the quick test ([`SlotLimit::surely_inside`]): the cosine of the smallest reach of
    /// any sector, and of each sector's reach (a hair less); the half twist interval's middle as
    /// a half-angle rotation (cos, sin), and the tangent of a quarter of its width (infinite for
    /// any twist).
    inner_cos: f64,
    reach_cos: [f64; SECTORS],
    twist_turn: (f64, f64),
    twist_tan: f64,
}

/// Every slot's limits (`None` for slots the library never showed).
#[derive(Clone, Debug, PartialEq)]
pub struct JointLimits {
    slots: [Option<SlotLimit>; SLOTS],
}

impl JointLimits {
    /// The limits of `seen`, each widened by `margin` radians.
    pub fn new(seen: &SeenRanges, margin: f64) -> JointLimits {
        JointLimits {
            slots: std::array::from_fn(|s| {
                let (swing, twist) = seen.slot(s);
                slot_limit(swing, twist, margin)
            }),
        }
    }

    /// The limit of `slot`, if the library showed it.
    pub fn slot(&self, slot: Slot) -> Option<&SlotLimit> {
        self.slots[slot.index()].as_ref()
    }

    /// How far (radians) the worst slot of a pose's canonical orientations lies outside its
    /// limits (0 inside).
    pub fn excess(&self, canonical: &[DQuat; SLOTS]) -> f64 {
        Slot::ALL
            .into_iter()
            .filter_map(|slot| Some(self.slot(slot)?.excess(relative(canonical, slot))))
            .fold(0.0, f64::max)
    }
}

impl SlotLimit {
    /// True when relative rotation `q` lies surely inside (false: it may lie outside), without
    /// a trigonometric call: its bone within the region's inner cone, its twist (the
    /// swing-twist decomposition's, `(w, y)` of `q` normalised) within the interval. What every
    /// step asks of every slot, mostly of a pose well inside. `q` need not be normalised (a
    /// product of unit quaternions will do): the test is homogeneous in it, its bone direction
    /// `q·y·q*` measured against `|q|²`.
    #[inline]
    pub fn surely_inside(&self, q: DQuat) -> bool {
        let direction = q * DVec3::Y;
        let n2 = q.length_squared();
        let cos = direction.dot(self.centre);
        if cos < self.inner_cos * n2 {
            // Beyond the inner cone: inside all the same below the boundary's lower end between
            // the two sector middles about the azimuth (found to 1e-5 rad without atan2; both
            // neighbours too where it lies that close to a middle).
            let azimuth = fast_azimuth(direction.dot(self.e1), direction.dot(self.e2));
            let t = azimuth / (std::f64::consts::TAU / SECTORS as f64) - 0.5;
            let (k, f) = (t.floor(), t - t.floor());
            let at = |i: f64| self.reach_cos[(i as i64).rem_euclid(SECTORS as i64) as usize];
            let mut bound = at(k).max(at(k + 1.0));
            if !(1e-3..=1.0 - 1e-3).contains(&f) {
                bound = bound.max(at(k - 1.0)).max(at(k + 2.0));
            }
            if cos < bound * n2 {
                return false;
            }
        }
        if self.twist_tan == f64::INFINITY {
            return true;
        }
        // The twist's half-angle rotation turned back by the interval's middle's.
        let (c, s) = self.twist_turn;
        let (w, y) = (q.w * c + q.y * s, q.y * c - q.w * s);
        let (w, y) = if w < 0.0 { (-w, -y) } else { (w, y) };
        y.abs() <= self.twist_tan * w
    }

    /// How far (radians) relative rotation `q` lies outside: the swing's and the twist's excess,
    /// the larger.
    pub fn excess(&self, q: DQuat) -> f64 {
        let (direction, twist) = swing_twist(q);
        let (angle, boundary) = self.swing_of(direction);
        let twist_out = circular_offset(twist, self.twist_mid).abs() - self.twist_half;
        let excess = (angle - boundary).max(twist_out);
        if excess <= INSIDE {
            0.0
        } else {
            excess
        }
    }

    /// `q` moved into the limits by the least swing and twist (`None` when it is inside).
    pub fn project(&self, q: DQuat) -> Option<DQuat> {
        let (direction, twist) = swing_twist(q);
        let (angle, boundary) = self.swing_of(direction);
        let offset = circular_offset(twist, self.twist_mid);
        if angle <= boundary + INSIDE && offset.abs() <= self.twist_half + INSIDE {
            return None;
        }
        let direction = if angle > boundary {
            let across = direction - self.centre * direction.dot(self.centre);
            let across = across.try_normalize().unwrap_or(self.e1);
            self.centre * boundary.cos() + across * boundary.sin()
        } else {
            direction
        };
        let twist = self.twist_mid + offset.clamp(-self.twist_half, self.twist_half);
        Some(from_swing_twist(direction, twist))
    }

    /// The swing angle of `direction` from the region's middle and the region's boundary angle
    /// at its azimuth (interpolated between sector middles).
    fn swing_of(&self, direction: DVec3) -> (f64, f64) {
        let angle = direction.dot(self.centre).clamp(-1.0, 1.0).acos();
        let azimuth = direction.dot(self.e2).atan2(direction.dot(self.e1));
        let t = wrap(azimuth / std::f64::consts::TAU, 1.0) * SECTORS as f64 - 0.5;
        let k = t.floor();
        let f = t - k;
        let at = |i: f64| self.reach[(i as i64).rem_euclid(SECTORS as i64) as usize];
        (angle, at(k) * (1.0 - f) + at(k + 1.0) * f)
    }
}

/// The azimuth of `(x, y)` in `[0, 2π)`, to within 1e-5 rad (a polynomial of the octant's
/// arctangent): what finds a swing's sector, whose width is 0.2 rad.
fn fast_azimuth(x: f64, y: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI, TAU};
    let (ax, ay) = (x.abs(), y.abs());
    let (small, large) = if ax > ay { (ay, ax) } else { (ax, ay) };
    if large == 0.0 {
        return 0.0;
    }
    let z = small / large;
    let z2 = z * z;
    let a = z
        * (0.999_866
            + z2 * (-0.330_299_5 + z2 * (0.180_141 + z2 * (-0.085_133 + z2 * 0.020_835_1))));
    let a = if ay > ax { FRAC_PI_2 - a } else { a };
    let a = if x < 0.0 { PI - a } else { a };
    let a = if y < 0.0 { TAU - a } else { a };
    a.min(TAU - 1e-12)
}

/// `x.rem_euclid(period)` (`period > 0`), to the bit, without the remainder's division where
/// `x` lies within a period of 0 (an angle's: every call here).
#[inline]
fn wrap(x: f64, period: f64) -> f64 {
    if x.abs() < period {
        // `x % period` is `x` itself there.
        if x < 0.0 {
            x + period
        } else {
            x
        }
    } else {
        x.rem_euclid(period)
    }
}

/// `angle - mid` wrapped into (-π, π].
fn circular_offset(angle: f64, mid: f64) -> f64 {
    let d = wrap(angle - mid, std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// A slot's limit from its seen swing cells and twist bins.
fn slot_limit(swing: &[u8], twist: &[u8], margin: f64) -> Option<SlotLimit> {
    let cells: Vec<DVec3> = (0..SWING_CELLS)
        .filter(|&i| bit(swing, i))
        .map(cell_centre)
        .collect();
    let first = *cells.first()?;
    let centre = cells.iter().sum::<DVec3>().try_normalize().unwrap_or(first);
    let e1 = centre.any_orthonormal_vector();
    let e2 = centre.cross(e1);
    let mut reach = [0.0f64; SECTORS];
    let radius = cell_radius();
    let width = std::f64::consts::TAU / SECTORS as f64;
    for c in &cells {
        let angle = c.dot(centre).clamp(-1.0, 1.0).acos();
        let azimuth = c.dot(e2).atan2(c.dot(e1)).rem_euclid(std::f64::consts::TAU);
        // A cell covers the azimuths its disc subtends at this distance from the middle.
        let spread = if angle > radius {
            (radius.sin() / angle.sin()).min(1.0).asin()
        } else {
            std::f64::consts::PI
        };
        let reached = (angle + radius + margin).min(std::f64::consts::PI);
        for (k, sector) in reach.iter_mut().enumerate() {
            let middle = (k as f64 + 0.5) * width;
            if circular_offset(middle, azimuth).abs() <= spread + 0.5 * width {
                *sector = sector.max(reached);
            }
        }
    }
    let reach = without_spikes(reach);
    let (twist_mid, twist_half) = twist_interval(twist, margin);
    let smallest = reach.iter().copied().fold(f64::INFINITY, f64::min);
    let reach_cos = reach.map(|r| (r - 1e-9).max(0.0).cos());
    // A hair inside: the quick test must never call a rotation on the boundary inside.
    let quarter = 0.5 * (twist_half - 1e-9);
    Some(SlotLimit {
        centre,
        e1,
        e2,
        reach,
        twist_mid,
        twist_half,
        inner_cos: (smallest - 1e-9).max(0.0).cos(),
        reach_cos,
        twist_turn: ((0.5 * twist_mid).cos(), (0.5 * twist_mid).sin()),
        twist_tan: if twist_half >= std::f64::consts::PI {
            f64::INFINITY
        } else {
            quarter.tan()
        },
    })
}

/// `reach` raised so that it falls no faster than [`BOUNDARY_SLOPE`] radians per radian of
/// azimuth from any sector (the least such region holding the seen one): a few seen directions
/// make a cone, not a spike, so a swing leaving the region sideways is projected a short way back,
/// not far down the spike's side.
fn without_spikes(reach: [f64; SECTORS]) -> [f64; SECTORS] {
    let width = std::f64::consts::TAU / SECTORS as f64;
    std::array::from_fn(|k| {
        (0..SECTORS)
            .map(|j| {
                let apart = (k as i64 - j as i64).rem_euclid(SECTORS as i64);
                let steps = apart.min(SECTORS as i64 - apart) as f64;
                reach[j] - BOUNDARY_SLOPE * steps * width
            })
            .fold(reach[k], f64::max)
    })
}

/// How steeply a swing region's boundary may fall from one azimuth to the next (see
/// [`without_spikes`]).
const BOUNDARY_SLOPE: f64 = 1.0;

/// The shortest circular interval holding every seen twist bin, widened by half a bin and
/// `margin`: its middle and half width (π when it covers the circle).
fn twist_interval(twist: &[u8], margin: f64) -> (f64, f64) {
    let bin = std::f64::consts::TAU / TWIST_BINS as f64;
    let seen: Vec<usize> = (0..TWIST_BINS).filter(|&i| bit(twist, i)).collect();
    if seen.is_empty() {
        return (0.0, std::f64::consts::PI);
    }
    // The largest run of unseen bins is what the interval leaves out.
    let (mut gap_start, mut gap) = (0, 0);
    for (k, &b) in seen.iter().enumerate() {
        let next = seen[(k + 1) % seen.len()];
        let run = (next + TWIST_BINS - b - 1) % TWIST_BINS;
        if run > gap || seen.len() == 1 {
            (gap_start, gap) = (b, run);
        }
    }
    let covered = TWIST_BINS - gap;
    let start = -std::f64::consts::PI + (gap_start + gap + 1) as f64 * bin;
    let half = (0.5 * covered as f64 * bin + margin).min(std::f64::consts::PI);
    (start + 0.5 * covered as f64 * bin, half)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits_of(rotations: &[DQuat], slot: Slot, margin: f64) -> SlotLimit {
        let mut seen = SeenRanges::default();
        for &q in rotations {
            let mut canonical = [DQuat::IDENTITY; SLOTS];
            canonical[slot.index()] = q;
            seen.observe(&canonical);
        }
        *JointLimits::new(&seen, margin).slot(slot).unwrap()
    }

    #[test]
    fn swing_twist_round_trips() {
        for (axis, angle, twist) in [
            (DVec3::X, 0.7, 0.3),
            (DVec3::Z, 2.0, -2.5),
            (DVec3::new(1.0, 0.2, -0.4), 1.2, 3.0),
        ] {
            let q = DQuat::from_axis_angle(axis.normalize(), angle) * DQuat::from_rotation_y(twist);
            let (d, t) = swing_twist(q);
            let back = from_swing_twist(d, t);
            assert!(back.dot(q).abs() > 1.0 - 1e-12, "{q} {back}");
        }
    }

    /// A quaternion with a negative real part gave twists beyond π (a stored right shoulder of
    /// the library fell outside the limits learned from it).
    #[test]
    fn twists_lie_within_a_half_turn_whatever_the_quaternion_sign() {
        for twist in [-3.0, -1.0, 0.5, 3.1] {
            let q = DQuat::from_rotation_x(0.4) * DQuat::from_rotation_y(twist);
            for q in [q, -q] {
                let (_, t) = swing_twist(q);
                assert!((t - twist).abs() < 1e-9, "{q}: {t} for {twist}");
            }
        }
    }

    #[test]
    fn the_quick_test_never_calls_a_rotation_outside_inside() {
        // A hinge-like region (elongated: the inner cone is small) and random rotations about
        // it: what the quick test lets through lies inside by the full test.
        let seen: Vec<DQuat> = (0..=40)
            .flat_map(|k| {
                let bend = k as f64 * 3f64.to_radians();
                [-30.0f64, 0.0, 30.0]
                    .map(|t| DQuat::from_rotation_x(bend) * DQuat::from_rotation_y(t.to_radians()))
            })
            .collect();
        let slot = Slot::Limb(crate::roles::LimbPart::Forearm, crate::roles::Side::Left);
        let limit = limits_of(&seen, slot, 5f64.to_radians());
        let mut state = 11u64;
        let mut r = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let (mut quick, mut inside) = (0, 0);
        for _ in 0..20_000 {
            let axis = DVec3::new(r(), r(), r()).normalize();
            let q = DQuat::from_axis_angle(axis, 4.0 * r());
            inside += usize::from(limit.excess(q) == 0.0);
            if limit.surely_inside(q) {
                quick += 1;
                assert_eq!(limit.excess(q), 0.0, "{q}");
            }
            // Homogeneous: a quaternion off unit length is judged as its normalised self.
            for scale in [0.97, 1.03] {
                if limit.surely_inside(q * scale) {
                    assert_eq!(limit.excess(q), 0.0, "{q} × {scale}");
                }
            }
        }
        // The quick test settles most of what is inside.
        assert!(quick * 10 > inside * 7, "{quick} of {inside}");
    }

    #[test]
    fn wrap_is_rem_euclid_to_the_bit() {
        let tau = std::f64::consts::TAU;
        for x in [
            -7.0, -6.3, -tau, -3.0, -1e-300, -0.0, 0.0, 0.5, 1.0, 3.0, tau, 6.3, 20.0,
        ] {
            for period in [1.0, tau] {
                let (a, b) = (wrap(x, period), x.rem_euclid(period));
                assert_eq!(a.to_bits(), b.to_bits(), "{x} mod {period}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn the_fast_azimuth_is_atan2s_to_a_hair() {
        for k in 0..3600 {
            let a = k as f64 * std::f64::consts::TAU / 3600.0;
            let (x, y) = (a.cos() * 2.5, a.sin() * 2.5);
            let exact = y.atan2(x).rem_euclid(std::f64::consts::TAU);
            let d = (fast_azimuth(x, y) - exact).abs();
            assert!(d < 2e-5 || (std::f64::consts::TAU - d) < 2e-5, "{a}: {d}");
        }
    }

    #[test]
    fn every_cell_centre_lies_in_its_cell() {
        for i in 0..SWING_CELLS {
            assert_eq!(swing_cell(cell_centre(i)), i);
        }
    }

    #[test]
    fn seen_rotations_are_inside_and_far_ones_are_projected_onto_the_boundary() {
        // A hinge: bending about x up to 120°, twist within ±20°.
        let seen: Vec<DQuat> = (0..=60)
            .flat_map(|k| {
                let bend = k as f64 * 2f64.to_radians();
                [-20.0f64, 0.0, 20.0]
                    .map(|t| DQuat::from_rotation_x(bend) * DQuat::from_rotation_y(t.to_radians()))
            })
            .collect();
        let limit = limits_of(
            &seen,
            Slot::Limb(crate::roles::LimbPart::Forearm, crate::roles::Side::Left),
            0.0,
        );
        for &q in &seen {
            assert_eq!(limit.excess(q), 0.0, "{q}");
            assert!(limit.project(q).is_none());
        }
        // Bent backwards, and twisted far: outside, and projected inside, to the boundary.
        for q in [
            DQuat::from_rotation_x(-1.0),
            DQuat::from_rotation_x(0.8) * DQuat::from_rotation_y(1.5),
        ] {
            assert!(limit.excess(q) > 0.2, "{q}");
            let p = limit.project(q).unwrap();
            assert_eq!(limit.excess(p), 0.0, "{p}");
            assert!(limit.project(p).is_none());
        }
        // Sideways swing is bounded near the hinge's plane (a cell and a sector's width).
        assert!(limit.excess(DQuat::from_rotation_z(1.0)) > 0.4);
    }

    #[test]
    fn the_twist_interval_wraps_around_the_half_turn() {
        let mut bits = [0u8; TWIST_BINS / 8];
        for b in [0, 1, 70, 71] {
            set_bit(&mut bits, b);
        }
        let (mid, half) = twist_interval(&bits, 0.0);
        assert!(
            circular_offset(mid, std::f64::consts::PI).abs() < 1e-9,
            "{mid}"
        );
        assert!(
            (half - 4.0 * std::f64::consts::TAU / 72.0 * 0.5).abs() < 1e-9,
            "{half}"
        );
        let (_, all) = twist_interval(&[0xff; TWIST_BINS / 8], 0.0);
        assert!((all - std::f64::consts::PI).abs() < 1e-9);
    }
}
