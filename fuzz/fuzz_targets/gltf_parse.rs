//! glTF reader: `gltf::parse`, then world positions and write/read round trips (glTF and BVH).
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::gltf_parse(data));
