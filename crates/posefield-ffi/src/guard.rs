//! The boundary every call crosses: panics are caught (nothing unwinds into C), the outcome
//! becomes a status, and the thread's last error is set (empty after a call that succeeded).

use std::cell::RefCell;
use std::ffi::c_char;
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::args;
use crate::status::{Outcome, PosefieldStatus};

thread_local! {
    /// The last call's error message on this thread ("" when it succeeded).
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Runs `body`, the whole of the C function `name`, and turns what it did into a status; the
/// message is prefixed with `name` so that it says where it came from.
pub(crate) fn call(name: &str, body: impl FnOnce() -> Outcome) -> PosefieldStatus {
    // Unwind safety: a states handle whose step panicked is poisoned (its lock) and refuses later
    // calls, so no half-updated state is observed after a caught panic.
    let outcome = catch_unwind(AssertUnwindSafe(body));
    let (status, message) = match outcome {
        Ok(Ok(())) => (PosefieldStatus::Ok, None),
        Ok(Err(failure)) => (failure.status, Some(failure.message)),
        Err(payload) => (
            PosefieldStatus::Panic,
            Some(panic_message(payload.as_ref())),
        ),
    };
    set_last_error(message.map(|m| format!("{name}: {m}")));
    status
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    let text = payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("(no message)");
    format!("posefield panicked: {text} (a bug: please report it)")
}

fn set_last_error(message: Option<String>) {
    // `try_with`: during a thread's teardown the slot may be gone; the status still says it.
    let _ = LAST_ERROR.try_with(|slot| {
        let mut slot = slot.borrow_mut();
        slot.clear();
        if let Some(message) = message {
            *slot = message;
        }
    });
}

/// The calling thread's last error: the message of its last call that returned a status other
/// than `POSEFIELD_STATUS_OK` ("" when its last call succeeded), as UTF-8 with a NUL.
///
/// `*needed` (when `needed` is not null) is set to the bytes the message takes, its NUL
/// included. With `buf` null and `len` 0 nothing else is written (a size query); otherwise
/// `buf` must hold `len` bytes: the message is copied when it fits, else the call returns
/// `POSEFIELD_STATUS_WRONG_LENGTH`. Reading the message does not change it.
///
/// # Safety
/// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
/// `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_last_error_message(
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PosefieldStatus {
    let message = LAST_ERROR
        .try_with(|slot| slot.borrow().clone())
        .unwrap_or_default();
    // Not through `call`: that would replace the message being read.
    let copied = catch_unwind(|| {
        // SAFETY: the caller's contract above is the one `write_text` asks for.
        unsafe { args::write_text(&message, buf, len, needed, "the error message") }
    });
    match copied {
        Ok(Ok(())) => PosefieldStatus::Ok,
        Ok(Err(failure)) => failure.status,
        Err(_) => PosefieldStatus::Panic,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::status::Failure;

    fn last() -> String {
        LAST_ERROR.with(|s| s.borrow().clone())
    }

    #[test]
    fn a_panic_becomes_a_status_and_a_message() {
        let status = call("posefield_test", || panic!("boom"));
        assert_eq!(status, PosefieldStatus::Panic);
        assert!(last().starts_with("posefield_test: posefield panicked: boom"));
        let status = call("posefield_test", || panic!("{}", String::from("formatted")));
        assert_eq!(status, PosefieldStatus::Panic);
        assert!(last().contains("formatted"), "{}", last());
    }

    #[test]
    fn a_failure_sets_the_message_and_a_success_clears_it() {
        let status = call("posefield_test", || Err(Failure::invalid("bad")));
        assert_eq!(status, PosefieldStatus::InvalidArgument);
        assert_eq!(last(), "posefield_test: bad");
        assert_eq!(call("posefield_test", || Ok(())), PosefieldStatus::Ok);
        assert_eq!(last(), "");
    }
}
