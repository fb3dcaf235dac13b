//! The motion index's tensors in the database file (format 5): per clip its id and frame
//! count, per index frame the trackers, the root, the packed leg rotations and the contacts. Its
//! header (rate, features, weights, predictor) rides in the file's header.

use glam::{DQuat, DVec3};
use safetensors::tensor::{Dtype, SafeTensors};

use super::{f32_bytes, le_bytes, tensor, Tensor};
use crate::format::PACKED_BYTES;
use crate::tracking::{ClipTrack, IndexHeader, MotionIndex, Trackers, LEG_SLOTS};

/// Numbers per index frame: the head's position and rotation, both hands' positions.
const TRACKER_WIDTH: usize = 13;
/// The root's position and rotation.
const ROOT_WIDTH: usize = 7;
const LEGS: usize = LEG_SLOTS.len();

/// The index's tensors (none without an index).
pub(super) fn tensors(index: Option<&MotionIndex>) -> Vec<Tensor> {
    let Some(index) = index else {
        return Vec::new();
    };
    let n = index.frames();
    let frames = || {
        index.clips.iter().flat_map(|c| 0..c.len()).zip(
            index
                .clips
                .iter()
                .flat_map(|c| std::iter::repeat_n(c, c.len())),
        )
    };
    let clips: Vec<u32> = index
        .clips
        .iter()
        .flat_map(|c| [c.clip, c.len() as u32])
        .collect();
    let trackers = f32_bytes(frames().flat_map(|(f, c)| tracker_numbers(&c.trackers[f])));
    let roots = f32_bytes(frames().flat_map(|(f, c)| {
        let (p, q) = c.roots[f];
        [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
    }));
    let legs: Vec<u8> = frames().flat_map(|(f, c)| c.legs[f].concat()).collect();
    let contacts: Vec<u8> = index
        .clips
        .iter()
        .flat_map(|c| c.contacts.iter().copied())
        .collect();
    let t = |name, dtype, shape: Vec<usize>, data| Tensor {
        name,
        dtype,
        shape,
        data,
    };
    vec![
        t(
            "index_clips",
            Dtype::U32,
            vec![index.clips.len(), 2],
            le_bytes(&clips, u32::to_le_bytes),
        ),
        t(
            "index_trackers",
            Dtype::F32,
            vec![n, TRACKER_WIDTH],
            trackers,
        ),
        t("index_roots", Dtype::F32, vec![n, ROOT_WIDTH], roots),
        t("index_legs", Dtype::U8, vec![n, LEGS, PACKED_BYTES], legs),
        t("index_contacts", Dtype::U8, vec![n], contacts),
    ]
}

fn tracker_numbers(t: &Trackers) -> [f64; TRACKER_WIDTH] {
    let (h, q) = t.head;
    let (r, l) = (t.hands[0].0, t.hands[1].0);
    [
        h.x, h.y, h.z, q.x, q.y, q.z, q.w, r.x, r.y, r.z, l.x, l.y, l.z,
    ]
}

/// The index the file holds (None where its header has none), checked against `sources` (the
/// database's clip count).
pub(super) fn read(
    st: &SafeTensors,
    header: Option<&IndexHeader>,
    sources: usize,
) -> Result<Option<MotionIndex>, String> {
    let Some(header) = header else {
        return Ok(None);
    };
    check_header(header)?;
    let (clips, _) = tensor(st, "index_clips", Dtype::U32, &[2])?;
    let (trackers, n) = tensor(st, "index_trackers", Dtype::F32, &[TRACKER_WIDTH])?;
    let (roots, n_r) = tensor(st, "index_roots", Dtype::F32, &[ROOT_WIDTH])?;
    let (legs, n_l) = tensor(st, "index_legs", Dtype::U8, &[LEGS, PACKED_BYTES])?;
    let (contacts, n_c) = tensor(st, "index_contacts", Dtype::U8, &[])?;
    let spans: Vec<[u32; 2]> = super::u32s(&clips)
        .chunks_exact(2)
        .map(|c| [c[0], c[1]])
        .collect();
    let total: u64 = spans.iter().map(|s| u64::from(s[1])).sum();
    if [n_r, n_l, n_c].iter().any(|&m| m != n) || total != n as u64 {
        return Err("the motion index's tensors disagree on its frames".into());
    }
    if spans.windows(2).any(|w| w[0][0] >= w[1][0])
        || spans.iter().any(|s| s[0] as usize >= sources || s[1] == 0)
    {
        return Err(
            "the motion index names clips out of order, or not in the database's sources".into(),
        );
    }
    let trackers = super::f32s(&trackers);
    let roots = super::f32s(&roots);
    if trackers.iter().chain(&roots).any(|v| !v.is_finite()) {
        return Err("the motion index holds values that are not finite".into());
    }
    let unit = |rows: &[f64], width: usize, at: usize| {
        rows.chunks_exact(width).all(|r| {
            let q = &r[at..at + 4];
            ((q.iter().map(|v| v * v).sum::<f64>()).sqrt() - 1.0).abs() < 1e-3
        })
    };
    if !(unit(&trackers, TRACKER_WIDTH, 3) && unit(&roots, ROOT_WIDTH, 3)) {
        return Err("the motion index holds rotations that are not unit quaternions".into());
    }
    let mut index = MotionIndex {
        header: header.clone(),
        clips: Vec::with_capacity(spans.len()),
    };
    let mut at = 0;
    for [clip, frames] in spans {
        let range = at..at + frames as usize;
        index.clips.push(ClipTrack {
            clip,
            trackers: range
                .clone()
                .map(|f| trackers_of(&trackers[f * TRACKER_WIDTH..]))
                .collect(),
            roots: range
                .clone()
                .map(|f| root_of(&roots[f * ROOT_WIDTH..]))
                .collect(),
            legs: range
                .clone()
                .map(|f| legs_of(&legs[f * LEGS * PACKED_BYTES..]))
                .collect(),
            contacts: contacts[range].to_vec(),
        });
        at += frames as usize;
    }
    Ok(Some(index))
}

/// The header's parts agree: weights for every feature number, a predictor of matching shape.
fn check_header(header: &IndexHeader) -> Result<(), String> {
    let d = header.layout.width();
    let w = &header.weights;
    let p = &header.predictor;
    let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
    let weights_ok = w.mean.len() == d && w.scale.len() == d && finite(&w.mean) && finite(&w.scale);
    let predictor_ok = p.weights.len() == p.outputs() * d
        && p.scale.len() == p.outputs()
        && finite(&p.weights)
        && finite(&p.bias)
        && finite(&p.scale);
    let heading_ok = header.heading.as_ref().is_none_or(|h| h.is_consistent());
    if !(header.rate_hz.is_finite() && header.rate_hz > 0.0 && weights_ok && predictor_ok) {
        return Err(
            "the motion index's header is inconsistent (rate, weights or predictor)".into(),
        );
    }
    if !heading_ok {
        return Err("the motion index's heading model is inconsistent".into());
    }
    Ok(())
}

/// A stored rotation as stored (the build rounds unit ones to f32; checked unit on reading).
fn unit(c: &[f64]) -> DQuat {
    DQuat::from_xyzw(c[0], c[1], c[2], c[3])
}

fn trackers_of(c: &[f64]) -> Trackers {
    let v = |k: usize| DVec3::new(c[k], c[k + 1], c[k + 2]);
    Trackers {
        head: (v(0), unit(&c[3..7])),
        hands: [(v(7), DQuat::IDENTITY), (v(10), DQuat::IDENTITY)],
    }
}

fn root_of(c: &[f64]) -> (DVec3, DQuat) {
    (DVec3::new(c[0], c[1], c[2]), unit(&c[3..7]))
}

fn legs_of(bytes: &[u8]) -> [[u8; PACKED_BYTES]; LEGS] {
    std::array::from_fn(|k| std::array::from_fn(|i| bytes[k * PACKED_BYTES + i]))
}
