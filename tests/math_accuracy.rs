//! Accuracy of the shaders' own trigonometry and interpolation at the edges of the f32 range:
//! axis-angle quaternions for every finite angle, SLERP and NLERP for every finite t, and the
//! SLERP/NLERP hemisphere decision for pairs whose dot product is within 1e-6 of zero.
mod common;

use common::*;
use glam::{DQuat, Quat, Vec3, Vec4};
use rand::Rng;
use rand_pcg::Pcg64;
use std::f32::consts::{FRAC_PI_2, TAU};
use vkxform::cpu::{quat as cq, sample as cs, slerp as csl};
use vkxform::{Interpolation, RotationTracks, SampleOptions};

/// Component-wise difference, sign included.
fn diff(a: Quat, b: DQuat) -> f64 {
    (Vec4::from(a).as_dvec4() - glam::DVec4::new(b.x, b.y, b.z, b.w))
        .abs()
        .max_element()
}

fn unit_error(q: Quat) -> f64 {
    (q.as_dquat().length() - 1.0).abs()
}

/// A float with a random mantissa in the binade [2^e, 2^(e+1)).
fn in_binade(r: &mut Pcg64, e: i32) -> f32 {
    let biased = (e + 127) as u32;
    f32::from_bits((biased << 23) | r.gen_range(0..0x0080_0000u32))
}

/// Angles that stress the reduction: zero, both signs of zero, multiples of pi/2 and 2 pi (as
/// f32, so not exact multiples), the ends of the fast path, the magnitudes where the reduction
/// by pi/2 in f32 used to fail, the largest finite floats, and every binade from 2^-30 up.
fn hard_angles(r: &mut Pcg64) -> Vec<f32> {
    let mut v = vec![
        0.0,
        -0.0,
        f32::MIN_POSITIVE,
        1e-45,
        f32::MAX,
        -f32::MAX,
        f32::from_bits(f32::MAX.to_bits() - 1),
        8191.999,
        8192.0,
        16384.0,
        -16384.0,
        7.7e5,
        1e6,
        -1e6,
        1e7,
        3.5e7,
        1e10,
        1e13,
        -1e13,
        1e20,
        1e30,
        // The f32 nearest a multiple of pi/2 that the fast path sees last and the slow path
        // sees first.
        5215.0 * FRAC_PI_2,
        5216.0 * FRAC_PI_2,
    ];
    for k in -16i32..=16 {
        v.push(k as f32 * FRAC_PI_2);
        v.push(k as f32 * TAU);
    }
    for k in [1e3f64, 1e5, 1e7, 1e9, 1e12, 1e15, 1e20, 1e30] {
        v.push((k * std::f64::consts::FRAC_PI_2) as f32);
        v.push((k * std::f64::consts::TAU) as f32);
    }
    for e in -30..=127 {
        for _ in 0..64 {
            let x = in_binade(r, e);
            v.push(x);
            v.push(-x);
        }
    }
    v
}

/// Largest difference of the device and the CPU reference from the f64 axis-angle quaternion,
/// checking every item against `bound` and unit length.
fn check_axis_angle(axes: &[Vec3], angles: &[f32], bound: f64) -> (f64, f64) {
    let gpu = gpu().expect("checked by the caller");
    let got = gpu.quats_from_axis_angle(axes, angles).unwrap();
    let cpu = cq::quats_from_axis_angle(axes, angles).unwrap();
    let (mut worst_gpu, mut worst_cpu) = (0.0f64, 0.0f64);
    for i in 0..angles.len() {
        let want = cq::exact::from_axis_angle(axes[i], angles[i]);
        let (dg, dc) = (diff(got[i], want), diff(cpu[i], want));
        assert!(
            got[i].is_finite() && dg <= bound && unit_error(got[i]) <= 1e-6,
            "device axis-angle[{i}] angle {:e}: got {}, want {want:?}, |diff| {dg:e} > {bound:e} \
             or |q| = {}",
            angles[i],
            got[i],
            got[i].length()
        );
        assert!(
            dc <= bound,
            "CPU axis-angle[{i}] angle {:e}: got {}, want {want:?}, |diff| {dc:e}",
            angles[i],
            cpu[i]
        );
        worst_gpu = worst_gpu.max(dg);
        worst_cpu = worst_cpu.max(dc);
    }
    (worst_gpu, worst_cpu)
}

#[test]
fn axis_angle_is_accurate_for_every_finite_angle() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(71);
    let angles = hard_angles(&mut r);
    let n = angles.len();
    let mut axes: Vec<Vec3> = (0..n)
        .map(|_| {
            Vec3::new(
                r.gen_range(-3.0..3.0),
                r.gen_range(-3.0..3.0),
                r.gen_range(-3.0..3.0),
            )
        })
        .collect();
    // Every third item on a unit axis: the quaternion is then (sin(a/2), 0, 0, cos(a/2)) and
    // checks sin and cos themselves.
    for a in axes.iter_mut().step_by(3) {
        *a = Vec3::X;
    }
    let (g, c) = check_axis_angle(&axes, &angles, 1e-6);
    eprintln!("axis-angle, {n} hard angles up to f32::MAX: max |diff| device {g:.2e}, CPU {c:.2e}");
    assert_no_validation_errors(gpu);
}

#[test]
fn axis_angle_is_accurate_up_to_a_million_radians() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(72);
    let n = 1 << 20;
    let angles: Vec<f32> = (0..n).map(|_| r.gen_range(-1e6f32..1e6)).collect();
    let axes: Vec<Vec3> = (0..n)
        .map(|_| {
            Vec3::new(
                r.gen_range(-3.0..3.0),
                r.gen_range(-3.0..3.0),
                r.gen_range(-3.0..3.0),
            )
        })
        .collect();
    let (g, c) = check_axis_angle(&axes, &angles, 1e-6);
    eprintln!("axis-angle, {n} angles in [-1e6, 1e6]: max |diff| device {g:.2e}, CPU {c:.2e}");
    assert_no_validation_errors(gpu);
}

/// Unit pairs of every kind SLERP meets: random, close (theta 1e-4 and 1e-6, below the LERP
/// threshold), a quarter turn, nearly opposite rotations, identical, antipodal, and non-unit
/// scalings of them.
fn assorted_pairs(r: &mut Pcg64, n: usize) -> (Vec<Quat>, Vec<Quat>) {
    let (mut a, mut b) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for i in 0..n {
        let q = random_quat(r);
        let axis = random_quat(r).xyz().normalize();
        let p = match i % 9 {
            0 | 1 => random_quat(r),
            2 => q * Quat::from_axis_angle(axis, 2e-4),
            3 => q * Quat::from_axis_angle(axis, 2e-6),
            4 => q * Quat::from_axis_angle(axis, r.gen_range(2.0..3.1)),
            5 => -(q * Quat::from_axis_angle(axis, r.gen_range(0.0..1.0))),
            6 => q,
            7 => -q,
            _ => q * Quat::from_axis_angle(axis, r.gen_range(0.0..3.0)) * 1e20,
        };
        a.push(if i % 9 == 8 { q * 1e-20 } else { q });
        b.push(p);
    }
    (a, b)
}

/// Parameters from every binade of both signs, and the values that used to break SLERP.
fn hard_ts(r: &mut Pcg64) -> Vec<f32> {
    let mut v = vec![
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.5,
        2.0,
        8191.0,
        8192.0,
        1e4,
        1e6,
        1e10,
        2e10,
        -2e10,
        1.6e13,
        -1.6e13,
        1e20,
        1e30,
        -1e30,
        f32::MAX,
        -f32::MAX,
        f32::MIN_POSITIVE,
        1e-45,
    ];
    for e in -20..=127 {
        let x = in_binade(r, e);
        v.push(x);
        v.push(-x);
    }
    v
}

#[test]
fn slerp_and_nlerp_are_finite_and_unit_for_every_finite_t() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(73);
    let ts = hard_ts(&mut r);
    let (pa, pb) = assorted_pairs(&mut r, 90);
    let (mut a, mut b, mut t) = (Vec::new(), Vec::new(), Vec::new());
    for (qa, qb) in pa.iter().zip(&pb) {
        for &x in &ts {
            a.push(*qa);
            b.push(*qb);
            t.push(x);
        }
    }
    let n = t.len();
    type Each = fn(&[Quat], &[Quat], &[f32]) -> vkxform::Result<Vec<Quat>>;
    let ops: [(&str, Vec<Quat>, Each); 2] = [
        ("slerp", gpu.slerp_each(&a, &b, &t).unwrap(), csl::slerp_each),
        ("nlerp", gpu.nlerp_each(&a, &b, &t).unwrap(), csl::nlerp_each),
    ];
    for (name, got, cpu_each) in ops {
        let cpu = cpu_each(&a, &b, &t).unwrap();
        for i in 0..n {
            for (side, q) in [("device", got[i]), ("CPU", cpu[i])] {
                assert!(
                    q.is_finite() && unit_error(q) <= 1e-6,
                    "{side} {name}[{i}] a {} b {} t {:e}: {q} is not a unit quaternion",
                    a[i],
                    b[i],
                    t[i]
                );
            }
            // Identical and antipodal inputs are one rotation: every t gives it.
            let ua = a[i].normalize();
            if b[i].normalize() == ua || b[i].normalize() == -ua {
                for (side, q) in [("device", got[i]), ("CPU", cpu[i])] {
                    assert!(
                        diff(q, ua.as_dquat()) <= 1e-6,
                        "{side} {name}[{i}] of a rotation with itself at t {:e}: {q}, want {ua}",
                        t[i]
                    );
                }
            }
        }
    }
    assert_no_validation_errors(gpu);
}

/// Pairs whose dot product is within 1e-6 of zero, where the hemisphere decision is a coin toss
/// decided by rounding: b orthogonal to a (Gram-Schmidt in f64) moved towards or away from a by
/// tiny amounts of both signs, pairs whose dot is exactly zero in any order (signed zeros
/// included), and non-unit scalings of them (the kernels normalise first).
fn near_orthogonal_pairs(r: &mut Pcg64) -> (Vec<Quat>, Vec<Quat>) {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let to_f = |q: DQuat| Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32);
    let eps = [
        0.0, 1e-9, -1e-9, 1e-8, -1e-8, 2.5e-8, -2.5e-8, 6e-8, -6e-8, 1e-7, -1e-7, 3e-7, -3e-7, 8e-7, -8e-7,
    ];
    let scales = [1.0f32, 3.0, 1e-20, 1e20, 2f32.powi(-100)];
    for k in 0..4000 {
        let qa = random_quat(r).as_dquat().normalize();
        let c = random_quat(r).as_dquat();
        let c = (c - qa * c.dot(qa)).normalize();
        let e = eps[k % eps.len()];
        let qb = (c + qa * e).normalize();
        let (fa, fb) = (to_f(qa), to_f(qb));
        let s = scales[(k / eps.len()) % scales.len()];
        let fb = if k % 2 == 0 { fb * s } else { fb };
        // Rounding to f32 moves the dot by ~1e-7; keep the pairs that stay within 1e-6.
        if fa.as_dquat().normalize().dot(fb.as_dquat().normalize()).abs() < 1e-6 {
            a.push(fa);
            b.push(fb);
        }
    }
    assert!(a.len() > 3900, "only {} pairs within 1e-6 of orthogonal", a.len());
    // Exact zeros: (x, y, z, w) . (-y, x, -w, z) = 0 term by term in pairs.
    for _ in 0..200 {
        let q = random_quat(r);
        a.push(q);
        b.push(Quat::from_xyzw(-q.y, q.x, -q.w, q.z));
        a.push(q);
        b.push(-Quat::from_xyzw(-q.y, q.x, -q.w, q.z));
    }
    for (x, y) in [(0.6f32, 0.8f32), (1.0, 0.0), (0.0, 1.0)] {
        a.push(Quat::from_xyzw(x, y, 0.0, -0.0));
        b.push(Quat::from_xyzw(-y, x, -0.0, 0.0));
        a.push(Quat::from_xyzw(-0.0, -0.0, x, y));
        b.push(Quat::from_xyzw(0.0, -0.0, -y, x));
    }
    // The pair reported with a . b = -2.5e-8 in f32.
    let qa = Quat::from_xyzw(0.5, 0.5, 0.5, 0.5);
    let qb = Quat::from_xyzw(0.5, -0.5, 0.5, -0.5 - 5e-8);
    a.push(qa);
    b.push(qb);
    (a, b)
}

#[test]
fn hemisphere_decision_near_orthogonal_pairs_matches_the_reference() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(74);
    let (pa, pb) = near_orthogonal_pairs(&mut r);
    for (qa, qb) in pa.iter().zip(&pb) {
        let d = qa.as_dquat().normalize().dot(qb.as_dquat().normalize());
        assert!(d.abs() < 1e-6, "pair {qa} {qb} has dot {d:e}");
    }
    for t0 in [0.25f32, 0.5, 1.0, 1.5, -0.5, 3.0] {
        let t = vec![t0; pa.len()];
        type Each = fn(&[Quat], &[Quat], &[f32]) -> vkxform::Result<Vec<Quat>>;
        let ops: [(&str, Vec<Quat>, Each); 2] = [
            ("slerp", gpu.slerp_each(&pa, &pb, &t).unwrap(), csl::slerp_each),
            ("nlerp", gpu.nlerp_each(&pa, &pb, &t).unwrap(), csl::nlerp_each),
        ];
        for (name, got, cpu_each) in ops {
            let cpu = cpu_each(&pa, &pb, &t).unwrap();
            let mut worst = 0.0f64;
            for i in 0..pa.len() {
                // The other hemisphere moves the result by ~0.7 (or negates it at t = 1).
                let d = diff(got[i], cpu[i].as_dquat());
                worst = worst.max(d);
                assert!(
                    d <= 1e-6,
                    "{name}[{i}] t {t0}: a {} b {} (dot {:e}): device {} but CPU {}",
                    pa[i],
                    pb[i],
                    pa[i].dot(pb[i]),
                    got[i],
                    cpu[i]
                );
            }
            eprintln!(
                "{name} t {t0}: {} near-orthogonal pairs, max |device - CPU| {worst:.2e}",
                pa.len()
            );
        }
    }
    assert_no_validation_errors(gpu);
}

/// Worst |result - f64| of the device and the CPU reference for `t` drawn from `ts`, against
/// the f64 interpolation of the same inputs along the arc the reference's hemisphere decision
/// picked.
fn interpolation_error(a: &[Quat], b: &[Quat], t: &[f32], nlerp: bool) -> (f64, f64, usize) {
    let gpu = gpu().expect("checked by the caller");
    let (got, cpu) = if nlerp {
        (
            gpu.nlerp_each(a, b, t).unwrap(),
            csl::nlerp_each(a, b, t).unwrap(),
        )
    } else {
        (
            gpu.slerp_each(a, b, t).unwrap(),
            csl::slerp_each(a, b, t).unwrap(),
        )
    };
    let (mut wg, mut wc, mut at) = (0.0f64, 0.0f64, 0);
    for i in 0..t.len() {
        let ua = a[i].as_dquat().normalize();
        let ub = b[i].as_dquat().normalize() * f64::from(csl::hemisphere_sign(a[i], b[i]));
        let want = if nlerp {
            csl::nlerp_arc_f64(ua, ub, f64::from(t[i]))
        } else {
            csl::slerp_arc_f64(ua, ub, f64::from(t[i]))
        };
        let dg = diff(got[i], want);
        if dg > wg {
            wg = dg;
            at = i;
        }
        wc = wc.max(diff(cpu[i], want));
    }
    (wg, wc, at)
}

#[test]
fn interpolation_is_within_1e6_of_f64_over_the_stated_range_of_t() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(75);
    let n = 300_000;
    let (a, b) = assorted_pairs(&mut r, n);
    for (name, nlerp, range) in [
        ("slerp", false, csl::ACCURATE_T),
        ("nlerp", true, csl::NLERP_ACCURATE_T),
    ] {
        let (lo, hi) = (*range.start(), *range.end());
        let mut t: Vec<f32> = (0..n).map(|_| r.gen_range(lo..=hi)).collect();
        // The ends of the range, the key times and the integers between.
        for (i, x) in t.iter_mut().step_by(7).enumerate() {
            *x = lo + (i % ((hi - lo) as usize + 1)) as f32;
        }
        let (g, c, at) = interpolation_error(&a, &b, &t, nlerp);
        eprintln!("{name}, t in [{lo}, {hi}], {n} pairs: max |diff| from f64 device {g:.2e}, CPU {c:.2e}");
        assert!(
            g <= 1e-6 && c <= 1e-6,
            "{name} a {} b {} t {}: device {g:e}, CPU {c:e} from f64",
            a[at],
            b[at],
            t[at]
        );
    }
    assert_no_validation_errors(gpu);
}

/// For exactly orthogonal unit pairs the device's theta is the same float on every device
/// (acos(0) involves no rounding that a device may do differently), so sin(t theta) and
/// cos(t theta) can be checked against f64 for every t: the product is reduced exactly.
#[test]
fn slerp_reduces_t_theta_exactly_for_every_t() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(76);
    let ts = hard_ts(&mut r);
    let axes = [
        Quat::from_xyzw(1.0, 0.0, 0.0, 0.0),
        Quat::from_xyzw(0.0, 1.0, 0.0, 0.0),
        Quat::from_xyzw(0.0, 0.0, -1.0, 0.0),
        Quat::IDENTITY,
    ];
    let (mut a, mut b, mut t) = (Vec::new(), Vec::new(), Vec::new());
    for (i, qa) in axes.iter().enumerate() {
        for qb in axes.iter().skip(i + 1) {
            for &x in &ts {
                a.push(*qa);
                b.push(*qb);
                t.push(x);
            }
        }
    }
    let theta = f64::from(std::f32::consts::FRAC_PI_2); // acos(0) in f32
    let want = |qa: Quat, qb: Quat, t: f32| {
        let tt = f64::from(t) * theta; // exact: 48 bits
        let wa = tt.cos() - theta.cos() / theta.sin() * tt.sin(); // sin((1 - t) theta) / sin theta
        let wb = tt.sin() / theta.sin();
        (qa.as_dquat() * wa + qb.as_dquat() * wb).normalize()
    };
    let got = gpu.slerp_each(&a, &b, &t).unwrap();
    let cpu = csl::slerp_each(&a, &b, &t).unwrap();
    let (mut wg, mut wc) = (0.0f64, 0.0f64);
    for i in 0..t.len() {
        let w = want(a[i], b[i], t[i]);
        let (dg, dc) = (diff(got[i], w), diff(cpu[i], w));
        assert!(
            dg <= 1e-6 && dc <= 1e-6,
            "slerp({}, {}, {:e}): device {} CPU {} want {w:?}",
            a[i],
            b[i],
            t[i],
            got[i],
            cpu[i]
        );
        wg = wg.max(dg);
        wc = wc.max(dc);
    }
    eprintln!("slerp of orthogonal pairs, t up to f32::MAX: max |diff| device {wg:.2e}, CPU {wc:.2e}");
    assert_no_validation_errors(gpu);
}

/// Tracks whose consecutive keys are within 1e-6 of orthogonal: the hemisphere is fixed when
/// the tracks are built and the samplers decide again on the stored keys with the same bits,
/// so the device and the CPU sampler follow the same arc (a sign included) at every time.
#[test]
fn track_sampling_near_orthogonal_keys_matches_the_reference() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(77);
    let (pa, pb) = near_orthogonal_pairs(&mut r);
    let times = [0.0f32, 1.0, 2.0];
    let key_sets: Vec<[Quat; 3]> = pa
        .iter()
        .zip(&pb)
        .zip(pb.iter().skip(1))
        .map(|((a, b), c)| [*a, *b, *c])
        .collect();
    let tracks = RotationTracks::new(key_sets.iter().map(|k| (&times[..], &k[..]))).unwrap();
    let sample_times: Vec<f32> = (0..=16).map(|k| k as f32 / 8.0).collect();
    for interpolation in [Interpolation::Slerp, Interpolation::Nlerp] {
        let opts = SampleOptions {
            interpolation,
            ..SampleOptions::default()
        };
        let got = gpu.sample_tracks(&tracks, &sample_times, opts).unwrap();
        let cpu = cs::sample_tracks(&tracks, &sample_times, opts).unwrap();
        let exact = cs::sample_tracks_f64(&tracks, &sample_times, opts).unwrap();
        let mut worst = 0.0f64;
        for k in 0..got.len() {
            let d = diff(got[k], cpu[k].as_dquat());
            worst = worst.max(d);
            assert!(
                d <= 1e-6 && diff(got[k], exact[k]) <= 1e-6,
                "{interpolation:?} sample {k}: device {} CPU {} f64 {:?}",
                got[k],
                cpu[k],
                exact[k]
            );
        }
        eprintln!(
            "{interpolation:?}: {} tracks near orthogonal, max |device - CPU| {worst:.2e}",
            tracks.len()
        );
    }
    assert_no_validation_errors(gpu);
}
