//! Rotation helpers: Euler angles at the BVH boundary, rotation vectors (log / exp) for blending
//! in the tangent space, and angles between rotations.

use glam::{DMat3, DQuat, DVec3};

/// A coordinate axis, as used by Euler channels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Axis {
    /// The x axis.
    X,
    /// The y axis.
    Y,
    /// The z axis.
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// The unit vector along this axis.
    pub fn unit(self) -> DVec3 {
        match self {
            Axis::X => DVec3::X,
            Axis::Y => DVec3::Y,
            Axis::Z => DVec3::Z,
        }
    }

    /// "X", "Y" or "Z".
    pub fn letter(self) -> char {
        match self {
            Axis::X => 'X',
            Axis::Y => 'Y',
            Axis::Z => 'Z',
        }
    }
}

/// Rotation of `degrees` about `axis`.
pub fn axis_rotation(axis: Axis, degrees: f64) -> DQuat {
    DQuat::from_axis_angle(axis.unit(), degrees.to_radians())
}

/// The rotation `R = R_a0(e0) R_a1(e1) ...` for Euler angles in degrees applied in the listed
/// order (BVH's convention: the first channel is the outermost rotation).
pub fn quat_from_euler(axes: &[Axis], degrees: &[f64]) -> DQuat {
    let mut q = DQuat::IDENTITY;
    for (&axis, &angle) in axes.iter().zip(degrees) {
        q *= axis_rotation(axis, angle);
    }
    q.normalize()
}

/// Euler angles (degrees) in the order `axes` that reproduce `q`, choosing among the equivalent
/// solutions the one closest to `previous` (so that curves written out do not jump by 360°).
///
/// Three distinct axes give an exact decomposition; fewer axes keep the twist about them
/// (a one-axis joint stores only that part of any rotation given to it).
pub fn euler_from_quat(q: DQuat, axes: &[Axis], previous: Option<&[f64]>) -> Vec<f64> {
    match axes.len() {
        0 => Vec::new(),
        1 => {
            let a = axes[0].unit();
            let twist = 2.0 * q.xyz().dot(a).atan2(q.w);
            vec![unwrap_near(twist.to_degrees(), previous.map(|p| p[0]))]
        }
        2 => {
            let third = missing_axis(axes[0], axes[1]);
            let full = [axes[0], axes[1], third];
            let angles = tait_bryan(q, full, previous.map(|p| [p[0], p[1], 0.0]));
            angles[..2].to_vec()
        }
        _ => {
            let full = [axes[0], axes[1], axes[2]];
            let prev = previous.map(|p| [p[0], p[1], p[2]]);
            tait_bryan(q, full, prev).to_vec()
        }
    }
}

fn missing_axis(a: Axis, b: Axis) -> Axis {
    [Axis::X, Axis::Y, Axis::Z]
        .into_iter()
        .find(|&c| c != a && c != b)
        .unwrap_or(Axis::Z)
}

/// Decomposes `q` as `R_i(a) R_j(b) R_k(c)` for a permutation (i, j, k).
fn tait_bryan(q: DQuat, axes: [Axis; 3], previous: Option<[f64; 3]>) -> [f64; 3] {
    let (i, j, k) = (axes[0].index(), axes[1].index(), axes[2].index());
    // Even permutations (XYZ, YZX, ZXY) have sign +1.
    let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
    let m = DMat3::from_quat(q.normalize());
    let r = |row: usize, col: usize| m.col(col)[row];
    let sin_b = (s * r(i, k)).clamp(-1.0, 1.0);
    let b = sin_b.asin();
    let (a, c) = if b.cos() > 1e-9 {
        ((-s * r(j, k)).atan2(r(k, k)), (-s * r(i, j)).atan2(r(i, i)))
    } else {
        // Gimbal lock: a and c turn about the same axis; put it all into a.
        let rest = m * DMat3::from_quat(DQuat::from_axis_angle(axes[1].unit(), -b));
        let rr = |row: usize, col: usize| rest.col(col)[row];
        ((s * rr(k, j)).atan2(rr(j, j)), 0.0)
    };
    let first = [a.to_degrees(), b.to_degrees(), c.to_degrees()];
    let Some(prev) = previous else {
        return first;
    };
    // The other solution of the same rotation: (a + 180, 180 - b, c + 180).
    let second = [first[0] + 180.0, 180.0 - first[1], first[2] + 180.0];
    let near = |sol: [f64; 3]| -> [f64; 3] {
        [
            unwrap_near(sol[0], Some(prev[0])),
            unwrap_near(sol[1], Some(prev[1])),
            unwrap_near(sol[2], Some(prev[2])),
        ]
    };
    let (x, y) = (near(first), near(second));
    let dist = |v: [f64; 3]| (0..3).map(|n| (v[n] - prev[n]).abs()).sum::<f64>();
    if dist(y) + 1e-9 < dist(x) {
        y
    } else {
        x
    }
}

/// `angle` plus a multiple of 360 that brings it nearest `previous` (or into (-180, 180]).
pub fn unwrap_near(angle: f64, previous: Option<f64>) -> f64 {
    let center = previous.unwrap_or(0.0);
    let turns = ((angle - center) / 360.0).round();
    angle - 360.0 * turns
}

/// Rotation vector (axis times angle in radians, angle in [0, π]) of `q`: the logarithm map.
pub fn log(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let v = q.xyz();
    let s = v.length();
    if s < 1e-12 {
        return v * (2.0 / q.w.max(1e-300));
    }
    // A small rotation (the solver's every step): atan(x) / x by its series, no atan2.
    if s < SERIES_BELOW * q.w {
        let x2 = (s / q.w) * (s / q.w);
        let atan_over_x = 1.0
            - x2 * (1.0 / 3.0
                - x2 * (1.0 / 5.0 - x2 * (1.0 / 7.0 - x2 * (1.0 / 9.0 - x2 * (1.0 / 11.0)))));
        return v * (2.0 * atan_over_x / q.w);
    }
    v * (2.0 * s.atan2(q.w) / s)
}

/// `log` takes the series of atan below this tangent of the half angle, `exp` those of sin and
/// cos below this angle: their remainders lie below 1e-14 there.
const SERIES_BELOW: f64 = 0.1;
/// See [`SERIES_BELOW`].
const EXP_SERIES_BELOW: f64 = 0.3;

/// The rotation with rotation vector `v`: the exponential map.
pub fn exp(v: DVec3) -> DQuat {
    let angle2 = v.length_squared();
    if angle2 < EXP_SERIES_BELOW * EXP_SERIES_BELOW {
        // sin(h) / (2h) and cos(h) of the half angle h by their series: no sincos.
        let h2 = 0.25 * angle2;
        let s = 0.5 * (1.0 - h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0 * (1.0 - h2 / 72.0))));
        let c = 1.0 - h2 / 2.0 * (1.0 - h2 / 12.0 * (1.0 - h2 / 30.0 * (1.0 - h2 / 56.0)));
        return DQuat::from_xyzw(v.x * s, v.y * s, v.z * s, c);
    }
    let angle = angle2.sqrt();
    let half = 0.5 * angle;
    let s = half.sin() / angle;
    DQuat::from_xyzw(v.x * s, v.y * s, v.z * s, half.cos())
}

/// `e^x` for `x <= 0` to a relative 1e-9 (0 below -700): two to the power of `x / ln 2`'s
/// whole part by the exponent's bits, its fraction by a polynomial. What weighs a candidate, a
/// hundred times a step, where `f64::exp` is the step's largest cost.
#[inline]
pub fn fast_exp(x: f64) -> f64 {
    if x < -700.0 || x.is_nan() {
        return 0.0;
    }
    let x = x.min(0.0);
    let n = (x * std::f64::consts::LOG2_E).floor();
    let r = x - n * std::f64::consts::LN_2;
    // e^r on [0, ln 2), Taylor to r^11: its remainder is below 1e-10 there.
    let mut p = 1.0 / 39_916_800.0;
    for k in (0..11).rev() {
        p = p * r + 1.0 / FACTORIALS[k];
    }
    p * f64::from_bits(((n as i64 + 1023) as u64) << 52)
}

/// `ln x` for `x > 0` to 1e-12 (negative infinity for 0): the exponent's bits times ln 2, the
/// mantissa's logarithm by the series of `atanh`. See [`fast_exp`].
#[inline]
pub fn fast_ln(x: f64) -> f64 {
    if x <= 0.0 || !x.is_finite() || x < f64::MIN_POSITIVE {
        return if x == f64::INFINITY {
            x
        } else if x > 0.0 {
            x.ln()
        } else {
            f64::NEG_INFINITY
        };
    }
    let bits = x.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52));
    let mut e = e as f64;
    // The mantissa about 1 (in [0.707, 1.414)): the series converges fastest there.
    if m > std::f64::consts::SQRT_2 {
        m *= 0.5;
        e += 1.0;
    }
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    let mut sum = 1.0 / 19.0;
    for k in (0..9).rev() {
        sum = sum * t2 + 1.0 / (2 * k + 1) as f64;
    }
    e * std::f64::consts::LN_2 + 2.0 * t * sum
}

/// `k!` for `k` up to 10.
const FACTORIALS: [f64; 11] = [
    1.0,
    1.0,
    2.0,
    6.0,
    24.0,
    120.0,
    720.0,
    5040.0,
    40320.0,
    362_880.0,
    3_628_800.0,
];

/// The angle (radians, in [0, π]) of the rotation taking `a` to `b`.
pub fn angle_between(a: DQuat, b: DQuat) -> f64 {
    let d = a.conjugate() * b;
    2.0 * d.xyz().length().atan2(d.w.abs())
}

/// `to`, or where the way from `from` to it turns `limit` (radians) when it turns more: a turn
/// held to its budget.
#[inline]
pub fn turn_at_most(from: DQuat, to: DQuat, limit: f64) -> DQuat {
    let turned = angle_between(from, to);
    if turned > limit {
        from.slerp(to, limit / turned).normalize()
    } else {
        to
    }
}

/// `v` shortened to `limit` when longer. (glam's `clamp_length_max` rounds differently: this
/// keeps every figure bit for bit.)
#[inline]
pub fn clamp_length(v: DVec3, limit: f64) -> DVec3 {
    let length2 = v.length_squared();
    // Surely within the limit (by far more than the rounding of the squares): no root taken.
    if length2 < limit * limit * (1.0 - 1e-12) {
        return v;
    }
    let length = length2.sqrt();
    if length > limit {
        v * (limit / length)
    } else {
        v
    }
}

/// `q` or `-q`, whichever is on the same hemisphere as `reference` (same rotation, continuous
/// components).
pub fn same_hemisphere(q: DQuat, reference: DQuat) -> DQuat {
    if q.dot(reference) < 0.0 {
        -q
    } else {
        q
    }
}

#[cfg(test)]
mod fast_tests {
    use super::*;

    #[test]
    fn fast_exp_and_ln_are_the_library_s_to_a_hair() {
        for k in 0..20_000 {
            let x = -(k as f64) * 0.0371;
            let (a, b) = (fast_exp(x), x.exp());
            assert!((a - b).abs() <= 1e-9 * b + 1e-300, "exp {x}: {a} vs {b}");
        }
        assert_eq!(fast_exp(-800.0), 0.0);
        for k in 1..20_000 {
            let x = k as f64 * 1.7e-4 * (1.0 + (k % 7) as f64);
            let (a, b) = (fast_ln(x), x.ln());
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                "ln {x}: {a} vs {b}"
            );
        }
        assert_eq!(fast_ln(0.0), f64::NEG_INFINITY);
        assert!((fast_ln(1e-310) - 1e-310f64.ln()).abs() < 1e-9);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const ORDERS: [[Axis; 3]; 6] = [
        [Axis::X, Axis::Y, Axis::Z],
        [Axis::X, Axis::Z, Axis::Y],
        [Axis::Y, Axis::X, Axis::Z],
        [Axis::Y, Axis::Z, Axis::X],
        [Axis::Z, Axis::X, Axis::Y],
        [Axis::Z, Axis::Y, Axis::X],
    ];

    #[test]
    fn euler_composes_in_listed_order() {
        // R = Rz(90) Rx(90): x maps through Rx (unchanged) then Rz (to +y).
        let q = quat_from_euler(&[Axis::Z, Axis::X], &[90.0, 90.0]);
        let v = q * DVec3::X;
        assert!((v - DVec3::Y).length() < 1e-12, "{v}");
        // and y maps through Rx to +z, which Rz leaves alone.
        let w = q * DVec3::Y;
        assert!((w - DVec3::Z).length() < 1e-12, "{w}");
    }

    #[test]
    fn gimbal_lock_round_trips() {
        for order in ORDERS {
            for b in [90.0, -90.0] {
                let q = quat_from_euler(&order, &[30.0, b, -20.0]);
                let e = euler_from_quat(q, &order, None);
                let back = quat_from_euler(&order, &e);
                assert!(angle_between(q, back) < 1e-7, "{order:?} {b} {e:?}");
            }
        }
    }

    #[test]
    fn unwrap_follows_previous() {
        assert!((unwrap_near(-179.0, Some(179.0)) - 181.0).abs() < 1e-12);
        assert!((unwrap_near(350.0, None) + 10.0).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn euler_round_trip(order in 0usize..6, a in -179.0f64..179.0, b in -89.0f64..89.0,
                            c in -179.0f64..179.0) {
            let axes = ORDERS[order];
            let q = quat_from_euler(&axes, &[a, b, c]);
            let e = euler_from_quat(q, &axes, None);
            prop_assert!((e[0] - a).abs() < 1e-7 && (e[1] - b).abs() < 1e-7 && (e[2] - c).abs() < 1e-7,
                "{:?} -> {:?}", (a, b, c), e);
        }

        #[test]
        fn continuity_picks_equivalent_angles(order in 0usize..6, a in -170.0f64..170.0,
                                              b in -80.0f64..80.0, c in -170.0f64..170.0) {
            // Whatever the solution, it is the same rotation and no farther than the plain one.
            let axes = ORDERS[order];
            let prev = [a + 181.0, 180.0 - b, c - 179.0];
            let q = quat_from_euler(&axes, &[a, b, c]);
            let e = euler_from_quat(q, &axes, Some(&prev));
            prop_assert!(angle_between(q, quat_from_euler(&axes, &e)) < 1e-7);
            let d: f64 = (0..3).map(|n| (e[n] - prev[n]).abs()).sum();
            prop_assert!(d < 5.0, "{e:?} vs {prev:?}");
        }

        #[test]
        fn log_exp_inverse(x in -3.0f64..3.0, y in -3.0f64..3.0, z in -3.0f64..3.0) {
            let v = DVec3::new(x, y, z);
            prop_assume!(v.length() < std::f64::consts::PI - 1e-6);
            let back = log(exp(v));
            prop_assert!((back - v).length() < 1e-9, "{v} {back}");
            prop_assert!((exp(v).length() - 1.0).abs() < 1e-12);
        }
    }
}
