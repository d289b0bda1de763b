//! The bad-input contract of every registered operation, as a property: on random lengths and
//! on values that include NaN, infinities, huge and subnormal numbers and zero quaternions, a
//! call never panics, fails exactly when the CPU reference fails, with the same argument and
//! index, leaves `out` untouched when it fails, and otherwise matches the reference where the
//! reference is finite.
mod characters;
mod common;
mod contract_coords;

use common::*;
use glam::{Mat4, Quat, Vec3, Vec3A, Vec4};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRng, TestRunner};
use std::panic::{catch_unwind, AssertUnwindSafe};
use vkxform::cpu::{layouts as cl, quat as cq, sample as cs, slerp as csl};
use vkxform::{cpu, Error, Gpu, RotationTracks, SampleOptions, OPERATIONS};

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
fn named(e: &Error) -> Result<(String, Option<usize>), TestCaseError> {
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
            prop_assert_eq!(named(g)?, named(w)?, "{}: {} / reference: {}", name, g, w);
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

fn floats<T: bytemuck::Pod>(v: &[T]) -> &[f32] {
    bytemuck::cast_slice(v)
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
                (Err(g), Err(w)) => prop_assert_eq!(named(&g)?, named(&w)?),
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
