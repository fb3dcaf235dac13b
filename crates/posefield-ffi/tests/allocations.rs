//! Through the ABI a step allocates nothing once the handle's buffers have grown, and neither
//! does any result call: one state and many, one effector and three in full body with the free
//! root, orientations and a look-at point, every result of one state and of all. Counted by
//! allocation-counter's global allocator, on the calling thread (the thread every call and, for
//! one state or one thread, every step runs on).

// A test calls the ABI as a C program would: several calls under one stated contract.
#![allow(clippy::multiple_unsafe_ops_per_block)]

mod common;

use std::ptr::null;

use common::*;
use posefield_ffi::*;

/// Allocations `f` makes on this thread.
fn allocations(f: impl FnOnce()) -> u64 {
    allocation_counter::measure(f).count_total
}

#[test]
fn the_counter_counts() {
    assert_eq!(allocations(|| drop(vec![1u8; 10])), 1);
}

/// A states handle's steps along circles about where its effectors start, with the aims
/// given, and buffers for every result of one state and of all.
struct Walk {
    states: *mut PosefieldStates,
    start: Vec<f64>,
    targets: Vec<f64>,
    orientations: Vec<f64>,
    look_at: Vec<f64>,
    out: Vec<f64>,
    reports: Vec<PosefieldStepReport>,
}

impl Walk {
    fn new(states: *mut PosefieldStates, aims: bool) -> Walk {
        let (n, joints, e) = sizes(states);
        let start: Vec<f64> = (0..n).flat_map(|k| effector_positions(states, k)).collect();
        let look = (0..3).map(|i| start[i] + [0.0, 60.0, 100.0][i]).collect();
        Walk {
            targets: vec![0.0; start.len()],
            orientations: if aims {
                [0.0, 0.0, 0.0, 1.0].repeat(e * n)
            } else {
                Vec::new()
            },
            look_at: if aims { look } else { Vec::new() },
            out: vec![0.0; 7 * joints * n],
            reports: vec![PosefieldStepReport::default(); n],
            start,
            states,
        }
    }

    fn step(&mut self, f: usize) {
        let t = f as f64 / 30.0;
        let offset = [12.0 * t.cos(), 8.0 * (2.0 * t).sin(), 6.0 * t.sin()];
        for (i, (t, s)) in self.targets.iter_mut().zip(&self.start).enumerate() {
            *t = s + offset[i % 3];
        }
        let aims = (&self.orientations[..], 1.0);
        ok(step_aimed(
            self.states,
            &self.targets,
            aims,
            &self.look_at,
            KEEP,
            &[],
        ));
    }

    /// Every result, of state `index` (or of all), into the buffers.
    fn results(&mut self, index: usize) {
        let (n, joints, e) = sizes(self.states);
        let of = if index == ALL { n } else { 1 };
        let (s, out) = (self.states, self.out.as_mut_ptr());
        let readers: [(Reader, usize); 5] = [
            (posefield_states_rotations, 4 * joints),
            (posefield_states_translations, 3 * joints),
            (posefield_states_residuals, e),
            (posefield_states_effector_positions, 3 * e),
            (posefield_states_roots, 7),
        ];
        // SAFETY: `out` holds 7 × joints × states doubles, `reports` one per state: room for
        // every result.
        unsafe {
            for (read, per) in readers {
                ok(read(s, index, out, per * of));
            }
            for space in [
                PosefieldSpace::World,
                PosefieldSpace::Model,
                PosefieldSpace::Local,
            ] {
                ok(posefield_states_transforms(
                    s,
                    index,
                    space as u32,
                    out,
                    7 * joints * of,
                ));
            }
            ok(posefield_states_reports(
                s,
                index,
                self.reports.as_mut_ptr(),
                of,
            ));
        }
    }

    /// Steps the path once to grow every buffer (the handle's, the thread's scratch), then
    /// counts the allocations of the same path stepped again, every result read after each
    /// step, of state 0 and of all.
    fn steady_allocations(&mut self) -> u64 {
        for f in 0..180 {
            self.step(f);
            self.results(0);
            self.results(ALL);
        }
        allocations(|| {
            for f in 0..180 {
                self.step(f);
                self.results(0);
                self.results(ALL);
            }
        })
    }
}

/// `count` states (on `threads` threads) of `rig` with the characters' own `settings` and the
/// method `method`: their steady allocations, with aims or without.
fn counted(
    rig: *mut PosefieldRig,
    method: &std::ffi::CStr,
    settings: &str,
    (count, threads): (usize, usize),
    aims: bool,
) -> u64 {
    let json = c(settings);
    let mut states = std::ptr::null_mut();
    // SAFETY: NUL-terminated strings, `states` a local.
    ok(unsafe {
        posefield_states_new(
            rig,
            method.as_ptr(),
            json.as_ptr(),
            count,
            threads,
            &mut states,
        )
    });
    let n = Walk::new(states, aims).steady_allocations();
    ok(posefield_states_free(states));
    n
}

#[test]
fn one_state_and_many_on_one_thread_allocate_nothing_per_step_or_result() {
    let Some(bytes) = shared_database(&["right_hand"], 12) else {
        return;
    };
    let db = database(&bytes);
    let rig = rig(db, null(), None);
    for method in [c"apf", c"dls", c"nearest"] {
        for aims in [false, true] {
            let what = format!("{method:?}, aims {aims}");
            assert_eq!(
                counted(rig, method, "{}", (1, 0), aims),
                0,
                "one state, {what}"
            );
            assert_eq!(
                counted(rig, method, "{}", (40, 1), aims),
                0,
                "40 states, {what}"
            );
        }
    }
    ok(posefield_rig_free(rig));
    ok(posefield_database_free(db));
}

#[test]
fn a_free_root_three_point_step_allocates_nothing() {
    let Some(bytes) = shared_database(&["head", "right_hand", "left_hand"], 12) else {
        return;
    };
    let db = database(&bytes);
    let settings = r#"{"effectors": ["head", "right_hand", "left_hand"], "full_body": true}"#;
    let rig = rig(db, null(), Some(settings));
    for method in [c"apf", c"dls"] {
        let n = counted(rig, method, r#"{"free_root": true}"#, (1, 0), true);
        assert_eq!(n, 0, "{method:?}");
        let n = counted(rig, method, r#"{"free_root": true}"#, (8, 0), true);
        assert_eq!(n, 0, "{method:?}, 8 states");
    }
    ok(posefield_rig_free(rig));
    ok(posefield_database_free(db));
}

/// Many states on a pool of two threads: the steps hand their work to rayon, whose queue
/// (crossbeam's injector) allocates a block of 63 slots once every 63 hand-offs from a thread
/// outside the pool; nothing else allocates.
#[test]
fn many_states_on_a_pool_allocate_only_the_pools_queue_blocks() {
    let Some(bytes) = shared_database(&["right_hand"], 12) else {
        return;
    };
    let db = database(&bytes);
    let rig = rig(db, null(), None);
    let n = counted(rig, c"apf", "{}", (64, 2), true);
    eprintln!("64 states on 2 threads, 180 steps: {n} allocations");
    assert!(n <= 180 / 63 + 1, "{n} allocations in 180 steps");
    ok(posefield_rig_free(rig));
    ok(posefield_database_free(db));
}
