//! SLERP, NLERP and keyframe-track sampling on the device against f64, glam and the CPU
//! reference.
mod common;

use common::*;
use glam::{DQuat, Mat4, Quat, Vec3, Vec4};
use rand::Rng;
use rand_pcg::Pcg64;
use vkxform::cpu::{sample as cs, slerp as csl};
use vkxform::{
    Error, Extrapolation, GpuOptions, Interpolation, MemoryStrategy, RotationTracks, SampleOptions,
    TransformTracks, Vec3Tracks,
};

/// Component-wise difference up to sign (q and -q are the same rotation).
fn diff_up_to_sign(a: Quat, b: DQuat) -> f64 {
    let a = Vec4::from(a).as_dvec4();
    let b = glam::DVec4::new(b.x, b.y, b.z, b.w);
    (a - b).abs().max_element().min((a + b).abs().max_element())
}

/// Random unit pairs: general, near-identical (theta ~ 1e-4 and 1e-6), opposite hemisphere,
/// identical, antipodal.
fn pairs(r: &mut Pcg64, n: usize) -> (Vec<Quat>, Vec<Quat>) {
    let mut a = Vec::with_capacity(n);
    let mut b = Vec::with_capacity(n);
    for i in 0..n {
        let q = random_quat(r);
        let axis = random_quat(r).xyz().normalize();
        let p = match i % 7 {
            0 | 1 => random_quat(r),
            2 => q * Quat::from_axis_angle(axis, 2e-4),
            3 => q * Quat::from_axis_angle(axis, 2e-6),
            4 => -(q * Quat::from_axis_angle(axis, r.gen_range(0.0..3.0))),
            5 => q,
            _ => -q,
        };
        a.push(q);
        b.push(p);
    }
    (a, b)
}

#[test]
fn slerp_matches_f64_within_1e6_and_is_unit() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(1);
    let n = 70_001;
    let (a, b) = pairs(&mut r, n);
    for t_fixed in [Some(0.0f32), Some(1.0), Some(0.5), Some(-0.5), Some(1.5), None] {
        let t: Vec<f32> = (0..n)
            .map(|_| t_fixed.unwrap_or_else(|| r.gen_range(-0.25..1.25)))
            .collect();
        let got = gpu.slerp_each(&a, &b, &t).unwrap();
        let cpu = csl::slerp_each(&a, &b, &t).unwrap();
        let mut worst = 0.0f64;
        for i in 0..n {
            let want = csl::slerp_f64(a[i].as_dquat(), b[i].as_dquat(), f64::from(t[i]));
            let d = diff_up_to_sign(got[i], want);
            worst = worst.max(d);
            assert!(
                d <= 1e-6,
                "slerp[{i}] t {}: got {}, want {want:?}, diff {d}",
                t[i],
                got[i]
            );
            assert!(
                (got[i].length() - 1.0).abs() <= 1e-6,
                "unit length [{i}]: {}",
                got[i].length()
            );
            assert!(diff_up_to_sign(got[i], cpu[i].as_dquat()) <= 1e-6, "vs cpu [{i}]");
            if (0.0..=1.0).contains(&t[i]) {
                // glam's slerp: same shorter-arc convention inside [0, 1].
                let g = a[i].slerp(b[i], t[i]).normalize();
                assert!(
                    diff_up_to_sign(got[i], g.as_dquat()) <= 2e-6,
                    "vs glam [{i}] t {}: {g} vs {}",
                    t[i],
                    got[i]
                );
            }
        }
        eprintln!("slerp t={t_fixed:?}: max error vs f64 {worst:.2e}");
        // Exact end points.
        if t_fixed == Some(0.0) {
            for i in 0..n {
                assert!(
                    diff_up_to_sign(got[i], a[i].as_dquat()) <= 3e-7,
                    "t=0 gives a [{i}]"
                );
            }
        }
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn nlerp_matches_reference_and_differs_from_slerp_in_speed() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(2);
    let n = 20_000;
    let (a, b) = pairs(&mut r, n);
    let t: Vec<f32> = (0..n).map(|_| r.gen_range(-0.5..1.5)).collect();
    let got = gpu.nlerp_each(&a, &b, &t).unwrap();
    for i in 0..n {
        let want = csl::nlerp_f64(a[i].as_dquat(), b[i].as_dquat(), f64::from(t[i]));
        assert!(diff_up_to_sign(got[i], want) <= 1e-6, "nlerp[{i}]");
        assert!((got[i].length() - 1.0).abs() <= 1e-6);
        let g = a[i].lerp(b[i], t[i]).normalize();
        if (0.0..=1.0).contains(&t[i]) {
            assert!(
                diff_up_to_sign(got[i], g.as_dquat()) <= 2e-6,
                "vs glam lerp [{i}]"
            );
        }
    }
    // A quarter turn in 8 equal steps: SLERP steps are equal, NLERP's are not.
    let q0 = Quat::IDENTITY;
    let q1 = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
    let ts: Vec<f32> = (0..=8).map(|k| k as f32 / 8.0).collect();
    let s = gpu.slerp_each(&[q0; 9], &[q1; 9], &ts).unwrap();
    let l = gpu.nlerp_each(&[q0; 9], &[q1; 9], &ts).unwrap();
    let steps = |v: &[Quat]| {
        v.windows(2)
            .map(|w| w[0].angle_between(w[1]))
            .collect::<Vec<f32>>()
    };
    let (ss, ls) = (steps(&s), steps(&l));
    let spread =
        |v: &[f32]| v.iter().cloned().fold(f32::MIN, f32::max) - v.iter().cloned().fold(f32::MAX, f32::min);
    assert!(spread(&ss) < 1e-5, "slerp steps {ss:?}");
    assert!(spread(&ls) > 1e-3, "nlerp steps {ls:?}");
    assert_no_validation_errors(gpu);
}

#[test]
fn constant_angular_speed_including_extrapolation() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(3);
    for _ in 0..50 {
        let a = random_quat(&mut r);
        let b = random_quat(&mut r);
        let ts: Vec<f32> = (0..=40).map(|k| -1.0 + k as f32 * 0.075).collect();
        let n = ts.len();
        let q = gpu.slerp_each(&vec![a; n], &vec![b; n], &ts).unwrap();
        let steps: Vec<f32> = q.windows(2).map(|w| w[0].angle_between(w[1])).collect();
        let mean = steps.iter().sum::<f32>() / steps.len() as f32;
        for (k, s) in steps.iter().enumerate() {
            assert!((s - mean).abs() <= 2e-5, "step {k}: {s} vs mean {mean}");
        }
    }
}

#[test]
fn interpolation_errors_name_the_argument() {
    let Some(gpu) = gpu() else { return };
    let n = 1000;
    let a = vec![Quat::IDENTITY; n];
    let b = vec![Quat::from_rotation_x(1.0); n];
    let t = vec![0.5f32; n];
    let mut bad_a = a.clone();
    bad_a[10] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    let mut bad_b = b.clone();
    bad_b[20].y = f32::NAN;
    let mut bad_t = t.clone();
    bad_t[30] = f32::INFINITY;
    let mut tiny_a = a.clone();
    tiny_a[30] = Quat::from_xyzw(0.0, 0.0, 0.0, 1e-25);
    for (err, arg, idx) in [
        (gpu.slerp_each(&bad_a, &b, &t).unwrap_err(), "a", 10),
        (gpu.slerp_each(&a, &bad_b, &t).unwrap_err(), "b", 20),
        (gpu.nlerp_each(&a, &b, &bad_t).unwrap_err(), "t", 30),
        (csl::slerp_each(&bad_a, &b, &t).unwrap_err(), "a", 10),
        (csl::slerp_each(&a, &b, &bad_t).unwrap_err(), "t", 30),
        // A tiny quaternion is valid (it is scaled before normalising): the NaN t is at fault.
        (gpu.slerp_each(&tiny_a, &b, &bad_t).unwrap_err(), "t", 30),
        (csl::slerp_each(&tiny_a, &b, &bad_t).unwrap_err(), "t", 30),
    ] {
        assert!(
            matches!(&err, Error::InvalidInput { argument, index: Some(i), .. } if argument == arg && *i == idx),
            "{err}"
        );
    }
    let err = gpu.slerp_each(&a, &b[..5], &t).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, .. } if argument == "b"),
        "{err}"
    );
    // Non-unit inputs are normalised.
    let got = gpu
        .slerp_each(
            &[Quat::IDENTITY * 3.0],
            &[Quat::from_rotation_z(1.0) * 0.1],
            &[0.5],
        )
        .unwrap();
    assert!(diff_up_to_sign(got[0], Quat::from_rotation_z(0.5).as_dquat()) <= 1e-6);
    assert!(gpu.slerp_each(&[], &[], &[]).unwrap().is_empty());
}

/// Random tracks with sign flips between keys and lengths from 1 to `max_keys`.
fn random_tracks(r: &mut Pcg64, ntracks: usize, max_keys: usize) -> (Vec<Vec<f32>>, Vec<Vec<Quat>>) {
    let mut times = Vec::new();
    let mut keys = Vec::new();
    for k in 0..ntracks {
        let n = match k % 5 {
            0 => 1,
            1 => 2,
            _ => r.gen_range(1..=max_keys),
        };
        let mut t = r.gen_range(-2.0..2.0f32);
        let mut ts = Vec::with_capacity(n);
        let mut ks = Vec::with_capacity(n);
        let mut q = random_quat(r);
        for _ in 0..n {
            ts.push(t);
            t += r.gen_range(0.01..0.5);
            q = (q * Quat::from_axis_angle(random_quat(r).xyz().normalize(), r.gen_range(0.0..2.0)))
                .normalize();
            ks.push(if r.gen_bool(0.5) { -q } else { q } * r.gen_range(0.5..2.0));
        }
        times.push(ts);
        keys.push(ks);
    }
    (times, keys)
}

fn build(times: &[Vec<f32>], keys: &[Vec<Quat>]) -> RotationTracks {
    RotationTracks::new(times.iter().zip(keys).map(|(t, k)| (t.as_slice(), k.as_slice()))).unwrap()
}

fn all_options() -> Vec<SampleOptions> {
    let mut v = Vec::new();
    for interpolation in [Interpolation::Slerp, Interpolation::Nlerp, Interpolation::Step] {
        for extrapolation in [Extrapolation::Clamp, Extrapolation::Loop] {
            v.push(SampleOptions {
                interpolation,
                extrapolation,
            });
        }
    }
    v
}

#[test]
fn track_sampling_matches_cpu_and_f64() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(4);
    let (times, keys) = random_tracks(&mut r, 203, 300);
    let tracks = build(&times, &keys);
    let mut sample_times: Vec<f32> = (0..300).map(|_| r.gen_range(-4.0..80.0)).collect();
    // Exact key times of several tracks, and the end of each track.
    for ts in times.iter().take(20) {
        sample_times.extend_from_slice(ts);
    }
    // Fastest angular speed of each track (radians of quaternion arc per second).
    let speed: Vec<f64> = (0..tracks.len())
        .map(|i| {
            let (ts, ks) = tracks.track(i).unwrap();
            (1..ts.len())
                .map(|k| f64::from(ks[k - 1].dot(ks[k]).min(1.0).acos()) / f64::from(ts[k] - ts[k - 1]))
                .fold(0.0, f64::max)
        })
        .collect();
    for opts in all_options() {
        let got = gpu.sample_tracks(&tracks, &sample_times, opts).unwrap();
        let cpu = cs::sample_tracks(&tracks, &sample_times, opts).unwrap();
        let exact = cs::sample_tracks_f64(&tracks, &sample_times, opts).unwrap();
        assert_eq!(got.len(), tracks.len() * sample_times.len());
        for (k, g) in got.iter().enumerate() {
            let (j, i) = (k / tracks.len(), k % tracks.len());
            // Loop maps times in f32 (as the CPU reference does): a time far from the range is
            // off by about eps |t|, which moves the result by that times the angular speed.
            let tol: f64 = if opts.extrapolation == Extrapolation::Loop {
                1e-6 + 4.0 * f64::from(f32::EPSILON) * f64::from(sample_times[j].abs() + 4.0) * speed[i]
            } else {
                1e-6
            };
            // Within the f32 rounding of the loop seam (last key -> first key) the two sides may
            // legitimately land on different sides of the jump; the f32 CPU check still applies.
            let (ts, _) = tracks.track(i).unwrap();
            let (first, period) = (f64::from(ts[0]), f64::from(ts[ts.len() - 1] - ts[0]));
            let near_seam = opts.extrapolation == Extrapolation::Loop && period > 0.0 && {
                let rel = (f64::from(sample_times[j]) - first).rem_euclid(period);
                rel.min(period - rel)
                    <= 8.0
                        * f64::from(f32::EPSILON)
                        * (f64::from(sample_times[j].abs()) + first.abs() + period)
            };
            assert!(
                near_seam || diff_up_to_sign(*g, exact[k]) <= tol,
                "{opts:?} track {i} time {}: got {g}, f64 {:?}",
                sample_times[j],
                exact[k]
            );
            assert!(
                diff_up_to_sign(*g, cpu[k].as_dquat()) <= 2e-6,
                "{opts:?} track {i} time {}: got {g}, cpu {}",
                sample_times[j],
                cpu[k]
            );
            assert!((g.length() - 1.0).abs() <= 1e-6);
        }
    }
    // Exact key times give the stored key bit for bit (the last key included), in Clamp mode.
    let key_times: Vec<f32> = times[7].clone();
    let got = gpu
        .sample_tracks(&tracks, &key_times, SampleOptions::default())
        .unwrap();
    let (_, stored) = tracks.track(7).unwrap();
    for (j, key) in stored.iter().enumerate() {
        assert_eq!(got[j * tracks.len() + 7], *key, "key {j} of track 7");
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn clamp_and_loop_outside_the_key_range() {
    let Some(gpu) = gpu() else { return };
    let q = [
        Quat::from_rotation_x(0.2),
        Quat::from_rotation_x(0.6),
        Quat::from_rotation_x(1.0),
    ];
    let t = [1.0f32, 2.0, 3.0];
    let single = [Quat::from_rotation_y(1.0)];
    let tracks = RotationTracks::new([(&t[..], &q[..]), (&[5.0f32][..], &single[..])]).unwrap();
    let ts = [-10.0f32, 0.5, 1.0, 1.5, 3.0, 3.5, 4.5, 100.25];
    let clamp = gpu.sample_tracks(&tracks, &ts, SampleOptions::default()).unwrap();
    let lp = gpu
        .sample_tracks(
            &tracks,
            &ts,
            SampleOptions {
                extrapolation: Extrapolation::Loop,
                ..Default::default()
            },
        )
        .unwrap();
    let angle = |x: Quat| x.to_axis_angle().1;
    let want_clamp = [0.2, 0.2, 0.2, 0.4, 1.0, 1.0, 1.0, 1.0];
    // Loop: period 2; t = 3.0 maps to 1.0 (key 0), 3.5 -> 1.5, 4.5 -> 2.5, -10 -> 2.0, 0.5 -> 2.5, 100.25 -> 2.25.
    let want_loop = [0.6, 0.8, 0.2, 0.4, 0.2, 0.4, 0.8, 0.7];
    for j in 0..ts.len() {
        assert!(
            (angle(clamp[2 * j]) - want_clamp[j]).abs() < 2e-6,
            "clamp t={} got {}",
            ts[j],
            angle(clamp[2 * j])
        );
        assert!(
            (angle(lp[2 * j]) - want_loop[j]).abs() < 2e-6,
            "loop t={} got {}",
            ts[j],
            angle(lp[2 * j])
        );
        assert_eq!(clamp[2 * j + 1], single[0]);
        assert_eq!(lp[2 * j + 1], single[0]);
    }
}

#[test]
fn sample_at_pairs_and_errors() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(5);
    let (times, keys) = random_tracks(&mut r, 97, 50);
    let tracks = build(&times, &keys);
    let n = 100_003;
    let track: Vec<u32> = (0..n).map(|_| r.gen_range(0..97)).collect();
    let time: Vec<f32> = (0..n).map(|_| r.gen_range(-3.0..30.0)).collect();
    for opts in all_options() {
        let got = gpu.sample_tracks_at(&tracks, &track, &time, opts).unwrap();
        let cpu = cs::sample_tracks_at(&tracks, &track, &time, opts).unwrap();
        for i in 0..n {
            assert!(
                diff_up_to_sign(got[i], cpu[i].as_dquat()) <= 2e-6,
                "{opts:?} [{i}]"
            );
        }
    }
    let mut bad = track.clone();
    bad[4321] = 97;
    let err = gpu
        .sample_tracks_at(&tracks, &bad, &time, SampleOptions::default())
        .unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, index: Some(4321), .. } if argument == "track"),
        "{err}"
    );
    assert!(err.to_string().contains("97"));
    let mut bad_time = time.clone();
    bad_time[77] = f32::NAN;
    let err = gpu
        .sample_tracks_at(&tracks, &track, &bad_time, SampleOptions::default())
        .unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, index: Some(77), .. } if argument == "time"),
        "{err}"
    );
    let err = gpu
        .sample_tracks(&tracks, &bad_time[..100], SampleOptions::default())
        .unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, index: Some(77), .. } if argument == "times"),
        "{err}"
    );
    for (tr, tm, arg) in [
        (&track[..3], &time[..4], "time"),
        (&track[..5], &time[..4], "track"),
    ] {
        let err = gpu
            .sample_tracks_at(&tracks, tr, tm, SampleOptions::default())
            .unwrap_err();
        let cpu = cs::sample_tracks_at(&tracks, tr, tm, SampleOptions::default()).unwrap_err();
        let want = tr.len().min(tm.len());
        for e in [&err, &cpu] {
            assert!(
                matches!(e, Error::InvalidInput { argument, index: Some(i), .. } if argument == arg && *i == want),
                "{e}"
            );
        }
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn invalid_tracks_are_rejected_field_by_field() {
    let q = [Quat::IDENTITY, Quat::from_rotation_x(1.0)];
    let check = |r: vkxform::Result<RotationTracks>, arg: &str, idx: Option<usize>| {
        let e = r.unwrap_err();
        assert!(
            matches!(&e, Error::InvalidInput { argument, index, .. } if argument == arg && *index == idx),
            "{e}"
        );
    };
    let good_t = [0.0f32, 1.0];
    check(
        RotationTracks::new([(&good_t[..], &q[..]), (&[][..], &[][..])]),
        "tracks[1].times",
        None,
    );
    check(
        RotationTracks::new([(&good_t[..], &q[..1])]),
        "tracks[0].keys",
        None,
    );
    check(
        RotationTracks::new([(&[0.0f32, f32::NAN][..], &q[..])]),
        "tracks[0].times",
        Some(1),
    );
    check(
        RotationTracks::new([(&[1.0f32, 1.0][..], &q[..])]),
        "tracks[0].times",
        Some(1),
    );
    check(
        RotationTracks::new([(&[1.0f32, 0.5][..], &q[..])]),
        "tracks[0].times",
        Some(1),
    );
    check(
        RotationTracks::new([(
            &good_t[..],
            &[Quat::IDENTITY, Quat::from_xyzw(0.0, 0.0, 0.0, 0.0)][..],
        )]),
        "tracks[0].keys",
        Some(1),
    );
    check(
        RotationTracks::new([(
            &good_t[..],
            &[Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0), Quat::IDENTITY][..],
        )]),
        "tracks[0].keys",
        Some(0),
    );
    // Hemisphere fixed at build time: a key and its negation become equal neighbours.
    let t = RotationTracks::new([(&good_t[..], &[Quat::IDENTITY, -Quat::from_rotation_x(0.1)][..])]).unwrap();
    assert!(t.keys()[0].dot(t.keys()[1]) > 0.0);
}

#[test]
fn poses_match_cpu() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(6);
    let (times, keys) = random_tracks(&mut r, 41, 40);
    let rot = build(&times, &keys);
    let vec_tracks = |r: &mut Pcg64, scale: f32| {
        let mut ts = Vec::new();
        let mut ks = Vec::new();
        for k in 0..41 {
            let n = 1 + (k * 7) % 30;
            let mut t = r.gen_range(-1.0..1.0f32);
            let mut tv = Vec::new();
            let mut kv = Vec::new();
            for _ in 0..n {
                tv.push(t);
                t += r.gen_range(0.05..0.7);
                kv.push(Vec3::new(
                    r.gen_range(-scale..scale),
                    r.gen_range(-scale..scale),
                    r.gen_range(-scale..scale),
                ));
            }
            ts.push(tv);
            ks.push(kv);
        }
        Vec3Tracks::new(ts.iter().zip(&ks).map(|(t, k)| (t.as_slice(), k.as_slice()))).unwrap()
    };
    let tr = vec_tracks(&mut r, 10.0);
    let sc = vec_tracks(&mut r, 3.0);
    let tracks = TransformTracks::new(rot, tr, sc).unwrap();
    let sample_times: Vec<f32> = (0..500).map(|_| r.gen_range(-2.0..20.0)).collect();
    for opts in all_options() {
        let got = gpu.sample_poses(&tracks, &sample_times, opts).unwrap();
        let cpu = cs::sample_poses(&tracks, &sample_times, opts).unwrap();
        for k in 0..got.len() {
            let scale = cpu[k].abs().to_cols_array().into_iter().fold(1.0f32, f32::max);
            let d = (got[k] - cpu[k])
                .abs()
                .to_cols_array()
                .into_iter()
                .fold(0.0f32, f32::max);
            assert!(
                d <= 4e-6 * scale,
                "{opts:?} pose {k}: diff {d}\n{}\n{}",
                got[k],
                cpu[k]
            );
            assert_eq!(got[k].row(3), Vec4::W);
        }
    }
    let _ = Mat4::IDENTITY;
    assert_no_validation_errors(gpu);
}

#[test]
fn chunked_sampling_on_the_staging_path() {
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: 2 << 20,
        memory: MemoryStrategy::Staging,
        ..test_options()
    }) else {
        return;
    };
    let mut r = rng(7);
    let (times, keys) = random_tracks(&mut r, 100, 200);
    let tracks = build(&times, &keys);
    let sample_times: Vec<f32> = (0..3000).map(|_| r.gen_range(-3.0..60.0)).collect();
    let got = gpu
        .sample_tracks(&tracks, &sample_times, SampleOptions::default())
        .unwrap();
    let cpu = cs::sample_tracks(&tracks, &sample_times, SampleOptions::default()).unwrap();
    assert_eq!(got.len(), 300_000);
    for k in 0..got.len() {
        assert!(diff_up_to_sign(got[k], cpu[k].as_dquat()) <= 2e-6, "[{k}]");
    }
    let a = random_tracks(&mut r, 1, 2).1;
    let n = 200_001;
    let qa: Vec<Quat> = (0..n).map(|_| random_quat(&mut r)).collect();
    let qb: Vec<Quat> = (0..n).map(|_| random_quat(&mut r)).collect();
    let t: Vec<f32> = (0..n).map(|_| r.gen_range(0.0..1.0)).collect();
    let got = gpu.slerp_each(&qa, &qb, &t).unwrap();
    for i in 0..n {
        assert!(
            diff_up_to_sign(
                got[i],
                csl::slerp_f64(qa[i].as_dquat(), qb[i].as_dquat(), f64::from(t[i]))
            ) <= 1e-6
        );
    }
    let _ = a;
    assert!(gpu.memory_stats().peak <= 2 << 20, "{:?}", gpu.memory_stats());
    assert_no_validation_errors(&gpu);
}

#[test]
fn constant_data_counts_against_the_budget_across_threads() {
    let budget = 4 << 20;
    let Some(gpu) = gpu_with(GpuOptions {
        memory_budget: budget,
        ..test_options()
    }) else {
        return;
    };
    let mut r = rng(8);
    let (times, keys) = random_tracks(&mut r, 50, 100);
    let tracks = build(&times, &keys);
    let sample_times: Vec<f32> = (0..200_000).map(|_| r.gen_range(-3.0..40.0)).collect();
    let want = cs::sample_tracks(&tracks, &sample_times[..2000], SampleOptions::default()).unwrap();
    std::thread::scope(|s| {
        for _ in 0..4 {
            s.spawn(|| {
                let got = gpu
                    .sample_tracks(&tracks, &sample_times[..2000], SampleOptions::default())
                    .unwrap();
                for k in 0..got.len() {
                    assert!(diff_up_to_sign(got[k], want[k].as_dquat()) <= 2e-6);
                }
                // 800 KB of sample times as constant data in each of four threads.
                let big = gpu
                    .sample_tracks(&tracks, &sample_times, SampleOptions::default())
                    .unwrap();
                assert_eq!(big.len(), 50 * 200_000);
            });
        }
    });
    assert!(
        gpu.memory_stats().peak <= budget,
        "peak {} over budget {budget}",
        gpu.memory_stats().peak
    );
    assert_no_validation_errors(&gpu);
}

#[test]
fn clustered_and_huge_key_times_pick_the_right_segment() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(9);
    // 999 keys in the first millisecond, one at 100 s; and a track far from zero.
    let mut t1: Vec<f32> = (0..999).map(|k| k as f32 * 1e-6).collect();
    t1.push(100.0);
    let k1: Vec<Quat> = (0..1000).map(|_| random_quat(&mut r)).collect();
    let t2: Vec<f32> = (0..500).map(|k| 1.0e5 + k as f32 * 0.125).collect();
    let k2: Vec<Quat> = (0..500).map(|_| random_quat(&mut r)).collect();
    let tracks = RotationTracks::new([(&t1[..], &k1[..]), (&t2[..], &k2[..])]).unwrap();
    let mut times: Vec<f32> = (0..3000).map(|_| r.gen_range(-1.0..1.0e-3)).collect();
    times.extend((0..3000).map(|_| r.gen_range(1.0e5..1.0e5 + 70.0)));
    times.extend_from_slice(&t1);
    times.extend_from_slice(&t2);
    for opts in all_options() {
        let got = gpu.sample_tracks(&tracks, &times, opts).unwrap();
        let cpu = cs::sample_tracks(&tracks, &times, opts).unwrap();
        for k in 0..got.len() {
            assert!(
                diff_up_to_sign(got[k], cpu[k].as_dquat()) <= 2e-6,
                "{opts:?} [{k}] time {}",
                times[k / 2]
            );
        }
    }
    assert_no_validation_errors(gpu);
}

/// Tracks with evenly spaced keys (where the key search's spacing guess hits), then the random
/// uneven ones (where it mostly misses).
fn even_and_uneven_tracks(r: &mut Pcg64) -> RotationTracks {
    let (mut times, mut keys) = random_tracks(r, 60, 80);
    for k in 0..40 {
        let n = 2 + k * 3;
        // Half of them start at 0, so that the sample times below land on their keys.
        let start = if k % 2 == 0 {
            0.0
        } else {
            r.gen_range(-1.0..1.0f32)
        };
        let step = [1.0 / 30.0, 0.04, 0.1, 1.0][k % 4];
        times.push((0..n).map(|i| start + step * i as f32).collect());
        keys.push((0..n).map(|_| random_quat(r)).collect());
    }
    build(&times, &keys)
}

#[test]
fn uploaded_tracks_sample_exactly_as_host_tracks() {
    for memory in [MemoryStrategy::Auto, MemoryStrategy::Staging] {
        let Some(gpu) = gpu_with(GpuOptions {
            memory,
            memory_budget: 4 << 20,
            ..test_options()
        }) else {
            return;
        };
        let mut r = rng(21);
        let rot = even_and_uneven_tracks(&mut r);
        let n = rot.len();
        let mut sample_times: Vec<f32> = (0..300).map(|_| r.gen_range(-3.0..90.0)).collect();
        // Times on keys and halfway between them.
        sample_times.extend((0..200).map(|i| i as f32 * 0.02));
        let uploaded = gpu.upload_tracks(&rot).unwrap();
        assert_eq!((uploaded.len(), uploaded.has_poses()), (n, false));
        let mut dst = gpu.buffer::<Quat>(n * sample_times.len()).unwrap();
        // The first call fills the pool of reusable working memory. Later calls do not upload
        // the tracks again.
        gpu.sample_uploaded_tracks_buf(&uploaded, &sample_times, SampleOptions::default(), &mut dst)
            .unwrap();
        let mut dsts: Vec<_> = all_options()
            .iter()
            .map(|_| gpu.buffer::<Quat>(n * sample_times.len()).unwrap())
            .collect();
        let peak = gpu.memory_stats().peak;
        for (opts, dst) in all_options().into_iter().zip(&mut dsts) {
            gpu.sample_uploaded_tracks_buf(&uploaded, &sample_times, opts, dst)
                .unwrap();
        }
        // Only the sample times are copied for each call (twice when staged).
        let growth = gpu.memory_stats().peak - peak;
        let times_bytes = 2 * (4 * sample_times.len() as u64 + 256);
        assert!(16 * rot.key_count() as u64 > 10 * times_bytes);
        assert!(
            growth <= times_bytes,
            "{memory:?}: {growth} bytes more at peak: the tracks were copied again"
        );
        for (opts, dst) in all_options().into_iter().zip(&dsts) {
            let got = dst.read().unwrap();
            let want = gpu.sample_tracks(&rot, &sample_times, opts).unwrap();
            assert_eq!(got, want, "{opts:?}, {memory:?}");
            let cpu = cs::sample_tracks(&rot, &sample_times, opts).unwrap();
            for k in 0..want.len() {
                assert!(
                    diff_up_to_sign(want[k], cpu[k].as_dquat()) <= 2e-6,
                    "{opts:?} [{k}]"
                );
            }
        }

        let vec3 = |r: &mut Pcg64| {
            let ts: Vec<Vec<f32>> = (0..n)
                .map(|k| (0..1 + k % 7).map(|i| i as f32 * 0.5).collect())
                .collect();
            let ks: Vec<Vec<Vec3>> = ts
                .iter()
                .map(|t| {
                    t.iter()
                        .map(|_| Vec3::new(r.gen(), r.gen(), r.gen()) * 5.0)
                        .collect()
                })
                .collect();
            Vec3Tracks::new(ts.iter().zip(&ks).map(|(t, k)| (t.as_slice(), k.as_slice()))).unwrap()
        };
        let (tr, sc) = (vec3(&mut r), vec3(&mut r));
        let transforms = TransformTracks::new(rot.clone(), tr, sc).unwrap();
        let uploaded_t = gpu.upload_transform_tracks(&transforms).unwrap();
        assert!(uploaded_t.has_poses());
        let mut poses = gpu.buffer::<Mat4>(n * sample_times.len()).unwrap();
        for opts in all_options() {
            gpu.sample_uploaded_poses_buf(&uploaded_t, &sample_times, opts, &mut poses)
                .unwrap();
            let want = gpu.sample_poses(&transforms, &sample_times, opts).unwrap();
            assert_eq!(poses.read().unwrap(), want, "{opts:?}, {memory:?}");
            // Their rotations alone, as the rotation tracks give them.
            gpu.sample_uploaded_tracks_buf(&uploaded_t, &sample_times, opts, &mut dst)
                .unwrap();
            assert_eq!(
                dst.read().unwrap(),
                gpu.sample_tracks(&rot, &sample_times, opts).unwrap()
            );
        }

        let opts = SampleOptions::default();
        let named = |e: Error, arg: &str, index: Option<usize>| {
            assert!(
                matches!(&e, Error::InvalidInput { argument, index: i, .. } if argument == arg && *i == index),
                "{e}"
            );
        };
        named(
            gpu.sample_uploaded_poses_buf(&uploaded, &sample_times, opts, &mut poses)
                .unwrap_err(),
            "tracks",
            None,
        );
        let mut short = gpu.buffer::<Quat>(3).unwrap();
        named(
            gpu.sample_uploaded_tracks_buf(&uploaded, &sample_times, opts, &mut short)
                .unwrap_err(),
            "dst",
            None,
        );
        let bad_times = [0.5, f32::NAN, 1.0];
        let mut three = gpu.buffer::<Quat>(3 * n).unwrap();
        named(
            gpu.sample_uploaded_tracks_buf(&uploaded, &bad_times, opts, &mut three)
                .unwrap_err(),
            "times",
            Some(1),
        );
        let other = gpu_with(test_options()).unwrap();
        let foreign = other.upload_tracks(&rot).unwrap();
        named(
            gpu.sample_uploaded_tracks_buf(
                &foreign,
                &bad_times[..1],
                opts,
                &mut gpu.buffer::<Quat>(n).unwrap(),
            )
            .unwrap_err(),
            "tracks",
            None,
        );
        assert_no_validation_errors(&gpu);
    }
}

#[test]
fn sampling_into_an_imported_vec_over_several_chunks() {
    let Some(gpu) = gpu() else { return };
    if !gpu.uses_zero_copy() {
        eprintln!("zero-copy import is off or not offered; nothing to check");
        return;
    }
    let mut r = rng(23);
    let (times, keys) = random_tracks(&mut r, 1000, 4);
    let tracks = build(&times, &keys);
    // 8.5M samples: 136 MB of output, more than one binding holds, so several chunks write
    // into the returned Vec in place.
    let sample_times: Vec<f32> = (0..8500).map(|j| -2.0 + 4.0 * j as f32 / 8500.0).collect();
    let imported = gpu.memory_stats().imported;
    let got = gpu
        .sample_tracks(&tracks, &sample_times, SampleOptions::default())
        .unwrap();
    assert!(
        gpu.memory_stats().imported > imported,
        "the output was not imported"
    );
    assert_eq!(got.len(), 8_500_000);
    // Where the first chunk ends at the latest: one binding's worth of quaternions.
    let boundary = (gpu.device_info().max_storage_buffer_range as usize / 16).min(got.len() - 1000);
    let checked = (0..got.len())
        .step_by(4999)
        .chain(boundary - 1000..boundary + 1000)
        .chain([got.len() - 1]);
    for i in checked {
        let (k, j) = (i % 1000, i / 1000);
        let want = cs::sample_tracks_at(&tracks, &[k as u32], &[sample_times[j]], SampleOptions::default())
            .unwrap()[0];
        assert!(
            diff_up_to_sign(got[i], want.as_dquat()) <= 2e-6,
            "[{i}]: {} vs {want}",
            got[i]
        );
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn extreme_sample_times_give_the_end_keys() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(24);
    let (mut times, mut keys) = random_tracks(&mut r, 30, 50);
    // A tiny span: the spacing guess overflows to infinity.
    times.push(vec![0.0, 1e-30, 2e-30]);
    keys.push((0..3).map(|_| random_quat(&mut r)).collect());
    let tracks = build(&times, &keys);
    let sample_times = [-f32::MAX, -1e30, -1e10, 1e10, 1e30, f32::MAX, 0.0, 1e-30, 1.5e-30];
    for extrapolation in [Extrapolation::Clamp, Extrapolation::Loop] {
        let opts = SampleOptions {
            extrapolation,
            ..SampleOptions::default()
        };
        let got = gpu.sample_tracks(&tracks, &sample_times, opts).unwrap();
        let cpu = cs::sample_tracks(&tracks, &sample_times, opts).unwrap();
        for (j, t) in sample_times.iter().enumerate() {
            for k in 0..tracks.len() {
                let i = j * tracks.len() + k;
                let (kt, kq) = tracks.track(k).unwrap();
                if extrapolation == Extrapolation::Clamp && (*t <= kt[0] || *t >= kt[kt.len() - 1]) {
                    let end = if *t <= kt[0] { kq[0] } else { kq[kq.len() - 1] };
                    assert_eq!(got[i], end, "t = {t}, track {k}");
                }
                assert!(
                    diff_up_to_sign(got[i], cpu[i].as_dquat()) <= 2e-6,
                    "{extrapolation:?} t = {t}, track {k}: {} vs {}",
                    got[i],
                    cpu[i]
                );
            }
        }
    }
    assert_no_validation_errors(gpu);
}
