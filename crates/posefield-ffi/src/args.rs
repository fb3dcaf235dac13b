//! The caller's pointers, checked before use: null where a value is needed, misaligned, or an
//! array too long to exist becomes a status. What cannot be checked (that a pointer really
//! points to as many values as its length says) is each function's documented contract; every
//! `unsafe` block of the crate's reading and writing is here.

use std::ffi::{c_char, CStr};
use std::mem::{align_of, size_of, MaybeUninit};

use crate::status::{Failure, Outcome, PosefieldStatus};

/// Refuses a pointer that could not point to `len` values of `T`: misaligned, or `len` values
/// that would not fit in memory.
fn check_layout<T>(ptr: usize, len: usize, what: &str) -> Outcome {
    if ptr % align_of::<T>() != 0 {
        return Err(Failure::invalid(format!(
            "{what} is misaligned: its address must be a multiple of {}",
            align_of::<T>()
        )));
    }
    if len
        .checked_mul(size_of::<T>())
        .is_none_or(|bytes| bytes > isize::MAX as usize)
    {
        return Err(Failure::new(
            PosefieldStatus::WrongLength,
            format!("{what}: a length of {len} cannot be right"),
        ));
    }
    Ok(())
}

/// The `len` values the caller passed at `ptr` (null allowed when `len` is 0).
///
/// # Safety
/// `ptr` is null or points to `len` initialised values of `T` that nothing writes during the
/// call.
pub(crate) unsafe fn input<'a, T>(ptr: *const T, len: usize, what: &str) -> Outcome<&'a [T]> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(Failure::null(&format!("{what} (of length {len})")));
    }
    check_layout::<T>(ptr as usize, len, what)?;
    // SAFETY: non-null, aligned, a length that fits in memory, and (the function's contract)
    // `len` readable values that nothing writes while the call lasts.
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// The caller's buffer of `len` values at `ptr`, to write results into.
///
/// # Safety
/// `ptr` is null or points to `len` writable values of `T` that nothing else reads or writes
/// during the call.
pub(crate) unsafe fn output<'a, T: Copy>(
    ptr: *mut T,
    len: usize,
    what: &str,
) -> Outcome<&'a mut [T]> {
    if ptr.is_null() {
        return Err(Failure::null(what));
    }
    check_layout::<T>(ptr as usize, len, what)?;
    // SAFETY: non-null, aligned, a length that fits in memory, and (the function's contract)
    // `len` writable values nobody else touches during the call. `T: Copy` values have no
    // destructor, so writing over uninitialised ones drops nothing.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, len) })
}

/// The out-parameter `ptr` points to, to be written once.
///
/// # Safety
/// `ptr` is null or points to a writable `T` that nothing else reads or writes during the call.
pub(crate) unsafe fn out<'a, T>(ptr: *mut T, what: &str) -> Outcome<&'a mut MaybeUninit<T>> {
    if ptr.is_null() {
        return Err(Failure::null(what));
    }
    check_layout::<T>(ptr as usize, 1, what)?;
    // SAFETY: non-null and aligned; (the contract) a writable `T` nobody else touches. As
    // `MaybeUninit`, writing it never reads or drops what was there.
    Ok(unsafe { &mut *ptr.cast::<MaybeUninit<T>>() })
}

/// An out-parameter for a new handle, set to null at once so that a call that fails leaves
/// null there, never a stale handle.
///
/// # Safety
/// As for [`out`].
pub(crate) unsafe fn handle_out<'a, T>(
    ptr: *mut *mut T,
    what: &str,
) -> Outcome<&'a mut MaybeUninit<*mut T>> {
    // SAFETY: the caller's contract is `out`'s.
    let slot = unsafe { out(ptr, what) }?;
    slot.write(std::ptr::null_mut());
    Ok(slot)
}

/// A NUL-terminated UTF-8 string the caller passed.
///
/// # Safety
/// `ptr` is null or points to a NUL-terminated string that nothing writes during the call.
pub(crate) unsafe fn text<'a>(ptr: *const c_char, what: &str) -> Outcome<&'a str> {
    // SAFETY: the contract is `optional_text`'s.
    unsafe { optional_text(ptr, what) }?.ok_or_else(|| Failure::null(what))
}

/// A NUL-terminated UTF-8 string the caller passed, or None for a null pointer.
///
/// # Safety
/// As for [`text`].
pub(crate) unsafe fn optional_text<'a>(ptr: *const c_char, what: &str) -> Outcome<Option<&'a str>> {
    if ptr.is_null() {
        return Ok(None);
    }
    // SAFETY: non-null and (the contract) NUL-terminated, unchanged during the call.
    let bytes = unsafe { CStr::from_ptr(ptr) };
    bytes
        .to_str()
        .map(Some)
        .map_err(|e| Failure::invalid(format!("{what} is not UTF-8 ({e})")))
}

/// `text` with a NUL into the caller's `buf` of `len` bytes; `*needed` (when not null) gets the
/// bytes it takes, the NUL included. `buf` null with `len` 0 asks for the size only; a buffer
/// too small gets nothing and the status `POSEFIELD_STATUS_WRONG_LENGTH`.
///
/// # Safety
/// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
/// `size_t`.
pub(crate) unsafe fn write_text(
    text: &str,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
    what: &str,
) -> Outcome {
    let size = text.len() + 1;
    if !needed.is_null() {
        // SAFETY: the contract above.
        unsafe { out(needed, "needed") }?.write(size);
    }
    if buf.is_null() && len == 0 {
        return Ok(());
    }
    if len < size {
        return Err(Failure::length(
            &format!("buffer for {what}"),
            len,
            &format!("{size} bytes (its NUL included)"),
        ));
    }
    // SAFETY: the contract above; `c_char` is a byte.
    let buf = unsafe { output(buf.cast::<u8>(), len, "buf") }?;
    buf[..text.len()].copy_from_slice(text.as_bytes());
    buf[text.len()] = 0;
    Ok(())
}

/// Each of `values` into the out-parameter beside it in `outs`, where that is not null (a call
/// asks for the sizes it wants).
///
/// # Safety
/// Each of `outs` is null or points to a writable `size_t`.
pub(crate) unsafe fn write_sizes(outs: &[*mut usize], values: &[usize]) -> Outcome {
    for (&ptr, &value) in outs.iter().zip(values) {
        if !ptr.is_null() {
            // SAFETY: the contract above.
            unsafe { out(ptr, "size") }?.write(value);
        }
    }
    Ok(())
}
