//! Forward kinematics of one pose and BVH parsing of one clip.
//!
//! cargo bench -p posefield-core --bench fk

use criterion::{criterion_group, criterion_main, Criterion};
use posefield_core::pose::{transforms_into, Transform};
use posefield_core::{io::bvh, Space};

fn clip() -> Vec<u8> {
    let shared = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/motion/bandai-namco/dataset-2/dataset-2_walk_normal_001.bvh"
    );
    let local = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/arm_yup_cm.bvh"
    );
    std::fs::read(shared)
        .or_else(|_| std::fs::read(local))
        .unwrap()
}

fn bench(c: &mut Criterion) {
    let bytes = clip();
    let motion = bvh::parse(&bytes, "clip", &Default::default()).unwrap();
    let skeleton = motion.skeleton().clone();
    let (r, t) = (
        motion.frame_rotations(0).to_vec(),
        motion.frame_translations(0).to_vec(),
    );
    let mut out = vec![Transform::IDENTITY; skeleton.len()];
    c.bench_function("fk_one_pose_world", |b| {
        b.iter(|| transforms_into(&skeleton, &r, &t, Space::World, &mut out))
    });
    c.bench_function("fk_one_pose_model", |b| {
        b.iter(|| transforms_into(&skeleton, &r, &t, Space::Model, &mut out))
    });
    c.bench_function("parse_one_clip", |b| {
        b.iter(|| bvh::parse(&bytes, "clip", &Default::default()).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
