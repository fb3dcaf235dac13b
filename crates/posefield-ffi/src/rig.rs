//! A rig: a pose database retargeted onto a character under the rig's settings, once (the
//! core's `Rig`). Read only once made: any number of threads use one at once, without a lock,
//! and every character state made from it (`states.rs`) shares it.

use std::ffi::c_char;
use std::sync::Arc;

use posefield_core::character::Character;
use posefield_core::solver::Rig;

use crate::args;
use crate::character::PosefieldCharacter;
use crate::database::PosefieldDatabase;
use crate::guard::call;
use crate::handles::{self, Handle};
use crate::settings::{json_object, of_rig};
use crate::status::{Failure, Outcome, PosefieldStatus};

/// A rig (opaque): a database retargeted onto a character, with the settings every character
/// of it shares (the effectors, full body, the chains' weights, the floor, the gaze). Read only:
/// use it from any number of threads at once; it may be freed while states made from it live
/// (they keep what they need).
pub struct PosefieldRig {
    pub(crate) rig: Arc<Rig>,
}

impl Handle for PosefieldRig {
    const NAME: &'static str = "PosefieldRig";
}

/// The character a rig animates: the given one, or (null) the database's own, as Python's
/// `character=None`.
pub(crate) fn character_of(
    db: &PosefieldDatabase,
    character: *const PosefieldCharacter,
) -> Outcome<Arc<Character>> {
    if character.is_null() {
        return Ok(Arc::new(db.db.character().clone()));
    }
    Ok(handles::get(character, "character")?.character.clone())
}

/// Effector `index`'s joint name, of the character's rig.
pub(crate) fn effector_name(rig: &Rig, index: usize) -> Outcome<String> {
    let joints = rig.effector_joints();
    let joint = joints.get(index).ok_or_else(|| {
        Failure::invalid(format!(
            "effector {index} out of range: the rig has {}",
            joints.len()
        ))
    })?;
    Ok(rig.character().skeleton().name(*joint).to_string())
}

/// The rig of `db` on `character` (null: the database's own): the database is retargeted onto
/// the character here, once, however many character states are then made from it.
/// `settings_json` holds the rig's settings by name as a JSON object (null: the defaults), e.g.
/// `{"effectors": ["right_hand", "left_hand", "head"], "full_body": true}`; a character's own
/// setting (`max_iterations`, `free_root`, ...: those go to `posefield_states_new`) is
/// `POSEFIELD_STATUS_INVALID_ARGUMENT`, its message listing the rig's (`posefield settings`
/// lists them all). `*out` is the new rig.
///
/// # Safety
/// `settings_json` is null or a NUL-terminated string; `out` is null or points to a writable
/// `PosefieldRig*`.
#[no_mangle]
pub unsafe extern "C" fn posefield_rig_new(
    db: *const PosefieldDatabase,
    character: *const PosefieldCharacter,
    settings_json: *const c_char,
    out: *mut *mut PosefieldRig,
) -> PosefieldStatus {
    call("posefield_rig_new", || {
        // SAFETY: the contract above.
        let out = unsafe { args::handle_out(out, "out") }?;
        // SAFETY: the contract above.
        let json = unsafe { args::optional_text(settings_json, "settings_json") }?;
        let db = handles::get(db, "db")?;
        let settings = of_rig(&json_object(json)?)?;
        let character = character_of(&db, character)?;
        let rig = Rig::new(db.db.clone(), character, &settings)?;
        out.write(handles::register(PosefieldRig { rig: Arc::new(rig) }));
        Ok(())
    })
}

/// Frees a rig (null: nothing to do); states made from it keep working. The handle is looked
/// up, never dereferenced.
#[no_mangle]
pub extern "C" fn posefield_rig_free(rig: *mut PosefieldRig) -> PosefieldStatus {
    call("posefield_rig_free", || handles::release(rig, "rig"))
}

/// The rig's sizes into `*joints` (of the character's whole rig: every pose result holds this
/// many per state, in the character's joint order) and `*effectors` (a step takes 3 numbers
/// for each, per state); either pointer may be null.
///
/// # Safety
/// Each pointer is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_rig_sizes(
    rig: *const PosefieldRig,
    joints: *mut usize,
    effectors: *mut usize,
) -> PosefieldStatus {
    call("posefield_rig_sizes", || {
        let rig = handles::get(rig, "rig")?;
        let sizes = [
            rig.rig.character().skeleton().len(),
            rig.rig.effectors().len(),
        ];
        // SAFETY: the contract above.
        unsafe { args::write_sizes(&[joints, effectors], &sizes) }
    })
}

/// Effector `index`'s joint name (of the character's rig, in target order) into `buf`, as
/// `posefield_last_error_message` writes text.
///
/// # Safety
/// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
/// `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_rig_effector_name(
    rig: *const PosefieldRig,
    index: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PosefieldStatus {
    call("posefield_rig_effector_name", || {
        let name = effector_name(&handles::get(rig, "rig")?.rig, index)?;
        // SAFETY: the contract above.
        unsafe { args::write_text(&name, buf, len, needed, "the effector's name") }
    })
}

/// The character the rig animates, as a handle of its own into `*out` (its joints' names,
/// parents and roles, its units and up axis: the `posefield_character_*` queries); free it
/// with `posefield_character_free`.
///
/// # Safety
/// `out` is null or points to a writable `PosefieldCharacter*`.
#[no_mangle]
pub unsafe extern "C" fn posefield_rig_character(
    rig: *const PosefieldRig,
    out: *mut *mut PosefieldCharacter,
) -> PosefieldStatus {
    call("posefield_rig_character", || {
        // SAFETY: the contract above.
        let out = unsafe { args::handle_out(out, "out") }?;
        let character = handles::get(rig, "rig")?.rig.character().clone();
        out.write(handles::register(PosefieldCharacter { character }));
        Ok(())
    })
}

/// The rig's settings as a JSON object (each of the rig's settings by name) into `buf`, as
/// `posefield_last_error_message` writes text.
///
/// # Safety
/// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
/// `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_rig_settings_json(
    rig: *const PosefieldRig,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PosefieldStatus {
    call("posefield_rig_settings_json", || {
        let rig = handles::get(rig, "rig")?;
        let text = crate::settings::to_json(rig.rig.settings())?;
        // SAFETY: the contract above.
        unsafe { args::write_text(&text, buf, len, needed, "the settings") }
    })
}
