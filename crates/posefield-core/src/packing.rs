//! A stored rotation's packed form: 40 bits a quaternion, the only form a database keeps (its
//! poses and its motion index's legs alike).

/// Bits of each of a packed rotation's three smallest components.
const PACK_BITS: u32 = 12;
/// Bytes of a packed rotation: 2 bits of index and three components, in 5 bytes.
pub const PACKED_BYTES: usize = 5;
/// Their range: the largest component of a unit quaternion is at least 1/2, so the others lie
/// within ±1/√2.
const PACK_RANGE: f64 = std::f64::consts::FRAC_1_SQRT_2;
/// Levels of a component: an odd count, so that 0 is one of them.
const PACK_LEVELS: f64 = ((1u32 << PACK_BITS) - 2) as f64;

/// A unit quaternion in 40 bits, "smallest three": the index of its largest component (2 bits)
/// and the other three (12 bits each, within ±1/√2), the largest taken positive (`q` and `-q`
/// are one rotation). Within 0.06° of `q`: a stored pose's hand moves less than 1 mm.
pub fn pack_rotation(q: glam::DQuat) -> [u8; PACKED_BYTES] {
    let c = q.to_array();
    // The largest component, the last of those within a packing step of it: the largest an
    // unpacked rotation reconstructs comes out that far off the others, and the same index then
    // packs it again the same way.
    let most = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let largest = (0..4)
        .rev()
        .find(|&k| c[k].abs() >= most - 1e-3)
        .unwrap_or(3);
    let sign = if c[largest] < 0.0 { -1.0 } else { 1.0 };
    let mut packed = largest as u64;
    for (slot, &v) in c
        .iter()
        .enumerate()
        .filter(|&(k, _)| k != largest)
        .map(|(_, v)| v)
        .enumerate()
    {
        let unit = ((sign * v / PACK_RANGE).clamp(-1.0, 1.0) + 1.0) * 0.5;
        let level = (unit * PACK_LEVELS).round() as u64;
        packed |= level << (2 + PACK_BITS as usize * slot);
    }
    let bytes = packed.to_le_bytes();
    std::array::from_fn(|k| bytes[k])
}

/// The unit quaternion [`pack_rotation`] packed.
pub fn unpack_rotation(bytes: [u8; PACKED_BYTES]) -> glam::DQuat {
    let mut wide = [0u8; 8];
    wide[..PACKED_BYTES].copy_from_slice(&bytes);
    let packed = u64::from_le_bytes(wide);
    let largest = (packed & 3) as usize;
    let mut c = [0.0; 4];
    let mut sum = 0.0;
    let others = (0..4).filter(|&k| k != largest);
    for (slot, k) in others.enumerate() {
        let level = (packed >> (2 + PACK_BITS as usize * slot)) & ((1 << PACK_BITS) - 1);
        c[k] = (level as f64 / PACK_LEVELS * 2.0 - 1.0) * PACK_RANGE;
        sum += c[k] * c[k];
    }
    c[largest] = (1.0 - sum).max(0.0).sqrt();
    glam::DQuat::from_array(c).normalize()
}
