//! A character from the joint table an engine already holds: names, parents and rest offsets.

use std::ffi::c_char;

use glam::DVec3;
use posefield_core::character::Character;
use posefield_core::{roles, Channel, Hierarchy, Skeleton, Units, UpAxis};

use crate::args;
use crate::character::{made, overrides, PosefieldCharacter};
use crate::guard::call;
use crate::status::{Failure, Outcome, PosefieldStatus};

/// The table as the caller gave it.
struct Table<'a> {
    names: Vec<String>,
    parents: &'a [i32],
    offsets: &'a [f64],
}

/// A character from a joint table, as an engine holds its skeleton: `joint_count` joints, parents
/// before children; `names[j]` each joint's name (UTF-8, unique); `parents[j]` its parent's index
/// (-1 for a top joint); `offsets` 3 numbers per joint (`offsets_len` = 3 × `joint_count`): its
/// rest position relative to its parent's, in rig units, **in world axes**. That is BVH's rest
/// pose: at rest every local rotation is the identity and every joint's axes are the world's. A
/// skeleton whose bind pose has rotated joints (Unity's, Unreal's) gives each joint's bind
/// position minus its parent's, in world axes; a pose result's local rotation `q` of a joint is
/// then, in the engine's own joint axes, `B_parent⁻¹ · q_world_aligned · B_joint` with `B` the
/// joint's bind world rotation (the glTF reader does the same, see ARCHITECTURE.md).
///
/// `units` (`"cm"`, `"m"`, `"inches"`, ...) and `up` (`"y"`, `"z"`) say what the engine's
/// skeleton is in (Unity and Godot: `"m"`, `"y"`; Unreal: `"cm"`, `"z"`); null takes them from
/// `mapping_json`, and one given in neither is `POSEFIELD_STATUS_INVALID_ARGUMENT`. Roles
/// (which joint is the right hand, ...) are detected from the names as for a file, or given in
/// `mapping_json` (null, or JSON like the command line's `--mapping` file:
/// `{"roles": {"right_hand": "hand_r"}}`). The rest pose is the character's own pose (what
/// fingers and face keep). `*out` is the new character.
///
/// # Safety
/// `names` is null or points to `joint_count` pointers, each null or a NUL-terminated string;
/// `parents` is null or points to `joint_count` `int32_t`s; `offsets` is null or points to
/// `offsets_len` doubles; `units`, `up` and `mapping_json` are null or NUL-terminated strings;
/// `out` is null or points to a writable `PosefieldCharacter*`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn posefield_character_from_joints(
    names: *const *const c_char,
    parents: *const i32,
    joint_count: usize,
    offsets: *const f64,
    offsets_len: usize,
    units: *const c_char,
    up: *const c_char,
    mapping_json: *const c_char,
    out: *mut *mut PosefieldCharacter,
) -> PosefieldStatus {
    call("posefield_character_from_joints", || {
        // SAFETY: the contract above.
        let out = unsafe { args::handle_out(out, "out") }?;
        if joint_count == 0 {
            return Err(Failure::invalid("joint_count is 0: a character has joints"));
        }
        // SAFETY: the contract above.
        let table = unsafe { table(names, parents, joint_count, offsets, offsets_len) }?;
        // SAFETY: the contract above.
        let units = unsafe { args::optional_text(units, "units") }?;
        // SAFETY: the contract above.
        let up = unsafe { args::optional_text(up, "up") }?;
        // SAFETY: the contract above.
        let mapping = unsafe { args::optional_text(mapping_json, "mapping_json") }?;
        out.write(made(character(table, units, up, mapping)?));
        Ok(())
    })
}

/// The caller's arrays, their lengths checked against each other.
///
/// # Safety
/// As for [`posefield_character_from_joints`].
unsafe fn table<'a>(
    names: *const *const c_char,
    parents: *const i32,
    joint_count: usize,
    offsets: *const f64,
    offsets_len: usize,
) -> Outcome<Table<'a>> {
    if offsets_len != joint_count.saturating_mul(3) {
        return Err(Failure::length(
            "offsets",
            offsets_len,
            &format!("3 per joint: {}", joint_count.saturating_mul(3)),
        ));
    }
    // SAFETY: the caller's contract.
    let name_ptrs = unsafe { args::input(names, joint_count, "names") }?;
    let names = name_ptrs
        .iter()
        .enumerate()
        // SAFETY: the caller's contract (each name null or NUL-terminated).
        .map(|(j, &p)| unsafe { args::text(p, &format!("names[{j}]")) }.map(str::to_owned))
        .collect::<Outcome<Vec<String>>>()?;
    Ok(Table {
        names,
        // SAFETY: the caller's contract.
        parents: unsafe { args::input(parents, joint_count, "parents") }?,
        // SAFETY: the caller's contract.
        offsets: unsafe { args::input(offsets, offsets_len, "offsets") }?,
    })
}

fn character(
    table: Table<'_>,
    units: Option<&str>,
    up: Option<&str>,
    mapping: Option<&str>,
) -> Outcome<Character> {
    let overrides = overrides(mapping)?;
    let units = match units {
        Some(text) => Units::parse(text)?,
        None => overrides
            .units
            .ok_or_else(|| missing("units", "\"cm\", \"m\""))?,
    };
    let up = match up {
        Some(text) => UpAxis::parse(text)?,
        None => overrides.up.ok_or_else(|| missing("up", "\"y\", \"z\""))?,
    };
    let hierarchy = hierarchy(table)?;
    let roles = roles::detect(&hierarchy, &overrides.roles)?;
    Ok(Character::new(Skeleton::new(hierarchy, units, up, roles)?)?)
}

fn missing(what: &str, examples: &str) -> Failure {
    Failure::invalid(format!(
        "{what} not given: pass {what} ({examples}) or put it in mapping_json"
    ))
}

/// The table as a hierarchy with the channels a BVH file of it would have: every joint turns
/// (Z, X, Y), a top joint also moves.
fn hierarchy(table: Table<'_>) -> Outcome<Hierarchy> {
    use posefield_core::math::Axis;
    let n = table.names.len();
    let parents = table
        .parents
        .iter()
        .enumerate()
        .map(|(j, &p)| match p {
            -1 => Ok(None),
            p if p >= 0 && (p as usize) < j => Ok(Some(p as usize)),
            p => Err(Failure::invalid(format!(
                "parents[{j}] is {p}: a parent is -1 (none) or a joint before it (0 to {})",
                j as i64 - 1
            ))),
        })
        .collect::<Outcome<Vec<Option<usize>>>>()?;
    let rotation = [Axis::Z, Axis::X, Axis::Y].map(Channel::Rotation);
    let position = [Axis::X, Axis::Y, Axis::Z].map(Channel::Position);
    let channels = parents
        .iter()
        .map(|p| match p {
            None => position.iter().chain(&rotation).copied().collect(),
            Some(_) => rotation.to_vec(),
        })
        .collect();
    Ok(Hierarchy {
        names: table.names,
        parents,
        offsets: table
            .offsets
            .chunks_exact(3)
            .map(DVec3::from_slice)
            .collect(),
        channels,
        end_sites: vec![None; n],
    })
}
