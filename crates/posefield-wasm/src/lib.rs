//! posefield-wasm: posefield's C ABI (`posefield-ffi`) compiled to WebAssembly
//! (`wasm32-unknown-unknown`), for the npm package in `web/`. Every `posefield_*` function of the
//! ABI is exported as it is (its rules hold: handles, statuses, the last error, flat arrays);
//! this crate adds what a JavaScript caller needs and a C caller has already:
//!
//! - **Memory.** `posefield_wasm_alloc` / `posefield_wasm_free`: byte buffers in the module's
//!   memory (8-byte aligned, as the ABI's `double` arrays must be), where the glue writes inputs
//!   and reads outputs.
//! - **Panics.** On wasm32 a panic aborts (a trap: `catch_unwind` catches nothing), so the ABI's
//!   `POSEFIELD_STATUS_PANIC` never comes back. [`posefield_wasm_init`] installs a panic hook that
//!   keeps the message, which the glue reads after the trap (`posefield_wasm_panic_message`)
//!   and throws; the module is not used again after that. Bad input never panics (the ABI checks
//!   every value first); a panic is a bug.
//! - **Its arithmetic.** `posefield_wasm_math` evaluates the transcendental functions the core
//!   calls as this module computes them (Rust's own libm on wasm32, where a native build calls
//!   the platform's): what `web/test` compares with glibc to say which ones round otherwise.
//!
//! Threads: none. The module runs on the thread that calls it (a page's main thread or a
//! worker); a batch steps its characters one after another there (rayon's global pool falls back
//! to the calling thread where threads cannot be spawned).

use std::alloc::Layout;
use std::sync::Mutex;

pub use posefield_ffi::*;

/// Every buffer's alignment: a `double`'s (the ABI refuses misaligned arrays).
const ALIGN: usize = 8;

/// The last panic's message ("" when none happened).
static PANIC: Mutex<String> = Mutex::new(String::new());

/// Installs the panic hook that keeps a panic's message for the caller (see the crate's
/// documentation). Call once, before anything else; calling again does nothing more.
#[no_mangle]
pub extern "C" fn posefield_wasm_init() {
    std::panic::set_hook(Box::new(|info| {
        let text = format!("posefield panicked: {info} (a bug: please report it)");
        if let Ok(mut slot) = PANIC.lock() {
            *slot = text;
        }
    }));
}

fn layout(len: usize) -> Option<Layout> {
    Layout::from_size_align(len.max(1), ALIGN).ok()
}

/// A new buffer of `len` bytes (uninitialised, 8-byte aligned), or null when there is no memory
/// for it; give it back with `posefield_wasm_free(ptr, len)`.
#[no_mangle]
pub extern "C" fn posefield_wasm_alloc(len: usize) -> *mut u8 {
    match layout(len) {
        // SAFETY: the layout's size is at least 1 (`layout`), as `alloc` needs.
        Some(layout) => unsafe { std::alloc::alloc(layout) },
        None => std::ptr::null_mut(),
    }
}

/// Gives back a buffer `posefield_wasm_alloc(len)` made (null: nothing to do).
///
/// # Safety
/// `ptr` is null or was returned by `posefield_wasm_alloc(len)` with this `len` and not freed
/// since.
#[no_mangle]
pub unsafe extern "C" fn posefield_wasm_free(ptr: *mut u8, len: usize) {
    if let (false, Some(layout)) = (ptr.is_null(), layout(len)) {
        // SAFETY: the contract above: `ptr` came from `alloc` with this very layout.
        unsafe { std::alloc::dealloc(ptr, layout) }
    }
}

/// The last panic's message into `buf` (UTF-8, no NUL), at most `len` bytes; returns the
/// message's whole length in bytes (0 when nothing panicked). A size query: `buf` null, `len` 0.
///
/// # Safety
/// `buf` is null or points to `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn posefield_wasm_panic_message(buf: *mut u8, len: usize) -> usize {
    let text = PANIC.lock().map(|s| s.clone()).unwrap_or_default();
    let n = text.len().min(len);
    if !buf.is_null() && n > 0 {
        // SAFETY: the contract above: `buf` holds `len >= n` writable bytes, and `text` is a
        // separate allocation of at least `n` bytes.
        unsafe { std::ptr::copy_nonoverlapping(text.as_ptr(), buf, n) }
    }
    text.len()
}

/// A function of one argument (the second ignored) or two.
type MathFn = fn(f64, f64) -> f64;

/// The functions `posefield_wasm_math` evaluates, in its `function` numbering.
const MATH: [(&str, MathFn); 11] = [
    ("sin", |x, _| x.sin()),
    ("cos", |x, _| x.cos()),
    ("tan", |x, _| x.tan()),
    ("asin", |x, _| x.asin()),
    ("acos", |x, _| x.acos()),
    ("atan", |x, _| x.atan()),
    ("atan2", f64::atan2),
    ("exp", |x, _| x.exp()),
    ("ln", |x, _| x.ln()),
    ("powf", f64::powf),
    ("hypot", f64::hypot),
];

/// `out[i] = f(x[i], y[i])` for the `function`-th of sin, cos, tan, asin, acos, atan, atan2(x,
/// y), exp, ln, powf(x, y), hypot(x, y) (the one-argument ones ignore `y`), over `n` values;
/// returns 0, or 1 for a `function` out of range (nothing written).
///
/// # Safety
/// `x`, `y` and `out` each point to `n` doubles (`out` writable, apart from the others).
#[no_mangle]
pub unsafe extern "C" fn posefield_wasm_math(
    function: u32,
    x: *const f64,
    y: *const f64,
    out: *mut f64,
    n: usize,
) -> u32 {
    let Some(&(_, f)) = MATH.get(function as usize) else {
        return 1;
    };
    if n == 0 {
        return 0;
    }
    // SAFETY: the contract above: `n` readable doubles at `x`.
    let x = unsafe { std::slice::from_raw_parts(x, n) };
    // SAFETY: the contract above: `n` readable doubles at `y`.
    let y = unsafe { std::slice::from_raw_parts(y, n) };
    // SAFETY: the contract above: `n` writable doubles at `out`, apart from `x` and `y`.
    let out = unsafe { std::slice::from_raw_parts_mut(out, n) };
    for ((o, &a), &b) in out.iter_mut().zip(x).zip(y) {
        *o = f(a, b);
    }
    0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_are_aligned_for_doubles_and_given_back() {
        for len in [0, 1, 7, 24, 4096] {
            let p = posefield_wasm_alloc(len);
            assert!(!p.is_null() && p as usize % ALIGN == 0, "{len}");
            // SAFETY: `p` was just made with this length.
            unsafe { posefield_wasm_free(p, len) };
        }
        // SAFETY: null is allowed.
        unsafe { posefield_wasm_free(std::ptr::null_mut(), 8) };
        assert!(posefield_wasm_alloc(usize::MAX).is_null());
    }

    #[test]
    fn math_evaluates_each_function_by_its_number() {
        let (x, y, mut out) = ([0.5, 2.0], [1.0, 3.0], [0.0; 2]);
        for (k, (name, f)) in MATH.iter().enumerate() {
            // SAFETY: each array holds 2 doubles.
            let status = unsafe {
                posefield_wasm_math(k as u32, x.as_ptr(), y.as_ptr(), out.as_mut_ptr(), 2)
            };
            assert_eq!(
                (status, out[1].to_bits()),
                (0, f(2.0, 3.0).to_bits()),
                "{name}"
            );
        }
        // SAFETY: nothing is read for an unknown function.
        let unknown =
            unsafe { posefield_wasm_math(11, x.as_ptr(), y.as_ptr(), out.as_mut_ptr(), 2) };
        assert_eq!(unknown, 1);
    }

    #[test]
    fn a_panic_leaves_its_message() {
        posefield_wasm_init();
        let caught = std::panic::catch_unwind(|| panic!("boom"));
        assert!(caught.is_err());
        let _ = std::panic::take_hook();
        let mut buf = [0u8; 256];
        // SAFETY: `buf` holds 256 bytes.
        let n = unsafe { posefield_wasm_panic_message(buf.as_mut_ptr(), buf.len()) };
        let text = std::str::from_utf8(&buf[..n.min(256)]).unwrap();
        assert!(
            text.starts_with("posefield panicked: ") && text.contains("boom"),
            "{text}"
        );
    }
}
