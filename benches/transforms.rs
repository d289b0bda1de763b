//! Criterion benchmarks of the operations `vkxform bench` measures: the GPU (plain API and
//! resident buffers) against glam on one thread. `cargo bench`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::{Mat4, Quat, Vec3};
use vkxform::{Gpu, RotationTracks, SampleOptions};

fn points(n: usize) -> Vec<Vec3> {
    (0..n)
        .map(|i| Vec3::new((i % 1000) as f32, (i / 1000 % 1000) as f32, (i % 7) as f32))
        .collect()
}

fn quats(n: usize, seed: u32) -> Vec<Quat> {
    (0..n)
        .map(|i| {
            let a = (i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed) as f32 / u32::MAX as f32;
            Quat::from_axis_angle(Vec3::new(a, 1.0 - a, 0.5).normalize(), a * 6.0)
        })
        .collect()
}

fn gpu() -> Gpu {
    Gpu::new().expect("a Vulkan device (apt-get install mesa-vulkan-drivers)")
}

fn affine_and_rotate(c: &mut Criterion) {
    let gpu = gpu();
    let m = Mat4::from_scale_rotation_translation(Vec3::splat(2.0), Quat::from_rotation_y(0.5), Vec3::ONE);
    let q = Quat::from_rotation_x(0.3);
    let mut group = c.benchmark_group("affine_rotate");
    group.sample_size(10);
    for n in [1 << 16, 1 << 20] {
        let p = points(n);
        let src = gpu.buffer_from(&p).unwrap();
        let mut dst = gpu.buffer::<Vec3>(n).unwrap();
        let mut out = vec![Vec3::ZERO; n];
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::new("affine_gpu_plain", n), &p, |b, p| {
            b.iter(|| gpu.transform_points(&m, p).unwrap())
        });
        group.bench_function(BenchmarkId::new("affine_gpu_resident", n), |b| {
            b.iter(|| gpu.transform_points_buf(&m, &src, &mut dst).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("affine_glam_1t", n), &p, |b, p| {
            b.iter(|| {
                out.iter_mut()
                    .zip(p)
                    .for_each(|(o, x)| *o = m.transform_point3(*x))
            })
        });
        group.bench_with_input(BenchmarkId::new("rotate_gpu_plain", n), &p, |b, p| {
            b.iter(|| gpu.rotate_vectors(q, p).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("rotate_glam_1t", n), &p, |b, p| {
            b.iter(|| out.iter_mut().zip(p).for_each(|(o, x)| *o = q * *x))
        });
    }
    group.finish();
}

fn slerp_and_sample(c: &mut Criterion) {
    let gpu = gpu();
    let mut group = c.benchmark_group("slerp_sample");
    group.sample_size(10);
    let n = 1 << 18;
    let (a, b) = (quats(n, 1), quats(n, 2));
    let t: Vec<f32> = (0..n).map(|i| (i % 100) as f32 / 100.0).collect();
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("slerp_gpu_plain", |bch| {
        bch.iter(|| gpu.slerp_each(&a, &b, &t).unwrap())
    });
    group.bench_function("slerp_glam_1t", |bch| {
        bch.iter(|| (0..n).map(|i| a[i].slerp(b[i], t[i])).collect::<Vec<_>>())
    });
    let keys = quats(100 * 1000, 3);
    let times: Vec<f32> = (0..1000).map(|k| k as f32 * 0.04).collect();
    let tracks =
        RotationTracks::new((0..100).map(|i| (&times[..], &keys[i * 1000..(i + 1) * 1000]))).unwrap();
    let at: Vec<f32> = (0..n / 100).map(|j| j as f32 * 0.015).collect();
    group.bench_function("sample_gpu_plain", |bch| {
        bch.iter(|| gpu.sample_tracks(&tracks, &at, SampleOptions::default()).unwrap())
    });
    group.bench_function("sample_cpu_1t", |bch| {
        bch.iter(|| vkxform::cpu::sample::sample_tracks(&tracks, &at, SampleOptions::default()).unwrap())
    });
    group.finish();
}

criterion_group!(benches, affine_and_rotate, slerp_and_sample);
criterion_main!(benches);
