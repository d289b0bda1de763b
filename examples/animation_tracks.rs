//! Samples rotation tracks for a small skeleton at 60 frames and builds T * R * S pose matrices,
//! checking one sample against the CPU reference, then plays the clip frame by frame from tracks
//! uploaded once. Run:
//! `cargo run --release --example animation_tracks`.

use glam::{Quat, Vec3};
use vkxform::{RotationTracks, SampleOptions, TransformTracks, Vec3Tracks};

fn main() -> Result<(), vkxform::Error> {
    let gpu = vkxform::Gpu::new()?;
    let bones = 64;
    let times: Vec<f32> = (0..5).map(|k| k as f32 * 0.25).collect();
    let rot_keys: Vec<Vec<Quat>> = (0..bones)
        .map(|b| {
            (0..5)
                .map(|k| Quat::from_rotation_y((b * k) as f32 * 0.1))
                .collect()
        })
        .collect();
    let rotations = RotationTracks::new(rot_keys.iter().map(|k| (&times[..], &k[..])))?;
    let moves: Vec<Vec<Vec3>> = (0..bones)
        .map(|b| vec![Vec3::ZERO, Vec3::new(b as f32, 0.0, 0.0)])
        .collect();
    let two = [0.0f32, 1.0];
    let translations = Vec3Tracks::new(moves.iter().map(|k| (&two[..], &k[..])))?;
    let scales = Vec3Tracks::new((0..bones).map(|_| (&two[..1], &[Vec3::ONE][..])))?;
    let tracks = TransformTracks::new(rotations.clone(), translations, scales)?;

    let frames: Vec<f32> = (0..60).map(|f| f as f32 / 60.0).collect();
    let quats = gpu.sample_tracks(&rotations, &frames, SampleOptions::default())?;
    let poses = gpu.sample_poses(&tracks, &frames, SampleOptions::default())?;
    let cpu = vkxform::cpu::sample::sample_tracks(&rotations, &frames, SampleOptions::default())?;
    let k = 30 * bones + 7; // frame 30, bone 7
    println!("bone 7 at t = 0.5: GPU {} / CPU {}", quats[k], cpu[k]);
    println!("pose matrix:\n{}", poses[k]);

    // Playback: upload the tracks once, then sample one frame at a time into a device buffer.
    let uploaded = gpu.upload_transform_tracks(&tracks)?;
    let mut frame_poses = gpu.buffer::<glam::Mat4>(bones)?;
    for f in &frames {
        gpu.sample_uploaded_poses_buf(&uploaded, &[*f], SampleOptions::default(), &mut frame_poses)?;
    }
    let last = frame_poses.read()?;
    assert_eq!(last[7], poses[59 * bones + 7]);
    println!("frame 59, bone 7 from the uploaded tracks matches");
    Ok(())
}
