//! The character a solver animates: a rig read from a BVH or glTF file, the database's own, or
//! (`joints.rs`) a joint table an engine holds. Read only once made: thread-safe.

use std::ffi::c_char;
use std::path::Path;
use std::sync::Arc;

use posefield_core::character::Character;
use posefield_core::{io, RigOverrides, Role, UpAxis};

use crate::args;
use crate::database::PosefieldDatabase;
use crate::guard::call;
use crate::handles::{self, Handle};
use crate::status::{Failure, Outcome, PosefieldStatus};

/// A character: a rig seen as a human body (opaque). Thread-safe: read only, it may be used from
/// any number of threads at once, and freed once rigs are made from it (they keep it alive).
pub struct PosefieldCharacter {
    pub(crate) character: Arc<Character>,
}

impl Handle for PosefieldCharacter {
    const NAME: &'static str = "PosefieldCharacter";
}

/// A rig's up axis, as `posefield_character_up_axis` reports it.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PosefieldUpAxis {
    /// +Y up (BVH's usual convention; glTF, Unity, Godot).
    Y = 1,
    /// +Z up (Unreal, Blender).
    Z = 2,
}

pub(crate) fn made(character: Character) -> *mut PosefieldCharacter {
    handles::register(PosefieldCharacter {
        character: Arc::new(character),
    })
}

/// A role mapping as the command line's `--mapping` file holds it (JSON; null: detect all).
pub(crate) fn overrides(mapping: Option<&str>) -> Outcome<RigOverrides> {
    Ok(match mapping {
        Some(json) => RigOverrides::from_json(json, "mapping")?,
        None => RigOverrides::default(),
    })
}

/// The character of a motion file, as the Python `Solver(db, character=path)` makes it: the
/// file's skeleton, its first frame the pose of the joints no database moves (fingers, face).
fn from_file(path: &Path, overrides: &RigOverrides) -> Outcome<Character> {
    from_motion(io::read_motion(path, overrides)?)
}

/// Whether a file's bytes are glTF: by its name's extension (`.glb`, `.gltf`), or GLB's magic.
fn is_gltf(name: &str, bytes: &[u8]) -> bool {
    let ext = Path::new(name).extension().and_then(|e| e.to_str());
    let by_name =
        ext.is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"));
    by_name || bytes.starts_with(b"glTF")
}

/// The character of a file's bytes (`name` labels it and, by its extension, says its format).
fn from_bytes(bytes: &[u8], name: &str, overrides: &RigOverrides) -> Outcome<Character> {
    if !is_gltf(name, bytes) {
        return from_motion(io::bvh::parse(bytes, name, overrides)?);
    }
    let clips = io::gltf::parse(bytes, name, overrides)?;
    let first = clips.into_iter().next();
    from_motion(
        first
            .ok_or_else(|| Failure::new(PosefieldStatus::Gltf, format!("{name}: no clip read")))?,
    )
}

/// A motion's skeleton as a character, its first frame the base pose.
fn from_motion(motion: posefield_core::Motion) -> Outcome<Character> {
    let character = Character::new(motion.skeleton().clone())?;
    if motion.num_frames() == 0 {
        return Ok(character);
    }
    Ok(character.with_base_pose(&motion.pose(0))?)
}

/// Reads the character of a BVH or glTF file at `path` (UTF-8; `.glb`/`.gltf` are glTF, anything
/// else BVH): its skeleton, units, up axis and roles, detected as `posefield info` shows them, or
/// as `mapping_json` says (null, or JSON like the command line's `--mapping` file:
/// `{"units": "cm", "up": "y", "roles": {"right_hand": "Wrist_R"}}`). The clip's first frame
/// gives the pose of the joints no database moves (fingers, face). `*out` is the new character.
///
/// # Safety
/// `path` and `mapping_json` are null or NUL-terminated strings; `out` is null or points to a
/// writable `PosefieldCharacter*`.
#[no_mangle]
pub unsafe extern "C" fn posefield_character_load(
    path: *const c_char,
    mapping_json: *const c_char,
    out: *mut *mut PosefieldCharacter,
) -> PosefieldStatus {
    call("posefield_character_load", || {
        // SAFETY: the contract above.
        let out = unsafe { args::handle_out(out, "out") }?;
        // SAFETY: the contract above.
        let path = unsafe { args::text(path, "path") }?;
        // SAFETY: the contract above.
        let mapping = unsafe { args::optional_text(mapping_json, "mapping_json") }?;
        out.write(made(from_file(Path::new(path), &overrides(mapping)?)?));
        Ok(())
    })
}

/// Reads a character from the `len` bytes at `bytes` (a file's contents held in memory, as a
/// game ships an asset or a web page gets a dropped file), as `posefield_character_load` reads a
/// file: glTF (a `.glb`, or a `.gltf` whose buffers are embedded) when `name` ends in `.glb` or
/// `.gltf` or the bytes start with GLB's magic `glTF`, BVH text otherwise. `name` (UTF-8; null:
/// `"character.bvh"`) names the file in error messages; `mapping_json` as for
/// `posefield_character_load`. The bytes are not kept. `*out` is the new character.
///
/// # Safety
/// `bytes` is null or points to `len` readable bytes; `name` and `mapping_json` are null or
/// NUL-terminated strings; `out` is null or points to a writable `PosefieldCharacter*`.
#[no_mangle]
pub unsafe extern "C" fn posefield_character_from_bytes(
    bytes: *const u8,
    len: usize,
    name: *const c_char,
    mapping_json: *const c_char,
    out: *mut *mut PosefieldCharacter,
) -> PosefieldStatus {
    call("posefield_character_from_bytes", || {
        // SAFETY: the contract above.
        let out = unsafe { args::handle_out(out, "out") }?;
        if bytes.is_null() {
            return Err(Failure::null("bytes"));
        }
        // SAFETY: the contract above.
        let bytes = unsafe { args::input(bytes, len, "bytes") }?;
        // SAFETY: the contract above.
        let name = unsafe { args::optional_text(name, "name") }?.unwrap_or("character.bvh");
        // SAFETY: the contract above.
        let mapping = unsafe { args::optional_text(mapping_json, "mapping_json") }?;
        out.write(made(from_bytes(bytes, name, &overrides(mapping)?)?));
        Ok(())
    })
}

/// The database's own character (the median rig of its library), into `*out`.
///
/// # Safety
/// `out` is null or points to a writable `PosefieldCharacter*`.
#[no_mangle]
pub unsafe extern "C" fn posefield_character_of_database(
    db: *const PosefieldDatabase,
    out: *mut *mut PosefieldCharacter,
) -> PosefieldStatus {
    call("posefield_character_of_database", || {
        // SAFETY: the contract above.
        let out = unsafe { args::handle_out(out, "out") }?;
        let db = handles::get(db, "db")?;
        out.write(made(db.db.character().clone()));
        Ok(())
    })
}

/// Frees a character (null: nothing to do). Solvers made from it keep working. The handle is
/// looked up, never dereferenced.
#[no_mangle]
pub extern "C" fn posefield_character_free(character: *mut PosefieldCharacter) -> PosefieldStatus {
    call("posefield_character_free", || {
        handles::release(character, "character")
    })
}

/// Runs `f` on the character and writes what it gives into `*out`.
///
/// # Safety
/// `out` is null or points to a writable `T`.
unsafe fn query<T>(
    character: *const PosefieldCharacter,
    out: *mut T,
    f: impl FnOnce(&Character) -> Outcome<T>,
) -> Outcome {
    // SAFETY: the caller's contract.
    let out = unsafe { args::out(out, "out") }?;
    let character = handles::get(character, "character")?;
    out.write(f(&character.character)?);
    Ok(())
}

fn joint_in(character: &Character, index: usize) -> Outcome<usize> {
    let n = character.skeleton().len();
    if index < n {
        return Ok(index);
    }
    Err(Failure::invalid(format!(
        "joint {index} out of range: the character has {n} (0 to {})",
        n - 1
    )))
}

/// The number of joints of the character's whole rig, into `*count`: the joints every pose
/// result holds, in this order.
///
/// # Safety
/// `count` is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_character_joint_count(
    character: *const PosefieldCharacter,
    count: *mut usize,
) -> PosefieldStatus {
    call("posefield_character_joint_count", || {
        // SAFETY: the contract above.
        unsafe { query(character, count, |c| Ok(c.skeleton().len())) }
    })
}

/// Joint `index`'s name into `buf`, as `posefield_last_error_message` writes text.
///
/// # Safety
/// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
/// `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_character_joint_name(
    character: *const PosefieldCharacter,
    index: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PosefieldStatus {
    call("posefield_character_joint_name", || {
        let character = handles::get(character, "character")?;
        let c = &character.character;
        let name = c.skeleton().name(joint_in(c, index)?);
        // SAFETY: the contract above.
        unsafe { args::write_text(name, buf, len, needed, "the joint's name") }
    })
}

/// Joint `index`'s parent into `*parent` (-1 for a top joint).
///
/// # Safety
/// `parent` is null or points to a writable `int32_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_character_joint_parent(
    character: *const PosefieldCharacter,
    index: usize,
    parent: *mut i32,
) -> PosefieldStatus {
    call("posefield_character_joint_parent", || {
        let of = |c: &Character| {
            let p = c.skeleton().parent(joint_in(c, index)?);
            Ok(p.map_or(-1, |p| p as i32))
        };
        // SAFETY: the contract above.
        unsafe { query(character, parent, of) }
    })
}

/// The joint named `name` (UTF-8, exact), into `*index`; an unknown name is
/// `POSEFIELD_STATUS_INVALID_ARGUMENT`, its message listing the joints.
///
/// # Safety
/// `name` is null or a NUL-terminated string; `index` is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_character_find_joint(
    character: *const PosefieldCharacter,
    name: *const c_char,
    index: *mut usize,
) -> PosefieldStatus {
    call("posefield_character_find_joint", || {
        // SAFETY: the contract above.
        let name = unsafe { args::text(name, "name") }?;
        // SAFETY: the contract above.
        unsafe { query(character, index, |c| Ok(c.skeleton().joint(name)?)) }
    })
}

/// The joint that has role `role` (`"right_hand"`, `"head"`, `"root"`, ...) into `*joint`, -1
/// where the rig has none; an unknown role is `POSEFIELD_STATUS_INVALID_ARGUMENT`.
///
/// # Safety
/// `role` is null or a NUL-terminated string; `joint` is null or points to a writable `int32_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_character_role_joint(
    character: *const PosefieldCharacter,
    role: *const c_char,
    joint: *mut i32,
) -> PosefieldStatus {
    call("posefield_character_role_joint", || {
        // SAFETY: the contract above.
        let name = unsafe { args::text(role, "role") }?;
        let role = Role::parse(name).ok_or_else(|| Role::unknown(name))?;
        let of = |c: &Character| Ok(c.skeleton().roles().get(role).map_or(-1, |j| j as i32));
        // SAFETY: the contract above.
        unsafe { query(character, joint, of) }
    })
}

/// Centimetres per rig unit (1 for a rig in cm, 100 for one in metres) into `*cm_per_unit`:
/// targets and results are in rig units, reports in cm.
///
/// # Safety
/// `cm_per_unit` is null or points to a writable `double`.
#[no_mangle]
pub unsafe extern "C" fn posefield_character_cm_per_unit(
    character: *const PosefieldCharacter,
    cm_per_unit: *mut f64,
) -> PosefieldStatus {
    call("posefield_character_cm_per_unit", || {
        // SAFETY: the contract above.
        unsafe { query(character, cm_per_unit, |c| Ok(c.skeleton().cm_per_unit())) }
    })
}

/// The rig's up axis, a `PosefieldUpAxis` (`POSEFIELD_UP_AXIS_Y` or `POSEFIELD_UP_AXIS_Z`), into `*axis`.
///
/// # Safety
/// `axis` is null or points to a writable `uint32_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_character_up_axis(
    character: *const PosefieldCharacter,
    axis: *mut u32,
) -> PosefieldStatus {
    call("posefield_character_up_axis", || {
        let of = |c: &Character| {
            Ok(match c.skeleton().up() {
                UpAxis::Y => PosefieldUpAxis::Y as u32,
                UpAxis::Z => PosefieldUpAxis::Z as u32,
            })
        };
        // SAFETY: the contract above.
        unsafe { query(character, axis, of) }
    })
}
