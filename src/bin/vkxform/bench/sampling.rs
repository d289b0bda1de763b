//! The sampling scenarios: `sample` and `sample_uneven`, 1,000 rotation tracks of 1,000 keys
//! sampled at n / 1,000 times each.

use super::accuracy::quat_dist;
use super::inputs::{host_vec, points, unit_quats};
use super::measure::{Measured, Row};
use crate::CliResult;
use glam::Quat;
use vkxform::{cpu, Gpu, RotationTracks, SampleOptions};

/// Tracks of the sampling scenarios.
pub(crate) const TRACKS: usize = 1000;

/// Keys per track.
const KEYS: usize = 1000;

/// 1,000 tracks of 1,000 keys, sampled at n / 1,000 times spread over (and past) their range.
/// Keys are 0.04 s apart (25 fps), or with `uneven` each track's key times are moved by up to
/// 0.03 s, so that the spacing guess of the key search mostly fails and the binary search runs.
fn sample(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>, uneven: bool) -> CliResult {
    let op = if uneven { "sample_uneven" } else { "sample" };
    if n < TRACKS {
        return Err(format!("--n: {op} needs at least {TRACKS} samples (one time for every track)").into());
    }
    let keys = unit_quats(TRACKS * KEYS, 12)?;
    let jitter = points(TRACKS * KEYS, 13, 0.015)?;
    let times: Vec<Vec<f32>> = (0..TRACKS)
        .map(|i| {
            (0..KEYS)
                .map(|k| {
                    let moved = if uneven {
                        0.015 + jitter[i * KEYS + k].x
                    } else {
                        0.0
                    };
                    k as f32 * 0.04 + moved
                })
                .collect()
        })
        .collect();
    let tracks = RotationTracks::new((0..TRACKS).map(|i| (&times[i][..], &keys[i * KEYS..(i + 1) * KEYS])))?;
    let nt = n / TRACKS;
    let sample_times: Vec<f32> = (0..nt).map(|j| -1.0 + 42.0 * j as f32 / nt as f32).collect();
    let n = nt * TRACKS;
    let opts = SampleOptions::default();
    let got = gpu.sample_tracks(&tracks, &sample_times, opts)?;
    // The f64 reference at about 200 of the times (every track at each): `[t * tracks + i]`.
    let every = (nt / 200).max(1);
    let checked: Vec<f32> = sample_times.iter().step_by(every).copied().collect();
    let want = cpu::sample::sample_tracks_f64(&tracks, &checked, opts)?;
    let err = (0..want.len())
        .map(|k| quat_dist(got[(k / TRACKS * every) * TRACKS + k % TRACKS], want[k]))
        .fold(0.0, f64::max);
    drop((got, want));
    let uploaded = gpu.upload_tracks(&tracks)?;
    let mut dst = gpu.buffer::<Quat>(n)?;
    let mut into = host_vec(n, Quat::IDENTITY)?;
    let mut out = host_vec(n, Quat::IDENTITY)?;
    // `gpu_plain` gets a tracks value the device has not seen in every run (the keys are
    // packed and copied), `gpu_plain_again` the same value every time (its kept copy is bound).
    // The fresh values stay alive to the end, so that no copy is freed inside a timed run.
    let mut fresh: Vec<RotationTracks> = (0..=runs)
        .map(|_| vkxform::AxisChange::IDENTITY.convert_rotation_tracks(&tracks))
        .collect();
    let mut seen: Vec<RotationTracks> = Vec::with_capacity(fresh.len());
    let mut ms = Measured::new(rows, op, n, 16 * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        let t = fresh.pop().ok_or("sample: more runs than fresh tracks values")?;
        std::hint::black_box(gpu.sample_tracks(&t, &sample_times, opts)?);
        seen.push(t);
        Ok(())
    });
    ms.add("gpu_plain_again", Some(err), || {
        std::hint::black_box(gpu.sample_tracks(&tracks, &sample_times, opts)?);
        Ok(())
    });
    ms.add("gpu_into", Some(err), || {
        Ok(gpu.sample_tracks_into(&tracks, &sample_times, opts, &mut into)?)
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(gpu.sample_uploaded_tracks_buf(&uploaded, &sample_times, opts, &mut dst)?)
    });
    ms.add("glam_1t", None, || {
        cpu::sample::sample_tracks_into(&tracks, &sample_times, opts, &mut out)?;
        std::hint::black_box(&mut out);
        Ok(())
    });
    ms.add("glam_1t_alloc", None, || {
        std::hint::black_box(cpu::sample::sample_tracks(&tracks, &sample_times, opts)?);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        std::hint::black_box(cpu::sample::sample_tracks_rayon(&tracks, &sample_times, opts)?);
        Ok(())
    });
    ms.finish()
}

/// `sample`: evenly spaced keys.
pub(crate) fn even(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    sample(gpu, n, runs, rows, false)
}

/// `sample_uneven`: unevenly spaced keys.
pub(crate) fn uneven(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    sample(gpu, n, runs, rows, true)
}
