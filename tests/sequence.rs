//! Recorded sequences: their results equal the same operations called one by one (and the CPU
//! references), runs with changed parameters follow them, empty and one-element shapes work,
//! and misuse is refused with errors naming the step and argument.

mod common;

use common::{
    assert_no_validation_errors, gpu, gpu_with, random_affine, random_points, random_quat, rng, test_options,
};
use glam::{Mat4, Quat, Vec3};
use rand::Rng;
use vkxform::{Error, RotationTracks, SampleOptions, Skeleton, TransformTracks, Vec3Tracks};

const JOINTS: usize = 64;

/// A tree of `n` joints: each joint's parent is one of the joints before it.
fn skeleton(n: usize) -> Skeleton {
    let mut r = rng(5);
    let parents: Vec<Option<usize>> = (0..n)
        .map(|j| if j == 0 { None } else { Some(r.gen_range(0..j)) })
        .collect();
    Skeleton::new(&parents).unwrap()
}

/// `n` joints' tracks of 12 keys over 0..2.2 s.
fn clip(n: usize) -> TransformTracks {
    let mut r = rng(6);
    let times: Vec<f32> = (0..12).map(|k| k as f32 * 0.2).collect();
    let rot: Vec<Vec<Quat>> = (0..n)
        .map(|_| (0..12).map(|_| random_quat(&mut r)).collect())
        .collect();
    let mut vecs = |base: f32| -> Vec<Vec<Vec3>> {
        (0..n)
            .map(|_| {
                (0..12)
                    .map(|_| Vec3::splat(base) + Vec3::new(r.gen(), r.gen(), r.gen()) * 0.5)
                    .collect()
            })
            .collect()
    };
    let (tr, sc) = (vecs(-0.25), vecs(0.75));
    TransformTracks::new(
        RotationTracks::new(rot.iter().map(|k| (&times[..], &k[..]))).unwrap(),
        Vec3Tracks::new(tr.iter().map(|k| (&times[..], &k[..]))).unwrap(),
        Vec3Tracks::new(sc.iter().map(|k| (&times[..], &k[..]))).unwrap(),
    )
    .unwrap()
}

fn frame_times(frame: usize, characters: usize) -> Vec<f32> {
    (0..characters)
        .map(|c| frame as f32 / 30.0 + c as f32 * 0.021 - 0.1)
        .collect()
}

#[track_caller]
fn assert_mats_near(what: &str, got: &[Mat4], want: &[Mat4], tol: f32) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            g.abs_diff_eq(*w, tol),
            "{what}, item {i}: {g} vs {w} (allowed {tol})"
        );
    }
}

fn invalid(e: &Error) -> (&str, Option<usize>) {
    match e {
        Error::InvalidInput { argument, index, .. } => (argument.as_str(), *index),
        e => panic!("not an input error: {e}"),
    }
}

#[test]
fn sample_then_hierarchy_equals_the_calls_one_by_one_and_follows_new_times() {
    let Some(gpu) = gpu() else { return };
    let (tracks, skel) = (clip(JOINTS), skeleton(JOINTS));
    let uploaded = gpu.upload_transform_tracks(&tracks).unwrap();
    let opts = SampleOptions::default();
    let characters = 100;
    let mut b = gpu.sequence();
    let times = b.times(characters).unwrap();
    let locals = b.sample_poses(&uploaded, times, opts).unwrap();
    let model = b.local_to_model(&skel, locals).unwrap();
    let mut seq = b.build().unwrap();
    assert_eq!(seq.len(), 2);
    for frame in [0, 1, 2, 40, 1] {
        let t = frame_times(frame, characters);
        seq.set_times(times, &t).unwrap();
        seq.run().unwrap();
        let want_locals = gpu.sample_uploaded_poses(&uploaded, &t, opts).unwrap();
        let want_model = gpu.local_to_model(&skel, &want_locals).unwrap();
        assert_eq!(
            seq.read(locals).unwrap(),
            want_locals,
            "frame {frame}: sampled poses"
        );
        assert_mats_near(
            &format!("frame {frame}: model"),
            &seq.read(model).unwrap(),
            &want_model,
            0.0,
        );
        let cpu_locals = vkxform::cpu::sample::sample_poses(&tracks, &t, opts).unwrap();
        let cpu_model = vkxform::cpu::hierarchy::local_to_model(&skel, &cpu_locals).unwrap();
        assert_mats_near(
            &format!("frame {frame}: model vs CPU"),
            &seq.read(model).unwrap(),
            &cpu_model,
            1e-3,
        );
    }
    assert_no_validation_errors(gpu);
}

#[test]
fn rotations_and_points_with_a_matrix_set_per_frame() {
    let Some(gpu) = gpu() else { return };
    let tracks = clip(7);
    let rotations = gpu.upload_tracks(tracks.rotations()).unwrap();
    let pts = random_points(3, 1003, 10.0);
    let points = gpu.buffer_from(&pts).unwrap();
    let mut r = rng(9);
    let m0 = random_affine(&mut r);
    let opts = SampleOptions::default();
    let mut b = gpu.sequence();
    let times = b.times(3).unwrap();
    let q = b.sample_tracks(&rotations, times, opts).unwrap();
    let input = b.input(&points).unwrap();
    let world = b.transform_points(&m0, input).unwrap();
    let twice = b.transform_points(&m0, world).unwrap();
    let mut seq = b.build().unwrap();
    seq.set_times(times, &[0.1, 0.5, 3.0]).unwrap();
    seq.run().unwrap();
    assert_eq!(
        seq.read(q).unwrap(),
        gpu.sample_uploaded_tracks(&rotations, &[0.1, 0.5, 3.0], opts)
            .unwrap()
    );
    let w0 = gpu.transform_points(&m0, &pts).unwrap();
    assert_eq!(seq.read(world).unwrap(), w0);
    assert_eq!(seq.read(twice).unwrap(), gpu.transform_points(&m0, &w0).unwrap());
    // A new matrix for the first step only, then a run without changes.
    let m1 = random_affine(&mut r);
    seq.set_matrix(world, &m1).unwrap();
    for _ in 0..2 {
        seq.run().unwrap();
        let w1 = gpu.transform_points(&m1, &pts).unwrap();
        assert_eq!(seq.read(world).unwrap(), w1);
        assert_eq!(seq.read(twice).unwrap(), gpu.transform_points(&m0, &w1).unwrap());
    }
    let mut out = vec![Vec3::ZERO; pts.len()];
    seq.read_into(world, &mut out).unwrap();
    assert_eq!(out, gpu.transform_points(&m1, &pts).unwrap());
    assert_no_validation_errors(gpu);
}

#[test]
fn empty_and_one_element_sequences() {
    let Some(gpu) = gpu() else { return };
    let (tracks, skel) = (clip(1), skeleton(1));
    let uploaded = gpu.upload_transform_tracks(&tracks).unwrap();
    let opts = SampleOptions::default();
    // No steps at all.
    let mut seq = gpu.sequence().build().unwrap();
    assert!(seq.is_empty());
    seq.run().unwrap();
    // No times: empty results.
    let mut b = gpu.sequence();
    let none = b.times(0).unwrap();
    let locals = b.sample_poses(&uploaded, none, opts).unwrap();
    let model = b.local_to_model(&skel, locals).unwrap();
    let mut seq = b.build().unwrap();
    seq.set_times(none, &[]).unwrap();
    seq.run().unwrap();
    assert!(seq.read(model).unwrap().is_empty());
    // One joint at one time.
    let mut b = gpu.sequence();
    let one = b.times(1).unwrap();
    let locals = b.sample_poses(&uploaded, one, opts).unwrap();
    let model = b.local_to_model(&skel, locals).unwrap();
    let mut seq = b.build().unwrap();
    seq.set_times(one, &[0.3]).unwrap();
    seq.run().unwrap();
    let want = gpu.sample_uploaded_poses(&uploaded, &[0.3], opts).unwrap();
    assert_eq!(seq.read(model).unwrap(), want, "a root keeps its local transform");
    assert_no_validation_errors(gpu);
}

#[test]
fn misuse_is_refused_naming_the_step() {
    let Some(gpu) = gpu() else { return };
    let (tracks, skel) = (clip(JOINTS), skeleton(JOINTS));
    let uploaded = gpu.upload_transform_tracks(&tracks).unwrap();
    let rotations = gpu.upload_tracks(tracks.rotations()).unwrap();
    let opts = SampleOptions::default();
    let pts = gpu.buffer_from(&[Vec3::ONE; 5]).unwrap();
    let mut b = gpu.sequence();
    let times = b.times(4).unwrap();
    // Rotation tracks cannot be sampled as poses.
    let e = b.sample_poses(&rotations, times, opts).unwrap_err();
    assert_eq!(invalid(&e), ("steps[0].tracks", None), "{e}");
    // Cubic splines need tangents.
    let cubic = SampleOptions {
        interpolation: vkxform::Interpolation::CubicSpline,
        ..opts
    };
    let e = b.sample_poses(&uploaded, times, cubic).unwrap_err();
    assert_eq!(invalid(&e).0, "steps[0].opts", "{e}");
    let q = b.sample_tracks(&rotations, times, opts).unwrap();
    let locals = b.sample_poses(&uploaded, times, opts).unwrap();
    // Not whole poses of a 65-joint skeleton.
    let e = b.local_to_model(&skeleton(JOINTS + 1), locals).unwrap_err();
    assert_eq!(invalid(&e).0, "steps[2].locals", "{e}");
    // A non-affine matrix.
    let input = b.input(&pts).unwrap();
    let e = b
        .transform_points(&Mat4::from_cols_array(&[1.0; 16]), input)
        .unwrap_err();
    assert_eq!(invalid(&e).0, "steps[2].m", "{e}");
    // Handles of another sequence.
    let mut other = gpu.sequence();
    let other_times = other.times(4).unwrap();
    let e = b.sample_poses(&uploaded, other_times, opts).unwrap_err();
    assert_eq!(invalid(&e).0, "steps[2].times", "{e}");
    let model = b.local_to_model(&skel, locals).unwrap();
    let world = b.transform_points(&Mat4::IDENTITY, input).unwrap();
    let mut seq = b.build().unwrap();
    // Parameters: length, finiteness, the wrong kind of step.
    let e = seq.set_times(times, &[0.0; 3]).unwrap_err();
    assert_eq!(invalid(&e).0, "times", "{e}");
    let e = seq.set_times(times, &[0.0, 1.0, f32::INFINITY, 2.0]).unwrap_err();
    assert_eq!(invalid(&e), ("times", Some(2)), "{e}");
    let e = seq.set_times(other_times, &[0.0; 4]).unwrap_err();
    assert_eq!(invalid(&e).0, "times", "{e}");
    let e = seq
        .set_matrix(world, &Mat4::from_cols_array(&[f32::NAN; 16]))
        .unwrap_err();
    assert_eq!(invalid(&e).0, "steps[3].m", "{e}");
    let e = seq.read(input).unwrap_err();
    assert_eq!(invalid(&e).0, "value", "{e}");
    let e = seq.read_into(q, &mut [Quat::IDENTITY; 3]).unwrap_err();
    assert_eq!(invalid(&e).0, "out", "{e}");
    seq.run().unwrap();
    assert_eq!(seq.read(model).unwrap().len(), 4 * JOINTS);
    drop(seq);
    drop(other);
    // Buffers and tracks of another Gpu.
    let Some(second) = gpu_with(test_options()) else {
        return;
    };
    let mut b = second.sequence();
    let t = b.times(1).unwrap();
    let e = b.sample_poses(&uploaded, t, opts).unwrap_err();
    assert_eq!(invalid(&e).0, "steps[0].tracks", "{e}");
    let e = b.input(&pts).unwrap_err();
    assert_eq!(invalid(&e).0, "input", "{e}");
    drop(b);
    assert_no_validation_errors(&second);
    assert_no_validation_errors(gpu);
}

#[test]
fn a_bad_input_element_fails_the_run_naming_step_and_index() {
    let Some(gpu) = gpu() else { return };
    let skel = skeleton(8);
    let mut r = rng(11);
    let mut mats: Vec<Mat4> = (0..8 * 3).map(|_| random_affine(&mut r)).collect();
    let good = mats.clone();
    mats[13].w_axis.x = f32::NAN;
    let mut buf = gpu.buffer_from(&mats).unwrap();
    {
        let mut b = gpu.sequence();
        let locals = b.input(&buf).unwrap();
        let model = b.local_to_model(&skel, locals).unwrap();
        let mut seq = b.build().unwrap();
        let e = seq.run().unwrap_err();
        assert_eq!(invalid(&e), ("steps[0].locals", Some(13)), "{e}");
        assert!(e.to_string().contains("local_to_model"), "{e}");
        let _ = model;
    }
    buf.write(&good).unwrap();
    let mut b = gpu.sequence();
    let locals = b.input(&buf).unwrap();
    let model = b.local_to_model(&skel, locals).unwrap();
    let mut seq = b.build().unwrap();
    seq.run().unwrap();
    assert_eq!(
        seq.read(model).unwrap(),
        gpu.local_to_model(&skel, &good).unwrap()
    );
    assert_no_validation_errors(gpu);
}

#[test]
fn sequences_on_several_threads_share_one_gpu() {
    let Some(gpu) = gpu() else { return };
    let (tracks, skel) = (clip(JOINTS), skeleton(JOINTS));
    let uploaded = gpu.upload_transform_tracks(&tracks).unwrap();
    let opts = SampleOptions::default();
    let me = std::thread::current().name().unwrap_or("seq").to_string();
    std::thread::scope(|s| {
        for k in 0..3 {
            let (uploaded, skel) = (&uploaded, &skel);
            std::thread::Builder::new()
                .name(format!("{me}/{k}"))
                .spawn_scoped(s, move || {
                    let mut b = gpu.sequence();
                    let times = b.times(10).unwrap();
                    let locals = b.sample_poses(uploaded, times, opts).unwrap();
                    let model = b.local_to_model(skel, locals).unwrap();
                    let mut seq = b.build().unwrap();
                    for frame in 0..5 {
                        let t = frame_times(frame + 7 * k, 10);
                        seq.set_times(times, &t).unwrap();
                        seq.run().unwrap();
                        let want = gpu
                            .local_to_model(skel, &gpu.sample_uploaded_poses(uploaded, &t, opts).unwrap())
                            .unwrap();
                        assert_eq!(seq.read(model).unwrap(), want);
                    }
                })
                .unwrap();
        }
    });
    assert_no_validation_errors(gpu);
}
