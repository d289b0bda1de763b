//! A LiDAR-sized tile at UTM coordinates streamed chunk by chunk through the f64 path: a
//! registration transform (a small rotation about the tile and a shift) keeps every point
//! within a fraction of a millimetre, where f32 alone loses centimetres. Then the same points
//! from ROS's ENU axes into Unity's. Run: `cargo run --release --example lidar_utm`.

use glam::{DMat4, DQuat, DVec3};
use vkxform::{Axes, LocalOrigin, LocalOriginTransform};

fn main() -> Result<(), vkxform::Error> {
    let gpu = vkxform::Gpu::new()?;
    let centre = DVec3::new(637_412.0, 5_213_456.0, 112.0);
    // 2M points on a 1 mm grid within +-100 m of the centre.
    let mut points: Vec<DVec3> = (0..2_000_000u64)
        .map(|i| {
            let h = i.wrapping_mul(0x9E37_79B9_7F4A_7C15);
            let mm = |shift: u32| ((h >> shift) % 200_001) as f64 * 1e-3 - 100.0;
            centre + DVec3::new(mm(0), mm(20), mm(40) * 0.1)
        })
        .collect();
    let original = points.clone();
    let m = DMat4::from_translation(DVec3::new(0.412, -0.25, 0.031))
        * DMat4::from_translation(centre)
        * DMat4::from_quat(DQuat::from_rotation_z(2e-3))
        * DMat4::from_translation(-centre);
    // As a file reader would: one transform, checked once, applied chunk after chunk.
    let mut t = LocalOriginTransform::new(&gpu, &m, LocalOrigin::Auto)?;
    for chunk in points.chunks_mut(250_000) {
        t.apply_in_place(chunk)?;
    }
    let worst = points
        .iter()
        .zip(&original)
        .map(|(g, p)| (*g - m.transform_point3(*p)).abs().max_element())
        .fold(0.0, f64::max);
    println!("largest error against f64: {:.4} mm", worst * 1e3);
    let enu_to_unity = Axes::RIGHT_Z_UP.to(&Axes::LEFT_Y_UP);
    let unity = gpu.transform_points_f64(&enu_to_unity.to_dmat4(), &points[..3])?;
    println!(
        "{} in ROS ENU is {} in Unity (a mirror: {})",
        points[0],
        unity[0],
        enu_to_unity.flips_handedness()
    );
    Ok(())
}
