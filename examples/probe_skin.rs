use std::time::Instant;
use vkxform::{cpu, Gpu, SkinOptions};
fn main() {
    let gpu = Gpu::new().unwrap();
    let n = 1_000_000usize;
    let k = 64usize;
    let parents: Vec<Option<usize>> = (0..k).map(|j| (j > 0).then(|| j - 1)).collect();
    let skel = vkxform::Skeleton::new(&parents).unwrap();
    let m: Vec<glam::Mat4> = (0..k)
        .map(|i| {
            glam::Mat4::from_rotation_translation(
                glam::Quat::from_rotation_y(i as f32),
                glam::Vec3::splat(i as f32),
            )
        })
        .collect();
    let skin = vkxform::Skin::new(&skel, &(0..k).collect::<Vec<_>>(), &m).unwrap();
    let mut s = 12345u64;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let p: Vec<glam::Vec3> = (0..n).map(|_| glam::Vec3::new(rnd(), rnd(), rnd())).collect();
    let idx: Vec<[u16; 4]> = (0..n)
        .map(|v| {
            let j = (v * k / n) as u16;
            [j, (j + 1) % k as u16, (j + 2) % k as u16, (j + 3) % k as u16]
        })
        .collect();
    let w: Vec<glam::Vec4> = (0..n).map(|_| glam::Vec4::new(0.5, 0.3, 0.15, 0.05)).collect();
    let mesh = vkxform::SkinnedMesh::new(
        p.clone(),
        None,
        vkxform::JointStorage::U16(idx.clone()),
        w.clone(),
        k,
    )
    .unwrap();
    let gskin = gpu.upload_skin(&skel, &skin, &mesh).unwrap();
    let pal = gpu.buffer_from(&m).unwrap();
    let opts = SkinOptions::default();
    let mut out = vec![glam::Vec3::ZERO; n];
    let mut dst = gpu.buffer::<glam::Vec3>(n).unwrap();
    let (mut bg, mut b1, mut bv) = (1e9f64, 1e9f64, 1e9f64);
    for _ in 0..15 {
        let t = Instant::now();
        gpu.skin_uploaded_points_buf(&gskin, &pal, opts, &mut dst)
            .unwrap();
        bg = bg.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        gpu.skin_uploaded_points_buf(&gskin, &pal, opts, &mut dst)
            .unwrap();
        bv = bv.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        cpu::skin::skin_points_into(&p, (&idx).into(), &w, &m, opts, &mut out).unwrap();
        b1 = b1.min(t.elapsed().as_secs_f64());
    }
    println!(
        "best: gpu {:.2} ms, variant {:.2} ms, glam {:.2}: {:.2}x {:.2}x",
        bg * 1e3,
        bv * 1e3,
        b1 * 1e3,
        b1 / bg,
        b1 / bv
    );
}
