//! A per-frame loop over a recorded sequence: 100 characters share one 64-joint clip, each at
//! its own time; every frame samples all their poses, composes them to model space and moves a
//! point cloud (a prop, say) by a matrix that changes every frame, as one submission with one
//! wait. The sequence is recorded once; each frame only sets its times and its matrix. Run:
//! `cargo run --release --example per_frame_sequence`.

use glam::{Mat4, Quat, Vec3};
use vkxform::{RotationTracks, SampleOptions, Skeleton, TransformTracks, Vec3Tracks};

fn main() -> Result<(), vkxform::Error> {
    let gpu = vkxform::Gpu::new()?;
    let (joints, characters) = (64, 100);

    // A chain-like skeleton and a one-second clip of 5 keys per joint.
    let parents: Vec<Option<usize>> = (0..joints).map(|j| (j > 0).then(|| (j - 1) * 3 / 4)).collect();
    let skeleton = Skeleton::new(&parents)?;
    let times: Vec<f32> = (0..5).map(|k| k as f32 * 0.25).collect();
    let rot_keys: Vec<Vec<Quat>> = (0..joints)
        .map(|j| {
            (0..5)
                .map(|k| Quat::from_rotation_z((j + k) as f32 * 0.05))
                .collect()
        })
        .collect();
    let offsets: Vec<Vec<Vec3>> = (0..joints).map(|_| vec![Vec3::new(0.0, 0.3, 0.0)]).collect();
    let ones: Vec<Vec<Vec3>> = (0..joints).map(|_| vec![Vec3::ONE]).collect();
    let tracks = TransformTracks::new(
        RotationTracks::new(rot_keys.iter().map(|k| (&times[..], &k[..])))?,
        Vec3Tracks::new(offsets.iter().map(|k| (&times[..1], &k[..])))?,
        Vec3Tracks::new(ones.iter().map(|k| (&times[..1], &k[..])))?,
    )?;
    let clip = gpu.upload_transform_tracks(&tracks)?;
    let prop: Vec<Vec3> = (0..1000).map(|i| Vec3::new(i as f32 * 0.01, 0.0, 0.0)).collect();
    let prop = gpu.buffer_from(&prop)?;

    // Record once.
    let mut b = gpu.sequence();
    let frame_times = b.times(characters)?;
    let locals = b.sample_poses(&clip, frame_times, SampleOptions::default())?;
    let model = b.local_to_model(&skeleton, locals)?;
    let prop_in = b.input(&prop)?;
    let prop_world = b.transform_points(&Mat4::IDENTITY, prop_in)?;
    let mut seq = b.build()?;

    // Run every frame with new parameters.
    let mut poses = vec![Mat4::IDENTITY; model.len()];
    let mut moved = vec![Vec3::ZERO; prop_world.len()];
    for frame in 0..60 {
        let now = frame as f32 / 60.0;
        let t: Vec<f32> = (0..characters).map(|c| (now + c as f32 * 0.01) % 1.0).collect();
        seq.set_times(frame_times, &t)?;
        seq.set_matrix(prop_world, &Mat4::from_translation(Vec3::new(0.0, now, 0.0)))?;
        seq.run()?;
        seq.read_into(model, &mut poses)?;
        seq.read_into(prop_world, &mut moved)?;
    }
    // The last frame against the operations called one by one.
    let t: Vec<f32> = (0..characters)
        .map(|c| (59.0 / 60.0 + c as f32 * 0.01) % 1.0)
        .collect();
    let want = gpu.local_to_model(
        &skeleton,
        &gpu.sample_uploaded_poses(&clip, &t, SampleOptions::default())?,
    )?;
    assert_eq!(poses, want);
    println!(
        "character 99, last joint: {:?}; prop point 10: {:?}",
        poses[99 * joints + joints - 1].w_axis,
        moved[10]
    );
    Ok(())
}
