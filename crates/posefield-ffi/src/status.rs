//! What every call returns: a status code, and (where it is not OK) a message for this thread.

use std::ffi::c_char;

use posefield_core::Error;

/// What a call did: `POSEFIELD_STATUS_OK`, or why it did nothing. Where it is not OK,
/// `posefield_last_error_message` gives the reason in one line, on the thread that made the call.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PosefieldStatus {
    /// The call did what it says.
    Ok = 0,
    /// A pointer the call needs (a handle, an array, an out-parameter, a string) is null.
    NullPointer = 1,
    /// A handle that is not live: freed already, never made by posefield, or of another kind.
    InvalidHandle = 2,
    /// An array's length is not the one the call needs (the message says which it needs).
    WrongLength = 3,
    /// A value that cannot be used: NaN or infinite, out of range, an unknown name or method,
    /// text that is not UTF-8, settings that are not a JSON object of known settings.
    InvalidArgument = 4,
    /// A file could not be read.
    Io = 5,
    /// A BVH file that does not follow the format.
    Bvh = 6,
    /// A glTF file that does not follow the format, or holds what posefield cannot read.
    Gltf = 7,
    /// A rig posefield cannot work with (no hips, no spine, a hand the solver needs missing).
    Rig = 8,
    /// A pose database that is truncated, corrupted or of another version.
    Database = 9,
    /// Two inputs that must agree do not.
    Mismatch = 10,
    /// The handle is in use on another thread right now: a states handle is used by one
    /// thread at a time.
    Busy = 11,
    /// posefield panicked (a bug, caught at the boundary: nothing unwinds into the caller). A
    /// states handle that panicked answers this from then on: free it and make another.
    Panic = 12,
}

/// Every status, in code order.
const ALL: [PosefieldStatus; 13] = [
    PosefieldStatus::Ok,
    PosefieldStatus::NullPointer,
    PosefieldStatus::InvalidHandle,
    PosefieldStatus::WrongLength,
    PosefieldStatus::InvalidArgument,
    PosefieldStatus::Io,
    PosefieldStatus::Bvh,
    PosefieldStatus::Gltf,
    PosefieldStatus::Rig,
    PosefieldStatus::Database,
    PosefieldStatus::Mismatch,
    PosefieldStatus::Busy,
    PosefieldStatus::Panic,
];

impl PosefieldStatus {
    /// The status's name as the header spells it, NUL-terminated.
    pub fn name(self) -> &'static std::ffi::CStr {
        match self {
            PosefieldStatus::Ok => c"POSEFIELD_STATUS_OK",
            PosefieldStatus::NullPointer => c"POSEFIELD_STATUS_NULL_POINTER",
            PosefieldStatus::InvalidHandle => c"POSEFIELD_STATUS_INVALID_HANDLE",
            PosefieldStatus::WrongLength => c"POSEFIELD_STATUS_WRONG_LENGTH",
            PosefieldStatus::InvalidArgument => c"POSEFIELD_STATUS_INVALID_ARGUMENT",
            PosefieldStatus::Io => c"POSEFIELD_STATUS_IO",
            PosefieldStatus::Bvh => c"POSEFIELD_STATUS_BVH",
            PosefieldStatus::Gltf => c"POSEFIELD_STATUS_GLTF",
            PosefieldStatus::Rig => c"POSEFIELD_STATUS_RIG",
            PosefieldStatus::Database => c"POSEFIELD_STATUS_DATABASE",
            PosefieldStatus::Mismatch => c"POSEFIELD_STATUS_MISMATCH",
            PosefieldStatus::Busy => c"POSEFIELD_STATUS_BUSY",
            PosefieldStatus::Panic => c"POSEFIELD_STATUS_PANIC",
        }
    }
}

/// Why a call failed: its status and one line for the caller.
#[derive(Debug)]
pub(crate) struct Failure {
    pub status: PosefieldStatus,
    pub message: String,
}

/// A call's result inside the crate.
pub(crate) type Outcome<T = ()> = Result<T, Failure>;

impl Failure {
    pub fn new(status: PosefieldStatus, message: impl Into<String>) -> Failure {
        Failure {
            status,
            message: message.into(),
        }
    }

    pub fn null(what: &str) -> Failure {
        Failure::new(PosefieldStatus::NullPointer, format!("{what} is null"))
    }

    pub fn invalid(message: impl Into<String>) -> Failure {
        Failure::new(PosefieldStatus::InvalidArgument, message)
    }

    pub fn length(what: &str, given: usize, expected: &str) -> Failure {
        Failure::new(
            PosefieldStatus::WrongLength,
            format!("{what}: {given} given, {expected} expected"),
        )
    }
}

/// Each kind of core error has its status, as each has its Python exception.
impl From<Error> for Failure {
    fn from(err: Error) -> Failure {
        let status = match &err {
            Error::Bvh { .. } => PosefieldStatus::Bvh,
            Error::Gltf { .. } => PosefieldStatus::Gltf,
            Error::Io { .. } => PosefieldStatus::Io,
            Error::Rig(_) => PosefieldStatus::Rig,
            Error::Database { .. } => PosefieldStatus::Database,
            Error::InvalidInput(_) => PosefieldStatus::InvalidArgument,
            Error::WrongLength(_) => PosefieldStatus::WrongLength,
            Error::Mismatch(_) => PosefieldStatus::Mismatch,
        };
        Failure::new(status, err.to_string())
    }
}

/// The name of `status` as the header spells it (`"POSEFIELD_STATUS_WRONG_LENGTH"`), a static
/// NUL-terminated string; `"POSEFIELD_STATUS_UNKNOWN"` for a code that is none of them. Never
/// fails and leaves the thread's last error as it was.
#[no_mangle]
pub extern "C" fn posefield_status_name(status: i32) -> *const c_char {
    ALL.iter()
        .find(|s| **s as i32 == status)
        .map_or(c"POSEFIELD_STATUS_UNKNOWN", |s| s.name())
        .as_ptr()
}
