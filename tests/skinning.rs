//! Skinning on the device against the f64 reference: linear and dual-quaternion blending of
//! positions and normals, 0 to 4 influences, u8 and u16 indices, weights that do not sum to 1,
//! many instances, several chunks, and bad influences named by the vertex.
mod common;
mod skin_inputs;

use common::*;
use glam::{Mat4, Vec3, Vec4};
use skin_inputs::*;
use vkxform::cpu::skin as cs;
use vkxform::{Error, GpuOptions, JointIndices, SkinMethod, SkinOptions};

#[test]
fn linear_and_dual_quaternion_match_the_f64_reference() {
    let Some(gpu) = gpu() else { return };
    let (v, k, inst) = (2_003usize, 37usize, 5usize);
    let (p, n, idx16, w) = mesh(1, v, k);
    let idx8: Vec<[u8; 4]> = idx16.iter().map(|i| i.map(|j| j as u8)).collect();
    for method in [SkinMethod::Linear, SkinMethod::DualQuaternion] {
        let m = joint_matrices(2, k * inst, method == SkinMethod::DualQuaternion);
        let opts = SkinOptions {
            method,
            instances: inst,
        };
        for idx in [JointIndices::U16(&idx16), JointIndices::U8(&idx8)] {
            let want = cs::exact::skin(&p, idx, &w, &m, opts, false).unwrap();
            let got = gpu.skin_points(&p, idx, &w, &m, opts).unwrap();
            let e = worst_of_extent(&got, &want, v);
            let glam = cs::skin_points(&p, idx, &w, &m, opts).unwrap();
            let eg = worst_of_extent(&glam, &want, v);
            println!("{method:?} positions: {e:.2e} relative to the extent (glam {eg:.2e})");
            assert!(e < 1e-6 && eg < 1e-6, "{method:?}: {e:e}, glam {eg:e}");
            assert_eq!(glam, cs::par::skin_points(&p, idx, &w, &m, opts).unwrap());
            let want_n = cs::exact::skin(&n, idx, &w, &m, opts, true).unwrap();
            let got_n = gpu.skin_normals(&n, idx, &w, &m, opts).unwrap();
            let glam_n = cs::skin_normals(&n, idx, &w, &m, opts).unwrap();
            // A normal's direction is as well conditioned as the blended matrix: where blending
            // very different non-uniformly scaled joints makes it nearly singular, f32 loses
            // digits in proportion. Bound: 4 eps times the condition number (1 for rotations).
            let (mut e, mut ratio) = (0.0f64, 0.0f64);
            for q in 0..got_n.len() {
                let c = q / v;
                let cond = condition(&m[c * k..(c + 1) * k], idx.get(q % v), w[q % v]);
                let d = (got_n[q].as_dvec3() - want_n[q]).abs().max_element();
                let dg = (glam_n[q].as_dvec3() - want_n[q]).abs().max_element();
                e = e.max(d);
                ratio = ratio.max(d.max(dg) / (cond * f32::EPSILON as f64));
            }
            println!("{method:?} normals: {e:.2e}, at most {ratio:.2} eps x condition number");
            assert!(ratio < 4.0, "{method:?} normals: {ratio}");
            assert!(got_n.iter().all(|n| (n.length() - 1.0).abs() < 1e-6));
            // Every form gives the same.
            let mut into = vec![Vec3::ZERO; got.len()];
            gpu.skin_points_into(&p, idx, &w, &m, opts, &mut into).unwrap();
            assert_eq!(into, got);
            let mut dst = gpu.buffer(got.len()).unwrap();
            gpu.skin_points_buf(&p, idx, &w, &m, opts, &mut dst).unwrap();
            assert_eq!(dst.read().unwrap(), got);
        }
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn zero_weights_keep_the_bind_pose_and_weights_are_normalised() {
    let Some(gpu) = gpu() else { return };
    let m = joint_matrices(3, 2, true);
    let p = vec![Vec3::new(1.0, 2.0, 3.0); 3];
    let idx = vec![[0u16, 1, 0, 0]; 3];
    let w = vec![
        Vec4::ZERO,
        Vec4::new(2.0, 0.0, 0.0, 0.0),
        Vec4::new(3.0, 1.0, 0.0, 0.0),
    ];
    for method in [SkinMethod::Linear, SkinMethod::DualQuaternion] {
        let opts = SkinOptions {
            method,
            ..SkinOptions::default()
        };
        let got = gpu.skin_points(&p, (&idx).into(), &w, &m, opts).unwrap();
        assert_eq!(got[0], p[0], "{method:?}");
        assert!(
            got[1].abs_diff_eq(m[0].transform_point3(p[0]), 1e-5),
            "{method:?}"
        );
    }
    let got = gpu
        .skin_points(&p, (&idx).into(), &w, &m, SkinOptions::default())
        .unwrap();
    let mix = m[0] * 0.75 + m[1] * 0.25;
    assert!(got[2].abs_diff_eq(mix.transform_point3(p[2]), 1e-5));
    assert_no_validation_errors(gpu);
}

/// The candy wrapper: halfway between two joints twisted 180 degrees apart, linear blending
/// collapses the surface onto the axis; dual quaternions keep its radius.
#[test]
fn dual_quaternions_keep_volume_where_linear_blending_collapses() {
    let Some(gpu) = gpu() else { return };
    let m = [
        Mat4::IDENTITY,
        Mat4::from_rotation_x(std::f32::consts::PI * 0.999),
    ];
    let p = [Vec3::new(0.0, 1.0, 0.0)];
    let idx = [[0u16, 1, 0, 0]];
    let w = [Vec4::new(0.5, 0.5, 0.0, 0.0)];
    let radius = |method| {
        let opts = SkinOptions {
            method,
            ..SkinOptions::default()
        };
        let q = gpu
            .skin_points(&p, JointIndices::U16(&idx), &w, &m, opts)
            .unwrap()[0];
        (q.y * q.y + q.z * q.z).sqrt()
    };
    assert!(radius(SkinMethod::Linear) < 0.01);
    assert!((radius(SkinMethod::DualQuaternion) - 1.0).abs() < 1e-5);
}

#[test]
fn several_chunks_give_the_same_result() {
    let (v, k, inst) = (30_001usize, 64usize, 3usize);
    let (p, _, idx, w) = mesh(4, v, k);
    let m = joint_matrices(5, k * inst, false);
    let opts = SkinOptions {
        instances: inst,
        ..SkinOptions::default()
    };
    let want = cs::skin_points(&p, (&idx).into(), &w, &m, opts).unwrap();
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: 3 << 20,
        ..test_options()
    }) else {
        return;
    };
    let got = gpu.skin_points(&p, (&idx).into(), &w, &m, opts).unwrap();
    let e = worst_of_extent(&got, &want.iter().map(|v| v.as_dvec3()).collect::<Vec<_>>(), v);
    assert!(e < 1e-6, "{e:e}");
    assert_no_validation_errors(&gpu);
}

fn named(e: Error) -> (String, Option<usize>) {
    match e {
        Error::InvalidInput { argument, index, .. } => (argument, index),
        other => panic!("expected InvalidInput, got {other}"),
    }
}

#[test]
fn bad_influences_and_matrices_are_named() {
    let Some(gpu) = gpu() else { return };
    let (v, k) = (1_000usize, 8usize);
    let (p, _, mut idx, mut w) = mesh(6, v, k);
    let m = joint_matrices(7, k * 2, false);
    let opts = SkinOptions {
        instances: 2,
        ..SkinOptions::default()
    };
    let expect = |idx: &[[u16; 4]], w: &[Vec4], m: &[Mat4], opts, want: (&str, Option<usize>)| {
        let got = named(
            gpu.skin_points(&p, JointIndices::U16(idx), w, m, opts)
                .unwrap_err(),
        );
        assert_eq!((got.0.as_str(), got.1), want);
        let cpu = named(cs::skin_points(&p, JointIndices::U16(idx), w, m, opts).unwrap_err());
        assert_eq!((cpu.0.as_str(), cpu.1), want);
        let mut out = vec![Vec3::ONE; p.len() * 2];
        assert!(gpu
            .skin_points_into(&p, JointIndices::U16(idx), w, m, opts, &mut out)
            .is_err());
        assert!(out.iter().all(|v| *v == Vec3::ONE));
    };
    w[700].z = -0.5;
    expect(&idx, &w, &m, opts, ("weights", Some(700)));
    idx[650][3] = k as u16;
    expect(&idx, &w, &m, opts, ("joint_indices", Some(650)));
    w[650].y = f32::NAN;
    // One vertex with both faults: the index is named first, as the device checks it first.
    expect(&idx, &w, &m, opts, ("joint_indices", Some(650)));
    idx[650][3] = 0;
    expect(&idx, &w, &m, opts, ("weights", Some(650)));
    let (_, _, idx, w) = mesh(6, v, k);
    let mut bad = m.clone();
    bad[11].z_axis.w = 0.25;
    expect(&idx, &w, &bad, opts, ("joint_matrices", Some(11)));
    let dq = SkinOptions {
        method: SkinMethod::DualQuaternion,
        ..opts
    };
    // Non-uniform scale cannot be a dual quaternion.
    expect(&idx, &w, &m, dq, ("joint_matrices", Some(0)));
    expect(&idx, &w, &m[..15], opts, ("joint_matrices", None));
    expect(&idx, &w[..999], &m, opts, ("weights", None));
    expect(&idx, &w, &[], SkinOptions::default(), ("joint_indices", Some(0)));
    let none = SkinOptions { instances: 0, ..opts };
    expect(&idx, &w, &m, none, ("opts.instances", None));
    assert!(gpu
        .skin_points(&[], JointIndices::U8(&[]), &[], &[], SkinOptions::default())
        .unwrap()
        .is_empty());
    assert_no_validation_errors(gpu);
}
