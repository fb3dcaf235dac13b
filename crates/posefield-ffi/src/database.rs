//! The pose database: from a file or from bytes in memory (a game ships it as an asset). Read
//! only once made: one database handle serves solvers on any number of threads at once.

use std::ffi::c_char;
use std::path::Path;
use std::sync::Arc;

use posefield_core::{archive, PoseDatabase};

use crate::args;
use crate::guard::call;
use crate::handles::{self, Handle};
use crate::status::{Failure, PosefieldStatus};

/// A pose database (opaque). Thread-safe: read only, it may be used from any number of threads
/// at once, and freed once the rigs made from it are (a rig keeps what it needs alive).
pub struct PosefieldDatabase {
    pub(crate) db: Arc<PoseDatabase>,
}

impl Handle for PosefieldDatabase {
    const NAME: &'static str = "PosefieldDatabase";
}

fn made(db: PoseDatabase) -> *mut PosefieldDatabase {
    handles::register(PosefieldDatabase { db: Arc::new(db) })
}

/// Reads the pose database file at `path` (UTF-8), checking its version, checksum and shapes;
/// `*out` is the new database (null when the call fails).
///
/// # Safety
/// `path` is null or a NUL-terminated string; `out` is null or points to a writable
/// `PosefieldDatabase*`.
#[no_mangle]
pub unsafe extern "C" fn posefield_database_load(
    path: *const c_char,
    out: *mut *mut PosefieldDatabase,
) -> PosefieldStatus {
    call("posefield_database_load", || {
        // SAFETY: the contract above.
        let out = unsafe { args::handle_out(out, "out") }?;
        // SAFETY: the contract above.
        let path = unsafe { args::text(path, "path") }?;
        out.write(made(archive::load(Path::new(path))?));
        Ok(())
    })
}

/// Reads a pose database from the `len` bytes at `bytes` (a file's contents held in memory),
/// with the checks `posefield_database_load` makes; the bytes are not kept. `*out` is the new
/// database (null when the call fails).
///
/// # Safety
/// `bytes` is null or points to `len` readable bytes; `out` is null or points to a writable
/// `PosefieldDatabase*`.
#[no_mangle]
pub unsafe extern "C" fn posefield_database_from_bytes(
    bytes: *const u8,
    len: usize,
    out: *mut *mut PosefieldDatabase,
) -> PosefieldStatus {
    call("posefield_database_from_bytes", || {
        // SAFETY: the contract above.
        let out = unsafe { args::handle_out(out, "out") }?;
        if bytes.is_null() {
            return Err(Failure::null("bytes"));
        }
        // SAFETY: the contract above.
        let bytes = unsafe { args::input(bytes, len, "bytes") }?;
        out.write(made(archive::from_bytes(bytes, "the database bytes")?));
        Ok(())
    })
}

/// Frees a database (null: nothing to do). Solvers made from it keep working. The handle is
/// looked up, never dereferenced: freeing one twice is `POSEFIELD_STATUS_INVALID_HANDLE`.
#[no_mangle]
pub extern "C" fn posefield_database_free(db: *mut PosefieldDatabase) -> PosefieldStatus {
    call("posefield_database_free", || handles::release(db, "db"))
}

/// The number of stored poses, into `*count`.
///
/// # Safety
/// `count` is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_database_pose_count(
    db: *const PosefieldDatabase,
    count: *mut usize,
) -> PosefieldStatus {
    call("posefield_database_pose_count", || {
        // SAFETY: the contract above.
        let out = unsafe { args::out(count, "count") }?;
        out.write(handles::get(db, "db")?.db.len());
        Ok(())
    })
}

/// The number of effectors the database was built for, into `*count`.
///
/// # Safety
/// `count` is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_database_effector_count(
    db: *const PosefieldDatabase,
    count: *mut usize,
) -> PosefieldStatus {
    call("posefield_database_effector_count", || {
        // SAFETY: the contract above.
        let out = unsafe { args::out(count, "count") }?;
        out.write(handles::get(db, "db")?.db.effectors().len());
        Ok(())
    })
}

/// Effector `index`'s role name (`"right_hand"`, `"head"`, ...; the first picks the cell) into
/// `buf`, as `posefield_last_error_message` writes text: `*needed` gets its size with the NUL,
/// `buf` null and `len` 0 ask for the size only.
///
/// # Safety
/// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
/// `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_database_effector_name(
    db: *const PosefieldDatabase,
    index: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PosefieldStatus {
    call("posefield_database_effector_name", || {
        let db = handles::get(db, "db")?;
        let effectors = db.db.effectors();
        let slot = effectors.get(index).ok_or_else(|| {
            Failure::invalid(format!(
                "effector {index} out of range: the database has {}",
                effectors.len()
            ))
        })?;
        // SAFETY: the contract above.
        unsafe { args::write_text(&slot.name(), buf, len, needed, "the effector's name") }
    })
}
