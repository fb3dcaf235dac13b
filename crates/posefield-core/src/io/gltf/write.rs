//! The glTF writer: one binary glTF (GLB) holding the skeleton as a skin, a simple skinned body
//! and one animation per motion, in glTF's metres and +Y up.

use glam::{DMat4, DQuat, DVec3};
use serde_json::{json, Value};

use super::mesh::Body;
use crate::error::{Error, Result};
use crate::hierarchy::Channel;
use crate::math::same_hemisphere;
use crate::motion::Motion;
use crate::rig::UpAxis;
use crate::skeleton::Skeleton;

/// From the rig's units and axes to glTF's: uniform scale to metres, then for a Z-up rig the
/// rotation taking +Z to +Y (x, y, z) → (x, z, −y). Joint spaces are world-aligned at rest, so
/// conjugating local rotations by it is exact.
#[derive(Clone, Copy)]
pub(crate) struct Axes {
    pub rotation: DQuat,
    pub scale: f64,
}

impl Axes {
    pub fn of(skeleton: &Skeleton) -> Axes {
        let rotation = match skeleton.up() {
            UpAxis::Y => DQuat::IDENTITY,
            UpAxis::Z => DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2),
        };
        Axes {
            rotation,
            scale: skeleton.cm_per_unit() / 100.0,
        }
    }

    pub fn point(&self, v: DVec3) -> DVec3 {
        self.rotation * (self.scale * v)
    }

    pub fn rotation(&self, q: DQuat) -> DQuat {
        (self.rotation * q * self.rotation.conjugate()).normalize()
    }
}

/// How the skeleton is laid out as nodes. posefield writes world-aligned joints (`bind` all
/// identity, no armature); tests write other layouts to check that the reader normalises them.
#[derive(Clone, Debug, Default)]
pub(crate) struct Layout {
    /// World rotation of each joint's node at bind.
    pub bind: Option<Vec<DQuat>>,
    /// A non-joint node above the joints: rotation, uniform scale, translation.
    pub armature: Option<(DQuat, f64, DVec3)>,
    /// No body mesh (the fuzzer's seeds must stay small).
    pub without_body: bool,
}

const ARRAY_BUFFER: u32 = 34962;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;

/// The BIN chunk under construction, with its buffer views and accessors.
#[derive(Default)]
struct Bin {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    /// A buffer view of `data` (4-byte aligned), for `target` if it holds vertex data.
    fn view(&mut self, data: &[u8], target: Option<u32>) -> usize {
        self.bytes.resize(self.bytes.len().next_multiple_of(4), 0);
        let mut view =
            json!({"buffer": 0, "byteOffset": self.bytes.len(), "byteLength": data.len()});
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bytes.extend_from_slice(data);
        self.views.push(view);
        self.views.len() - 1
    }

    fn accessor(
        &mut self,
        view: usize,
        offset: usize,
        component: u32,
        count: usize,
        kind: &str,
    ) -> usize {
        self.accessors.push(json!({
            "bufferView": view, "byteOffset": offset, "componentType": component, "count": count, "type": kind,
        }));
        self.accessors.len() - 1
    }

    /// Floats in a view of their own; with `bounds`, the accessor's min and max (required for
    /// positions and animation inputs).
    fn floats(
        &mut self,
        values: &[f32],
        width: usize,
        kind: &str,
        target: Option<u32>,
        bounds: bool,
    ) -> usize {
        let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&data, target);
        let a = self.accessor(view, 0, FLOAT, values.len() / width, kind);
        if bounds {
            let (lo, hi) = min_max(values, width);
            self.accessors[a]["min"] = json!(lo);
            self.accessors[a]["max"] = json!(hi);
        }
        a
    }
}

fn min_max(values: &[f32], width: usize) -> (Vec<f64>, Vec<f64>) {
    let mut lo = vec![f64::INFINITY; width];
    let mut hi = vec![f64::NEG_INFINITY; width];
    for chunk in values.chunks(width) {
        for (i, &v) in chunk.iter().enumerate() {
            lo[i] = lo[i].min(f64::from(v));
            hi[i] = hi[i].max(f64::from(v));
        }
    }
    (lo, hi)
}

/// `v` in single precision, or an error where it does not fit.
fn single(values: impl IntoIterator<Item = f64>, out: &mut Vec<f32>, what: &str) -> Result<()> {
    for v in values {
        let s = v as f32;
        if !s.is_finite() {
            return Err(Error::invalid(format!(
                "{what}: {v} does not fit glTF's single-precision floats"
            )));
        }
        out.push(s);
    }
    Ok(())
}

/// The skeleton in glTF's axes, as the writer lays it out.
struct Scene {
    axes: Axes,
    /// World rotation of each joint's node at bind.
    bind: Vec<DQuat>,
    /// World position of each joint at rest (metres, +Y up, under the armature if any).
    rest: Vec<DVec3>,
    /// Joints that get a translation channel.
    moved: Vec<bool>,
    /// The armature node's transform (identity without one).
    armature: DMat4,
}

impl Scene {
    fn new(motions: &[Motion], layout: &Layout) -> Result<Scene> {
        let skeleton = motions[0].skeleton();
        let axes = Axes::of(skeleton);
        let joints = skeleton.len();
        let bind = layout
            .bind
            .clone()
            .unwrap_or_else(|| vec![DQuat::IDENTITY; joints]);
        if bind.len() != joints {
            return Err(Error::invalid(
                "a layout's bind rotations must be one per joint",
            ));
        }
        let mut rest: Vec<DVec3> = Vec::with_capacity(joints);
        for j in 0..joints {
            let offset = axes.point(skeleton.offsets()[j]);
            rest.push(skeleton.parent(j).map_or(offset, |p| rest[p] + offset));
        }
        let armature = layout.armature.map_or(DMat4::IDENTITY, |(r, s, t)| {
            DMat4::from_scale_rotation_translation(DVec3::splat(s), r, t)
        });
        Ok(Scene {
            axes,
            bind,
            rest,
            moved: moved_joints(motions),
            armature,
        })
    }

    fn bind_parent(&self, skeleton: &Skeleton, j: usize) -> DQuat {
        skeleton.parent(j).map_or(DQuat::IDENTITY, |p| self.bind[p])
    }

    /// Joint `j`'s node rotation and translation for our local rotation `q` and translation `t`.
    fn node(&self, skeleton: &Skeleton, j: usize, q: DQuat, t: DVec3) -> (DQuat, DVec3) {
        let inverse_parent = self.bind_parent(skeleton, j).conjugate();
        let rotation = (inverse_parent * self.axes.rotation(q) * self.bind[j]).normalize();
        (rotation, inverse_parent * self.axes.point(t))
    }
}

/// The joints that get a translation channel: those with position channels, the character
/// root, and any whose translation leaves its rest offset in some frame.
fn moved_joints(motions: &[Motion]) -> Vec<bool> {
    let skeleton = motions[0].skeleton();
    let mut moved: Vec<bool> = (0..skeleton.len())
        .map(|j| {
            skeleton
                .channels(j)
                .iter()
                .any(|c| matches!(c, Channel::Position(_)))
        })
        .collect();
    moved[skeleton.roles().root] = true;
    for m in motions {
        for frame in m.translations().chunks(skeleton.len()) {
            for (j, (t, o)) in frame.iter().zip(skeleton.offsets()).enumerate() {
                moved[j] |= t != o;
            }
        }
    }
    moved
}

/// The whole GLB file of `motions` (one rig), one animation each.
pub(crate) fn to_glb(motions: &[Motion], layout: &Layout) -> Result<Vec<u8>> {
    let first = motions
        .first()
        .ok_or_else(|| Error::invalid("no motion to write"))?;
    let skeleton = first.skeleton();
    if let Some(other) = motions.iter().find(|m| !m.skeleton().same_rig(skeleton)) {
        return Err(Error::Mismatch(format!(
            "the motions to write are of different rigs ({} and {})",
            skeleton.rig_id(),
            other.skeleton().rig_id()
        )));
    }
    if skeleton.len() > usize::from(u16::MAX) {
        return Err(Error::invalid(format!(
            "{} joints; glTF skins written by posefield hold at most {}",
            skeleton.len(),
            u16::MAX
        )));
    }
    let scene = Scene::new(motions, layout)?;
    let mut bin = Bin::default();
    let inverse_bind = inverse_bind_matrices(&scene, &mut bin)?;
    let mesh = match layout.without_body {
        true => None,
        false => body(&scene, skeleton, &mut bin)?,
    };
    let mut animations = Vec::with_capacity(motions.len());
    for (i, m) in motions.iter().enumerate() {
        if m.num_frames() > 0 {
            let name = if motions.len() == 1 {
                "clip".to_string()
            } else {
                format!("clip{i}")
            };
            animations.push(animation(m, &scene, &mut bin, name)?);
        }
    }
    let (nodes, scene_nodes) = nodes(first, &scene, layout, mesh.is_some())?;
    let mut root = json!({
        "asset": {"version": "2.0", "generator": concat!("posefield ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"nodes": scene_nodes}],
        "nodes": nodes,
        "skins": [skin(skeleton, inverse_bind, layout)],
        "buffers": [{"byteLength": bin.bytes.len()}],
    });
    if let Some(mesh) = mesh {
        root["meshes"] = json!([mesh]);
        root["materials"] = json!([{
            "name": "body",
            "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.55, 0.35, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.7},
        }]);
    }
    if !animations.is_empty() {
        root["animations"] = json!(animations);
    }
    root["bufferViews"] = json!(bin.views);
    root["accessors"] = json!(bin.accessors);
    let text = serde_json::to_vec(&root).map_err(|e| Error::invalid(format!("glTF JSON: {e}")))?;
    super::glb::pack(&text, &bin.bytes)
}

fn skin(skeleton: &Skeleton, inverse_bind: usize, layout: &Layout) -> Value {
    let mut skin = json!({"name": "skeleton", "joints": (0..skeleton.len()).collect::<Vec<_>>(), "inverseBindMatrices": inverse_bind});
    let tops: Vec<usize> = (0..skeleton.len())
        .filter(|&j| skeleton.parent(j).is_none())
        .collect();
    if let ([top], None) = (tops.as_slice(), layout.armature) {
        skin["skeleton"] = json!(top);
    }
    skin
}

/// The inverse of each joint's world transform at bind, column-major.
fn inverse_bind_matrices(scene: &Scene, bin: &mut Bin) -> Result<usize> {
    let mut values = Vec::with_capacity(16 * scene.rest.len());
    for (p, r) in scene.rest.iter().zip(&scene.bind) {
        let world = scene.armature * DMat4::from_rotation_translation(*r, *p);
        single(
            world.inverse().to_cols_array(),
            &mut values,
            "inverse bind matrix",
        )?;
    }
    Ok(bin.floats(&values, 16, "MAT4", None, false))
}

/// The skinned body (`None` where every bone is too short to draw).
fn body(scene: &Scene, skeleton: &Skeleton, bin: &mut Bin) -> Result<Option<Value>> {
    let world = |p: DVec3| scene.armature.transform_point3(p);
    let mut body = Body::default();
    for j in 0..skeleton.len() {
        let joint = j as u16; // at most u16::MAX joints, checked by the caller
        if let Some(p) = skeleton.parent(j) {
            body.bone(p as u16, world(scene.rest[p]), world(scene.rest[j]));
        }
        if let Some(end) = skeleton.hierarchy().end_sites[j] {
            let tip = scene.rest[j] + scene.axes.point(end);
            body.bone(joint, world(scene.rest[j]), world(tip));
        }
    }
    if body.len() == 0 {
        return Ok(None);
    }
    let positions: Vec<f32> = body.positions.iter().flatten().copied().collect();
    if !positions.iter().all(|v| v.is_finite()) {
        return Err(Error::invalid(
            "the skeleton's rest pose does not fit glTF's single-precision floats",
        ));
    }
    let normals: Vec<f32> = body.normals.iter().flatten().copied().collect();
    let weights: Vec<f32> = body
        .joints
        .iter()
        .flat_map(|_| [1.0, 0.0, 0.0, 0.0])
        .collect();
    let joints: Vec<u8> = body
        .joints
        .iter()
        .flat_map(|&j| [j, 0, 0, 0])
        .flat_map(u16::to_le_bytes)
        .collect();
    let position = bin.floats(&positions, 3, "VEC3", Some(ARRAY_BUFFER), true);
    let normal = bin.floats(&normals, 3, "VEC3", Some(ARRAY_BUFFER), false);
    let joint_view = bin.view(&joints, Some(ARRAY_BUFFER));
    let joint = bin.accessor(joint_view, 0, UNSIGNED_SHORT, body.len(), "VEC4");
    let weight = bin.floats(&weights, 4, "VEC4", Some(ARRAY_BUFFER), false);
    Ok(Some(json!({
        "name": "body",
        "primitives": [{
            "attributes": {"POSITION": position, "NORMAL": normal, "JOINTS_0": joint, "WEIGHTS_0": weight},
            "material": 0,
        }],
    })))
}

/// The nodes: joints (in skeleton order), end sites, the armature if any, the body; and the
/// scene's root nodes.
fn nodes(
    first: &Motion,
    scene: &Scene,
    layout: &Layout,
    with_body: bool,
) -> Result<(Vec<Value>, Vec<usize>)> {
    let skeleton = first.skeleton();
    let joints = skeleton.len();
    let mut nodes: Vec<Value> = (0..joints)
        .map(|j| joint_node(first, scene, j))
        .collect::<Result<_>>()?;
    let mut children = vec![Vec::new(); joints];
    for (j, parent) in skeleton.parents().iter().enumerate() {
        if let Some(p) = parent {
            children[*p].push(j);
        }
    }
    for (j, end) in skeleton.hierarchy().end_sites.iter().enumerate() {
        if let Some(end) = end {
            let at = scene.bind[j].conjugate() * scene.axes.point(*end);
            let name = format!("{}_end", skeleton.name(j));
            nodes.push(
                json!({"name": name, "translation": checked(at.to_array(), skeleton.name(j))?}),
            );
            children[j].push(nodes.len() - 1);
        }
    }
    for (node, children) in nodes.iter_mut().zip(children) {
        if !children.is_empty() {
            node["children"] = json!(children);
        }
    }
    let mut roots: Vec<usize> = (0..joints)
        .filter(|&j| skeleton.parent(j).is_none())
        .collect();
    if let Some((r, s, t)) = layout.armature {
        nodes.push(json!({"name": "Armature", "rotation": r.to_array(), "scale": [s, s, s], "translation": t.to_array(), "children": roots}));
        roots = vec![nodes.len() - 1];
    }
    if with_body {
        nodes.push(json!({"name": "body", "mesh": 0, "skin": 0}));
        roots.push(nodes.len() - 1);
    }
    Ok((nodes, roots))
}

/// Joint `j`'s node: its rest offset, and its rotation at the first frame (the rest pose
/// without frames).
fn joint_node(first: &Motion, scene: &Scene, j: usize) -> Result<Value> {
    let skeleton = first.skeleton();
    let q = match first.num_frames() {
        0 => DQuat::IDENTITY,
        _ => first.frame_rotations(0)[j],
    };
    let (rotation, _) = scene.node(skeleton, j, q, DVec3::ZERO);
    let (_, translation) = scene.node(skeleton, j, DQuat::IDENTITY, skeleton.offsets()[j]);
    Ok(json!({
        "name": skeleton.name(j),
        "translation": checked(translation.to_array(), skeleton.name(j))?,
        "rotation": checked(rotation.to_array(), skeleton.name(j))?,
    }))
}

/// Values for the JSON, which cannot hold infinities or NaN.
fn checked<const N: usize>(values: [f64; N], joint: &str) -> Result<[f64; N]> {
    if values
        .iter()
        .all(|v| v.is_finite() && (*v as f32).is_finite())
    {
        Ok(values)
    } else {
        Err(Error::invalid(format!(
            "joint '{joint}': a transform value does not fit glTF's floats"
        )))
    }
}

/// Key times of `frames` frames: strictly increasing in single precision.
fn key_times(motion: &Motion) -> Result<Vec<f32>> {
    // An f32 time is within half an f32 step of the frame's time; up to 2^19 frames that is
    // within 1/32 of a frame, so the reader sees evenly spaced keys and the same frame count.
    let frames = motion.num_frames();
    if frames > 1 << 19 {
        return Err(Error::invalid(format!("{frames} frames are more than glTF's single-precision key times can hold (at most 524288)")));
    }
    let times: Vec<f32> = (0..frames)
        .map(|f| (f as f64 * motion.frame_time()) as f32)
        .collect();
    if !times.iter().all(|t| t.is_finite()) || times.windows(2).any(|w| w[1] <= w[0]) {
        return Err(Error::invalid(format!(
            "a frame time of {} s over {frames} frames does not fit glTF's single-precision key times",
            motion.frame_time()
        )));
    }
    Ok(times)
}

/// One animation: a LINEAR rotation channel per joint, a translation channel per moved joint.
fn animation(motion: &Motion, scene: &Scene, bin: &mut Bin, name: String) -> Result<Value> {
    let skeleton = motion.skeleton();
    let times = key_times(motion)?;
    let frames = times.len();
    let mut data: Vec<f32> = times.clone();
    // (node, path, float offset, width)
    let mut outputs: Vec<(usize, &str, usize, usize)> = Vec::new();
    for j in 0..skeleton.len() {
        let at = data.len();
        let mut previous = DQuat::IDENTITY;
        for f in 0..frames {
            let (q, _) = scene.node(skeleton, j, motion.frame_rotations(f)[j], DVec3::ZERO);
            previous = same_hemisphere(q, previous);
            single(previous.to_array(), &mut data, skeleton.name(j))?;
        }
        outputs.push((j, "rotation", at, 4));
        if scene.moved[j] {
            let at = data.len();
            for f in 0..frames {
                let (_, t) = scene.node(
                    skeleton,
                    j,
                    DQuat::IDENTITY,
                    motion.frame_translations(f)[j],
                );
                single(t.to_array(), &mut data, skeleton.name(j))?;
            }
            outputs.push((j, "translation", at, 3));
        }
    }
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    let view = bin.view(&bytes, None);
    let input = bin.accessor(view, 0, FLOAT, frames, "SCALAR");
    bin.accessors[input]["min"] = json!([f64::from(times[0])]);
    bin.accessors[input]["max"] = json!([f64::from(times[frames - 1])]);
    let mut samplers = Vec::with_capacity(outputs.len());
    let mut channels = Vec::with_capacity(outputs.len());
    for (k, (node, path, at, width)) in outputs.into_iter().enumerate() {
        let kind = if width == 4 { "VEC4" } else { "VEC3" };
        let output = bin.accessor(view, 4 * at, FLOAT, frames, kind);
        samplers.push(json!({"input": input, "output": output, "interpolation": "LINEAR"}));
        channels.push(json!({"sampler": k, "target": {"node": node, "path": path}}));
    }
    Ok(json!({"name": name, "samplers": samplers, "channels": channels}))
}
