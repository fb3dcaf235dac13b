//! Pose-database loader: `archive::from_bytes`, queries, and a save/load round trip; each input is
//! also tried with its checksum corrected, to reach the checks behind it.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::database_load(data));
