//! Criterion benchmarks of the same operations as `vkxform bench`: the GPU plain API against
//! glam on one thread. `cargo bench`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::{Mat4, Quat, Vec3};

fn points(n: usize) -> Vec<Vec3> {
    (0..n)
        .map(|i| Vec3::new((i % 1000) as f32, (i / 1000 % 1000) as f32, (i % 7) as f32))
        .collect()
}

fn affine(c: &mut Criterion) {
    let gpu = vkxform::Gpu::new().expect("a Vulkan device (apt-get install mesa-vulkan-drivers)");
    let m = Mat4::from_scale_rotation_translation(Vec3::splat(2.0), Quat::from_rotation_y(0.5), Vec3::ONE);
    let mut group = c.benchmark_group("affine");
    group.sample_size(10);
    for n in [1 << 16, 1 << 20] {
        let p = points(n);
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::new("gpu_plain", n), &p, |b, p| {
            b.iter(|| gpu.transform_points(&m, p).unwrap())
        });
        let mut out = vec![Vec3::ZERO; n];
        group.bench_with_input(BenchmarkId::new("glam_1t", n), &p, |b, p| {
            b.iter(|| {
                for (o, q) in out.iter_mut().zip(p) {
                    *o = m.transform_point3(*q);
                }
            })
        });
    }
    group.finish();
}

criterion_group!(benches, affine);
criterion_main!(benches);
