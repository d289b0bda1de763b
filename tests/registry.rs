//! The tests every registered operation must pass.
//!
//! - Every operation x every form x memory strategy x shader variant x access path x zero-copy
//!   on and off, on random data against the CPU reference; and a bad element named identically
//!   by every form, with the caller's buffers untouched.
//! - The bad-input contract, as a property: on random lengths and on values that include NaN,
//!   infinities, huge and subnormal numbers and zero quaternions, a call never panics, fails
//!   exactly when the CPU reference fails, with the same argument and index, leaves `out`
//!   untouched when it fails, and otherwise matches the reference where the reference is finite.
//!
//! A new operation adds its case to each (both fail when a registered operation has none).
mod characters;
mod common;
mod contract_coords;

use common::*;
use glam::{DMat4, DQuat, DVec3, Mat3, Mat4, Quat, Vec3, Vec3A, Vec4};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRng, TestRunner};
use rand::Rng;
use std::collections::BTreeSet;
use std::panic::{catch_unwind, AssertUnwindSafe};
use vkxform::cpu::{
    clip as ccl, coords as cc, hierarchy as ch, layouts as cl, local_origin as clo, quat as cq, sample as cs,
    skin as csk, slerp as csl, vectors as cv,
};
use vkxform::{
    cpu, AccessPath, Axes, ClipOptions, Error, Gpu, GpuOptions, JointIndices, MemoryStrategy, RotationTracks,
    SampleOptions, ShaderVariant, Skeleton, SkinOptions, TransformTracks, Trs, Vec3Tracks, OPERATIONS,
};

/// Items per case: not a multiple of any kernel unit, and enough for zero-copy to import the
/// head and copy the tail.
const N: usize = 1_003;

/// The forms each case ran, by operation.
type Seen = std::collections::BTreeMap<&'static str, BTreeSet<&'static str>>;

/// Largest component difference of two f32 sequences, relative to the larger magnitude.
fn max_rel(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / x.abs().max(y.abs()).max(1.0))
        .fold(0.0, f32::max)
}

fn floats<T: bytemuck::Pod>(v: &[T]) -> &[f32] {
    bytemuck::cast_slice(v)
}

/// Quaternions compare up to sign.
fn quat_rel(a: &[Quat], b: &[Quat]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let (x, y) = (Vec4::from(*x), Vec4::from(*y));
            (x - y).abs().max_element().min((x + y).abs().max_element())
        })
        .fold(0.0, f32::max)
}

/// Runs the forms of one operation, checks they agree bit for bit and returns the result.
macro_rules! forms {
    ($seen:expr, $name:literal, $gpu:expr, plain: $plain:expr, into: |$o:ident| $into:expr,
     $(in_place: ($t:ident = $init:expr) => $ip:expr,)? buf: |$dst:ident| $buf:expr) => {{
        let seen = $seen.entry($name).or_default();
        let plain = $plain.unwrap();
        seen.insert($name);
        let mut $o = vec![Default::default(); plain.len()];
        $into.unwrap();
        assert!($o == plain, "{}_into differs from {}", $name, $name);
        seen.insert(concat!($name, "_into"));
        $(
            let mut $t = $init;
            $ip.unwrap();
            assert!($t == plain, "{}_in_place differs", $name);
            seen.insert(concat!($name, "_in_place"));
        )?
        let mut $dst = $gpu.buffer(plain.len()).unwrap();
        $buf.unwrap();
        assert!($dst.read().unwrap() == plain, "{}_buf differs", $name);
        seen.insert(concat!($name, "_buf"));
        plain
    }};
}

/// Runs the plain, `_into` and `_in_place` forms of an operation without a `_buf` form (the
/// f64 path, which works on host slices), checks they agree and returns the result.
macro_rules! host_forms {
    ($seen:expr, $name:literal, plain: $plain:expr, into: |$o:ident| $into:expr,
     in_place: ($t:ident = $init:expr) => $ip:expr) => {{
        let seen = $seen.entry($name).or_default();
        let plain = $plain.unwrap();
        seen.insert($name);
        let mut $o = vec![Default::default(); plain.len()];
        $into.unwrap();
        assert!($o == plain, "{}_into differs from {}", $name, $name);
        seen.insert(concat!($name, "_into"));
        let mut $t = $init;
        $ip.unwrap();
        assert!($t == plain, "{}_in_place differs", $name);
        seen.insert(concat!($name, "_in_place"));
        plain
    }};
}

/// The forms of a structure-of-arrays operation, checked to agree bit for bit.
macro_rules! soa_forms {
    ($seen:expr, $name:literal, $gpu:expr, $u:expr, $op:ident, $into:ident, $in_place:ident, $buf:ident, $cols:expr) => {{
        let seen = $seen.entry($name).or_default();
        let [xs, ys, zs] = $cols;
        let plain = $gpu.$op($u, xs, ys, zs).unwrap();
        seen.insert($name);
        let n = xs.len();
        let (mut a, mut b, mut c) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        $gpu.$into($u, xs, ys, zs, &mut a, &mut b, &mut c).unwrap();
        assert!(
            [&a, &b, &c] == [&plain[0], &plain[1], &plain[2]],
            "{}_into differs",
            $name
        );
        seen.insert(concat!($name, "_into"));
        let (mut a, mut b, mut c) = (xs.to_vec(), ys.to_vec(), zs.to_vec());
        $gpu.$in_place($u, &mut a, &mut b, &mut c).unwrap();
        assert!(
            [&a, &b, &c] == [&plain[0], &plain[1], &plain[2]],
            "{}_in_place differs",
            $name
        );
        seen.insert(concat!($name, "_in_place"));
        let up = |v: &[f32]| $gpu.buffer_from(v).unwrap();
        let (bx, by, bz) = (up(xs), up(ys), up(zs));
        let (mut da, mut db, mut dc) = (
            $gpu.buffer(n).unwrap(),
            $gpu.buffer(n).unwrap(),
            $gpu.buffer(n).unwrap(),
        );
        $gpu.$buf($u, &bx, &by, &bz, &mut da, &mut db, &mut dc).unwrap();
        let got = [da.read().unwrap(), db.read().unwrap(), dc.read().unwrap()];
        assert!(got == plain, "{}_buf differs", $name);
        seen.insert(concat!($name, "_buf"));
        plain
    }};
}

/// The argument and index of an `InvalidInput` error.
fn named(e: Error) -> (String, Option<usize>) {
    match e {
        Error::InvalidInput { argument, index, .. } => (argument, index),
        other => panic!("expected InvalidInput, got {other}"),
    }
}

/// Every form of one operation rejects the same bad element with the same argument and index,
/// and leaves `out` / the in-place data as they were.
macro_rules! bad {
    ($want:expr, $name:literal, $gpu:expr, plain: $plain:expr, into: |$o:ident $(: $ot:ty)?| $into:expr,
     $(in_place: ($t:ident = $init:expr) => $ip:expr,)? buf: |$dst:ident| $buf:expr) => {{
        let want: (&str, Option<usize>) = $want;
        let got = named($plain.unwrap_err());
        assert_eq!((got.0.as_str(), got.1), want, "{}", $name);
        let mut $o $(: $ot)? = vec![Default::default(); N];
        let before = $o.clone();
        let got = named($into.unwrap_err());
        assert_eq!((got.0.as_str(), got.1), want, "{}_into", $name);
        assert!($o == before, "{}_into changed `out`", $name);
        $(
            let mut $t = $init;
            let before = $t.clone();
            let got = named($ip.unwrap_err());
            assert_eq!((got.0.as_str(), got.1), want, "{}_in_place", $name);
            assert!($t == before, "{}_in_place changed its data", $name);
        )?
        let mut $dst = $gpu.buffer(N).unwrap();
        let got = named($buf.unwrap_err());
        assert_eq!((got.0.as_str(), got.1), want, "{}_buf", $name);
    }};
}

fn tracks(seed: u64, n: usize, keys: usize) -> (RotationTracks, TransformTracks) {
    let mut r = rng(seed);
    let times: Vec<Vec<f32>> = (0..n)
        .map(|_| {
            let mut t = 0.0;
            (0..keys)
                .map(|_| {
                    t += r.gen_range(0.01..0.5);
                    t
                })
                .collect()
        })
        .collect();
    let rot: Vec<Vec<Quat>> = (0..n)
        .map(|_| (0..keys).map(|_| random_quat(&mut r)).collect())
        .collect();
    let vecs: Vec<Vec<Vec3>> = (0..n).map(|_| random_points(r.gen(), keys, 3.0)).collect();
    let rt = RotationTracks::new(times.iter().zip(&rot).map(|(t, k)| (&t[..], &k[..]))).unwrap();
    let vt = Vec3Tracks::new(times.iter().zip(&vecs).map(|(t, k)| (&t[..], &k[..]))).unwrap();
    let st = Vec3Tracks::new(times.iter().zip(&vecs).map(|(t, k)| (&t[..], &k[..]))).unwrap();
    (rt.clone(), TransformTracks::new(rt, vt, st).unwrap())
}

/// All operations on one context.
fn all_operations(gpu: &Gpu, seen: &mut Seen) {
    let mut r = rng(42);
    let m = random_affine(&mut r);
    let q = random_quat(&mut r);
    let p = random_points(1, N, 50.0);
    let ms: Vec<Mat4> = (0..N).map(|_| random_affine(&mut r)).collect();
    let qs: Vec<Quat> = (0..N)
        .map(|_| random_quat(&mut r) * r.gen_range(0.5..2.0))
        .collect();
    let qb: Vec<Quat> = (0..N).map(|_| random_quat(&mut r)).collect();
    let t: Vec<f32> = (0..N).map(|_| r.gen_range(-0.5..1.5)).collect();
    let angles: Vec<f32> = (0..N).map(|_| r.gen_range(-7.0..7.0)).collect();
    let buf = |v: &[Vec3]| gpu.buffer_from(v).unwrap();
    let (bp, bms, bqs, bqb, bt) = (
        buf(&p),
        gpu.buffer_from(&ms).unwrap(),
        gpu.buffer_from(&qs).unwrap(),
        gpu.buffer_from(&qb).unwrap(),
        gpu.buffer_from(&t).unwrap(),
    );

    let got = forms!(seen, "transform_points", gpu, plain: gpu.transform_points(&m, &p),
        into: |o| gpu.transform_points_into(&m, &p, &mut o),
        in_place: (d = p.clone()) => gpu.transform_points_in_place(&m, &mut d),
        buf: |dst| gpu.transform_points_buf(&m, &bp, &mut dst));
    assert!(max_rel(floats(&got), floats(&cpu::transform_points(&m, &p).unwrap())) < 1e-5);
    let got = forms!(seen, "transform_vectors", gpu, plain: gpu.transform_vectors(&m, &p),
        into: |o| gpu.transform_vectors_into(&m, &p, &mut o),
        in_place: (d = p.clone()) => gpu.transform_vectors_in_place(&m, &mut d),
        buf: |dst| gpu.transform_vectors_buf(&m, &bp, &mut dst));
    assert!(max_rel(floats(&got), floats(&cpu::transform_vectors(&m, &p).unwrap())) < 1e-5);
    let got = forms!(seen, "transform_normals", gpu, plain: gpu.transform_normals(&m, &p),
        into: |o| gpu.transform_normals_into(&m, &p, &mut o),
        in_place: (d = p.clone()) => gpu.transform_normals_in_place(&m, &mut d),
        buf: |dst| gpu.transform_normals_buf(&m, &bp, &mut dst));
    assert!(max_rel(floats(&got), floats(&cpu::transform_normals(&m, &p).unwrap())) < 1e-5);
    let got = forms!(seen, "transform_points_each", gpu, plain: gpu.transform_points_each(&ms, &p),
        into: |o| gpu.transform_points_each_into(&ms, &p, &mut o),
        in_place: (d = p.clone()) => gpu.transform_points_each_in_place(&ms, &mut d),
        buf: |dst| gpu.transform_points_each_buf(&bms, &bp, &mut dst));
    assert!(
        max_rel(
            floats(&got),
            floats(&cpu::transform_points_each(&ms, &p).unwrap())
        ) < 1e-5
    );

    let got = forms!(seen, "rotate_vectors", gpu, plain: gpu.rotate_vectors(q, &p),
        into: |o| gpu.rotate_vectors_into(q, &p, &mut o),
        in_place: (d = p.clone()) => gpu.rotate_vectors_in_place(q, &mut d),
        buf: |dst| gpu.rotate_vectors_buf(q, &bp, &mut dst));
    assert!(max_rel(floats(&got), floats(&cq::rotate_vectors(q, &p).unwrap())) < 1e-5);
    let got = forms!(seen, "rotate_vectors_each", gpu, plain: gpu.rotate_vectors_each(&qs, &p),
        into: |o| gpu.rotate_vectors_each_into(&qs, &p, &mut o),
        in_place: (d = p.clone()) => gpu.rotate_vectors_each_in_place(&qs, &mut d),
        buf: |dst| gpu.rotate_vectors_each_buf(&bqs, &bp, &mut dst));
    assert!(max_rel(floats(&got), floats(&cq::rotate_vectors_each(&qs, &p).unwrap())) < 1e-5);
    let got = forms!(seen, "transform_points_rigid_each", gpu,
        plain: gpu.transform_points_rigid_each(&qs, &p, &p),
        into: |o| gpu.transform_points_rigid_each_into(&qs, &p, &p, &mut o),
        in_place: (d = p.clone()) => gpu.transform_points_rigid_each_in_place(&qs, &p, &mut d),
        buf: |dst| gpu.transform_points_rigid_each_buf(&bqs, &bp, &bp, &mut dst));
    assert!(
        max_rel(
            floats(&got),
            floats(&cq::transform_points_rigid_each(&qs, &p, &p).unwrap())
        ) < 1e-5
    );

    let got = forms!(seen, "quat_mul_each", gpu, plain: gpu.quat_mul_each(&qs, &qb),
        into: |o| gpu.quat_mul_each_into(&qs, &qb, &mut o),
        in_place: (d = qs.clone()) => gpu.quat_mul_each_in_place(&mut d, &qb),
        buf: |dst| gpu.quat_mul_each_buf(&bqs, &bqb, &mut dst));
    assert!(quat_rel(&got, &cq::quat_mul_each(&qs, &qb).unwrap()) < 1e-5);
    let got = forms!(seen, "quat_normalize_each", gpu, plain: gpu.quat_normalize_each(&qs),
        into: |o| gpu.quat_normalize_each_into(&qs, &mut o),
        in_place: (d = qs.clone()) => gpu.quat_normalize_each_in_place(&mut d),
        buf: |dst| gpu.quat_normalize_each_buf(&bqs, &mut dst));
    assert!(quat_rel(&got, &cq::quat_normalize_each(&qs).unwrap()) < 1e-6);
    let got = forms!(seen, "quat_inverse_each", gpu, plain: gpu.quat_inverse_each(&qs),
        into: |o| gpu.quat_inverse_each_into(&qs, &mut o),
        in_place: (d = qs.clone()) => gpu.quat_inverse_each_in_place(&mut d),
        buf: |dst| gpu.quat_inverse_each_buf(&bqs, &mut dst));
    assert!(quat_rel(&got, &cq::quat_inverse_each(&qs).unwrap()) < 1e-5);
    let baxes = buf(&p);
    let got = forms!(seen, "quats_from_axis_angle", gpu, plain: gpu.quats_from_axis_angle(&p, &angles),
        into: |o| gpu.quats_from_axis_angle_into(&p, &angles, &mut o),
        buf: |dst| gpu.quats_from_axis_angle_buf(&baxes, &gpu.buffer_from(&angles).unwrap(), &mut dst));
    assert!(quat_rel(&got, &cq::quats_from_axis_angle(&p, &angles).unwrap()) < 2e-6);
    let got: Vec<Mat4> = forms!(seen, "quats_to_mat4", gpu, plain: gpu.quats_to_mat4(&qs),
        into: |o| gpu.quats_to_mat4_into(&qs, &mut o),
        buf: |dst| gpu.quats_to_mat4_buf(&bqs, &mut dst));
    assert!(max_rel(floats(&got), floats(&cq::quats_to_mat4(&qs).unwrap())) < 1e-5);
    let got: Vec<Mat3> = forms!(seen, "quats_to_mat3", gpu, plain: gpu.quats_to_mat3(&qs),
        into: |o| gpu.quats_to_mat3_into(&qs, &mut o),
        buf: |dst| gpu.quats_to_mat3_buf(&bqs, &mut dst));
    assert!(max_rel(floats(&got), floats(&cq::quats_to_mat3(&qs).unwrap())) < 1e-5);

    // The fourth floats differ, so that keeping them is checked.
    let pa: Vec<Vec3A> = p
        .iter()
        .enumerate()
        .map(|(i, v)| bytemuck::cast([v.x, v.y, v.z, i as f32]))
        .collect();
    let w = |v: &[Vec3A]| -> Vec<f32> {
        v.iter()
            .map(|p| bytemuck::cast::<Vec3A, [f32; 4]>(*p)[3])
            .collect()
    };
    let bpa = gpu.buffer_from(&pa).unwrap();
    let xyz = |v: &[Vec3A]| -> Vec<f32> { v.iter().flat_map(|p| p.to_array()).collect() };
    macro_rules! vec4_case {
        ($name:literal, $u:expr, $op:ident, $into:ident, $in_place:ident, $buf:ident, $cpu:path) => {{
            let got = forms!(seen, $name, gpu, plain: gpu.$op($u, &pa),
                into: |o| gpu.$into($u, &pa, &mut o),
                in_place: (d = pa.clone()) => gpu.$in_place($u, &mut d),
                buf: |dst| gpu.$buf($u, &bpa, &mut dst));
            assert!(max_rel(&xyz(&got), &xyz(&$cpu($u, &pa).unwrap())) < 1e-5, $name);
            assert_eq!(w(&got), w(&pa), "{}: the fourth floats", $name);
        }};
    }
    vec4_case!(
        "transform_points_a",
        &m,
        transform_points_a,
        transform_points_a_into,
        transform_points_a_in_place,
        transform_points_a_buf,
        cl::transform_points_a
    );
    vec4_case!(
        "transform_vectors_a",
        &m,
        transform_vectors_a,
        transform_vectors_a_into,
        transform_vectors_a_in_place,
        transform_vectors_a_buf,
        cl::transform_vectors_a
    );
    vec4_case!(
        "transform_normals_a",
        &m,
        transform_normals_a,
        transform_normals_a_into,
        transform_normals_a_in_place,
        transform_normals_a_buf,
        cl::transform_normals_a
    );
    vec4_case!(
        "rotate_vectors_a",
        q,
        rotate_vectors_a,
        rotate_vectors_a_into,
        rotate_vectors_a_in_place,
        rotate_vectors_a_buf,
        cl::rotate_vectors_a
    );
    let cols: [Vec<f32>; 3] = [0, 1, 2].map(|k| p.iter().map(|v| v[k]).collect());
    let colr = [&cols[0][..], &cols[1][..], &cols[2][..]];
    macro_rules! soa_case {
        ($name:literal, $u:expr, $op:ident, $into:ident, $in_place:ident, $buf:ident, $cpu:path) => {{
            let got = soa_forms!(seen, $name, gpu, $u, $op, $into, $in_place, $buf, colr);
            let want = $cpu($u, colr[0], colr[1], colr[2]).unwrap();
            for k in 0..3 {
                assert!(max_rel(&got[k], &want[k]) < 1e-5, $name);
            }
        }};
    }
    soa_case!(
        "transform_points_soa",
        &m,
        transform_points_soa,
        transform_points_soa_into,
        transform_points_soa_in_place,
        transform_points_soa_buf,
        cl::transform_points_soa
    );
    soa_case!(
        "transform_vectors_soa",
        &m,
        transform_vectors_soa,
        transform_vectors_soa_into,
        transform_vectors_soa_in_place,
        transform_vectors_soa_buf,
        cl::transform_vectors_soa
    );
    soa_case!(
        "transform_normals_soa",
        &m,
        transform_normals_soa,
        transform_normals_soa_into,
        transform_normals_soa_in_place,
        transform_normals_soa_buf,
        cl::transform_normals_soa
    );
    soa_case!(
        "rotate_vectors_soa",
        q,
        rotate_vectors_soa,
        rotate_vectors_soa_into,
        rotate_vectors_soa_in_place,
        rotate_vectors_soa_buf,
        cl::rotate_vectors_soa
    );

    let got = forms!(seen, "slerp_each", gpu, plain: gpu.slerp_each(&qs, &qb, &t),
        into: |o| gpu.slerp_each_into(&qs, &qb, &t, &mut o),
        in_place: (d = qs.clone()) => gpu.slerp_each_in_place(&mut d, &qb, &t),
        buf: |dst| gpu.slerp_each_buf(&bqs, &bqb, &bt, &mut dst));
    assert!(quat_rel(&got, &csl::slerp_each(&qs, &qb, &t).unwrap()) < 2e-6);
    let got = forms!(seen, "nlerp_each", gpu, plain: gpu.nlerp_each(&qs, &qb, &t),
        into: |o| gpu.nlerp_each_into(&qs, &qb, &t, &mut o),
        in_place: (d = qs.clone()) => gpu.nlerp_each_in_place(&mut d, &qb, &t),
        buf: |dst| gpu.nlerp_each_buf(&bqs, &bqb, &bt, &mut dst));
    assert!(quat_rel(&got, &csl::nlerp_each(&qs, &qb, &t).unwrap()) < 2e-6);

    let (rt, tt) = tracks(7, 17, 23);
    let times: Vec<f32> = (0..59).map(|_| r.gen_range(-1.0..12.0)).collect();
    let opts = SampleOptions::default();
    let want = cs::sample_tracks(&rt, &times, opts).unwrap();
    let got = forms!(seen, "sample_tracks", gpu, plain: gpu.sample_tracks(&rt, &times, opts),
        into: |o| gpu.sample_tracks_into(&rt, &times, opts, &mut o),
        buf: |dst| gpu.sample_tracks_buf(&rt, &times, opts, &mut dst));
    assert!(quat_rel(&got, &want) < 2e-6);
    let up = gpu.upload_tracks(&rt).unwrap();
    let got = forms!(seen, "sample_uploaded_tracks", gpu, plain: gpu.sample_uploaded_tracks(&up, &times, opts),
        into: |o| gpu.sample_uploaded_tracks_into(&up, &times, opts, &mut o),
        buf: |dst| gpu.sample_uploaded_tracks_buf(&up, &times, opts, &mut dst));
    assert!(quat_rel(&got, &want) < 2e-6);
    let want_poses = cs::sample_poses(&tt, &times, opts).unwrap();
    let got = forms!(seen, "sample_poses", gpu, plain: gpu.sample_poses(&tt, &times, opts),
        into: |o| gpu.sample_poses_into(&tt, &times, opts, &mut o),
        buf: |dst| gpu.sample_poses_buf(&tt, &times, opts, &mut dst));
    assert!(max_rel(floats(&got), floats(&want_poses)) < 1e-5);
    let upt = gpu.upload_transform_tracks(&tt).unwrap();
    let got = forms!(seen, "sample_uploaded_poses", gpu, plain: gpu.sample_uploaded_poses(&upt, &times, opts),
        into: |o| gpu.sample_uploaded_poses_into(&upt, &times, opts, &mut o),
        buf: |dst| gpu.sample_uploaded_poses_buf(&upt, &times, opts, &mut dst));
    assert!(max_rel(floats(&got), floats(&want_poses)) < 1e-5);
    let track: Vec<u32> = (0..N).map(|_| r.gen_range(0..rt.len() as u32)).collect();
    let time: Vec<f32> = (0..N).map(|_| r.gen_range(-1.0..12.0)).collect();
    let (btrack, btime) = (gpu.buffer_from(&track).unwrap(), gpu.buffer_from(&time).unwrap());
    let got = forms!(seen, "sample_tracks_at", gpu, plain: gpu.sample_tracks_at(&rt, &track, &time, opts),
        into: |o| gpu.sample_tracks_at_into(&rt, &track, &time, opts, &mut o),
        buf: |dst| gpu.sample_tracks_at_buf(&rt, &btrack, &btime, opts, &mut dst));
    assert!(quat_rel(&got, &cs::sample_tracks_at(&rt, &track, &time, opts).unwrap()) < 2e-6);
    coordinate_cases(gpu, seen, &p, &bp);
    vector_cases(gpu, seen, &p, &bp);
    axes_cases(gpu, seen, &p, &bp, &qs, &bqs, &ms, &bms);
    f64_cases(gpu, seen, &p, &qs);
    characters_in_every_form(gpu, seen);
}

/// Angles compare on the circle; lengths relative to the larger magnitude.
fn angle_rel(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let d = (*x - *y).abs();
            let phi = d.z.min(std::f32::consts::TAU - d.z);
            (d.x / x.x.abs().max(1.0)).max(d.y).max(phi)
        })
        .fold(0.0, f32::max)
}

fn coordinate_cases(gpu: &Gpu, seen: &mut Seen, p: &[Vec3], bp: &vkxform::GpuBuffer<'_, Vec3>) {
    let got = forms!(seen, "cartesian_to_spherical", gpu, plain: gpu.cartesian_to_spherical(p),
        into: |o| gpu.cartesian_to_spherical_into(p, &mut o),
        in_place: (d = p.to_vec()) => gpu.cartesian_to_spherical_in_place(&mut d),
        buf: |dst| gpu.cartesian_to_spherical_buf(bp, &mut dst));
    assert!(angle_rel(&got, &cc::cartesian_to_spherical(p).unwrap()) < 1e-6);
    let bs = gpu.buffer_from(&got).unwrap();
    let back = forms!(seen, "spherical_to_cartesian", gpu, plain: gpu.spherical_to_cartesian(&got),
        into: |o| gpu.spherical_to_cartesian_into(&got, &mut o),
        in_place: (d = got.clone()) => gpu.spherical_to_cartesian_in_place(&mut d),
        buf: |dst| gpu.spherical_to_cartesian_buf(&bs, &mut dst));
    assert!(max_rel(floats(&back), floats(p)) < 1e-5);
    let got = forms!(seen, "cartesian_to_cylindrical", gpu, plain: gpu.cartesian_to_cylindrical(p),
        into: |o| gpu.cartesian_to_cylindrical_into(p, &mut o),
        in_place: (d = p.to_vec()) => gpu.cartesian_to_cylindrical_in_place(&mut d),
        buf: |dst| gpu.cartesian_to_cylindrical_buf(bp, &mut dst));
    let want = cc::cartesian_to_cylindrical(p).unwrap();
    assert!(got
        .iter()
        .zip(&want)
        .all(|(a, b)| (a.x - b.x).abs() <= 1e-5 * b.x.max(1.0) && (a.y - b.y).abs() < 1e-6 && a.z == b.z));
    let bc = gpu.buffer_from(&got).unwrap();
    let back = forms!(seen, "cylindrical_to_cartesian", gpu, plain: gpu.cylindrical_to_cartesian(&got),
        into: |o| gpu.cylindrical_to_cartesian_into(&got, &mut o),
        in_place: (d = got.clone()) => gpu.cylindrical_to_cartesian_in_place(&mut d),
        buf: |dst| gpu.cylindrical_to_cartesian_buf(&bc, &mut dst));
    assert!(max_rel(floats(&back), floats(p)) < 1e-5);
}

fn vector_cases(gpu: &Gpu, seen: &mut Seen, p: &[Vec3], bp: &vkxform::GpuBuffer<'_, Vec3>) {
    let q: Vec<Vec3> = p.iter().map(|v| Vec3::new(v.y, -v.z, v.x + 1.0)).collect();
    let bq = gpu.buffer_from(&q).unwrap();
    let got: Vec<f32> = forms!(seen, "dot_each", gpu, plain: gpu.dot_each(p, &q),
        into: |o| gpu.dot_each_into(p, &q, &mut o),
        buf: |dst| gpu.dot_each_buf(bp, &bq, &mut dst));
    assert!(max_rel(&got, &cv::dot_each(p, &q).unwrap()) < 1e-4);
    let got = forms!(seen, "cross_each", gpu, plain: gpu.cross_each(p, &q),
        into: |o| gpu.cross_each_into(p, &q, &mut o),
        in_place: (d = p.to_vec()) => gpu.cross_each_in_place(&mut d, &q),
        buf: |dst| gpu.cross_each_buf(bp, &bq, &mut dst));
    assert!(max_rel(floats(&got), floats(&cv::cross_each(p, &q).unwrap())) < 1e-4);
    let got = forms!(seen, "normalize_each", gpu, plain: gpu.normalize_each(p),
        into: |o| gpu.normalize_each_into(p, &mut o),
        in_place: (d = p.to_vec()) => gpu.normalize_each_in_place(&mut d),
        buf: |dst| gpu.normalize_each_buf(bp, &mut dst));
    assert!(max_rel(floats(&got), floats(&cv::normalize_each(p).unwrap())) < 1e-6);
    let got = forms!(seen, "normalize_or_zero_each", gpu, plain: gpu.normalize_or_zero_each(p),
        into: |o| gpu.normalize_or_zero_each_into(p, &mut o),
        in_place: (d = p.to_vec()) => gpu.normalize_or_zero_each_in_place(&mut d),
        buf: |dst| gpu.normalize_or_zero_each_buf(bp, &mut dst));
    assert!(max_rel(floats(&got), floats(&cv::normalize_or_zero_each(p).unwrap())) < 1e-6);
    let got: Vec<f32> = forms!(seen, "length_each", gpu, plain: gpu.length_each(p),
        into: |o| gpu.length_each_into(p, &mut o),
        buf: |dst| gpu.length_each_buf(bp, &mut dst));
    assert!(max_rel(&got, &cv::length_each(p).unwrap()) < 1e-6);
    let got: Vec<f32> = forms!(seen, "projection_length_each", gpu, plain: gpu.projection_length_each(p, &q),
        into: |o| gpu.projection_length_each_into(p, &q, &mut o),
        buf: |dst| gpu.projection_length_each_buf(bp, &bq, &mut dst));
    assert!(max_rel(&got, &cv::projection_length_each(p, &q).unwrap()) < 1e-4);
}

#[allow(clippy::too_many_arguments)]
fn axes_cases(
    gpu: &Gpu,
    seen: &mut Seen,
    p: &[Vec3],
    bp: &vkxform::GpuBuffer<'_, Vec3>,
    qs: &[Quat],
    bqs: &vkxform::GpuBuffer<'_, Quat>,
    ms: &[Mat4],
    bms: &vkxform::GpuBuffer<'_, Mat4>,
) {
    let c = Axes::RIGHT_Y_UP.to(&Axes::LEFT_Z_UP);
    let got = forms!(seen, "convert_axes", gpu, plain: gpu.convert_axes(&c, p),
        into: |o| gpu.convert_axes_into(&c, p, &mut o),
        in_place: (d = p.to_vec()) => gpu.convert_axes_in_place(&c, &mut d),
        buf: |dst| gpu.convert_axes_buf(&c, bp, &mut dst));
    assert!(got.iter().zip(p).all(|(g, v)| *g == c.convert_vec3(*v)));
    let got = forms!(seen, "convert_axes_quats", gpu, plain: gpu.convert_axes_quats(&c, qs),
        into: |o| gpu.convert_axes_quats_into(&c, qs, &mut o),
        in_place: (d = qs.to_vec()) => gpu.convert_axes_quats_in_place(&c, &mut d),
        buf: |dst| gpu.convert_axes_quats_buf(&c, bqs, &mut dst));
    assert!(got.iter().zip(qs).all(|(g, q)| *g == c.convert_quat(*q)));
    let got = forms!(seen, "convert_axes_mat4", gpu, plain: gpu.convert_axes_mat4(&c, ms),
        into: |o| gpu.convert_axes_mat4_into(&c, ms, &mut o),
        in_place: (d = ms.to_vec()) => gpu.convert_axes_mat4_in_place(&c, &mut d),
        buf: |dst| gpu.convert_axes_mat4_buf(&c, bms, &mut dst));
    assert!(got.iter().zip(ms).all(|(g, m)| *g == c.convert_mat4(m)));
}

/// The origin the f64 path picks for `p` (one block).
fn block_origin(p: &[DVec3]) -> DVec3 {
    vkxform::local_origin::block_origin(p).0
}

/// Largest |got - want| / bound of the f64 path under per-point matrices `m`.
fn f64_err(m: impl Fn(usize) -> DMat4, p: &[DVec3], got: &[DVec3]) -> f64 {
    let o = block_origin(p);
    (0..p.len())
        .map(|i| {
            let mi = m(i);
            let want = clo::transform_point(&mi, p[i]);
            ((got[i] - want).abs() / clo::bound(&mi, p[i] - o, o)).max_element()
        })
        .fold(0.0, f64::max)
}

/// Largest |got - want| / bound of the f64 rotation forms.
fn f64_rot_err(q: impl Fn(usize) -> DQuat, t: &[DVec3], p: &[DVec3], got: &[DVec3]) -> f64 {
    let o = block_origin(p);
    (0..p.len())
        .map(|i| {
            let ti = t.get(i).copied().unwrap_or(DVec3::ZERO);
            let want = clo::rotate(q(i), p[i], ti);
            (got[i] - want).abs().max_element() / clo::rotation_bound(p[i] - o, o, ti)
        })
        .fold(0.0, f64::max)
}

fn f64_cases(gpu: &Gpu, seen: &mut Seen, p: &[Vec3], qs: &[Quat]) {
    let base = DVec3::new(637_000.0, 5_200_000.0, 100.0);
    let dp: Vec<DVec3> = p.iter().map(|v| base + v.as_dvec3()).collect();
    let m = DMat4::from_rotation_translation(DQuat::from_rotation_z(0.4), DVec3::new(-637_000.0, 12.5, 3.0));
    let got = host_forms!(seen, "transform_points_f64", plain: gpu.transform_points_f64(&m, &dp),
        into: |o| gpu.transform_points_f64_into(&m, &dp, &mut o),
        in_place: (d = dp.clone()) => gpu.transform_points_f64_in_place(&m, &mut d));
    assert!(f64_err(|_| m, &dp, &got) <= 1.0);
    let ms: Vec<DMat4> = (0..dp.len())
        .map(|i| m * DMat4::from_rotation_x(i as f64 * 1e-3))
        .collect();
    let got = host_forms!(seen, "transform_points_f64_each", plain: gpu.transform_points_f64_each(&ms, &dp),
        into: |o| gpu.transform_points_f64_each_into(&ms, &dp, &mut o),
        in_place: (d = dp.clone()) => gpu.transform_points_f64_each_in_place(&ms, &mut d));
    assert!(f64_err(|i| ms[i], &dp, &got) <= 1.0);
    let dq = qs[0].as_dquat();
    let got = host_forms!(seen, "rotate_vectors_f64", plain: gpu.rotate_vectors_f64(dq, &dp),
        into: |o| gpu.rotate_vectors_f64_into(dq, &dp, &mut o),
        in_place: (d = dp.clone()) => gpu.rotate_vectors_f64_in_place(dq, &mut d));
    assert!(f64_rot_err(|_| dq, &[], &dp, &got) <= 1.0);
    let dqs: Vec<DQuat> = qs.iter().map(|q| q.as_dquat()).collect();
    let got = host_forms!(seen, "rotate_vectors_f64_each", plain: gpu.rotate_vectors_f64_each(&dqs, &dp),
        into: |o| gpu.rotate_vectors_f64_each_into(&dqs, &dp, &mut o),
        in_place: (d = dp.clone()) => gpu.rotate_vectors_f64_each_in_place(&dqs, &mut d));
    assert!(f64_rot_err(|i| dqs[i], &[], &dp, &got) <= 1.0);
    let got = host_forms!(seen, "transform_points_rigid_f64_each", plain: gpu.transform_points_rigid_f64_each(&dqs, &dp, &dp),
        into: |o| gpu.transform_points_rigid_f64_each_into(&dqs, &dp, &dp, &mut o),
        in_place: (d = dp.clone()) => gpu.transform_points_rigid_f64_each_in_place(&dqs, &dp, &mut d));
    assert!(f64_rot_err(|i| dqs[i], &dp, &dp, &got) <= 1.0);
}

/// 17 joints x 59 poses, and 17 vertices x 59 instances: N items in all.
const JOINTS: usize = 17;
const POSES: usize = N / JOINTS;

fn chain(n: usize) -> Skeleton {
    // Shuffled: joint j hangs below joint (j + 5) % n for every j but the root, 0.
    let parents: Vec<Option<usize>> = (0..n).map(|j| (j != 0).then(|| (j * 7 + 3) % j)).collect();
    Skeleton::new(&parents).unwrap()
}

fn characters_in_every_form(gpu: &Gpu, seen: &mut Seen) {
    let mut r = rng(44);
    let s = chain(JOINTS);
    let trs: Vec<Trs> = (0..N)
        .map(|_| {
            Trs::new(
                random_points(r.gen(), 1, 1.0)[0],
                random_quat(&mut r),
                Vec3::splat(r.gen_range(0.8..1.2)),
            )
        })
        .collect();
    let locals: Vec<Mat4> = trs.iter().map(Trs::to_mat4).collect();
    let blocals = gpu.buffer_from(&locals).unwrap();
    let want = ch::local_to_model(&s, &locals).unwrap();
    let got = forms!(seen, "local_to_model", gpu, plain: gpu.local_to_model(&s, &locals),
        into: |o| gpu.local_to_model_into(&s, &locals, &mut o),
        in_place: (d = locals.clone()) => gpu.local_to_model_in_place(&s, &mut d),
        buf: |dst| gpu.local_to_model_buf(&s, &blocals, &mut dst));
    assert!(max_rel(floats(&got), floats(&want)) < 1e-5);
    let btrs = gpu.buffer_from(&trs).unwrap();
    let got = forms!(seen, "local_to_model_trs", gpu, plain: gpu.local_to_model_trs(&s, &trs),
        into: |o| gpu.local_to_model_trs_into(&s, &trs, &mut o),
        buf: |dst| gpu.local_to_model_trs_buf(&s, &btrs, &mut dst));
    assert!(max_rel(floats(&got), floats(&ch::local_to_model_trs(&s, &trs).unwrap())) < 1e-5);

    let shape = characters::Shape {
        nodes: 9,
        vertices: JOINTS,
        scale: true,
        interpolations: characters::ALL,
    };
    let c = characters::character(45, shape);
    let (skel, skin, clip, mesh) = (c.skeleton(), c.skin(), c.clip(), c.mesh(true));
    let k = skin.len();
    let times = c.times(46, POSES);
    let opts = SkinOptions {
        instances: POSES,
        ..SkinOptions::default()
    };
    let mats = ccl::evaluate_clip_joints(&clip, &skel, &skin, &times, ClipOptions::default()).unwrap();
    let (p, idx, w) = (mesh.positions(), mesh.joint_indices(), mesh.weights());
    let n = mesh.normals().unwrap();
    let want = csk::skin_points(p, idx, w, &mats, opts).unwrap();
    let got = forms!(seen, "skin_points", gpu, plain: gpu.skin_points(p, idx, w, &mats, opts),
        into: |o| gpu.skin_points_into(p, idx, w, &mats, opts, &mut o),
        buf: |dst| gpu.skin_points_buf(p, idx, w, &mats, opts, &mut dst));
    assert!(max_rel(floats(&got), floats(&want)) < 1e-5);
    let got = forms!(seen, "skin_normals", gpu, plain: gpu.skin_normals(n, idx, w, &mats, opts),
        into: |o| gpu.skin_normals_into(n, idx, w, &mats, opts, &mut o),
        buf: |dst| gpu.skin_normals_buf(n, idx, w, &mats, opts, &mut dst));
    assert!(
        max_rel(
            floats(&got),
            floats(&csk::skin_normals(n, idx, w, &mats, opts).unwrap())
        ) < 1e-4
    );
    let gskin = gpu.upload_skin(&skel, &skin, &mesh).unwrap();
    let bmats = gpu.buffer_from(&mats).unwrap();
    let got = forms!(seen, "skin_uploaded_points", gpu, plain: gpu.skin_uploaded_points(&gskin, &bmats, opts),
        into: |o| gpu.skin_uploaded_points_into(&gskin, &bmats, opts, &mut o),
        buf: |dst| gpu.skin_uploaded_points_buf(&gskin, &bmats, opts, &mut dst));
    assert!(max_rel(floats(&got), floats(&want)) < 1e-5);

    let gclip = gpu.upload_clip(&clip).unwrap();
    let copts = ClipOptions::default();
    let got = forms!(seen, "evaluate_clip", gpu, plain: gpu.evaluate_clip(&gclip, &gskin, &times, copts),
        into: |o| gpu.evaluate_clip_into(&gclip, &gskin, &times, copts, &mut o),
        buf: |dst| gpu.evaluate_clip_buf(&gclip, &gskin, &times, copts, &mut dst));
    assert!(
        max_rel(
            floats(&got),
            floats(&ccl::evaluate_clip(&clip, &skel, &skin, &mesh, &times, copts).unwrap())
        ) < 1e-5
    );
    let (gp, gn) = gpu
        .evaluate_clip_with_normals(&gclip, &gskin, &times, copts)
        .unwrap();
    assert_eq!(gp, got);
    let (wp, wn) = ccl::evaluate_clip_with_normals(&clip, &skel, &skin, &mesh, &times, copts).unwrap();
    assert!(max_rel(floats(&gp), floats(&wp)) < 1e-5 && max_rel(floats(&gn), floats(&wn)) < 1e-4);
    let (mut ip, mut inn) = (vec![Vec3::ZERO; gp.len()], vec![Vec3::ZERO; gp.len()]);
    gpu.evaluate_clip_with_normals_into(&gclip, &gskin, &times, copts, &mut ip, &mut inn)
        .unwrap();
    assert!(ip == gp && inn == gn);
    let (mut bp, mut bn) = (gpu.buffer(gp.len()).unwrap(), gpu.buffer(gp.len()).unwrap());
    gpu.evaluate_clip_with_normals_buf(&gclip, &gskin, &times, copts, &mut bp, &mut bn)
        .unwrap();
    assert!(bp.read().unwrap() == gp && bn.read().unwrap() == gn);
    seen.entry("evaluate_clip_with_normals").or_default().extend([
        "evaluate_clip_with_normals",
        "evaluate_clip_with_normals_into",
        "evaluate_clip_with_normals_buf",
    ]);
    let got = forms!(seen, "evaluate_clip_joints", gpu, plain: gpu.evaluate_clip_joints(&gclip, &gskin, &times, copts),
        into: |o| gpu.evaluate_clip_joints_into(&gclip, &gskin, &times, copts, &mut o),
        buf: |dst| gpu.evaluate_clip_joints_buf(&gclip, &gskin, &times, copts, &mut dst));
    assert!(max_rel(floats(&got), floats(&mats)) < 1e-5);
    assert_eq!(got.len(), times.len() * k);
    let got = forms!(seen, "evaluate_clip_model", gpu, plain: gpu.evaluate_clip_model(&gclip, &gskin, &times, copts),
        into: |o| gpu.evaluate_clip_model_into(&gclip, &gskin, &times, copts, &mut o),
        buf: |dst| gpu.evaluate_clip_model_buf(&gclip, &gskin, &times, copts, &mut dst));
    assert!(
        max_rel(
            floats(&got),
            floats(&ccl::evaluate_clip_model(&clip, &skel, &times, copts).unwrap())
        ) < 1e-5
    );
}

/// A bad element in the imported head and in the copied tail, named alike by every form.
fn bad_elements(gpu: &Gpu) {
    let mut r = rng(43);
    let p = random_points(2, N, 50.0);
    let bp = gpu.buffer_from(&p).unwrap();
    let qb: Vec<Quat> = (0..N).map(|_| random_quat(&mut r)).collect();
    let bqb = gpu.buffer_from(&qb).unwrap();
    let zero = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    for at in [5usize, N - 2] {
        let mut ms: Vec<Mat4> = (0..N).map(|_| random_affine(&mut r)).collect();
        ms[at].x_axis.w = 0.5;
        let bms = gpu.buffer_from(&ms).unwrap();
        bad!(("ms", Some(at)), "transform_points_each", gpu, plain: gpu.transform_points_each(&ms, &p),
            into: |o| gpu.transform_points_each_into(&ms, &p, &mut o),
            in_place: (d = p.clone()) => gpu.transform_points_each_in_place(&ms, &mut d),
            buf: |dst| gpu.transform_points_each_buf(&bms, &bp, &mut dst));
        let mut qs = qb.clone();
        qs[at] = zero;
        let bqs = gpu.buffer_from(&qs).unwrap();
        bad!(("qs", Some(at)), "rotate_vectors_each", gpu, plain: gpu.rotate_vectors_each(&qs, &p),
            into: |o| gpu.rotate_vectors_each_into(&qs, &p, &mut o),
            in_place: (d = p.clone()) => gpu.rotate_vectors_each_in_place(&qs, &mut d),
            buf: |dst| gpu.rotate_vectors_each_buf(&bqs, &bp, &mut dst));
        bad!(("rot", Some(at)), "transform_points_rigid_each", gpu,
            plain: gpu.transform_points_rigid_each(&qs, &p, &p),
            into: |o| gpu.transform_points_rigid_each_into(&qs, &p, &p, &mut o),
            in_place: (d = p.clone()) => gpu.transform_points_rigid_each_in_place(&qs, &p, &mut d),
            buf: |dst| gpu.transform_points_rigid_each_buf(&bqs, &bp, &bp, &mut dst));
        bad!(("b", Some(at)), "quat_mul_each", gpu, plain: gpu.quat_mul_each(&qb, &qs),
            into: |o| gpu.quat_mul_each_into(&qb, &qs, &mut o),
            in_place: (d = qb.clone()) => gpu.quat_mul_each_in_place(&mut d, &qs),
            buf: |dst| gpu.quat_mul_each_buf(&bqb, &bqs, &mut dst));
        bad!(("q", Some(at)), "quat_normalize_each", gpu, plain: gpu.quat_normalize_each(&qs),
            into: |o| gpu.quat_normalize_each_into(&qs, &mut o),
            in_place: (d = qs.clone()) => gpu.quat_normalize_each_in_place(&mut d),
            buf: |dst| gpu.quat_normalize_each_buf(&bqs, &mut dst));
        bad!(("q", Some(at)), "quat_inverse_each", gpu, plain: gpu.quat_inverse_each(&qs),
            into: |o| gpu.quat_inverse_each_into(&qs, &mut o),
            in_place: (d = qs.clone()) => gpu.quat_inverse_each_in_place(&mut d),
            buf: |dst| gpu.quat_inverse_each_buf(&bqs, &mut dst));
        bad!(("q", Some(at)), "quats_to_mat4", gpu, plain: gpu.quats_to_mat4(&qs),
            into: |o: Vec<Mat4>| gpu.quats_to_mat4_into(&qs, &mut o),
            buf: |dst| gpu.quats_to_mat4_buf(&bqs, &mut dst));
        let mut angles = vec![0.5f32; N];
        angles[at] = f32::NAN;
        let bangles = gpu.buffer_from(&angles).unwrap();
        bad!(("angles", Some(at)), "quats_from_axis_angle", gpu, plain: gpu.quats_from_axis_angle(&p, &angles),
            into: |o| gpu.quats_from_axis_angle_into(&p, &angles, &mut o),
            buf: |dst| gpu.quats_from_axis_angle_buf(&bp, &bangles, &mut dst));
        let mut t = vec![0.5f32; N];
        t[at] = f32::INFINITY;
        let bt = gpu.buffer_from(&t).unwrap();
        bad!(("t", Some(at)), "slerp_each", gpu, plain: gpu.slerp_each(&qb, &qb, &t),
            into: |o| gpu.slerp_each_into(&qb, &qb, &t, &mut o),
            in_place: (d = qb.clone()) => gpu.slerp_each_in_place(&mut d, &qb, &t),
            buf: |dst| gpu.slerp_each_buf(&bqb, &bqb, &bt, &mut dst));
        bad!(("a", Some(at)), "nlerp_each", gpu, plain: gpu.nlerp_each(&qs, &qb, &t),
            into: |o| gpu.nlerp_each_into(&qs, &qb, &t, &mut o),
            in_place: (d = qs.clone()) => gpu.nlerp_each_in_place(&mut d, &qb, &t),
            buf: |dst| gpu.nlerp_each_buf(&bqs, &bqb, &bt, &mut dst));
        let mut v = p.clone();
        v[at] = Vec3::ZERO;
        let bv = gpu.buffer_from(&v).unwrap();
        bad!(("v", Some(at)), "normalize_each", gpu, plain: gpu.normalize_each(&v),
            into: |o| gpu.normalize_each_into(&v, &mut o),
            in_place: (d = v.clone()) => gpu.normalize_each_in_place(&mut d),
            buf: |dst| gpu.normalize_each_buf(&bv, &mut dst));
        bad!(("u", Some(at)), "projection_length_each", gpu, plain: gpu.projection_length_each(&p, &v),
            into: |o: Vec<f32>| gpu.projection_length_each_into(&p, &v, &mut o),
            buf: |dst| gpu.projection_length_each_buf(&bp, &bv, &mut dst));
        let c = Axes::RIGHT_Z_UP.to(&Axes::LEFT_Y_UP);
        bad!(("q", Some(at)), "convert_axes_quats", gpu, plain: gpu.convert_axes_quats(&c, &qs),
            into: |o| gpu.convert_axes_quats_into(&c, &qs, &mut o),
            in_place: (d = qs.clone()) => gpu.convert_axes_quats_in_place(&c, &mut d),
            buf: |dst| gpu.convert_axes_quats_buf(&c, &bqs, &mut dst));
        let (rt, _) = tracks(9, 5, 4);
        let mut track = vec![1u32; N];
        track[at] = 5;
        let time = vec![0.5f32; N];
        let (btrack, btime) = (gpu.buffer_from(&track).unwrap(), gpu.buffer_from(&time).unwrap());
        let opts = SampleOptions::default();
        bad!(("track", Some(at)), "sample_tracks_at", gpu, plain: gpu.sample_tracks_at(&rt, &track, &time, opts),
            into: |o| gpu.sample_tracks_at_into(&rt, &track, &time, opts, &mut o),
            buf: |dst| gpu.sample_tracks_at_buf(&rt, &btrack, &btime, opts, &mut dst));
        let s = chain(JOINTS);
        let mut locals: Vec<Mat4> = (0..N).map(|_| random_affine(&mut r)).collect();
        locals[at].y_axis.w = 0.5;
        let blocals = gpu.buffer_from(&locals).unwrap();
        bad!(("locals", Some(at)), "local_to_model", gpu, plain: gpu.local_to_model(&s, &locals),
            into: |o| gpu.local_to_model_into(&s, &locals, &mut o),
            in_place: (d = locals.clone()) => gpu.local_to_model_in_place(&s, &mut d),
            buf: |dst| gpu.local_to_model_buf(&s, &blocals, &mut dst));
        let mut trs = vec![Trs::IDENTITY; N];
        trs[at].rotation = zero;
        let btrs = gpu.buffer_from(&trs).unwrap();
        bad!(("locals", Some(at)), "local_to_model_trs", gpu, plain: gpu.local_to_model_trs(&s, &trs),
            into: |o| gpu.local_to_model_trs_into(&s, &trs, &mut o),
            buf: |dst| gpu.local_to_model_trs_buf(&s, &btrs, &mut dst));
        // Vertex at % 17 of the 17 x 59 instances has a negative weight.
        let v = at % JOINTS;
        let pos = random_points(3, JOINTS, 1.0);
        let idx = vec![[0u16, 1, 0, 0]; JOINTS];
        let mut w = vec![glam::Vec4::new(0.5, 0.5, 0.0, 0.0); JOINTS];
        w[v].y = -0.25;
        let mats = vec![Mat4::IDENTITY; 2 * POSES];
        let so = SkinOptions {
            instances: POSES,
            ..SkinOptions::default()
        };
        let ji = JointIndices::U16(&idx);
        bad!(("weights", Some(v)), "skin_points", gpu, plain: gpu.skin_points(&pos, ji, &w, &mats, so),
            into: |o| gpu.skin_points_into(&pos, ji, &w, &mats, so, &mut o),
            buf: |dst| gpu.skin_points_buf(&pos, ji, &w, &mats, so, &mut dst));
        bad!(("weights", Some(v)), "skin_normals", gpu, plain: gpu.skin_normals(&pos, ji, &w, &mats, so),
            into: |o| gpu.skin_normals_into(&pos, ji, &w, &mats, so, &mut o),
            buf: |dst| gpu.skin_normals_buf(&pos, ji, &w, &mats, so, &mut dst));
    }
}

#[test]
fn every_operation_in_every_form_on_every_path() {
    if gpu().is_none() {
        return;
    }
    let mut seen = Seen::new();
    let device = gpu().unwrap().device_info().clone();
    let mut accesses = vec![AccessPath::Descriptors];
    if device.buffer_device_address {
        accesses.push(AccessPath::DeviceAddress);
    } else {
        eprintln!(
            "{}: no bufferDeviceAddress; only descriptors are tested",
            device.name
        );
    }
    for (memory, access) in [MemoryStrategy::Auto, MemoryStrategy::Staging]
        .into_iter()
        .flat_map(|m| accesses.iter().map(move |a| (m, *a)))
    {
        for variant in [ShaderVariant::Wide, ShaderVariant::Lane] {
            for zero_copy in [true, false] {
                let gpu = gpu_with(GpuOptions {
                    memory,
                    variant,
                    access,
                    zero_copy,
                    zero_copy_min_bytes: 0,
                    // Small enough that the larger cases run in several chunks.
                    memory_budget: 64 << 10,
                    ..test_options()
                })
                .unwrap();
                let what = format!("{memory:?} {variant:?} {access:?} zero_copy={zero_copy}");
                assert_eq!(gpu.access_path(), access);
                eprintln!("{what}");
                all_operations(&gpu, &mut seen);
                bad_elements(&gpu);
                if zero_copy && gpu.uses_zero_copy() {
                    assert!(gpu.memory_stats().imported > 0, "{what}: nothing was imported");
                }
                assert_no_validation_errors(&gpu);
            }
        }
    }
    // Every registered operation was run, in exactly its registered forms.
    for op in OPERATIONS {
        let ran = seen
            .get(op.name)
            .unwrap_or_else(|| panic!("`{}` has no case here", op.name));
        let registered: BTreeSet<&str> = op.forms.iter().copied().collect();
        assert_eq!(ran, &registered, "forms of `{}`", op.name);
    }
    assert_eq!(seen.len(), OPERATIONS.len(), "cases for unregistered operations");
}

// The bad-input contract.

fn float() -> impl Strategy<Value = f32> {
    prop_oneof![
        12 => -100.0f32..100.0,
        1 => Just(0.0f32),
        1 => Just(-0.0f32),
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(1e30f32),
        1 => Just(-3e29f32),
        1 => Just(1e-40f32),
        1 => Just(f32::MIN_POSITIVE),
    ]
}

fn vec3() -> impl Strategy<Value = Vec3> {
    (float(), float(), float()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn quat() -> impl Strategy<Value = Quat> {
    prop_oneof![
        10 => (float(), float(), float(), float()).prop_map(|(x, y, z, w)| Quat::from_xyzw(x, y, z, w)),
        1 => Just(Quat::from_xyzw(0.0, 0.0, 0.0, 0.0)),
        1 => Just(Quat::from_xyzw(1e-30, 0.0, 0.0, -1e-30)),
        4 => (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, 0.1f32..1.0).prop_map(|(x, y, z, w)| Quat::from_xyzw(x, y, z, w)),
    ]
}

/// Mostly affine matrices, some with a bad bottom row or a non-finite entry.
fn mat() -> impl Strategy<Value = Mat4> {
    (prop::array::uniform16(-10.0f32..10.0), 0u8..12, float()).prop_map(|(a, kind, f)| {
        let mut m = Mat4::from_cols_array(&a);
        m.x_axis.w = 0.0;
        m.y_axis.w = 0.0;
        m.z_axis.w = 0.0;
        m.w_axis.w = 1.0;
        match kind {
            0 => m.y_axis.w = 1e-3,
            1 => m.z_axis.x = f,
            _ => {}
        }
        m
    })
}

/// Lengths for `k` arguments: usually equal, sometimes one differs.
fn lengths(k: usize) -> impl Strategy<Value = Vec<usize>> {
    (0usize..300, 0usize..k, 0u8..10, 0usize..300).prop_map(move |(n, which, odd, other)| {
        let mut v = vec![n; k];
        if odd == 0 {
            v[which] = other;
        }
        v
    })
}

/// `(argument, index)` of an `InvalidInput`; any other error fails the case.
fn named_case(e: &Error) -> Result<(String, Option<usize>), TestCaseError> {
    match e {
        Error::InvalidInput { argument, index, .. } => Ok((argument.clone(), *index)),
        other => Err(TestCaseError::fail(format!("expected InvalidInput, got {other}"))),
    }
}

/// Largest difference where the reference is finite, relative to its size (1 below 1).
fn worst(got: &[f32], want: &[f32]) -> f32 {
    got.iter()
        .zip(want)
        .filter(|(_, w)| w.is_finite())
        .map(|(g, w)| {
            let d = (g - w).abs();
            if d.is_nan() {
                f32::INFINITY
            } else {
                d / w.abs().max(1.0)
            }
        })
        .fold(0.0, f32::max)
}

/// Quaternion results compare up to sign.
fn worst_quat(got: &[Quat], want: &[Quat]) -> f32 {
    got.iter()
        .zip(want)
        .map(|(g, w)| {
            let (g, w) = (Vec4::from(*g), Vec4::from(*w));
            worst(g.as_ref(), w.as_ref()).min(worst(g.as_ref(), (-w).as_ref()))
        })
        .fold(0.0, f32::max)
}

/// One case of the contract: the device call (plain and `_into`) against the reference.
fn check<T, F, I, R>(
    name: &str,
    plain: F,
    into: I,
    reference: R,
    cmp: fn(&[T], &[T]) -> f32,
    tol: f32,
) -> Result<(), TestCaseError>
where
    T: bytemuck::Pod + Default + std::fmt::Debug,
    F: FnOnce() -> vkxform::Result<Vec<T>>,
    I: FnOnce(&mut [T]) -> vkxform::Result<()>,
    R: FnOnce() -> vkxform::Result<Vec<T>>,
{
    let got =
        catch_unwind(AssertUnwindSafe(plain)).map_err(|_| TestCaseError::fail(format!("{name} panicked")))?;
    let want = reference();
    match (&got, &want) {
        (Ok(g), Ok(w)) => {
            prop_assert_eq!(g.len(), w.len(), "{}", name);
            let e = cmp(g, w);
            prop_assert!(e <= tol, "{}: off by {} (allowed {})", name, e, tol);
            let mut out = vec![T::default(); w.len()];
            catch_unwind(AssertUnwindSafe(|| into(&mut out)))
                .map_err(|_| TestCaseError::fail(format!("{name}_into panicked")))?
                .map_err(|e| TestCaseError::fail(format!("{name}_into failed: {e}")))?;
            // Bit for bit: NaN results compare unequal to themselves.
            let same = bytemuck::cast_slice::<T, u8>(&out) == bytemuck::cast_slice::<T, u8>(g);
            prop_assert!(same, "{}_into differs", name);
        }
        (Err(g), Err(w)) => {
            prop_assert_eq!(
                named_case(g)?,
                named_case(w)?,
                "{}: {} / reference: {}",
                name,
                g,
                w
            );
            let n = want.as_ref().map_or(7, Vec::len);
            let mut out = vec![T::default(); n];
            let r = catch_unwind(AssertUnwindSafe(|| into(&mut out)))
                .map_err(|_| TestCaseError::fail(format!("{name}_into panicked")))?;
            prop_assert!(r.is_err(), "{}_into succeeded where the call failed", name);
            let before = vec![T::default(); n];
            let untouched = bytemuck::cast_slice::<T, u8>(&out) == bytemuck::cast_slice::<T, u8>(&before);
            prop_assert!(untouched, "{}_into changed `out`", name);
        }
        (g, w) => {
            return Err(TestCaseError::fail(format!(
                "{name}: device {g:?} but reference {w:?}"
            )))
        }
    }
    Ok(())
}

fn vec3_cmp(a: &[Vec3], b: &[Vec3]) -> f32 {
    worst(floats(a), floats(b))
}

fn mat_cmp(a: &[Mat4], b: &[Mat4]) -> f32 {
    worst(floats(a), floats(b))
}

fn run(
    gpu: &Gpu,
    name: &'static str,
    cases: u32,
    mut case: impl FnMut(&Gpu, &mut TestRunner) -> Result<(), String>,
) {
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    // The same cases on every run, so that a failure in CI reproduces.
    let rng = TestRng::deterministic_rng(config.rng_algorithm);
    let mut runner = TestRunner::new_with_rng(config, rng);
    if let Err(e) = case(gpu, &mut runner) {
        panic!("{name}: {e}");
    }
}

#[test]
fn every_operation_keeps_the_bad_input_contract() {
    let Some(gpu) = gpu() else { return };
    let cases = 64;
    let mut covered: Vec<&str> = Vec::new();
    let opts = SampleOptions::default();
    let key_times: Vec<Vec<f32>> = (0..6)
        .map(|i| (0..5).map(|k| k as f32 * 0.5 + i as f32 * 0.1).collect())
        .collect();
    let key_quats: Vec<Vec<Quat>> = (0..6)
        .map(|i| {
            (0..5)
                .map(|k| Quat::from_rotation_y(0.3 * (i + k) as f32))
                .collect()
        })
        .collect();
    let tracks =
        RotationTracks::new(key_times.iter().zip(&key_quats).map(|(t, k)| (&t[..], &k[..]))).unwrap();
    let (ones, twos) = ([Vec3::ONE; 5], [Vec3::splat(2.0); 5]);
    let transforms = vkxform::TransformTracks::new(
        tracks.clone(),
        vkxform::Vec3Tracks::new(key_times.iter().map(|t| (&t[..], &ones[..]))).unwrap(),
        vkxform::Vec3Tracks::new(key_times.iter().map(|t| (&t[..], &twos[..]))).unwrap(),
    )
    .unwrap();
    let uploaded = gpu.upload_tracks(&tracks).unwrap();
    let uploaded_poses = gpu.upload_transform_tracks(&transforms).unwrap();

    macro_rules! affine {
        ($op:ident, $into:ident, $cpu:path) => {{
            covered.push(stringify!($op));
            run(gpu, stringify!($op), cases, |gpu, r| {
                r.run(&(mat(), lengths(1)), |(m, n)| {
                    let p: Vec<Vec3> = (0..n[0])
                        .map(|i| Vec3::new(i as f32, -1.5, 1e-3 * i as f32))
                        .collect();
                    check(
                        stringify!($op),
                        || gpu.$op(&m, &p),
                        |o| gpu.$into(&m, &p, o),
                        || $cpu(&m, &p),
                        vec3_cmp,
                        1e-5,
                    )
                })
                .map_err(|e| e.to_string())
            });
        }};
    }
    affine!(transform_points, transform_points_into, cpu::transform_points);
    affine!(transform_vectors, transform_vectors_into, cpu::transform_vectors);
    affine!(transform_normals, transform_normals_into, cpu::transform_normals);

    macro_rules! affine_a {
        ($op:ident, $into:ident, $cpu:path) => {{
            covered.push(stringify!($op));
            run(gpu, stringify!($op), cases, |gpu, r| {
                r.run(
                    &(mat(), prop::collection::vec((vec3(), float()), 0..200)),
                    |(m, p)| {
                        let p: Vec<Vec3A> = p
                            .iter()
                            .map(|(v, w)| bytemuck::cast([v.x, v.y, v.z, *w]))
                            .collect();
                        check(
                            stringify!($op),
                            || gpu.$op(&m, &p),
                            |o| gpu.$into(&m, &p, o),
                            || $cpu(&m, &p),
                            |g: &[Vec3A], w: &[Vec3A]| worst(floats(g), floats(w)),
                            1e-5,
                        )
                    },
                )
                .map_err(|e| e.to_string())
            });
        }};
    }
    affine_a!(
        transform_points_a,
        transform_points_a_into,
        cl::transform_points_a
    );
    affine_a!(
        transform_vectors_a,
        transform_vectors_a_into,
        cl::transform_vectors_a
    );
    affine_a!(
        transform_normals_a,
        transform_normals_a_into,
        cl::transform_normals_a
    );
    covered.push("rotate_vectors_a");
    run(gpu, "rotate_vectors_a", cases, |gpu, r| {
        r.run(&(quat(), prop::collection::vec(vec3(), 0..200)), |(q, v)| {
            let v: Vec<Vec3A> = v.iter().map(|v| Vec3A::from(*v)).collect();
            check(
                "rotate_vectors_a",
                || gpu.rotate_vectors_a(q, &v),
                |o| gpu.rotate_vectors_a_into(q, &v, o),
                || cl::rotate_vectors_a(q, &v),
                |g: &[Vec3A], w: &[Vec3A]| worst(floats(g), floats(w)),
                1e-5,
            )
        })
        .map_err(|e| e.to_string())
    });
    macro_rules! soa {
        ($op:ident, $into:ident, $cpu:path, |$m:ident, $q:ident| $u:expr) => {{
            covered.push(stringify!($op));
            run(gpu, stringify!($op), cases, |gpu, r| {
                let columns = lengths(3).prop_flat_map(|n| {
                    (
                        prop::collection::vec(float(), n[0]),
                        prop::collection::vec(float(), n[1]),
                        prop::collection::vec(float(), n[2]),
                    )
                });
                r.run(&(columns, mat(), quat()), |((xs, ys, zs), $m, $q)| {
                    let u = $u;
                    check(
                        stringify!($op),
                        || gpu.$op(u, &xs, &ys, &zs).map(|c| c.concat()),
                        |o: &mut [f32]| {
                            let third = o.len() / 3;
                            let (a, rest) = o.split_at_mut(third);
                            let (b, c) = rest.split_at_mut(third);
                            gpu.$into(u, &xs, &ys, &zs, a, b, c)
                        },
                        || $cpu(u, &xs, &ys, &zs).map(|c| c.concat()),
                        worst,
                        1e-5,
                    )
                })
                .map_err(|e| e.to_string())
            });
        }};
    }
    soa!(
        transform_points_soa,
        transform_points_soa_into,
        cl::transform_points_soa,
        |m, _q| &m
    );
    soa!(
        transform_vectors_soa,
        transform_vectors_soa_into,
        cl::transform_vectors_soa,
        |m, _q| &m
    );
    soa!(
        transform_normals_soa,
        transform_normals_soa_into,
        cl::transform_normals_soa,
        |m, _q| &m
    );
    soa!(
        rotate_vectors_soa,
        rotate_vectors_soa_into,
        cl::rotate_vectors_soa,
        |_m, q| q
    );
    covered.push("transform_points_each");
    run(gpu, "transform_points_each", cases, |gpu, r| {
        r.run(
            &lengths(2).prop_flat_map(|n| {
                (
                    prop::collection::vec(mat(), n[0]),
                    prop::collection::vec(vec3(), n[1]),
                )
            }),
            |(ms, p)| {
                check(
                    "transform_points_each",
                    || gpu.transform_points_each(&ms, &p),
                    |o| gpu.transform_points_each_into(&ms, &p, o),
                    || cpu::transform_points_each(&ms, &p),
                    vec3_cmp,
                    1e-5,
                )
            },
        )
        .map_err(|e| e.to_string())
    });

    covered.push("rotate_vectors");
    run(gpu, "rotate_vectors", cases, |gpu, r| {
        r.run(&(quat(), prop::collection::vec(vec3(), 0..200)), |(q, v)| {
            check(
                "rotate_vectors",
                || gpu.rotate_vectors(q, &v),
                |o| gpu.rotate_vectors_into(q, &v, o),
                || cq::rotate_vectors(q, &v),
                vec3_cmp,
                1e-5,
            )
        })
        .map_err(|e| e.to_string())
    });
    covered.push("rotate_vectors_each");
    run(gpu, "rotate_vectors_each", cases, |gpu, r| {
        r.run(
            &lengths(2).prop_flat_map(|n| {
                (
                    prop::collection::vec(quat(), n[0]),
                    prop::collection::vec(vec3(), n[1]),
                )
            }),
            |(qs, v)| {
                check(
                    "rotate_vectors_each",
                    || gpu.rotate_vectors_each(&qs, &v),
                    |o| gpu.rotate_vectors_each_into(&qs, &v, o),
                    || cq::rotate_vectors_each(&qs, &v),
                    vec3_cmp,
                    1e-5,
                )
            },
        )
        .map_err(|e| e.to_string())
    });
    covered.push("transform_points_rigid_each");
    run(gpu, "transform_points_rigid_each", cases, |gpu, r| {
        let s = lengths(3).prop_flat_map(|n| {
            (
                prop::collection::vec(quat(), n[0]),
                prop::collection::vec(vec3(), n[1]),
                prop::collection::vec(vec3(), n[2]),
            )
        });
        r.run(&s, |(q, t, p)| {
            check(
                "transform_points_rigid_each",
                || gpu.transform_points_rigid_each(&q, &t, &p),
                |o| gpu.transform_points_rigid_each_into(&q, &t, &p, o),
                || cq::transform_points_rigid_each(&q, &t, &p),
                vec3_cmp,
                1e-5,
            )
        })
        .map_err(|e| e.to_string())
    });
    covered.push("quat_mul_each");
    run(gpu, "quat_mul_each", cases, |gpu, r| {
        r.run(
            &lengths(2).prop_flat_map(|n| {
                (
                    prop::collection::vec(quat(), n[0]),
                    prop::collection::vec(quat(), n[1]),
                )
            }),
            |(a, b)| {
                check(
                    "quat_mul_each",
                    || gpu.quat_mul_each(&a, &b),
                    |o| gpu.quat_mul_each_into(&a, &b, o),
                    || cq::quat_mul_each(&a, &b),
                    |g, w| worst(floats(g), floats(w)),
                    1e-5,
                )
            },
        )
        .map_err(|e| e.to_string())
    });
    macro_rules! unary {
        ($op:ident, $into:ident, $cpu:path) => {{
            covered.push(stringify!($op));
            run(gpu, stringify!($op), cases, |gpu, r| {
                r.run(&prop::collection::vec(quat(), 0..200), |q| {
                    check(
                        stringify!($op),
                        || gpu.$op(&q),
                        |o| gpu.$into(&q, o),
                        || $cpu(&q),
                        worst_quat,
                        1e-5,
                    )
                })
                .map_err(|e| e.to_string())
            });
        }};
    }
    unary!(
        quat_normalize_each,
        quat_normalize_each_into,
        cq::quat_normalize_each
    );
    unary!(quat_inverse_each, quat_inverse_each_into, cq::quat_inverse_each);
    covered.push("quats_to_mat4");
    run(gpu, "quats_to_mat4", cases, |gpu, r| {
        r.run(&prop::collection::vec(quat(), 0..200), |q| {
            check(
                "quats_to_mat4",
                || gpu.quats_to_mat4(&q),
                |o| gpu.quats_to_mat4_into(&q, o),
                || cq::quats_to_mat4(&q),
                mat_cmp,
                1e-5,
            )
        })
        .map_err(|e| e.to_string())
    });
    covered.push("quats_to_mat3");
    run(gpu, "quats_to_mat3", cases, |gpu, r| {
        r.run(&prop::collection::vec(quat(), 0..200), |q| {
            check(
                "quats_to_mat3",
                || gpu.quats_to_mat3(&q),
                |o| gpu.quats_to_mat3_into(&q, o),
                || cq::quats_to_mat3(&q),
                |g, w| worst(floats(g), floats(w)),
                1e-5,
            )
        })
        .map_err(|e| e.to_string())
    });
    covered.push("quats_from_axis_angle");
    run(gpu, "quats_from_axis_angle", cases, |gpu, r| {
        r.run(
            &lengths(2).prop_flat_map(|n| {
                (
                    prop::collection::vec(vec3(), n[0]),
                    prop::collection::vec(-50.0f32..50.0, n[1]),
                    prop::collection::vec(float(), 0..3),
                )
            }),
            |(axes, mut angles, extra)| {
                // A few special angles among the ordinary ones.
                for (k, a) in extra.into_iter().enumerate() {
                    if let Some(slot) = angles.get_mut(k * 7) {
                        *slot = a;
                    }
                }
                check(
                    "quats_from_axis_angle",
                    || gpu.quats_from_axis_angle(&axes, &angles),
                    |o| gpu.quats_from_axis_angle_into(&axes, &angles, o),
                    || cq::quats_from_axis_angle(&axes, &angles),
                    worst_quat,
                    1e-5,
                )
            },
        )
        .map_err(|e| e.to_string())
    });
    macro_rules! lerp {
        ($op:ident, $into:ident, $cpu:path) => {{
            covered.push(stringify!($op));
            run(gpu, stringify!($op), cases, |gpu, r| {
                let s = lengths(3).prop_flat_map(|n| {
                    (prop::collection::vec(quat(), n[0]), prop::collection::vec(quat(), n[1]), prop::collection::vec(prop_oneof![8 => -1.0f32..2.0, 1 => float()], n[2]))
                });
                r.run(&s, |(a, b, t)| {
                    // Huge t is measured elsewhere; the contract here is about which inputs fail.
                    let t: Vec<f32> = t.into_iter().map(|t| if t.is_finite() { t.clamp(-4.0, 4.0) } else { t }).collect();
                    check(stringify!($op), || gpu.$op(&a, &b, &t), |o| gpu.$into(&a, &b, &t, o), || $cpu(&a, &b, &t), worst_quat, 2e-5)
                })
                .map_err(|e| e.to_string())
            });
        }};
    }
    lerp!(slerp_each, slerp_each_into, csl::slerp_each);
    lerp!(nlerp_each, nlerp_each_into, csl::nlerp_each);

    let times = || prop::collection::vec(prop_oneof![12 => -1.0f32..3.0, 1 => float()], 0..40);
    covered.push("sample_tracks");
    run(gpu, "sample_tracks", cases, |gpu, r| {
        r.run(&times(), |t| {
            check(
                "sample_tracks",
                || gpu.sample_tracks(&tracks, &t, opts),
                |o| gpu.sample_tracks_into(&tracks, &t, opts, o),
                || cs::sample_tracks(&tracks, &t, opts),
                worst_quat,
                2e-5,
            )
        })
        .map_err(|e| e.to_string())
    });
    covered.push("sample_uploaded_tracks");
    run(gpu, "sample_uploaded_tracks", cases, |gpu, r| {
        r.run(&times(), |t| {
            check(
                "sample_uploaded_tracks",
                || gpu.sample_uploaded_tracks(&uploaded, &t, opts),
                |o| gpu.sample_uploaded_tracks_into(&uploaded, &t, opts, o),
                || cs::sample_tracks(&tracks, &t, opts),
                worst_quat,
                2e-5,
            )
        })
        .map_err(|e| e.to_string())
    });
    covered.push("sample_poses");
    run(gpu, "sample_poses", cases, |gpu, r| {
        r.run(&times(), |t| {
            check(
                "sample_poses",
                || gpu.sample_poses(&transforms, &t, opts),
                |o| gpu.sample_poses_into(&transforms, &t, opts, o),
                || cs::sample_poses(&transforms, &t, opts),
                mat_cmp,
                1e-5,
            )
        })
        .map_err(|e| e.to_string())
    });
    covered.push("sample_uploaded_poses");
    run(gpu, "sample_uploaded_poses", cases, |gpu, r| {
        r.run(&times(), |t| {
            check(
                "sample_uploaded_poses",
                || gpu.sample_uploaded_poses(&uploaded_poses, &t, opts),
                |o| gpu.sample_uploaded_poses_into(&uploaded_poses, &t, opts, o),
                || cs::sample_poses(&transforms, &t, opts),
                mat_cmp,
                1e-5,
            )
        })
        .map_err(|e| e.to_string())
    });
    covered.push("sample_tracks_at");
    run(gpu, "sample_tracks_at", cases, |gpu, r| {
        let s = lengths(2).prop_flat_map(|n| {
            (
                prop::collection::vec(
                    prop_oneof![12 => 0u32..6, 1 => 6u32..1000, 1 => Just(u32::MAX)],
                    n[0],
                ),
                prop::collection::vec(prop_oneof![12 => -1.0f32..3.0, 1 => float()], n[1]),
            )
        });
        r.run(&s, |(track, time)| {
            check(
                "sample_tracks_at",
                || gpu.sample_tracks_at(&tracks, &track, &time, opts),
                |o| gpu.sample_tracks_at_into(&tracks, &track, &time, opts, o),
                || cs::sample_tracks_at(&tracks, &track, &time, opts),
                worst_quat,
                2e-5,
            )
        })
        .map_err(|e| e.to_string())
    });

    contract_coords::coordinate_properties(gpu, cases, &mut covered);
    contract_coords::vector_properties(gpu, cases, &mut covered);
    contract_coords::axes_properties(gpu, cases, &mut covered);
    contract_coords::f64_properties(gpu, cases, &mut covered);
    characters_keep_the_contract(gpu, cases, &mut covered);

    for op in OPERATIONS {
        assert!(covered.contains(&op.name), "`{}` has no property here", op.name);
    }
    assert_no_validation_errors(gpu);
}

/// Skeletons, skinning and clip evaluation under the same contract.
fn characters_keep_the_contract(gpu: &Gpu, cases: u32, covered: &mut Vec<&'static str>) {
    use vkxform::cpu::{clip as cc, hierarchy as ch, skin as csk};
    use vkxform::{ClipOptions, Extrapolation, JointIndices, Skeleton, SkinOptions, Trs};
    let skeleton = Skeleton::new(&[Some(2), None, Some(1), Some(2)]).unwrap();

    covered.push("local_to_model");
    run(gpu, "local_to_model", cases, |gpu, r| {
        r.run(&prop::collection::vec(mat(), 0usize..40), |locals| {
            check(
                "local_to_model",
                || gpu.local_to_model(&skeleton, &locals),
                |o| gpu.local_to_model_into(&skeleton, &locals, o),
                || ch::local_to_model(&skeleton, &locals),
                mat_cmp,
                1e-4,
            )
        })
        .map_err(|e| e.to_string())
    });

    covered.push("local_to_model_trs");
    run(gpu, "local_to_model_trs", cases, |gpu, r| {
        let trs = (vec3(), quat(), vec3()).prop_map(|(t, q, s)| Trs::new(t, q, s));
        r.run(&prop::collection::vec(trs, 0usize..40), |locals| {
            check(
                "local_to_model_trs",
                || gpu.local_to_model_trs(&skeleton, &locals),
                |o| gpu.local_to_model_trs_into(&skeleton, &locals, o),
                || ch::local_to_model_trs(&skeleton, &locals),
                mat_cmp,
                1e-4,
            )
        })
        .map_err(|e| e.to_string())
    });

    // Influences: mostly valid, sometimes an index past the joints or a bad weight.
    let influence = (
        prop::array::uniform4(prop_oneof![12 => 0u16..5, 1 => 5u16..300]),
        prop::array::uniform4(prop_oneof![12 => 0.0f32..1.0, 1 => float()]),
    );
    let skin_case = (
        1usize..3,
        0usize..3,
        prop::collection::vec((vec3(), influence), 0usize..30),
        prop::collection::vec(mat(), 0usize..12),
    );
    for normals in [false, true] {
        let name = if normals { "skin_normals" } else { "skin_points" };
        covered.push(name);
        run(gpu, name, cases, |gpu, r| {
            r.run(&skin_case, |(instances, method, verts, mats)| {
                let p: Vec<Vec3> = verts.iter().map(|v| v.0).collect();
                let idx: Vec<[u16; 4]> = verts.iter().map(|v| v.1 .0).collect();
                let w: Vec<Vec4> = verts.iter().map(|v| Vec4::from(v.1 .1)).collect();
                let opts = SkinOptions {
                    instances,
                    method: if method == 2 {
                        vkxform::SkinMethod::DualQuaternion
                    } else {
                        vkxform::SkinMethod::Linear
                    },
                };
                let ji = JointIndices::U16(&idx);
                if normals {
                    // Normals of arbitrary (ill-conditioned) matrices: the contract is the errors.
                    check(
                        name,
                        || gpu.skin_normals(&p, ji, &w, &mats, opts),
                        |o| gpu.skin_normals_into(&p, ji, &w, &mats, opts, o),
                        || csk::skin_normals(&p, ji, &w, &mats, opts),
                        vec3_cmp,
                        3.0,
                    )
                } else {
                    check(
                        name,
                        || gpu.skin_points(&p, ji, &w, &mats, opts),
                        |o| gpu.skin_points_into(&p, ji, &w, &mats, opts, o),
                        || csk::skin_points(&p, ji, &w, &mats, opts),
                        vec3_cmp,
                        1e-4,
                    )
                }
            })
            .map_err(|e| e.to_string())
        });
    }

    let shape = characters::Shape {
        nodes: 8,
        vertices: 12,
        scale: true,
        interpolations: characters::ALL,
    };
    let c = characters::character(60, shape);
    let (skel, skin, clip, mesh) = (c.skeleton(), c.skin(), c.clip(), c.mesh(false));
    let gskin = gpu.upload_skin(&skel, &skin, &mesh).unwrap();
    let gclip = gpu.upload_clip(&clip).unwrap();
    covered.push("skin_uploaded_points");
    run(gpu, "skin_uploaded_points", cases, |gpu, r| {
        r.run(
            &(1usize..4, prop::collection::vec(mat(), 0usize..40)),
            |(instances, mats)| {
                let opts = SkinOptions {
                    instances,
                    ..SkinOptions::default()
                };
                let buf = gpu.buffer_from(&mats).unwrap();
                // The host checks of the matrices, then the joint count (the mesh was checked when
                // uploaded).
                let reference = || {
                    if mats.len() % instances != 0 {
                        return Err(Error::invalid("joint_matrices", None, "not whole instances"));
                    }
                    for (i, m) in mats.iter().enumerate() {
                        vkxform::affine::check_affine(m, "joint_matrices", Some(i))?;
                    }
                    if mats.len() / instances != skin.len() {
                        return Err(Error::invalid(
                            "joint_matrices",
                            None,
                            "per-instance count differs from the skin",
                        ));
                    }
                    csk::skin_points(
                        mesh.positions(),
                        mesh.joint_indices(),
                        mesh.weights(),
                        &mats,
                        opts,
                    )
                };
                check(
                    "skin_uploaded_points",
                    || gpu.skin_uploaded_points(&gskin, &buf, opts),
                    |o| gpu.skin_uploaded_points_into(&gskin, &buf, opts, o),
                    reference,
                    vec3_cmp,
                    1e-4,
                )
            },
        )
        .map_err(|e| e.to_string())
    });

    let times = prop::collection::vec(prop_oneof![12 => -1.0f32..4.0, 1 => float()], 0usize..20);
    let ext = prop_oneof![Just(Extrapolation::Clamp), Just(Extrapolation::Loop)];
    macro_rules! clip_case {
        ($name:literal, $op:ident, $into:ident, $cpu:expr, $cmp:expr) => {{
            covered.push($name);
            run(gpu, $name, cases, |gpu, r| {
                r.run(&(times.clone(), ext.clone()), |(t, extrapolation)| {
                    let opts = ClipOptions {
                        extrapolation,
                        ..ClipOptions::default()
                    };
                    check(
                        $name,
                        || gpu.$op(&gclip, &gskin, &t, opts),
                        |o| gpu.$into(&gclip, &gskin, &t, opts, o),
                        || $cpu(&t, opts),
                        $cmp,
                        1e-4,
                    )
                })
                .map_err(|e| e.to_string())
            });
        }};
    }
    clip_case!(
        "evaluate_clip",
        evaluate_clip,
        evaluate_clip_into,
        |t: &[f32], o| cc::evaluate_clip(&clip, &skel, &skin, &mesh, t, o),
        vec3_cmp
    );
    clip_case!(
        "evaluate_clip_joints",
        evaluate_clip_joints,
        evaluate_clip_joints_into,
        |t: &[f32], o| cc::evaluate_clip_joints(&clip, &skel, &skin, t, o),
        mat_cmp
    );
    clip_case!(
        "evaluate_clip_model",
        evaluate_clip_model,
        evaluate_clip_model_into,
        |t: &[f32], o| cc::evaluate_clip_model(&clip, &skel, t, o),
        mat_cmp
    );
    // Positions and normals together: the positions half under the contract, the normals
    // checked to come with them.
    covered.push("evaluate_clip_with_normals");
    run(gpu, "evaluate_clip_with_normals", cases, |gpu, r| {
        r.run(&times, |t| {
            let opts = ClipOptions::default();
            let got = gpu.evaluate_clip_with_normals(&gclip, &gskin, &t, opts);
            let want = cc::evaluate_clip_with_normals(&clip, &skel, &skin, &mesh, &t, opts);
            match (got, want) {
                (Ok((gp, gn)), Ok((wp, wn))) => {
                    prop_assert!(vec3_cmp(&gp, &wp) <= 1e-4 && vec3_cmp(&gn, &wn) <= 1e-3);
                }
                (Err(g), Err(w)) => prop_assert_eq!(named_case(&g)?, named_case(&w)?),
                (g, w) => {
                    return Err(TestCaseError::fail(format!(
                        "device {:?} but reference {:?}",
                        g.is_ok(),
                        w.is_ok()
                    )))
                }
            }
            Ok(())
        })
        .map_err(|e| e.to_string())
    });
}
