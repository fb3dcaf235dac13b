//! Handles: what C holds is a number the library gave it, never an address it dereferences. The
//! registry of live handles maps each to its object; a call looks its handle up before it touches
//! anything, so a freed handle, one freed twice, a made-up value or a handle of another kind is a
//! status, never a read of freed memory. Numbers are never reused, so a handle freed long ago is
//! still told apart from every new one. The registry keeps each object behind an `Arc`: a call
//! holds its own reference while it runs, so a free on another thread drops the object only
//! after that call is done.

use std::any::Any;
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, LazyLock, Mutex, MutexGuard, PoisonError, RwLock, TryLockError};

use crate::status::{Failure, Outcome, PosefieldStatus};

/// An object C holds a handle to.
pub(crate) trait Handle: Any + Send + Sync {
    /// The handle's type as the header names it.
    const NAME: &'static str;
}

struct Entry {
    kind: &'static str,
    value: Arc<dyn Any + Send + Sync>,
}

static LIVE: LazyLock<RwLock<HashMap<usize, Entry>>> = LazyLock::new(Default::default);

fn live() -> std::sync::RwLockReadGuard<'static, HashMap<usize, Entry>> {
    // Nothing panics while holding the lock; if something did, the map is still whole.
    LIVE.read().unwrap_or_else(PoisonError::into_inner)
}

fn live_mut() -> std::sync::RwLockWriteGuard<'static, HashMap<usize, Entry>> {
    LIVE.write().unwrap_or_else(PoisonError::into_inner)
}

/// The next handle's number; handles are its multiples of 16 (so that they look like aligned
/// pointers to tools that show them), never 0 and never reused.
static NEXT: AtomicUsize = AtomicUsize::new(1);

/// Keeps `value` and returns its handle.
pub(crate) fn register<T: Handle>(value: T) -> *mut T {
    let key = NEXT.fetch_add(1, Ordering::Relaxed) << 4;
    let value = Arc::new(value);
    live_mut().insert(
        key,
        Entry {
            kind: T::NAME,
            value,
        },
    );
    std::ptr::without_provenance_mut(key)
}

/// The object behind `ptr` (a reference of the call's own), if it is a live `T`.
pub(crate) fn get<T: Handle>(ptr: *const T, what: &str) -> Outcome<Arc<T>> {
    if ptr.is_null() {
        return Err(Failure::null(what));
    }
    let map = live();
    let entry = map
        .get(&(ptr as usize))
        .ok_or_else(|| not_live::<T>(what))?;
    let kind = entry.kind;
    entry.value.clone().downcast::<T>().map_err(|_| {
        Failure::new(
            PosefieldStatus::InvalidHandle,
            format!("{what} is a {kind}, not a {}", T::NAME),
        )
    })
}

/// Frees the object behind `ptr` (a null `ptr` is a no-op, as `free(NULL)` is).
pub(crate) fn release<T: Handle>(ptr: *mut T, what: &str) -> Outcome {
    if ptr.is_null() {
        return Ok(());
    }
    let removed = {
        let mut map = live_mut();
        match map.get(&(ptr as usize)) {
            None => return Err(not_live::<T>(what)),
            Some(entry) if entry.kind != T::NAME => {
                return Err(Failure::new(
                    PosefieldStatus::InvalidHandle,
                    format!("{what} is a {}, not a {}", entry.kind, T::NAME),
                ))
            }
            Some(_) => map.remove(&(ptr as usize)),
        }
    };
    // Dropped outside the lock: freeing states (their threads) takes a while.
    drop(removed);
    Ok(())
}

/// How many handles are live (every kind): what a program that frees all it made sees as 0.
pub(crate) fn count() -> usize {
    live().len()
}

fn not_live<T: Handle>(what: &str) -> Failure {
    Failure::new(
        PosefieldStatus::InvalidHandle,
        format!(
            "{what} is not a live {}: freed already, or never made by posefield",
            T::NAME
        ),
    )
}

/// Runs `f` on the state behind the lock of handle `ptr` (`what` names it in messages; see
/// [`lock`]): a states handle's call.
pub(crate) fn with_locked<T: Handle, S, R>(
    ptr: *const T,
    what: &str,
    state: fn(&T) -> &Mutex<S>,
    f: impl FnOnce(&mut S) -> Outcome<R>,
) -> Outcome<R> {
    let handle = get(ptr, what)?;
    let mut guard = lock(state(&handle), what)?;
    f(&mut guard)
}

/// The state behind a states handle's lock, for one call. Another thread's call in progress
/// is `POSEFIELD_STATUS_BUSY` (states step on one thread at a time, and this says so rather
/// than racing); a lock poisoned by a panic mid-step refuses every later call.
pub(crate) fn lock<'a, T>(state: &'a Mutex<T>, what: &str) -> Outcome<MutexGuard<'a, T>> {
    match state.try_lock() {
        Ok(guard) => Ok(guard),
        Err(TryLockError::WouldBlock) => Err(Failure::new(
            PosefieldStatus::Busy,
            format!("{what} is in use on another thread: use each states handle from one thread at a time"),
        )),
        Err(TryLockError::Poisoned(_)) => Err(Failure::new(
            PosefieldStatus::Panic,
            format!("{what} panicked in an earlier call and its state is unknown: free it and make another"),
        )),
    }
}

/// How many handles (databases, characters, rigs, states) are live now, into `*count`: a
/// program that freed everything it made sees 0.
///
/// # Safety
/// `count` is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_live_handles(count: *mut usize) -> PosefieldStatus {
    crate::guard::call("posefield_live_handles", || {
        // SAFETY: the contract above.
        let out = unsafe { crate::args::out(count, "count") }?;
        out.write(self::count());
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug)]
    struct Apple;
    impl Handle for Apple {
        const NAME: &'static str = "Apple";
    }
    #[derive(Debug)]
    struct Pear;
    impl Handle for Pear {
        const NAME: &'static str = "Pear";
    }

    #[test]
    fn a_handle_is_live_until_freed_and_of_its_own_kind() {
        let apple = register(Apple);
        assert!(get(apple, "apple").is_ok());
        let as_pear = get(apple.cast::<Pear>(), "fruit").unwrap_err();
        assert_eq!(as_pear.status, PosefieldStatus::InvalidHandle);
        assert!(as_pear.message.contains("is a Apple, not a Pear"));
        assert_eq!(
            release(apple.cast::<Pear>(), "fruit").unwrap_err().status,
            PosefieldStatus::InvalidHandle
        );
        release(apple, "apple").unwrap();
        let freed = get(apple, "apple").unwrap_err();
        assert_eq!(freed.status, PosefieldStatus::InvalidHandle);
        assert!(freed.message.contains("freed already"));
        assert_eq!(
            release(apple, "apple").unwrap_err().status,
            PosefieldStatus::InvalidHandle
        );
        assert!(release(std::ptr::null_mut::<Apple>(), "apple").is_ok());
        // A number is never given out again: the freed handle stays freed whatever comes after.
        let later: Vec<_> = (0..100).map(|_| register(Apple)).collect();
        assert!(later.iter().all(|&p| p != apple && get(p, "apple").is_ok()));
        assert_eq!(
            get(apple, "apple").unwrap_err().status,
            PosefieldStatus::InvalidHandle
        );
        later.into_iter().for_each(|p| release(p, "apple").unwrap());
    }

    #[test]
    fn a_call_in_flight_keeps_the_object_alive_past_a_free() {
        let apple = register(Apple);
        let held = get(apple, "apple").unwrap();
        release(apple, "apple").unwrap();
        assert_eq!(Arc::strong_count(&held), 1);
    }
}
