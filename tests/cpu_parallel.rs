//! The all-core CPU references (the benchmark's `glam_rayon` baselines) give what the
//! one-thread ones give, errors included: the same results bit for bit over many parallel
//! blocks, and the same (lowest) bad index when several items are bad in different blocks.
mod characters;
mod common;

use characters::*;
use common::*;
use glam::{Mat4, Vec4};
use vkxform::cpu::{clip as cc, hierarchy as ch, skin as cs};
use vkxform::{ClipOptions, Error, JointIndices, Skeleton, SkinMethod, SkinOptions};

fn named(e: Error) -> (String, Option<usize>) {
    match e {
        Error::InvalidInput { argument, index, .. } => (argument, index),
        other => panic!("expected InvalidInput, got {other}"),
    }
}

#[test]
fn hierarchy_on_all_cores_matches_one_thread() {
    let parents: Vec<Option<usize>> = (0..37).map(|j| (j > 0).then(|| (j - 1) * 3 / 4)).collect();
    let s = Skeleton::new(&parents).unwrap();
    let mut r = rng(1);
    // 1,001 poses: 37,037 matrices, about 34 blocks of whole poses.
    let locals: Vec<Mat4> = (0..37 * 1_001).map(|_| random_affine(&mut r)).collect();
    let one = ch::local_to_model(&s, &locals).unwrap();
    assert_eq!(ch::par::local_to_model(&s, &locals).unwrap(), one);
    let mut bad = locals.clone();
    bad[30_001].w_axis.x = f32::NAN;
    bad[5_003].x_axis.w = 0.5;
    let want = named(ch::local_to_model(&s, &bad).unwrap_err());
    assert_eq!(want, ("locals".to_string(), Some(5_003)));
    assert_eq!(named(ch::par::local_to_model(&s, &bad).unwrap_err()), want);
    assert!(ch::par::local_to_model(&s, &locals[..36]).is_err());
    assert!(ch::par::local_to_model(&s, &[]).unwrap().is_empty());
}

#[test]
fn skinning_on_all_cores_matches_one_thread() {
    let (v, k) = (100_003usize, 16usize);
    let mut r = rng(2);
    let p = random_points(3, v, 2.0);
    let idx: Vec<[u16; 4]> = (0..v)
        .map(|i| [(i % k) as u16, ((i / 7) % k) as u16, 0, 3])
        .collect();
    let w: Vec<Vec4> = (0..v).map(|i| Vec4::new(1.0, (i % 3) as f32, 0.5, 0.0)).collect();
    let m: Vec<Mat4> = (0..2 * k).map(|_| random_affine(&mut r)).collect();
    let opts = SkinOptions {
        instances: 2,
        ..SkinOptions::default()
    };
    let one = cs::skin_points(&p, JointIndices::U16(&idx), &w, &m, opts).unwrap();
    assert_eq!(
        cs::par::skin_points(&p, JointIndices::U16(&idx), &w, &m, opts).unwrap(),
        one
    );
    let mut bad_w = w.clone();
    bad_w[90_000].y = -1.0;
    let mut bad_idx = idx.clone();
    bad_idx[40_000][3] = k as u16;
    let want = named(cs::skin_points(&p, JointIndices::U16(&bad_idx), &bad_w, &m, opts).unwrap_err());
    assert_eq!(want, ("joint_indices".to_string(), Some(40_000)));
    let got = cs::par::skin_points(&p, JointIndices::U16(&bad_idx), &bad_w, &m, opts).unwrap_err();
    assert_eq!(named(got), want);
    let got = cs::par::skin_points(&p, JointIndices::U16(&idx), &bad_w, &m, opts).unwrap_err();
    assert_eq!(named(got), ("weights".to_string(), Some(90_000)));
}

#[test]
fn clip_evaluation_on_all_cores_matches_one_thread() {
    let c = character(
        3,
        Shape {
            nodes: 40,
            vertices: 1_001,
            scale: true,
            interpolations: ALL,
        },
    );
    let (skeleton, skin, clip, mesh) = (c.skeleton(), c.skin(), c.clip(), c.mesh(false));
    let times = c.times(4, 300);
    let opts = ClipOptions::default();
    let one = cc::evaluate_clip_joints(&clip, &skeleton, &skin, &times, opts).unwrap();
    assert_eq!(
        cc::par::evaluate_clip_joints(&clip, &skeleton, &skin, &times, opts).unwrap(),
        one
    );
    let one = cc::evaluate_clip(&clip, &skeleton, &skin, &mesh, &times, opts).unwrap();
    assert_eq!(
        cc::par::evaluate_clip(&clip, &skeleton, &skin, &mesh, &times, opts).unwrap(),
        one
    );
    // Scaled joints: dual quaternions cannot follow them, and the first failing instance is
    // named the same way.
    let dq = ClipOptions {
        method: SkinMethod::DualQuaternion,
        ..opts
    };
    let want = named(cc::evaluate_clip_joints(&clip, &skeleton, &skin, &times, dq).unwrap_err());
    let got = named(cc::par::evaluate_clip_joints(&clip, &skeleton, &skin, &times, dq).unwrap_err());
    assert_eq!(got, want);
    assert_eq!(got.0, "times");
}
