//! The f64 path: UTM-sized coordinates (x ~ 6.4e5, y ~ 5e6 and ~ 1e7) on a 1 mm grid keep
//! their millimetres through the f32 device, every point within the documented bound; the
//! per-point and rotation forms; local origins; bad input named before anything is written.
mod common;

use common::*;
use glam::{DMat4, DQuat, DVec3, Vec3};
use rand::Rng;
use vkxform::cpu::local_origin::{bound, rotate, rotation_bound, transform_point};
use vkxform::local_origin::BLOCK_POINTS;
use vkxform::{Error, GpuOptions, LocalOrigin, LocalOriginTransform, MemoryStrategy, ShaderVariant};

/// A LiDAR-like tile: `n` points on a 1 mm grid within +-100 m (x, y) and +-15 m (z) of
/// `centre`.
fn tile(seed: u64, n: usize, centre: DVec3) -> Vec<DVec3> {
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            let mm = |r: &mut rand_pcg::Pcg64, half: i64| r.gen_range(-half..=half) as f64 * 1e-3;
            centre.round() + DVec3::new(mm(&mut r, 100_000), mm(&mut r, 100_000), mm(&mut r, 15_000))
        })
        .collect()
}

/// A rigid correction about the tile's centre and a shift of the whole survey: the kind of
/// transform a registration step produces.
fn survey_transform(centre: DVec3) -> DMat4 {
    DMat4::from_translation(DVec3::new(12.345, -6.789, 0.25))
        * DMat4::from_translation(centre)
        * DMat4::from_quat(DQuat::from_axis_angle(
            DVec3::new(0.1, -0.2, 1.0).normalize(),
            0.3,
        ))
        * DMat4::from_translation(-centre)
}

/// The origin the library picks for the block of `points` (a robust centre; points beyond
/// its reach are exact, which the bound of their offset allows too).
fn block_origin(points: &[DVec3]) -> DVec3 {
    vkxform::local_origin::block_origin(points).0
}

/// Checks every result against the exact transform and the bound of its block; returns the
/// largest error in metres.
#[track_caller]
fn check(what: &str, m: &DMat4, p: &[DVec3], got: &[DVec3]) -> f64 {
    let mut worst = 0.0f64;
    for (b, (pb, gb)) in p.chunks(BLOCK_POINTS).zip(got.chunks(BLOCK_POINTS)).enumerate() {
        let o = block_origin(pb);
        for (k, (p, g)) in pb.iter().zip(gb).enumerate() {
            let want = transform_point(m, *p);
            let err = (*g - want).abs();
            let allowed = bound(m, *p - o, o);
            assert!(
                err.cmple(allowed).all(),
                "{what}: point {} = {p}: got {g}, want {want}, error {err} above {allowed}",
                b * BLOCK_POINTS + k
            );
            worst = worst.max(err.max_element());
        }
    }
    worst
}

#[test]
fn utm_coordinates_keep_their_millimetres() {
    let Some(gpu) = gpu() else { return };
    for (name, centre) in [
        ("x ~ 6.4e5, y ~ 5.2e6", DVec3::new(637_123.0, 5_213_456.0, 112.0)),
        ("x ~ 6e5, y ~ 1e7", DVec3::new(600_321.0, 9_987_654.0, 1_520.0)),
        ("x, y ~ 1e7", DVec3::new(10_012_345.0, 9_876_543.0, 35.0)),
    ] {
        let p = tile(1, 3 * BLOCK_POINTS + 123, centre);
        let m = survey_transform(centre);
        let got = gpu.transform_points_f64(&m, &p).unwrap();
        let worst = check(name, &m, &p, &got);
        eprintln!("{name}: largest error {:.4} mm", worst * 1e3);
        assert!(worst < 5e-5, "{name}: {worst:e} m is not below 0.05 mm");
        // The same points through f32 as they are: centimetres.
        let p32: Vec<Vec3> = p.iter().map(|p| p.as_vec3()).collect();
        let naive = gpu.transform_points(&m.as_mat4(), &p32).unwrap();
        let naive_worst = p
            .iter()
            .zip(&naive)
            .map(|(p, g)| (g.as_dvec3() - transform_point(&m, *p)).abs().max_element())
            .fold(0.0, f64::max);
        eprintln!("{name}: through f32 as they are: {:.1} mm", naive_worst * 1e3);
        assert!(
            naive_worst > 5e-3,
            "{name}: f32 alone was expected to lose millimetres"
        );
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn stray_points_cost_the_others_nothing() {
    let Some(gpu) = gpu() else { return };
    // A UTM tile with a few points at the origin and one far away, as real files have them
    // (a reset GPS fix): the rest keep the bound of the tile's own extent, the strays are
    // exact to f64.
    let centre = DVec3::new(637_123.0, 5_213_456.0, 112.0);
    let mut p = tile(3, 2 * BLOCK_POINTS + 77, centre);
    for k in [5, 1_000, BLOCK_POINTS + 3] {
        p[k] = DVec3::ZERO;
    }
    p[40_000] = DVec3::new(-4.0e7, 1.0e8, -3.0e3);
    let m = survey_transform(centre);
    let got = gpu.transform_points_f64(&m, &p).unwrap();
    let tile_origin = centre.round();
    for (k, (q, g)) in p.iter().zip(&got).enumerate() {
        let want = transform_point(&m, *q);
        let err = (*g - want).abs();
        let stray = [5, 1_000, BLOCK_POINTS + 3, 40_000].contains(&k);
        let allowed = if stray {
            want.abs() * 1e-15 + DVec3::splat(1e-9)
        } else {
            // The tile spans +-100 m by +-100 m by +-15 m around its centre; the origin is
            // near that centre.
            bound(&m, DVec3::new(150.0, 150.0, 25.0), tile_origin)
        };
        assert!(err.cmple(allowed).all(), "point {k} = {q}: got {g}, want {want}");
    }
    let (o, reach) = vkxform::local_origin::block_origin(&p[..BLOCK_POINTS]);
    assert!((o - tile_origin).abs().max_element() < 60.0, "{o}");
    assert!(reach.max_element() < 500.0, "{reach}");
    assert_no_validation_errors(gpu);
}

#[test]
fn every_path_forms_and_origins() {
    if gpu().is_none() {
        return;
    }
    let centre = DVec3::new(637_000.0, 5_200_000.0, 100.0);
    let p = tile(2, BLOCK_POINTS + 7, centre);
    let m = survey_transform(centre);
    for (memory, variant) in [
        (MemoryStrategy::Staging, ShaderVariant::Lane),
        (MemoryStrategy::Auto, ShaderVariant::Wide),
    ] {
        let gpu = gpu_with(GpuOptions {
            memory,
            variant,
            memory_budget: 512 << 10,
            ..test_options()
        })
        .unwrap();
        let plain = gpu.transform_points_f64(&m, &p).unwrap();
        check(&format!("{memory:?} {variant:?}"), &m, &p, &plain);
        let mut out = vec![DVec3::ZERO; p.len()];
        gpu.transform_points_f64_into(&m, &p, &mut out).unwrap();
        assert_eq!(out, plain);
        let mut q = p.clone();
        gpu.transform_points_f64_in_place(&m, &mut q).unwrap();
        assert_eq!(q, plain);
        // Streaming: chunks of any size through one transform, with a fixed origin, give
        // the same as one call with that origin.
        let o = LocalOrigin::At(centre);
        let mut whole = p.clone();
        gpu.transform_points_f64_in_place_from(&m, &mut whole, o).unwrap();
        let mut t = LocalOriginTransform::new(&gpu, &m, o).unwrap();
        let mut streamed = p.clone();
        for c in streamed.chunks_mut(10_007) {
            t.apply_in_place(c).unwrap();
        }
        assert_eq!(streamed, whole);
        assert!(whole
            .iter()
            .zip(&plain)
            .all(|(a, b)| (*a - *b).abs().max_element() < 1e-4));
        assert_no_validation_errors(&gpu);
    }
}

#[test]
fn sensor_frames_and_per_point_poses() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(3);
    let n = BLOCK_POINTS + 99;
    // Points of a scanner's own frame (within 80 m) placed by one pose per point, the
    // trajectory at UTM coordinates: q_i p_i q_i^-1 + t_i.
    let local: Vec<DVec3> = (0..n)
        .map(|_| {
            DVec3::new(
                r.gen_range(-80.0..80.0),
                r.gen_range(-80.0..80.0),
                r.gen_range(-5.0..20.0),
            )
        })
        .collect();
    let rot: Vec<DQuat> = (0..n)
        .map(|i| {
            DQuat::from_axis_angle(DVec3::Z, i as f64 * 1e-4) * DQuat::from_rotation_x(0.01 * (i % 7) as f64)
        })
        .collect();
    let trans: Vec<DVec3> = (0..n)
        .map(|i| DVec3::new(637_000.0 + i as f64 * 0.01, 5_200_000.0 - i as f64 * 0.02, 150.0))
        .collect();
    let got = gpu.transform_points_rigid_f64_each(&rot, &trans, &local).unwrap();
    let mut worst = 0.0f64;
    let o = block_origin(&local[..BLOCK_POINTS]);
    for i in 0..n {
        let want = rotate(rot[i], local[i], trans[i]);
        let err = (got[i] - want).abs().max_element();
        let o = if i < BLOCK_POINTS {
            o
        } else {
            block_origin(&local[BLOCK_POINTS..])
        };
        assert!(
            err <= rotation_bound(local[i] - o, o, trans[i]),
            "rigid {i}: {err:e}"
        );
        worst = worst.max(err);
    }
    eprintln!("rigid, per-point poses at UTM: {:.4} mm", worst * 1e3);
    assert!(worst < 5e-5, "{worst:e}");
    // The same as matrices, and points already in world coordinates rotated about the origin.
    let ms: Vec<DMat4> = (0..n)
        .map(|i| DMat4::from_rotation_translation(rot[i], trans[i]))
        .collect();
    let each = gpu.transform_points_f64_each(&ms, &local).unwrap();
    assert!(each
        .iter()
        .zip(&got)
        .all(|(a, b)| (*a - *b).abs().max_element() < 5e-5));
    let world = tile(4, n, DVec3::new(637_000.0, 5_200_000.0, 100.0));
    let q = DQuat::from_axis_angle(DVec3::new(0.3, 0.1, 1.0).normalize(), 1e-3);
    let rotated = gpu.rotate_vectors_f64(q * 3.0, &world).unwrap();
    let each_rot = gpu.rotate_vectors_f64_each(&vec![q; n], &world).unwrap();
    let w1 = check_rotation("rotate_vectors_f64", q, &world, &rotated);
    let w2 = check_rotation("rotate_vectors_f64_each", q, &world, &each_rot);
    eprintln!("rotations of world points: {:.4} / {:.4} mm", w1 * 1e3, w2 * 1e3);
    for (name, o) in [("into", 0), ("in_place", 1)] {
        let mut out = world.clone();
        if o == 0 {
            gpu.rotate_vectors_f64_into(q, &world, &mut out).unwrap();
        } else {
            gpu.rotate_vectors_f64_in_place(q, &mut out).unwrap();
        }
        assert_eq!(out, rotated, "{name}");
    }
    assert_no_validation_errors(gpu);
}

/// [`check`] for the rotation forms, against their bound.
#[track_caller]
fn check_rotation(what: &str, q: DQuat, p: &[DVec3], got: &[DVec3]) -> f64 {
    let mut worst = 0.0f64;
    for (b, (pb, gb)) in p.chunks(BLOCK_POINTS).zip(got.chunks(BLOCK_POINTS)).enumerate() {
        let o = block_origin(pb);
        for (k, (p, g)) in pb.iter().zip(gb).enumerate() {
            let err = (*g - rotate(q, *p, DVec3::ZERO)).abs().max_element();
            let allowed = rotation_bound(*p - o, o, DVec3::ZERO);
            assert!(
                err <= allowed,
                "{what}: point {}: error {err:e} above {allowed:e}",
                b * BLOCK_POINTS + k
            );
            worst = worst.max(err);
        }
    }
    worst
}

fn named(e: Error) -> (String, Option<usize>) {
    match e {
        Error::InvalidInput { argument, index, .. } => (argument, index),
        other => panic!("expected InvalidInput, got {other}"),
    }
}

#[test]
fn bad_input_is_named_and_changes_nothing() {
    let Some(gpu) = gpu() else { return };
    let n = BLOCK_POINTS + 3;
    let p = tile(5, n, DVec3::new(637_000.0, 5_200_000.0, 0.0));
    let mut projective = DMat4::IDENTITY;
    projective.x_axis.w = 0.5;
    assert_eq!(
        named(gpu.transform_points_f64(&projective, &p).unwrap_err()),
        ("m".into(), None)
    );
    let huge = DMat4::from_scale(DVec3::splat(1e39));
    assert_eq!(
        named(gpu.transform_points_f64(&huge, &p).unwrap_err()),
        ("m".into(), None)
    );
    let mut ms = vec![DMat4::from_translation(DVec3::X); n];
    ms[n - 1] = projective;
    let mut q = p.clone();
    assert_eq!(
        named(gpu.transform_points_f64_each_in_place(&ms, &mut q).unwrap_err()),
        ("ms".into(), Some(n - 1))
    );
    assert_eq!(q, p, "nothing written before the bad matrix was found");
    let mut out = vec![DVec3::ONE; n];
    assert_eq!(
        named(gpu.transform_points_f64_each_into(&ms, &p, &mut out).unwrap_err()),
        ("ms".into(), Some(n - 1))
    );
    assert!(out.iter().all(|o| *o == DVec3::ONE));
    assert_eq!(
        named(gpu.transform_points_f64_each(&ms[1..], &p).unwrap_err()),
        ("ms".into(), None)
    );
    let zero = DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    assert_eq!(
        named(gpu.rotate_vectors_f64(zero, &p).unwrap_err()),
        ("q".into(), None)
    );
    let mut qs = vec![DQuat::IDENTITY; n];
    qs[65_530] = DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0);
    assert_eq!(
        named(gpu.rotate_vectors_f64_each(&qs, &p).unwrap_err()),
        ("qs".into(), Some(65_530))
    );
    let trans = vec![DVec3::ZERO; n];
    assert_eq!(
        named(gpu.transform_points_rigid_f64_each(&qs, &trans, &p).unwrap_err()),
        ("rot".into(), Some(65_530))
    );
    assert_eq!(
        named(
            gpu.transform_points_rigid_f64_each(&qs, &trans[1..], &p)
                .unwrap_err()
        ),
        ("trans".into(), None)
    );
    let bad_origin = LocalOrigin::At(DVec3::new(f64::NAN, 0.0, 0.0));
    let mut q = p.clone();
    assert_eq!(
        named(
            gpu.transform_points_f64_in_place_from(&DMat4::IDENTITY, &mut q, bad_origin)
                .unwrap_err()
        ),
        ("origin".into(), None)
    );
    assert_eq!(q, p);
    // Offsets, and transformed offsets, beyond f32 are computed on the host: still f64.
    let mut far = p[..10].to_vec();
    far[3] = DVec3::new(1e39, 0.0, 0.0);
    far[7] = DVec3::new(-1e39, 0.0, 0.0);
    let turn = DMat4::from_rotation_z(0.1);
    let got = gpu.transform_points_f64(&turn, &far).unwrap();
    // The outliers widen the block (its origin is near 0): the others are within the bound
    // for that origin, the outliers exact to f64.
    let o = block_origin(&far);
    for (k, (g, q)) in got.iter().zip(&far).enumerate() {
        let want = transform_point(&turn, *q);
        let err = (*g - want).abs();
        let allowed = if k == 3 || k == 7 {
            want.abs() * 1e-15
        } else {
            bound(&turn, *q - o, o)
        };
        assert!(err.cmple(allowed).all(), "{k}: {g} vs {want}");
    }
    let stretch = DMat4::from_scale(DVec3::new(1e30, 1.0, 1.0));
    let wide = [DVec3::new(-1e20, 0.0, 0.0), DVec3::new(1e20, 1.0, 2.0)];
    let got = gpu.transform_points_f64(&stretch, &wide).unwrap();
    assert_eq!(got[1], DVec3::new(1e50, 1.0, 2.0));
    let alone = [DVec3::new(1e300, -2e300, 5.0)];
    let moved = gpu.transform_points_f64(&turn, &alone).unwrap();
    assert!((moved[0] - transform_point(&turn, alone[0])).abs().max_element() <= 1e-15 * 2e300);
    // Tiny and huge quaternions are fine; NaN points propagate without moving the origin.
    let tiny = DQuat::from_xyzw(0.0, 0.0, 1e-200, 1e-200);
    let r = gpu.rotate_vectors_f64(tiny, &p[..5]).unwrap();
    let want = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2) * p[0];
    assert!((r[0] - want).abs().max_element() < 1e-3, "{} vs {want}", r[0]);
    let mut with_nan = p[..1000].to_vec();
    with_nan[10] = DVec3::new(f64::NAN, 0.0, 0.0);
    let m = survey_transform(p[0]);
    let got = gpu.transform_points_f64(&m, &with_nan).unwrap();
    assert!(got[10].x.is_nan());
    assert!((got[11] - transform_point(&m, with_nan[11])).abs().max_element() < 5e-5);
    for len in [0usize, 1, 2, BLOCK_POINTS] {
        let got = gpu.transform_points_f64(&m, &p[..len]).unwrap();
        check(&format!("{len} points"), &m, &p[..len], &got);
    }
    // A translation and an axis change are signed permutations plus a translation: exact.
    let change = vkxform::Axes::RIGHT_Z_UP.to(&vkxform::Axes::LEFT_Y_UP);
    let shift_axes = change.to_dmat4() * DMat4::from_translation(DVec3::new(-637_000.125, -5_200_000.5, 3.0));
    let got = gpu.transform_points_f64(&shift_axes, &p).unwrap();
    assert!(
        got.iter()
            .zip(&p)
            .all(|(g, q)| *g == transform_point(&shift_axes, *q)),
        "not exact"
    );
    // Points near the origin with a UTM-sized translation and no local origin: the
    // translation is exact in f64.
    let local = tile(6, 1000, DVec3::ZERO);
    let shift = DMat4::from_translation(DVec3::new(637_000.123_456, 5_200_000.987_654, 0.5));
    let mut q = local.clone();
    gpu.transform_points_f64_in_place_from(&shift, &mut q, LocalOrigin::Zero)
        .unwrap();
    for (a, b) in local.iter().zip(&q) {
        let want = transform_point(&shift, *a);
        assert!(
            (*b - want).abs().max_element() <= bound(&shift, *a, DVec3::ZERO).max_element(),
            "{b} vs {want}"
        );
    }
    assert_no_validation_errors(gpu);
}
