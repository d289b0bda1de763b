//! Skinning meshes whose per-vertex data exceed one storage binding (128 MiB on lavapipe) or
//! the memory budget: the vertex data are streamed with the chunks, instance after instance,
//! so chunks wrap round the mesh and quads of items straddle two instances. Every form is
//! checked against the f64 reference, with more workgroups than one dispatch allows, and the
//! tiny meshes whose quads span several instances; and clip evaluation of such a mesh.
mod common;
mod skin_inputs;

use common::*;
use glam::{DMat4, DVec3, Mat4, Quat, Vec3, Vec4};
use rayon::prelude::*;
use skin_inputs::*;
use vkxform::cpu::{clip as cc, skin as cs};
use vkxform::{
    AccessPath, Channel, ChannelData, Clip, ClipOptions, GpuOptions, Interpolation, JointIndices,
    JointStorage, MemoryStrategy, ShaderVariant, Skeleton, Skin, SkinMethod, SkinOptions, SkinnedMesh, Trs,
};

/// Largest |got - f64 reference| of each instance relative to the instance's extent, computed
/// on all cores without keeping the reference.
fn worst_positions(
    got: &[Vec3],
    p: &[Vec3],
    idx: JointIndices<'_>,
    w: &[Vec4],
    m: &[Mat4],
    opts: SkinOptions,
) -> f64 {
    let v = p.len();
    let joints = m.len() / opts.instances;
    assert_eq!(got.len(), v * opts.instances);
    (0..opts.instances)
        .map(|c| {
            let md: Vec<DMat4> = m[c * joints..(c + 1) * joints]
                .iter()
                .map(Mat4::as_dmat4)
                .collect();
            let (diff, extent) = got[c * v..(c + 1) * v]
                .par_iter()
                .enumerate()
                .map(|(k, g)| {
                    let want = cs::exact::skin_vertex(&md, idx.get(k), w[k], p[k], opts.method, false);
                    (
                        (g.as_dvec3() - want).abs().max_element(),
                        want.abs().max_element(),
                    )
                })
                .reduce(|| (0.0, 1e-30), |a, b| (a.0.max(b.0), a.1.max(b.1)));
            diff / extent
        })
        .fold(0.0, f64::max)
}

/// Largest normal error in units of 4 eps times the blend's condition number (the bound of the
/// skinning tests), against the f64 reference.
fn worst_normals(
    got: &[Vec3],
    n: &[Vec3],
    idx: JointIndices<'_>,
    w: &[Vec4],
    m: &[Mat4],
    opts: SkinOptions,
) -> f64 {
    let want: Vec<DVec3> = cs::exact::skin(n, idx, w, m, opts, true).unwrap();
    let (v, k) = (n.len(), m.len() / opts.instances);
    (0..got.len())
        .map(|q| {
            let c = q / v;
            let cond = condition(&m[c * k..(c + 1) * k], idx.get(q % v), w[q % v]);
            (got[q].as_dvec3() - want[q]).abs().max_element() / (4.0 * cond * f64::from(f32::EPSILON))
        })
        .fold(0.0, f64::max)
}

/// 3.6 MB of vertex data against a 3 MB budget (which the data bound whole cannot fit): the
/// vertices are streamed, with chunks that do not divide the mesh, 3 instances, u8 and u16
/// indices, both methods, positions and normals, every form; on contexts with at most 3
/// workgroups per dispatch, with one item per invocation on descriptors, and with staged
/// memory.
#[test]
fn a_mesh_past_the_memory_budget_streams_its_vertices() {
    let (v, k, inst) = (100_003usize, 64usize, 3usize);
    let (p, n, idx16, w) = mesh(11, v, k);
    let idx8: Vec<[u8; 4]> = idx16.iter().map(|i| i.map(|j| j as u8)).collect();
    let m = joint_matrices(12, k * inst, true);
    let contexts = [
        GpuOptions::default(),
        GpuOptions {
            max_workgroups_per_dispatch: Some(3),
            ..GpuOptions::default()
        },
        GpuOptions {
            variant: ShaderVariant::Lane,
            access: AccessPath::Descriptors,
            ..GpuOptions::default()
        },
        GpuOptions {
            memory: MemoryStrategy::Staging,
            ..GpuOptions::default()
        },
    ];
    for (k_ctx, o) in contexts.into_iter().enumerate() {
        // Every method and index width on the first context; the others take the first.
        let cases = if k_ctx == 0 { 2 } else { 1 };
        let label = format!(
            "{:?} {:?} {:?} {:?}",
            o.max_workgroups_per_dispatch, o.variant, o.access, o.memory
        );
        let Some(gpu) = gpu_with(GpuOptions {
            memory_budget: 3 << 20,
            max_workgroups_per_dispatch: o.max_workgroups_per_dispatch,
            variant: o.variant,
            access: o.access,
            memory: o.memory,
            ..test_options()
        }) else {
            return;
        };
        for method in [SkinMethod::Linear, SkinMethod::DualQuaternion]
            .into_iter()
            .take(cases)
        {
            let opts = SkinOptions {
                method,
                instances: inst,
            };
            for idx in [JointIndices::U16(&idx16), JointIndices::U8(&idx8)]
                .into_iter()
                .take(cases)
            {
                let got = gpu.skin_points(&p, idx, &w, &m, opts).unwrap();
                let e = worst_positions(&got, &p, idx, &w, &m, opts);
                println!("{label} {method:?}: positions {e:.2e} of the extent");
                assert!(e < 1e-6, "{label} {method:?}: {e:e}");
                let mut into = vec![Vec3::ZERO; got.len()];
                gpu.skin_points_into(&p, idx, &w, &m, opts, &mut into).unwrap();
                assert_eq!(into, got);
                let mut dst = gpu.buffer(got.len()).unwrap();
                gpu.skin_points_buf(&p, idx, &w, &m, opts, &mut dst).unwrap();
                assert_eq!(dst.read().unwrap(), got);
                let normals = gpu.skin_normals(&n, idx, &w, &m, opts).unwrap();
                let r = worst_normals(&normals, &n, idx, &w, &m, opts);
                println!("{label} {method:?}: normals {r:.2} x 4 eps x condition number");
                // Dual-quaternion normals pass through a matrix-to-quaternion conversion, a
                // blend and two normalisations: on this mesh the kernel reaches 4.9 eps with
                // the data bound whole too (the same bits as streamed), so 8 eps.
                let bound = if method == SkinMethod::Linear { 1.0 } else { 2.0 };
                assert!(r < bound, "{label} {method:?} normals: {r}");
            }
        }
        // A bad influence past the first chunk is still named by its vertex, and the caller's
        // output is left as it was.
        let mut bad = idx16.clone();
        bad[77_777][2] = k as u16;
        let opts = SkinOptions {
            instances: inst,
            ..SkinOptions::default()
        };
        let mut into = vec![Vec3::splat(7.0); v * inst];
        let e = gpu
            .skin_points_into(&p, JointIndices::U16(&bad), &w, &m, opts, &mut into)
            .unwrap_err();
        match e {
            vkxform::Error::InvalidInput { argument, index, .. } => {
                assert_eq!((argument.as_str(), index), ("joint_indices", Some(77_777)));
            }
            other => panic!("expected InvalidInput, got {other}"),
        }
        assert!(into.iter().all(|x| *x == Vec3::splat(7.0)));
        assert_no_validation_errors(&gpu);
    }
}

/// Meshes of 1 to 3 vertices with many instances: every quad of items spans several instances.
#[test]
fn tiny_meshes_with_many_instances() {
    let Some(gpu) = gpu() else { return };
    for v in 1..=5usize {
        let (k, inst) = (3usize, 9usize);
        let (p, _, idx, w) = mesh(20 + v as u64, v, k);
        let m = joint_matrices(30, k * inst, true);
        let opts = SkinOptions {
            instances: inst,
            ..SkinOptions::default()
        };
        let got = gpu
            .skin_points(&p, JointIndices::U16(&idx), &w, &m, opts)
            .unwrap();
        let e = worst_positions(&got, &p, JointIndices::U16(&idx), &w, &m, opts);
        assert!(e < 1e-6, "{v} vertices: {e:e}");
    }
    assert_no_validation_errors(gpu);
}

/// 11,200,003 vertices: 134.4 MB of positions and 179 MB of weights, each past one 128 MiB
/// binding; two instances (22.4M items, more than one dispatch of single items covers, the
/// second instance starting mid-quad), from host slices and from an uploaded skin (bound in
/// place for one instance, copied into the chunks for two).
#[test]
fn a_mesh_larger_than_one_binding() {
    let Some(gpu) = gpu() else { return };
    let (v, k) = (11_200_003usize, 16usize);
    let (p, _, idx, w) = mesh(40, v, k);
    assert!(12 * v as u64 > 128 << 20);
    let m = joint_matrices(41, 2 * k, true);
    let opts = SkinOptions {
        instances: 2,
        ..SkinOptions::default()
    };
    let got = gpu
        .skin_points(&p, JointIndices::U16(&idx), &w, &m, opts)
        .unwrap();
    let e = worst_positions(&got, &p, JointIndices::U16(&idx), &w, &m, opts);
    println!("2 instances from the host: {e:.2e} of the extent");
    assert!(e < 1e-6, "2 instances: {e:e}");
    drop(got);
    let parents: Vec<Option<usize>> = (0..k).map(|j| j.checked_sub(1)).collect();
    let skeleton = Skeleton::new(&parents).unwrap();
    let skin = Skin::new(&skeleton, &(0..k).collect::<Vec<_>>(), &vec![Mat4::IDENTITY; k]).unwrap();
    let mesh = SkinnedMesh::new(p.clone(), None, JointStorage::U16(idx.clone()), w.clone(), k).unwrap();
    let uploaded = gpu.upload_skin(&skeleton, &skin, &mesh).unwrap();
    drop(mesh);
    for inst in [1usize, 2] {
        let opts = SkinOptions {
            instances: inst,
            ..SkinOptions::default()
        };
        let palette = gpu.buffer_from(&m[..k * inst]).unwrap();
        let got = gpu.skin_uploaded_points(&uploaded, &palette, opts).unwrap();
        let e = worst_positions(&got, &p, JointIndices::U16(&idx), &w, &m[..k * inst], opts);
        println!("{inst} instances uploaded: {e:.2e} of the extent");
        assert!(e < 1e-6, "{inst} instances uploaded: {e:e}");
    }
    assert_no_validation_errors(gpu);
}

/// Clip evaluation of a mesh of 8,388,609 vertices (134.2 MB of weights, past one 128 MiB
/// binding), three instances (the windows wrap round the mesh and straddle instances):
/// positions and normals into host slices and into device buffers, against the f64 reference.
#[test]
fn clip_evaluation_of_a_mesh_larger_than_one_binding() {
    let Some(gpu) = gpu() else { return };
    let (v, k) = (8_388_609usize, 6usize);
    assert!(16 * v as u64 > 128 << 20);
    let parents: Vec<Option<usize>> = (0..k).map(|j| j.checked_sub(1)).collect();
    let skeleton = Skeleton::new(&parents).unwrap();
    let rest: Vec<Trs> = (0..k)
        .map(|j| {
            Trs::new(
                Vec3::new(0.0, 0.3, 0.0),
                Quat::from_rotation_z(0.1 * j as f32),
                Vec3::ONE,
            )
        })
        .collect();
    let skin = Skin::new(&skeleton, &(0..k).collect::<Vec<_>>(), &vec![Mat4::IDENTITY; k]).unwrap();
    let key_times = vec![0.0, 1.0];
    let channels: Vec<(usize, ChannelData)> = (0..k)
        .map(|j| {
            let keys = vec![rest[j].rotation, Quat::from_rotation_x(0.2 + 0.1 * j as f32)];
            (
                j,
                ChannelData::Rotation(Channel::new(key_times.clone(), keys, Interpolation::Slerp)),
            )
        })
        .collect();
    let clip = Clip::new(None, &rest, &channels).unwrap();
    let (p, n, idx, w) = mesh(50, v, k);
    let mesh = SkinnedMesh::new(p, Some(n), JointStorage::U16(idx), w, k).unwrap();
    let times = [0.2f32, 0.5, 0.9];
    let opts = ClipOptions::default();
    let gclip = gpu.upload_clip(&clip).unwrap();
    let gskin = gpu.upload_skin(&skeleton, &skin, &mesh).unwrap();
    let (got_p, got_n) = gpu
        .evaluate_clip_with_normals(&gclip, &gskin, &times, opts)
        .unwrap();
    let want = cc::exact::evaluate_clip(&clip, &skeleton, &skin, &mesh, &times, opts, false).unwrap();
    let e = worst_of_extent(&got_p, &want, v);
    println!("positions {e:.2e} of the extent");
    assert!(e < 1e-6, "positions {e:e}");
    let mut dst = gpu.buffer::<Vec3>(times.len() * v).unwrap();
    gpu.evaluate_clip_buf(&gclip, &gskin, &times, opts, &mut dst)
        .unwrap();
    assert_eq!(dst.read().unwrap(), got_p);
    drop((want, got_p, dst));
    let want = cc::exact::evaluate_clip(&clip, &skeleton, &skin, &mesh, &times, opts, true).unwrap();
    let e = worst_of_extent(&got_n, &want, v);
    println!("normals {e:.2e}");
    // Rigid joints: normals as well conditioned as rotations.
    assert!(e < 1e-6, "normals {e:e}");
    assert_no_validation_errors(gpu);
}
