//! Moves a million points by one rigid transform on the default Vulkan device and checks a few
//! against glam. Run: `cargo run --release --example transform_points`.

use glam::{Mat4, Quat, Vec3};

fn main() -> Result<(), vkxform::Error> {
    let gpu = vkxform::Gpu::new()?;
    println!("device: {}", gpu.device_info().name);
    let m = Mat4::from_rotation_translation(
        Quat::from_rotation_z(std::f32::consts::FRAC_PI_2),
        Vec3::new(1.0, 0.0, 0.0),
    );
    let points: Vec<Vec3> = (0..1_000_000)
        .map(|i| Vec3::new(i as f32 * 1e-3, 0.0, 1.0))
        .collect();
    let moved = gpu.transform_points(&m, &points)?;
    for i in [0, 1, 999_999] {
        println!(
            "{} -> {} (glam: {})",
            points[i],
            moved[i],
            m.transform_point3(points[i])
        );
    }
    Ok(())
}
