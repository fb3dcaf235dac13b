//! BVH reader: `bvh::parse`, then world positions and a write/read round trip.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::bvh_parse(data));
