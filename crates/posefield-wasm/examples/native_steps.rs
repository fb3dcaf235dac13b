//! The native side of `benchmarks/web_step.py`: the same ABI calls the page's benchmark makes in
//! WebAssembly (`posefield_solver_step` along a figure-eight), timed here natively.
//!
//!     native_steps DATABASE SETTINGS_JSON STEPS ROUNDS
//!
//! Each round resets the solver and steps it `STEPS` times along a figure-eight (24 cm wide, 16
//! cm tall, 120 steps a lap, each effector about where it starts, a phase of its own); prints
//! one line of JSON: the microseconds a step took in each round.

// An example calls the ABI as a C program would: several calls under one stated contract. It
// makes the calls web/src/abi.js makes, the deprecated solver functions of ABI version 1 among
// them, so that the two sides time the same work.
#![allow(clippy::multiple_unsafe_ops_per_block, deprecated)]

use std::ffi::CString;
use std::ptr::{null, null_mut};
use std::time::Instant;

use posefield_wasm::*;

fn check(status: PosefieldStatus, what: &str) {
    if status != PosefieldStatus::Ok {
        let mut message = [0u8; 1024];
        // SAFETY: the buffer holds 1024 bytes.
        unsafe { posefield_last_error_message(message.as_mut_ptr().cast(), 1024, null_mut()) };
        let end = message.iter().position(|&b| b == 0).unwrap_or(0);
        eprintln!(
            "{what}: {status:?}: {}",
            String::from_utf8_lossy(&message[..end])
        );
        std::process::exit(1);
    }
}

/// The targets of step `i`: each effector's start plus its figure-eight (as web/bench.js makes them).
fn figure_eight(start: &[f64], i: usize, cm_per_unit: f64, out: &mut [f64]) {
    let t = std::f64::consts::TAU * (i % 120) as f64 / 120.0;
    for (k, (o, s)) in out
        .chunks_exact_mut(3)
        .zip(start.chunks_exact(3))
        .enumerate()
    {
        let phase = t + k as f64;
        o.copy_from_slice(s);
        o[0] += 12.0 * phase.sin() / cm_per_unit;
        o[1] += 8.0 * (2.0 * phase).sin() / cm_per_unit;
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 5 {
        eprintln!("usage: {} DATABASE SETTINGS_JSON STEPS ROUNDS", args[0]);
        std::process::exit(2);
    }
    let bytes = std::fs::read(&args[1]).expect("the database");
    let settings = CString::new(args[2].as_str()).expect("settings");
    let (steps, rounds): (usize, usize) = (args[3].parse().unwrap(), args[4].parse().unwrap());
    let (mut db, mut cc, mut solver) = (null_mut(), null_mut(), null_mut());
    let (mut effectors, mut cm) = (0usize, 1.0);
    // SAFETY: every pointer is a local or a handle the ABI gave.
    unsafe {
        check(
            posefield_database_from_bytes(bytes.as_ptr(), bytes.len(), &mut db),
            "database",
        );
        check(posefield_character_of_database(db, &mut cc), "character");
        check(posefield_character_cm_per_unit(cc, &mut cm), "units");
        check(
            posefield_solver_new(db, cc, c"apf".as_ptr(), settings.as_ptr(), &mut solver),
            "solver",
        );
        check(
            posefield_solver_effector_count(solver, &mut effectors),
            "effectors",
        );
    }
    let mut start = vec![0.0; 3 * effectors];
    let mut targets = start.clone();
    // SAFETY: `start` holds 3 numbers an effector.
    check(
        unsafe { posefield_solver_effector_positions(solver, start.as_mut_ptr(), start.len()) },
        "start",
    );
    let mut times = Vec::new();
    for _ in 0..rounds {
        // SAFETY: a live solver; no root.
        check(
            unsafe { posefield_solver_reset(solver, null(), 0) },
            "reset",
        );
        let began = Instant::now();
        for i in 0..steps {
            figure_eight(&start, i, cm, &mut targets);
            // SAFETY: `targets` holds 3 numbers an effector; no report.
            let status = unsafe {
                posefield_solver_step(solver, targets.as_ptr(), targets.len(), null_mut())
            };
            check(status, "step");
        }
        times.push(began.elapsed().as_secs_f64() * 1e6 / steps as f64);
    }
    println!("{{\"us_per_step\": {times:?}}}");
    check(posefield_solver_free(solver), "free");
    check(posefield_character_free(cc), "free");
    check(posefield_database_free(db), "free");
}
