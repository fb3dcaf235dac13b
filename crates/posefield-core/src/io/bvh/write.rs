//! The BVH writer. Offsets and positions are written in Rust's shortest round-trip form (so they
//! read back exactly); rotations as Euler angles with 6 decimals in each joint's own channel order,
//! choosing at every frame the equivalent angles nearest the previous frame so that animation
//! curves in Blender or MotionBuilder do not jump by 360°.

use std::fmt::Write as _;

use glam::DVec3;

use super::rotation_axes;
use crate::hierarchy::Channel;
use crate::math::euler_from_quat;
use crate::motion::Motion;
use crate::skeleton::Skeleton;

/// The whole file as text.
pub fn to_string(motion: &Motion) -> String {
    let skeleton = motion.skeleton();
    let mut out = String::with_capacity(64 * skeleton.len() * (motion.num_frames() + 4));
    out.push_str("HIERARCHY\n");
    write_hierarchy(skeleton, &mut out);
    let _ = writeln!(out, "MOTION\nFrames: {}", motion.num_frames());
    let _ = writeln!(out, "Frame Time: {}", motion.frame_time());
    write_frames(motion, &mut out);
    out
}

fn children(skeleton: &Skeleton) -> Vec<Vec<usize>> {
    let mut children = vec![Vec::new(); skeleton.len()];
    for (j, parent) in skeleton.parents().iter().enumerate() {
        if let Some(p) = parent {
            children[*p].push(j);
        }
    }
    children
}

/// Depth-first, children in index order: the order the reader numbers joints in.
fn write_hierarchy(skeleton: &Skeleton, out: &mut String) {
    let children = children(skeleton);
    let h = skeleton.hierarchy();
    // (joint, depth, opening?) on an explicit stack: deep rigs do not recurse.
    let mut stack: Vec<(usize, usize, bool)> = (0..skeleton.len())
        .rev()
        .filter(|&j| skeleton.parent(j).is_none())
        .map(|j| (j, 0, true))
        .collect();
    while let Some((j, depth, opening)) = stack.pop() {
        let pad = "\t".repeat(depth);
        if !opening {
            if let Some(end) = h.end_sites[j] {
                let _ = writeln!(
                    out,
                    "{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {}\n{pad}\t}}",
                    vec3(end)
                );
            }
            let _ = writeln!(out, "{pad}}}");
            continue;
        }
        let keyword = if depth == 0 { "ROOT" } else { "JOINT" };
        let _ = writeln!(out, "{pad}{keyword} {}\n{pad}{{", h.names[j]);
        let _ = writeln!(out, "{pad}\tOFFSET {}", vec3(h.offsets[j]));
        let names: Vec<String> = h.channels[j].iter().map(|c| c.bvh_name()).collect();
        let _ = writeln!(out, "{pad}\tCHANNELS {} {}", names.len(), names.join(" "));
        stack.push((j, depth, false));
        for &c in children[j].iter().rev() {
            stack.push((c, depth + 1, true));
        }
    }
}

fn vec3(v: DVec3) -> String {
    format!("{} {} {}", exact(v.x), exact(v.y), exact(v.z))
}

/// Shortest text that reads back as the same f64.
fn exact(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v}")
    }
}

/// Fixed 6 decimals, trailing zeros trimmed.
fn angle(v: f64, out: &mut String) {
    let start = out.len();
    let _ = write!(out, "{v:.6}");
    let trimmed = out[start..]
        .trim_end_matches('0')
        .trim_end_matches('.')
        .len();
    out.truncate(start + trimmed);
    if &out[start..] == "-0" {
        out.truncate(start);
        out.push('0');
    }
}

fn write_frames(motion: &Motion, out: &mut String) {
    let skeleton = motion.skeleton();
    let axes: Vec<Vec<_>> = (0..skeleton.len())
        .map(|j| rotation_axes(skeleton.channels(j)))
        .collect();
    let mut previous: Vec<Option<Vec<f64>>> = vec![None; skeleton.len()];
    for f in 0..motion.num_frames() {
        let rotations = motion.frame_rotations(f);
        let translations = motion.frame_translations(f);
        let mut first = true;
        for j in 0..skeleton.len() {
            let euler = euler_from_quat(rotations[j], &axes[j], previous[j].as_deref());
            let mut next_rotation = euler.iter();
            for channel in skeleton.channels(j) {
                if !first {
                    out.push(' ');
                }
                first = false;
                match channel {
                    Channel::Position(a) => out.push_str(&exact(translations[j][a.index()])),
                    Channel::Rotation(_) => angle(*next_rotation.next().unwrap_or(&0.0), out),
                }
            }
            previous[j] = Some(euler);
        }
        out.push('\n');
    }
}
