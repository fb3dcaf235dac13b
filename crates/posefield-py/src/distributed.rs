//! The build's steps one at a time, for a distributed build (`posefield.distributed`, dask):
//! map a few clips, merge one cell's samples, reduce one cell, assemble once. Every function calls
//! the same core code as the local `Builder`, so the two builds write the same bytes.
//!
//! What travels between processes is plain data: the first clip's skeleton as JSON (only its
//! names, parents and roles are used on the workers), samples as `PoseSample::encode` bytes,
//! rest offsets as little-endian f64, settings as the keyword arguments of `Builder`.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use glam::DVec3;
use posefield_core as core;
use posefield_core::io::library;
use posefield_core::offline::{
    assemble_build, bottom_k, decode_track, encode_track, fill_in, reduce_cell as core_reduce_cell,
    BuildSettings, Builder, CellKey, CellReservoir, ClipOffsets, PoseSample, SourceClip,
};
use posefield_core::Skeleton;
use pyo3::prelude::*;
use pyo3::pybacked::PyBackedBytes;
use pyo3::types::{PyBytes, PyDict};
use rayon::prelude::*;

use crate::database::PyPoseDatabase;
use crate::errors::IntoPy;
use crate::motion::{overrides, PySkeleton};
use crate::settings::from_kwargs;

type Key = (i32, i32, i32);
/// One clip's result in `map_clips`: index, label, source (label, blake3, frames, rig), rest
/// offsets (empty for a clip of another rig than the main one), error.
type ClipResult<'py> = (
    u32,
    String,
    Option<(String, String, u64, String, String)>,
    Option<(Bound<'py, PyBytes>, Bound<'py, PyBytes>)>,
    Option<(String, String)>,
);
/// A clip's rest offsets and motion-index track as bytes (each empty where it has none).
type ClipBytes = (Vec<u8>, Vec<u8>);
/// What `map_clips` returns: per clip its result, and {cell key: samples}.
type Mapped<'py> = (Vec<ClipResult<'py>>, Bound<'py, PyDict>);

fn bad(message: impl Into<String>) -> PyErr {
    crate::errors::to_py(core::Error::invalid(message))
}

fn encode(samples: &[PoseSample]) -> Vec<u8> {
    let mut out = Vec::new();
    PoseSample::encode(samples, &mut out);
    out
}

fn encode_offsets(offsets: &[DVec3]) -> Vec<u8> {
    offsets
        .iter()
        .flat_map(|v| v.to_array())
        .flat_map(f64::to_le_bytes)
        .collect()
}

fn decode_offsets(bytes: &[u8], joints: usize) -> PyResult<Vec<DVec3>> {
    if bytes.len() != joints * 24 {
        return Err(bad(format!(
            "rest offsets of {} bytes do not fit a rig of {joints} joints",
            bytes.len()
        )));
    }
    let f = |c: &[u8]| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]));
    Ok(bytes
        .chunks_exact(24)
        .map(|c| DVec3::new(f(&c[..8]), f(&c[8..16]), f(&c[16..])))
        .collect())
}

/// Decodes parts of one cell's samples, checking they belong to `cell` (when given) and agree
/// in shape.
fn decode_cell(parts: &[&[u8]], cell: Option<CellKey>) -> PyResult<Vec<PoseSample>> {
    let mut all = Vec::new();
    for part in parts {
        all.extend(PoseSample::decode(part).py_err()?);
    }
    let shape = |s: &PoseSample| {
        [
            s.rotations.len(),
            s.effectors.len(),
            s.history.len(),
            s.feature.len(),
        ]
    };
    let Some(first) = all.first() else {
        return Ok(all);
    };
    let (key, dims) = (cell.unwrap_or(first.cell), shape(first));
    if all.iter().any(|s| s.cell != key || shape(s) != dims) {
        return Err(bad(format!(
            "samples of cell {key:?} mixed with samples of another cell or rig"
        )));
    }
    Ok(all)
}

/// The first clip's skeleton as JSON, for `map_clips` on other processes.
#[pyfunction]
pub fn skeleton_to_json(skeleton: &PySkeleton) -> PyResult<String> {
    serde_json::to_string(&skeleton.inner).map_err(|e| bad(e.to_string()))
}

/// The map step for a few clips: each read, hashed and sampled, the samples kept per cell in a
/// bounded reservoir (its bottom-k, whatever the number of clips). Returns per clip (index,
/// label, (label, blake3, frames) or None, (rest offsets, motion-index track) as bytes or None,
/// (error class, message) or None), and {cell key: samples bytes}.
#[pyfunction]
#[pyo3(signature = (skeleton_json, clips, *, settings = None, units = None, up = None, mapping = None))]
pub fn map_clips<'py>(
    py: Python<'py>,
    skeleton_json: &str,
    clips: Vec<(u32, String, PathBuf)>,
    settings: Option<&Bound<'_, PyDict>>,
    units: Option<&str>,
    up: Option<&str>,
    mapping: Option<PathBuf>,
) -> PyResult<Mapped<'py>> {
    let s: BuildSettings = from_kwargs(settings)?;
    // Light samples only: the workers hold keys, cells and features; the few frames k-means
    // picks are read back at the end (`complete_clips`).
    let capacity = s.samples_per_cell;
    let (builder, o) = worker_builder(skeleton_json, s, units, up, mapping)?;
    let (results, cells) = py.detach(|| {
        let mut reservoir = CellReservoir::new(capacity);
        let mut results = Vec::with_capacity(clips.len());
        // A few clips at a time in parallel (as many as the core's threads), so that memory
        // holds the reservoir and a few clips, never the task's every sample.
        for batch in clips.chunks(rayon::current_num_threads().max(1)) {
            let mapped: Vec<_> = batch
                .par_iter()
                .map(|(index, label, path)| map_clip(&builder, &o, *index, label, path))
                .collect();
            for ((index, label, _), result) in batch.iter().zip(mapped) {
                let kept = result.map(|(source, offsets, samples)| {
                    reservoir.add(samples);
                    (source, offsets)
                });
                results.push((*index, label.clone(), kept));
            }
        }
        let cells: Vec<(CellKey, Vec<u8>)> = reservoir
            .into_cells()
            .into_iter()
            .map(|(key, samples)| (key, encode(&samples)))
            .collect();
        (results, cells)
    });
    let per_clip = results
        .into_iter()
        .map(|(index, label, result)| clip_result(py, index, label, result))
        .collect::<PyResult<Vec<_>>>()?;
    let dict = PyDict::new(py);
    for (key, bytes) in cells {
        dict.set_item((key[0], key[1], key[2]), PyBytes::new(py, &bytes))?;
    }
    Ok((per_clip, dict))
}

/// One clip's map: read, hashed and sampled, with its rest offsets and motion-index track as
/// bytes (empty when it has none).
fn map_clip(
    builder: &Builder,
    rig_overrides: &core::RigOverrides,
    index: u32,
    label: &str,
    path: &std::path::Path,
) -> core::Result<(SourceClip, ClipBytes, Vec<PoseSample>)> {
    let clip = library::ClipFile {
        label: label.to_owned(),
        path: path.to_owned(),
    };
    let (motion, source) = library::read_clip(&clip, rig_overrides)?;
    let samples = builder.samples(index, &motion, &source)?;
    let offsets = builder
        .offsets_of(&motion)
        .map_or_else(Vec::new, |o| encode_offsets(&o));
    let track = builder.track(index, &motion, &source)?;
    let track = track.map_or_else(Vec::new, |t| encode_track(&t));
    Ok((source, (offsets, track), samples))
}

/// One clip's row of `map_clips`' answer: its source and bytes, or its error's class and message.
fn clip_result<'py>(
    py: Python<'py>,
    index: u32,
    label: String,
    result: core::Result<(SourceClip, ClipBytes)>,
) -> PyResult<ClipResult<'py>> {
    Ok(match result {
        Ok((source, (offsets, track))) => (
            index,
            label,
            Some((
                source.path,
                source.blake3,
                source.frames,
                source.rig,
                source.body,
            )),
            Some((PyBytes::new(py, &offsets), PyBytes::new(py, &track))),
            None,
        ),
        Err(e) => {
            let message = e.to_string();
            let class = crate::errors::to_py(e).get_type(py).name()?.to_string();
            (index, label, None, None, Some((class, message)))
        }
    })
}

/// The shuffle's merge for one cell: the bottom-k of the samples of every part (any order, any
/// grouping: the result is the same).
#[pyfunction]
pub fn merge_cells<'py>(
    py: Python<'py>,
    parts: Vec<PyBackedBytes>,
    capacity: usize,
) -> PyResult<Bound<'py, PyBytes>> {
    let merged = py.detach(|| {
        let slices: Vec<&[u8]> = parts.iter().map(|p| p.as_ref()).collect();
        decode_cell(&slices, None).map(|all| encode(&bottom_k(all, capacity)))
    })?;
    Ok(PyBytes::new(py, &merged))
}

/// The reduce step for one cell: k-means over its (bottom-k) samples; the representatives'
/// bytes.
#[pyfunction]
#[pyo3(signature = (cell, samples, *, settings = None))]
pub fn reduce_cell<'py>(
    py: Python<'py>,
    cell: Key,
    samples: PyBackedBytes,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyBytes>> {
    let s: BuildSettings = from_kwargs(settings)?;
    let key = [cell.0, cell.1, cell.2];
    let reduced = py.detach(|| {
        let all = decode_cell(&[samples.as_ref()], Some(key))?;
        // In key order and bounded, as the local reservoir hands cells to k-means.
        let sample = bottom_k(all, s.samples_per_cell);
        Ok::<_, PyErr>(encode(&core_reduce_cell(&s, key, sample)))
    })?;
    Ok(PyBytes::new(py, &reduced))
}

/// The frames k-means chose, by clip, from the reduced cells' bytes: {clip index: [frames]}.
#[pyfunction]
pub fn chosen_frames(
    py: Python<'_>,
    reduced: BTreeMap<Key, PyBackedBytes>,
) -> PyResult<BTreeMap<u32, Vec<u32>>> {
    py.detach(|| {
        let cells = reduced
            .iter()
            .map(|(&(x, y, z), bytes)| Ok(([x, y, z], decode_cell(&[bytes], Some([x, y, z]))?)))
            .collect::<PyResult<Vec<_>>>()?;
        Ok(core::offline::chosen_frames(&cells))
    })
}

/// The read-back of a streaming build for a few clips: full samples of the chosen frames,
/// as (clip index, label, path, frames, blake3 recorded by the map). A clip whose content changed
/// since the map is an error.
#[pyfunction]
#[pyo3(signature = (skeleton_json, clips, *, settings = None, units = None, up = None, mapping = None))]
pub fn complete_clips<'py>(
    py: Python<'py>,
    skeleton_json: &str,
    clips: Vec<(u32, String, PathBuf, Vec<u32>, String)>,
    settings: Option<&Bound<'_, PyDict>>,
    units: Option<&str>,
    up: Option<&str>,
    mapping: Option<PathBuf>,
) -> PyResult<Bound<'py, PyBytes>> {
    let s: BuildSettings = from_kwargs(settings)?;
    let (builder, o) = worker_builder(skeleton_json, s, units, up, mapping)?;
    let bytes = py.detach(|| {
        let full: Vec<core::Result<Vec<PoseSample>>> = clips
            .par_iter()
            .map(|(index, label, path, frames, blake3)| {
                let clip = library::ClipFile {
                    label: label.clone(),
                    path: path.clone(),
                };
                let (motion, source) = library::read_clip(&clip, &o)?;
                if &source.blake3 != blake3 {
                    return Err(core::Error::invalid(format!(
                        "{label}: the file changed during the build"
                    )));
                }
                builder.complete_samples(*index, &motion, &source, frames)
            })
            .collect();
        let full: Vec<PoseSample> = full
            .into_iter()
            .collect::<core::Result<Vec<_>>>()?
            .into_iter()
            .flatten()
            .collect();
        Ok::<_, core::Error>(encode(&full))
    });
    Ok(PyBytes::new(py, &bytes.py_err()?))
}

/// The assemble step, once: the database from the first clip's skeleton, the sources as
/// (clip index, label, blake3, frames, rig, body conventions), every clip's (rest offsets (empty
/// for clips of other rigs), motion-index track (empty for none)) and the reduced cells.
#[pyfunction]
#[pyo3(signature = (skeleton, sources, offsets, reduced, completed, *, settings = None))]
pub fn assemble(
    py: Python<'_>,
    skeleton: &PySkeleton,
    sources: Vec<(u32, String, String, u64, String, String)>,
    offsets: Vec<(PyBackedBytes, PyBackedBytes)>,
    reduced: BTreeMap<Key, PyBackedBytes>,
    completed: Vec<PyBackedBytes>,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyPoseDatabase> {
    let s: BuildSettings = from_kwargs(settings)?;
    let first = &skeleton.inner;
    // The same bounded, content-chosen clips as the local build's median skeleton.
    let mut kept = ClipOffsets::default();
    let mut tracks = BTreeMap::new();
    for (source, (bytes, track)) in sources.iter().zip(&offsets) {
        if !bytes.is_empty() {
            kept.offer(source.0, &source.2, decode_offsets(bytes, first.len())?);
        }
        if !track.is_empty() {
            tracks.insert(source.0, decode_track(track).py_err()?);
        }
    }
    let offsets = kept.offsets();
    let sources: BTreeMap<u32, SourceClip> = sources
        .into_iter()
        .map(|(index, path, blake3, frames, rig, body)| {
            let source = SourceClip {
                path,
                blake3,
                frames,
                rig,
                body,
            };
            (index, source)
        })
        .collect();
    let db = py.detach(|| {
        let cells = reduced
            .iter()
            .map(|(&(x, y, z), bytes)| Ok(([x, y, z], decode_cell(&[bytes], Some([x, y, z]))?)))
            .collect::<PyResult<Vec<_>>>()?;
        // Read-back samples of many cells: decoded as they are, matched by clip and frame.
        let mut full = Vec::new();
        for bytes in &completed {
            full.extend(PoseSample::decode(bytes).py_err()?);
        }
        let cells = fill_in(cells, full).py_err()?;
        assemble_build(first, s, sources, &offsets, (cells, tracks)).py_err()
    })?;
    Ok(PyPoseDatabase {
        inner: Arc::new(db),
    })
}

/// The streaming builder a worker task maps or reads back with, and the rig overrides.
fn worker_builder(
    skeleton_json: &str,
    settings: BuildSettings,
    units: Option<&str>,
    up: Option<&str>,
    mapping: Option<PathBuf>,
) -> PyResult<(Builder, core::RigOverrides)> {
    let o = overrides(units, up, mapping)?;
    let first: Skeleton = serde_json::from_str(skeleton_json).map_err(|e| bad(e.to_string()))?;
    Ok((Builder::streaming(settings, &first).py_err()?, o))
}
