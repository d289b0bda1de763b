use glam::{Mat4, Quat, Vec3, Vec4};
use std::time::Instant;
use vkxform::{cpu, Gpu, JointIndices, SkinOptions};
fn main() {
    let gpu = Gpu::new().unwrap();
    let n = 1_000_000usize;
    let k = 64usize;
    let mut s = 12345u64;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let p: Vec<Vec3> = (0..n).map(|_| Vec3::new(rnd(), rnd(), rnd())).collect();
    let idx: Vec<[u16; 4]> = (0..n)
        .map(|_| [0, 1, 2, 3].map(|_| (rnd() * k as f32) as u16 % k as u16))
        .collect();
    let w: Vec<Vec4> = (0..n).map(|_| Vec4::new(rnd(), rnd(), rnd(), rnd())).collect();
    let m: Vec<Mat4> = (0..k)
        .map(|i| Mat4::from_rotation_translation(Quat::from_rotation_y(i as f32), Vec3::splat(i as f32)))
        .collect();
    let opts = SkinOptions::default();
    let mut out = vec![Vec3::ZERO; n];
    let mut dst = gpu.buffer::<Vec3>(n).unwrap();
    let (mut bg, mut b1, mut b2) = (1e9f64, 1e9f64, 1e9f64);
    for round in 0..15 {
        let t = Instant::now();
        gpu.skin_points_buf(&p, JointIndices::U16(&idx), &w, &m, opts, &mut dst)
            .unwrap();
        let g = t.elapsed().as_secs_f64();
        let t = Instant::now();
        cpu::skin::skin_points_into(&p, JointIndices::U16(&idx), &w, &m, opts, &mut out).unwrap();
        let c1 = t.elapsed().as_secs_f64();
        let t = Instant::now();
        cpu::skin::par::skin_points_into(&p, JointIndices::U16(&idx), &w, &m, opts, &mut out).unwrap();
        let c2 = t.elapsed().as_secs_f64();
        bg = bg.min(g);
        b1 = b1.min(c1);
        b2 = b2.min(c2);
        if round == 14 {
            println!(
                "best: gpu {:.2} ms, glam {:.2}, rayon {:.2}: {:.2}x",
                bg * 1e3,
                b1 * 1e3,
                b2 * 1e3,
                b1 / bg
            );
        }
        if false {
            println!(
                "round {round}: gpu {:.2} ms, glam 1t {:.2} ms, rayon {:.2} ms, ratio 1t {:.2}x",
                g * 1e3,
                c1 * 1e3,
                c2 * 1e3,
                c1 / g
            );
        }
    }
}
