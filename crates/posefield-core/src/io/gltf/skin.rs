//! The skeleton of a glTF skin, normalised to posefield's conventions: joints parents before
//! children, each joint's space world-aligned at the bind pose (the rest pose is every local
//! rotation the identity, as in BVH), scales baked into lengths.
//!
//! For joint `j` with parent joint `p`, bind rotations `B` (world rotation at bind, from the
//! inverse bind matrices) and `S_j` the fixed transform of the non-joint nodes between them
//! (all ancestors, for a top joint), a node pose `(t_j, q_j)` becomes
//! `q_ours = B_p · rot(S_j) · q_j · B_j⁻¹` and `t_ours = B_p · c_p · pos(S_j · t_j)`, where
//! `c_p` is the parent's accumulated uniform scale. Forward kinematics on these gives every
//! joint's world position and (bind-relative) rotation exactly as the node hierarchy does.

use glam::{DQuat, DVec3};

use super::accessor::{short, Buffers, Kind};
use super::json::Root;
use super::transform::{from_matrix, uniform, unit_quat, Similar};
use crate::error::{Error, Result};

/// A node's own transform, from its TRS properties or its matrix.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Trs {
    pub translation: DVec3,
    pub rotation: DQuat,
    pub scale: f64,
}

impl Trs {
    fn similar(&self) -> Similar {
        Similar {
            rotation: self.rotation,
            scale: self.scale,
            translation: self.translation,
        }
    }
}

/// The skin's joints, in posefield's order, and how to turn node poses into local poses.
pub(crate) struct Rig {
    /// The node of each joint.
    pub nodes: Vec<usize>,
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
    /// Each node's joint, if it is one.
    pub joint_of: Vec<Option<usize>>,
    /// Fixed transform of the non-joint nodes between a joint and its parent joint.
    statics: Vec<Similar>,
    /// World rotation of each joint at bind.
    bind: Vec<DQuat>,
    /// Accumulated uniform scale of each joint's world transform.
    scale: Vec<f64>,
    /// Each joint node's own transform (the pose when nothing animates it).
    pub defaults: Vec<Trs>,
    pub end_sites: Vec<Option<DVec3>>,
}

/// How node `n` is called in messages: `joint 'Hips'` or `node 7`.
pub(crate) fn node_label(root: &Root, n: usize, what: &str) -> String {
    match root.nodes.get(n).and_then(|node| node.name.as_deref()) {
        Some(name) => format!("{what} '{}'", short(name)),
        None => format!("{what} {n}"),
    }
}

/// Node `n`'s transform, checked; `what` ("joint", "node") names it in errors.
pub(crate) fn node_trs(root: &Root, n: usize, what: &str, file: &str) -> Result<Trs> {
    let node = &root.nodes[n];
    let fail = |m: String| Error::gltf(file, format!("{} {m}", node_label(root, n, what)));
    if let Some(m) = &node.matrix {
        let s = from_matrix(m).map_err(fail)?;
        return Ok(Trs {
            translation: s.translation,
            rotation: s.rotation,
            scale: s.scale,
        });
    }
    let translation = DVec3::from_array(node.translation.unwrap_or([0.0; 3]));
    if !translation.is_finite() {
        return Err(fail("has a translation that is not finite".into()));
    }
    Ok(Trs {
        translation,
        rotation: unit_quat(node.rotation.unwrap_or([0.0, 0.0, 0.0, 1.0])).map_err(fail)?,
        scale: uniform(node.scale.unwrap_or([1.0; 3])).map_err(fail)?,
    })
}

/// Each node's parent, checking that the nodes form a forest.
fn node_parents(root: &Root, file: &str) -> Result<Vec<Option<usize>>> {
    let n = root.nodes.len();
    let mut parents = vec![None; n];
    for (p, node) in root.nodes.iter().enumerate() {
        for &c in &node.children {
            if c >= n {
                return Err(Error::gltf(
                    file,
                    format!("node {p} has child {c}, out of range (the file has {n} nodes)"),
                ));
            }
            if let Some(other) = parents[c] {
                return Err(Error::gltf(
                    file,
                    format!("the nodes do not form a tree: node {c} is a child of both node {other} and node {p}"),
                ));
            }
            parents[c] = Some(p);
        }
    }
    Ok(parents)
}

/// True for the nodes under a root (a node without a parent); the others are on cycles.
fn reachable(root: &Root, parents: &[Option<usize>]) -> Vec<bool> {
    let mut reached = vec![false; parents.len()];
    let mut stack: Vec<usize> = (0..parents.len())
        .filter(|&i| parents[i].is_none())
        .collect();
    while let Some(i) = stack.pop() {
        if !std::mem::replace(&mut reached[i], true) {
            stack.extend(root.nodes[i].children.iter().copied());
        }
    }
    reached
}

/// The skin's joint nodes, each once, on no cycle.
fn skin_joints(
    root: &Root,
    skin: usize,
    parents: &[Option<usize>],
    file: &str,
) -> Result<Vec<usize>> {
    let joints = &root.skins[skin].joints;
    if joints.is_empty() {
        return Err(Error::gltf(
            file,
            format!("skin {skin} has no joints; expected at least one"),
        ));
    }
    let reached = reachable(root, parents);
    let mut seen = vec![false; root.nodes.len()];
    for &n in joints {
        if n >= root.nodes.len() {
            return Err(Error::gltf(
                file,
                format!(
                    "skin {skin} has joint node {n}, out of range (the file has {} nodes)",
                    root.nodes.len()
                ),
            ));
        }
        if std::mem::replace(&mut seen[n], true) {
            return Err(Error::gltf(
                file,
                format!("skin {skin} lists {} twice", node_label(root, n, "joint")),
            ));
        }
        if !reached[n] {
            return Err(Error::gltf(
                file,
                format!(
                    "the joints do not form a tree: {} is on a cycle of nodes",
                    node_label(root, n, "joint")
                ),
            ));
        }
    }
    Ok(joints.clone())
}

/// Each joint's parent joint (by skin position) and the fixed transform of the non-joint nodes
/// between them (for a top joint: all its ancestors).
fn joint_parents(
    root: &Root,
    joints: &[usize],
    parents: &[Option<usize>],
    file: &str,
) -> Result<(Vec<Option<usize>>, Vec<Similar>)> {
    let mut joint_of = vec![None; root.nodes.len()];
    for (k, &n) in joints.iter().enumerate() {
        joint_of[n] = Some(k);
    }
    let mut up = Vec::with_capacity(joints.len());
    let mut statics = Vec::with_capacity(joints.len());
    for &n in joints {
        let mut s = Similar::IDENTITY;
        let mut at = parents[n];
        let mut parent = None;
        while let Some(a) = at {
            if let Some(k) = joint_of[a] {
                parent = Some(k);
                break;
            }
            s = node_trs(root, a, "node", file)?.similar().mul(&s);
            at = parents[a];
        }
        up.push(parent);
        statics.push(s);
    }
    Ok((up, statics))
}

/// Parents-before-children order of the skin's joints: depth first, children and top joints
/// in skin order. That is the order a BVH file numbers its joints in, so a clip keeps its joint
/// order through BVH and back (and a file posefield wrote reads back in its own order).
fn joint_order(parents: &[Option<usize>]) -> Vec<usize> {
    let mut children = vec![Vec::new(); parents.len()];
    for (k, p) in parents.iter().enumerate() {
        if let Some(p) = p {
            children[*p].push(k);
        }
    }
    let mut order = Vec::with_capacity(parents.len());
    let mut stack: Vec<usize> = (0..parents.len())
        .rev()
        .filter(|&k| parents[k].is_none())
        .collect();
    while let Some(k) = stack.pop() {
        order.push(k);
        stack.extend(children[k].iter().rev());
    }
    order
}

/// Joint names made usable as BVH joint names: printable, trimmed, unique.
fn joint_names(root: &Root, nodes: &[usize]) -> Vec<String> {
    let mut names: Vec<String> = Vec::with_capacity(nodes.len());
    let mut taken = std::collections::HashSet::new();
    for &n in nodes {
        let raw = root.nodes[n].name.as_deref().unwrap_or("");
        let clean: String = raw
            .chars()
            .map(|c| if c.is_control() { '_' } else { c })
            .collect();
        let mut name = clean.trim().trim_end_matches('{').trim_end().to_string();
        if name.is_empty() {
            name = format!("node{n}");
        }
        let mut unique = name.clone();
        let mut k = 1;
        while taken.contains(&unique) {
            unique = format!("{name}_{k}");
            k += 1;
        }
        taken.insert(unique.clone());
        names.push(unique);
    }
    names
}

impl Rig {
    /// The rig of skin `skin`, in posefield's conventions.
    pub fn new(root: &Root, skin: usize, buffers: &Buffers, file: &str) -> Result<Rig> {
        let node_parent = node_parents(root, file)?;
        let skin_nodes = skin_joints(root, skin, &node_parent, file)?;
        let (skin_parents, skin_statics) = joint_parents(root, &skin_nodes, &node_parent, file)?;
        let order = joint_order(&skin_parents);
        let mut position = vec![0; order.len()];
        for (j, &k) in order.iter().enumerate() {
            position[k] = j;
        }
        let nodes: Vec<usize> = order.iter().map(|&k| skin_nodes[k]).collect();
        let parents = order
            .iter()
            .map(|&k| skin_parents[k].map(|p| position[p]))
            .collect();
        let mut joint_of = vec![None; root.nodes.len()];
        for (j, &n) in nodes.iter().enumerate() {
            joint_of[n] = Some(j);
        }
        let defaults = nodes
            .iter()
            .map(|&n| node_trs(root, n, "joint", file))
            .collect::<Result<Vec<_>>>()?;
        let mut rig = Rig {
            names: joint_names(root, &nodes),
            statics: order.iter().map(|&k| skin_statics[k]).collect(),
            nodes,
            parents,
            joint_of,
            bind: Vec::new(),
            scale: Vec::new(),
            defaults,
            end_sites: Vec::new(),
        };
        rig.bind_pose(root, skin, buffers, &order, file)?;
        rig.end_sites = rig.find_end_sites(root, file)?;
        Ok(rig)
    }

    /// World rotations at bind and accumulated scales, from the inverse bind matrices (else
    /// from the nodes' own transforms).
    fn bind_pose(
        &mut self,
        root: &Root,
        skin: usize,
        buffers: &Buffers,
        order: &[usize],
        file: &str,
    ) -> Result<()> {
        let mut world: Vec<Similar> = Vec::with_capacity(self.nodes.len());
        for j in 0..self.nodes.len() {
            let parent = self.parents[j].map_or(Similar::IDENTITY, |p| world[p]);
            let w = parent
                .mul(&self.statics[j])
                .mul(&self.defaults[j].similar());
            if !w.is_finite() || w.scale <= 0.0 {
                let what = node_label(root, self.nodes[j], "joint");
                return Err(Error::gltf(
                    file,
                    format!("the transform of {what} is not finite"),
                ));
            }
            world.push(w);
        }
        self.scale = world.iter().map(|w| w.scale).collect();
        self.bind = world.iter().map(|w| w.rotation).collect();
        let Some(ibm) = root.skins[skin].inverse_bind_matrices else {
            return Ok(());
        };
        let what = format!("skin {skin} inverseBindMatrices");
        let values = buffers.read(ibm, &what, Kind::Mat4, false)?;
        if values.len() < 16 * order.len() {
            return Err(Error::gltf(
                file,
                format!(
                    "{what}: {} matrices for {} joints",
                    values.len() / 16,
                    order.len()
                ),
            ));
        }
        for (j, &k) in order.iter().enumerate() {
            let m: [f64; 16] = std::array::from_fn(|i| values[16 * k + i]);
            let inverse = from_matrix(&m).map_err(|e| {
                let joint = node_label(root, self.nodes[j], "joint");
                Error::gltf(file, format!("the inverse bind matrix of {joint} {e}"))
            })?;
            self.bind[j] = inverse.rotation.conjugate();
        }
        Ok(())
    }

    /// A joint's first child that is not a joint and has no children and no mesh is its end
    /// site (how posefield writes BVH End Sites), in the joint's world-aligned space.
    fn find_end_sites(&self, root: &Root, file: &str) -> Result<Vec<Option<DVec3>>> {
        let mut ends = vec![None; self.nodes.len()];
        for (j, &n) in self.nodes.iter().enumerate() {
            let end = root.nodes[n].children.iter().copied().find(|&c| {
                let child = &root.nodes[c];
                self.joint_of[c].is_none() && child.children.is_empty() && child.mesh.is_none()
            });
            if let Some(c) = end {
                let t = node_trs(root, c, "node", file)?.translation;
                ends[j] = Some(self.bind[j] * (self.scale[j] * t));
            }
        }
        Ok(ends)
    }

    /// Joint `j`'s local rotation and translation in posefield's conventions, from its node's
    /// translation `t` and rotation `q`.
    pub fn local(&self, j: usize, t: DVec3, q: DQuat) -> (DQuat, DVec3) {
        let s = &self.statics[j];
        let (bind_parent, scale_parent) = match self.parents[j] {
            Some(p) => (self.bind[p], self.scale[p]),
            None => (DQuat::IDENTITY, 1.0),
        };
        let rotation = (bind_parent * s.rotation * q * self.bind[j].conjugate()).normalize();
        let node = s.translation + s.rotation * (s.scale * t);
        (rotation, bind_parent * (scale_parent * node))
    }

    /// The rest offsets: each joint's local translation in its node's own pose.
    pub fn offsets(&self) -> Vec<DVec3> {
        (0..self.nodes.len())
            .map(|j| {
                self.local(j, self.defaults[j].translation, self.defaults[j].rotation)
                    .1
            })
            .collect()
    }
}
