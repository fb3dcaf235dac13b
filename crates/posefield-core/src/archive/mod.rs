//! The pose database file: a standard safetensors container (readable with the `safetensors`
//! Python package too) holding the pose arrays, plus one metadata entry `posefield` with the
//! header (rig, settings, sources) and a blake3 checksum over header and tensors.
//!
//! Written atomically; loading checks the format version first (a newer file gets a clear
//! message), then the checksum, then every shape and index.

mod index;

use std::collections::HashMap;
use std::path::Path;

use glam::{DQuat, DVec3};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use serde_json::value::RawValue;

use crate::character::SLOTS;
use crate::database::{PoseArrays, PoseDatabase};
use crate::error::{Error, Result};
use crate::format::{
    pack_rotation, unpack_rotation, Header, FORMAT_VERSION, OLDEST_FORMAT, PACKED_BYTES,
};
use crate::limits::{SeenRanges, SLOT_BYTES};
use crate::settings::Settings;

/// The metadata key holding posefield's envelope.
const KEY: &str = "posefield";

#[derive(Serialize)]
struct EnvelopeOut<'a> {
    format_version: u32,
    checksum: String,
    header: &'a RawValue,
}

#[derive(Deserialize)]
struct EnvelopeIn<'a> {
    format_version: u32,
    checksum: String,
    #[serde(borrow)]
    header: &'a RawValue,
}

pub(super) struct Tensor {
    name: &'static str,
    dtype: Dtype,
    shape: Vec<usize>,
    data: Vec<u8>,
}

pub(super) fn f32_bytes(values: impl Iterator<Item = f64>) -> Vec<u8> {
    values.flat_map(|v| (v as f32).to_le_bytes()).collect()
}

/// `values` as little-endian bytes, each by `to_le`.
pub(super) fn le_bytes<T: Copy, const N: usize>(values: &[T], to_le: fn(T) -> [u8; N]) -> Vec<u8> {
    values.iter().flat_map(|&v| to_le(v)).collect()
}

fn tensors(db: &PoseDatabase) -> Vec<Tensor> {
    let a = db.arrays();
    let (p, j, e, c) = (db.len(), SLOTS, db.effectors().len(), db.num_cells());
    let h = db.header().settings.history_s.len();
    let quats = |q: &[DQuat]| f32_bytes(q.iter().flat_map(|q| [q.x, q.y, q.z, q.w]));
    let vecs = |v: &[DVec3]| f32_bytes(v.iter().flat_map(|v| [v.x, v.y, v.z]));
    let u32s = |v: &[u32]| le_bytes(v, u32::to_le_bytes);
    let i32s = |v: &[i32]| le_bytes(v, i32::to_le_bytes);
    let t = |name, dtype, shape: Vec<usize>, data| Tensor {
        name,
        dtype,
        shape,
        data,
    };
    // As read or built (packed once); a database made some other way is packed here.
    let packed: Vec<u8> = match a.packed.len() == a.rotations.len() {
        true => a.packed.concat(),
        false => a.rotations.iter().flat_map(|&q| pack_rotation(q)).collect(),
    };
    let mut all = vec![
        t("rotations", Dtype::U8, vec![p, j, PACKED_BYTES], packed),
        t("effectors", Dtype::F32, vec![p, e, 3], vecs(&a.effectors)),
        t("history", Dtype::F32, vec![p, e, h, 3], vecs(&a.history)),
        t(
            "root_heights",
            Dtype::F32,
            vec![p],
            f32_bytes(a.root_heights.iter().copied()),
        ),
        t("root_tilts", Dtype::F32, vec![p, 4], quats(&a.root_tilts)),
        t(
            "origins",
            Dtype::U32,
            vec![p, 2],
            u32s(a.origins.as_flattened()),
        ),
        t(
            "cell_keys",
            Dtype::I32,
            vec![c, 3],
            i32s(a.cell_keys.as_flattened()),
        ),
        t("cell_starts", Dtype::U32, vec![c + 1], u32s(&a.cell_starts)),
        t(
            "seen_ranges",
            Dtype::U8,
            vec![j, SLOT_BYTES],
            a.seen.as_bytes().to_vec(),
        ),
    ];
    all.extend(index::tensors(db.motion_index()));
    all
}

/// blake3 over the header text and every tensor (name, dtype, shape, bytes) in name order.
fn checksum<'a>(
    header: &str,
    tensors: impl Iterator<Item = (&'a str, Dtype, &'a [usize], &'a [u8])>,
) -> String {
    let mut all: Vec<_> = tensors.collect();
    all.sort_by(|a, b| a.0.cmp(b.0));
    let mut h = blake3::Hasher::new();
    h.update(header.as_bytes());
    for (name, dtype, shape, data) in all {
        h.update(name.as_bytes());
        h.update(format!("{dtype:?}{shape:?}").as_bytes());
        h.update(&(data.len() as u64).to_le_bytes());
        h.update(data);
    }
    h.finalize().to_hex().to_string()
}

/// The database as file bytes.
pub fn to_bytes(db: &PoseDatabase) -> Result<Vec<u8>> {
    let (tensors, metadata) = prepare(db)?;
    safetensors::serialize(views(&tensors)?, Some(metadata)).map_err(serialize_error)
}

/// The tensors and the metadata (the checksummed header) of the file.
fn prepare(db: &PoseDatabase) -> Result<(Vec<Tensor>, HashMap<String, String>)> {
    let header_json = serde_json::to_string(db.header()).map_err(serialize_error)?;
    let tensors = tensors(db);
    let sum = checksum(
        &header_json,
        tensors
            .iter()
            .map(|t| (t.name, t.dtype, t.shape.as_slice(), t.data.as_slice())),
    );
    let raw = RawValue::from_string(header_json).map_err(serialize_error)?;
    let envelope = EnvelopeOut {
        format_version: db.header().format_version,
        checksum: sum,
        header: &raw,
    };
    let meta = serde_json::to_string(&envelope).map_err(serialize_error)?;
    // One metadata key only: safetensors writes its metadata map in hash order, and a single
    // entry keeps the file byte-identical from build to build.
    Ok((tensors, HashMap::from([(KEY.to_string(), meta)])))
}

fn views(tensors: &[Tensor]) -> Result<Vec<(&str, TensorView<'_>)>> {
    tensors
        .iter()
        .map(|t| TensorView::new(t.dtype, t.shape.clone(), &t.data).map(|v| (t.name, v)))
        .collect::<std::result::Result<_, _>>()
        .map_err(serialize_error)
}

fn serialize_error(e: impl std::fmt::Display) -> Error {
    Error::database("pose database", e.to_string())
}

/// Writes the database to `path` atomically, streaming it to the temporary file (no copy of
/// the whole file in memory: with a large library's source list, that copy is a build's peak).
pub fn save(db: &PoseDatabase, path: &Path) -> Result<()> {
    crate::io::atomic::write_via(path, |tmp| {
        let (tensors, metadata) = prepare(db)?;
        safetensors::serialize_to_file(views(&tensors)?, Some(metadata), tmp).map_err(|e| match e {
            safetensors::SafeTensorError::IoError(io) => Error::io(path, io),
            other => serialize_error(other),
        })
    })
}

/// Reads a database file.
pub fn load(path: &Path) -> Result<PoseDatabase> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    from_bytes(&bytes, &path.display().to_string())
}

/// Reads database bytes; `label` names the file in errors.
pub fn from_bytes(bytes: &[u8], label: &str) -> Result<PoseDatabase> {
    let err = |m: String| Error::database(label, m);
    let st = SafeTensors::deserialize(bytes).map_err(|e| {
        err(format!(
            "not a pose database, or truncated or corrupted ({e})"
        ))
    })?;
    let (_, meta) =
        SafeTensors::read_metadata(bytes).map_err(|e| err(format!("unreadable header ({e})")))?;
    let text = meta
        .metadata()
        .as_ref()
        .and_then(|m| m.get(KEY))
        .ok_or_else(|| err("a safetensors file, but not a posefield pose database".into()))?;
    let envelope: EnvelopeIn =
        serde_json::from_str(text).map_err(|e| err(format!("corrupted header ({e})")))?;
    let supported = FORMAT_VERSION;
    if envelope.format_version > supported {
        return Err(err(format!(
            "written by a newer posefield (format {}); this version reads format {supported}: upgrade posefield",
            envelope.format_version
        )));
    }
    if envelope.format_version < OLDEST_FORMAT {
        return Err(err(format!(
            "written by an older posefield (format {}); this version reads formats \
             {OLDEST_FORMAT} to {supported} (any rig, with the joint limits the library shows): \
             build the database again with `posefield build`",
            envelope.format_version
        )));
    }
    let stored: Vec<(String, TensorView)> = st.tensors();
    let sum = checksum(
        envelope.header.get(),
        stored
            .iter()
            .map(|(n, v)| (n.as_str(), v.dtype(), v.shape(), v.data())),
    );
    if sum != envelope.checksum {
        return Err(err("checksum mismatch: the file is corrupted".into()));
    }
    let mut header: Header = serde_json::from_str(envelope.header.get())
        .map_err(|e| err(format!("corrupted header ({e})")))?;
    if header.format_version != envelope.format_version {
        return Err(err(format!(
            "corrupted header (format {} inside a file of format {})",
            header.format_version, envelope.format_version
        )));
    }
    let arrays = read_arrays(&st, &header).map_err(err)?;
    let motion_index = index::read(&st, header.motion_index.as_ref(), header.sources.len());
    let motion_index = motion_index.map_err(err)?;
    // Read, an older file is a database of today's format: saved, it is written as one.
    header.format_version = FORMAT_VERSION;
    check_header(&header, &arrays).map_err(err)?;
    let db = PoseDatabase::new(header, arrays).map_err(|e| match e {
        Error::Database { message, .. } => err(message),
        other => other,
    })?;
    Ok(db.with_motion_index(motion_index))
}

/// The cell grid's bounding box at most, in cells: the runtime looks cells up in a dense array
/// over it (a human reach volume takes a few thousand cells of 10 cm).
const MAX_GRID_CELLS: u128 = 1 << 24;

/// What [`PoseDatabase::new`] takes for granted of the header, which a file may break: a valid
/// rig, settings in range, at least one effector, and a cell grid of bounded extent.
fn check_header(header: &Header, arrays: &PoseArrays) -> std::result::Result<(), String> {
    let skeleton = &header.skeleton;
    skeleton
        .hierarchy()
        .validate()
        .and_then(|()| skeleton.roles().validate(skeleton.len()))
        .map_err(|e| format!("invalid rig in the header ({e})"))?;
    header
        .settings
        .validate()
        .map_err(|e| format!("invalid build settings in the header ({e})"))?;
    if header.effectors.is_empty() {
        return Err("the header names no effector".into());
    }
    let axis = |a: usize| arrays.cell_keys.iter().map(move |k| i64::from(k[a]));
    let lo = [0, 1, 2].map(|a| axis(a).min().unwrap_or(0));
    let hi = [0, 1, 2].map(|a| axis(a).max().unwrap_or(0));
    let cells: u128 = (0..3).map(|a| (hi[a] - lo[a] + 1) as u128).product();
    if cells > MAX_GRID_CELLS {
        return Err(format!(
            "the cell grid spans {cells} cells (keys from {lo:?} to {hi:?}); at most {MAX_GRID_CELLS} are supported"
        ));
    }
    Ok(())
}

fn read_arrays(st: &SafeTensors, header: &Header) -> std::result::Result<PoseArrays, String> {
    let get = |name: &str, dtype: Dtype, width: &[usize]| tensor(st, name, dtype, width);
    let e = header.effectors.len();
    let (rotations, packed, p) = read_rotations(st, header)?;
    let (eff, p_e) = get("effectors", Dtype::F32, &[e, 3])?;
    let h = header.settings.history_s.len();
    let (hist, p_v) = get("history", Dtype::F32, &[e, h, 3])?;
    let (heights, p_h) = get("root_heights", Dtype::F32, &[])?;
    let (tilts, p_t) = get("root_tilts", Dtype::F32, &[4])?;
    let (origins, p_o) = get("origins", Dtype::U32, &[2])?;
    let (keys, _) = get("cell_keys", Dtype::I32, &[3])?;
    let (starts, _) = get("cell_starts", Dtype::U32, &[])?;
    let (seen, _) = get("seen_ranges", Dtype::U8, &[SLOT_BYTES])?;
    let seen =
        SeenRanges::from_bytes(seen).ok_or("tensor 'seen_ranges' is not one row per body slot")?;
    if [p_e, p_v, p_h, p_t, p_o].iter().any(|&n| n != p) {
        return Err("tensors disagree on the number of poses".into());
    }
    Ok(PoseArrays {
        rotations,
        packed,
        effectors: vecs(f32s(&eff)),
        history: vecs(f32s(&hist)),
        root_heights: f32s(&heights),
        root_tilts: quats(f32s(&tilts)),
        origins: u32s(&origins)
            .chunks_exact(2)
            .map(|c| [c[0], c[1]])
            .collect(),
        cell_keys: keys
            .chunks_exact(12)
            .map(|c| [0, 4, 8].map(|o| i32::from_le_bytes([c[o], c[o + 1], c[o + 2], c[o + 3]])))
            .collect(),
        cell_starts: u32s(&starts),
        seen,
    })
}

/// The stored rotations, unpacked and packed, and how many poses: format 4 packs each in 40
/// bits; format 3 held four f32 (kept as they were, packed for the next save).
#[allow(clippy::type_complexity)]
fn read_rotations(
    st: &SafeTensors,
    header: &Header,
) -> std::result::Result<(Vec<DQuat>, Vec<[u8; PACKED_BYTES]>, usize), String> {
    if header.format_version >= 4 {
        let (rot, p) = tensor(st, "rotations", Dtype::U8, &[SLOTS, PACKED_BYTES])?;
        let bytes = |c: &[u8]| -> [u8; PACKED_BYTES] { std::array::from_fn(|k| c[k]) };
        let packed: Vec<_> = rot.chunks_exact(PACKED_BYTES).map(bytes).collect();
        let rotations = packed.iter().map(|&b| unpack_rotation(b)).collect();
        return Ok((rotations, packed, p));
    }
    let (rot, p) = tensor(st, "rotations", Dtype::F32, &[SLOTS, 4])?;
    let rotations = quats(f32s(&rot));
    let packed = rotations.iter().copied().map(pack_rotation).collect();
    Ok((rotations, packed, p))
}

/// Tensor `name`'s bytes and rows, checked to be `dtype` with rows of shape `width`.
pub(super) fn tensor(
    st: &SafeTensors,
    name: &str,
    dtype: Dtype,
    width: &[usize],
) -> std::result::Result<(Vec<u8>, usize), String> {
    let t = st
        .tensor(name)
        .map_err(|_| format!("tensor '{name}' is missing"))?;
    let shape = t.shape();
    if t.dtype() != dtype || shape.len() != width.len() + 1 || shape[1..] != *width {
        return Err(format!(
            "tensor '{name}' has dtype {:?} shape {shape:?}, expected {dtype:?} (n, {width:?})",
            t.dtype()
        ));
    }
    Ok((t.data().to_vec(), shape[0]))
}

pub(super) fn f32s(b: &[u8]) -> Vec<f64> {
    b.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64)
        .collect()
}

pub(super) fn u32s(b: &[u8]) -> Vec<u32> {
    b.chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn quats(v: Vec<f64>) -> Vec<DQuat> {
    v.chunks_exact(4)
        .map(|c| DQuat::from_xyzw(c[0], c[1], c[2], c[3]))
        .collect()
}

fn vecs(v: Vec<f64>) -> Vec<DVec3> {
    v.chunks_exact(3)
        .map(|c| DVec3::new(c[0], c[1], c[2]))
        .collect()
}
