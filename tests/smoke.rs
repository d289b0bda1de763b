mod common;
use glam::{Mat4, Vec3};

#[test]
fn smoke() {
    let Some(gpu) = common::gpu() else { return };
    let m = Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0));
    let p = common::random_points(1, 1000, 10.0);
    let out = gpu.transform_points(&m, &p).unwrap();
    for i in 0..p.len() {
        assert_eq!(out[i], p[i] + Vec3::new(1.0, 2.0, 3.0), "{i}");
    }
    common::assert_no_validation_errors(gpu);
}
