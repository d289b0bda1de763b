//! `vkxform animate`: a glTF clip played on the device, every frame's skinned vertices
//! written as OUT's extension says ([`crate::animate_out`]): a `.npy` array of shape
//! (frames, vertices, 3) (or (frames, instances, vertices, 3)), one PLY per frame, or a
//! `.glb` with a static mesh per frame.

use crate::animate_out::{Kind, Plan};
use crate::signals::Stop;
use crate::{CliResult, UsageError};
use clap::{Args, ValueEnum};
use glam::Vec3;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use vkxform::gltf::{LoadOptions, Model};
use vkxform::{ClipOptions, Extrapolation, Gpu, SkinMethod};

/// Shown after the options by `vkxform animate --help`.
const AFTER_HELP: &str = "\
Outputs, by OUT's extension:
  .npy  one float32 array of shape (frames, vertices, 3), or (frames, instances,
        vertices, 3) with --instances.
  .ply  one binary little-endian PLY per frame: OUT names them with one %d or %0Nd field,
        numbered from 0 (--out walk_%04d.ply writes walk_0000.ply, walk_0001.ply, ...;
        a name without a field is accepted for a single frame). Each holds the frame's
        vertices (float x, y, z; nx, ny, nz with --normals) and the mesh's triangles
        (list uchar int vertex_indices), every instance's in one file, as MeshLab,
        CloudCompare and Blender read them.
  .glb  the skinned frames as static meshes (no skin, no morph targets): one node and mesh
        per frame, all sharing the mesh's triangles, shown one at a time by a STEP
        animation of the nodes' scale at the sampled rate (frame 0 alone when the
        animation is not played). Up to 65,536 frames and 4 GiB.
--normals writes the skinned normals (renormalised): into OUT when it is .ply or .glb, and
into FILE (a .npy of the positions' shape) when one is given.

Every output goes through a temporary file beside it that replaces it only when the whole
run succeeded, as for `vkxform apply`: links are written through, a directory, FIFO or
device is refused, a read-only file needs --force, no output may be the model or another
output, and SIGINT or SIGTERM leaves every output as it was. The sizes are computed before
the device starts: a run whose outputs would not fit the free space of their file systems
(or --max-bytes) is refused.";

/// Arguments of `vkxform animate`.
#[derive(Args)]
#[command(after_long_help = AFTER_HELP)]
pub struct AnimateArgs {
    /// The model (.glb, or .gltf with its buffers).
    model: PathBuf,
    /// The clip: its name, or its index in the file (default: the first).
    #[arg(long, default_value = "0")]
    clip: String,
    /// Frames per second.
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// First frame's time in seconds (default: the clip's first key).
    #[arg(long)]
    start: Option<f32>,
    /// Last frame's time at most (default: the clip's last key).
    #[arg(long)]
    end: Option<f32>,
    /// Copies per frame, copy k playing k/N of the clip ahead (the copies loop the clip); a
    /// .npy gains an instances axis: (frames, instances, vertices, 3).
    #[arg(long, default_value_t = 1)]
    instances: u64,
    /// Output: .npy (one array), .ply (one file per frame: frames_%04d.ply) or .glb (a static
    /// mesh per frame); see below.
    #[arg(long)]
    out: PathBuf,
    /// Also write the skinned normals (renormalised): into OUT when it is .ply or .glb, and
    /// into FILE (.npy) when given.
    #[arg(long, value_name = "FILE", num_args = 0..=1)]
    normals: Option<Option<PathBuf>>,
    /// Skinning: linear blending (glTF's) or dual quaternions.
    #[arg(long, value_enum, default_value_t = Method::Linear)]
    method: Method,
    /// Loop the clip for frames past its end instead of holding the last pose.
    #[arg(long = "loop")]
    looped: bool,
    /// Skip features the loader cannot honour (morph targets, more than four influences),
    /// with a warning for each, instead of failing.
    #[arg(long)]
    ignore_unsupported: bool,
    /// Replace outputs even if they are read-only.
    #[arg(long)]
    force: bool,
    /// Refuse to start when the outputs would be larger than this in all (e.g. 500M, 2GiB;
    /// the free space of their file systems is always checked).
    #[arg(long, value_name = "BYTES")]
    max_bytes: Option<String>,
    /// Device selector (index or name substring).
    #[arg(long)]
    device: Option<String>,
    /// No progress bar or summary.
    #[arg(long)]
    quiet: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum Method {
    Linear,
    DualQuaternion,
}

/// Most bytes of results one batch of samples holds.
const BATCH_BYTES: u64 = 64 << 20;
/// Most samples (frames x instances) of one run.
const MAX_SAMPLES: u64 = u32::MAX as u64;

/// The number of frames from `start` to `end` at `fps` (the first at `start`).
fn frame_count(start: f32, end: f32, fps: f64) -> Result<u64, String> {
    let frames = ((f64::from(end) - f64::from(start)) * fps + 1e-6).floor() + 1.0;
    if !(frames.is_finite() && frames <= MAX_SAMPLES as f64) {
        return Err(format!(
            "--fps {fps} from {start} s to {end} s gives {frames:e} frames, more than \
             {MAX_SAMPLES}: lower --fps or shorten the clip (--start, --end)"
        ));
    }
    Ok(frames as u64)
}

/// Checks the arguments that need no model.
fn check_args(args: &AnimateArgs) -> CliResult<(Kind, Option<u64>)> {
    if !(args.fps.is_finite() && args.fps > 0.0) {
        return Err(UsageError(format!("--fps {}: must be a positive number", args.fps)).into());
    }
    if args.instances == 0 {
        return Err(UsageError("--instances must be at least 1".into()).into());
    }
    let max_bytes = match &args.max_bytes {
        Some(s) => Some(crate::output::parse_bytes(s).map_err(|e| UsageError(format!("--max-bytes {e}")))?),
        None => None,
    };
    let kind = Kind::of(&args.out)?;
    match &args.normals {
        Some(Some(p)) if !crate::npy_out::is_npy(p) => {
            return Err(UsageError(format!(
            "--normals {}: expected a .npy file (or --normals alone, to put them into a .ply or .glb OUT)",
            p.display()
        ))
            .into())
        }
        Some(None) if kind == Kind::Npy => {
            return Err(UsageError(
                "--normals without FILE puts them into OUT, but a .npy OUT holds the positions \
                 only: give --normals FILE.npy"
                    .into(),
            )
            .into())
        }
        _ => {}
    }
    Ok((kind, max_bytes))
}

/// Runs `vkxform animate`.
pub fn run(args: &AnimateArgs) -> CliResult {
    let (kind, max_bytes) = check_args(args)?;
    let model = Model::open_with(
        &args.model,
        LoadOptions {
            ignore_unsupported: args.ignore_unsupported,
        },
    )?;
    for i in model.ignored() {
        eprintln!(
            "vkxform: warning: {}: skipped unsupported {i}",
            args.model.display()
        );
    }
    let Some((_, clip)) = model.clip(&args.clip) else {
        let names: Vec<String> = model
            .clips()
            .iter()
            .enumerate()
            .map(|(i, c)| format!("{i}: {}", c.name().unwrap_or("(unnamed)")))
            .collect();
        return Err(format!(
            "--clip {}: {} has no such clip (clips: {})",
            args.clip,
            args.model.display(),
            names.join(", ")
        )
        .into());
    };
    if args.normals.is_some() && model.mesh().normals().is_none() {
        return Err(format!(
            "--normals: {} has primitives without normals",
            args.model.display()
        )
        .into());
    }
    let start = args.start.unwrap_or(clip.start());
    let end = args.end.unwrap_or(clip.end());
    if !(start.is_finite() && end.is_finite() && end >= start) {
        return Err(UsageError(format!(
            "--start {start} --end {end}: need finite times with start <= end"
        ))
        .into());
    }
    let frames = frame_count(start, end, args.fps)?;
    let n = args.instances;
    let samples = frames
        .checked_mul(n)
        .filter(|s| *s <= MAX_SAMPLES)
        .ok_or_else(|| {
            format!("{frames} frames x {n} instances are more than {MAX_SAMPLES} samples: lower --fps or --instances")
        })?;
    let v = model.mesh().len() as u64;
    let mut plan = Plan {
        kind,
        out: &args.out,
        normals_file: args.normals.as_ref().and_then(|p| p.as_deref()),
        normals_in_out: args.normals.is_some() && kind != Kind::Npy,
        frames,
        instances: n,
        vertices: v,
        fps: args.fps,
        start,
        clip: clip.name().unwrap_or("").to_string(),
        model: &args.model,
        triangles: model.triangles(),
        force: args.force,
        ply_paths: Vec::new(),
    };
    plan.check(max_bytes)?;

    let gpu = Gpu::with_options(crate::gpu_options(args.device.as_deref())?)?;
    let skin = gpu.upload_skin(model.skeleton(), model.skin(), model.mesh())?;
    let gclip = gpu.upload_clip(clip)?;
    let opts = ClipOptions {
        method: match args.method {
            Method::Linear => SkinMethod::Linear,
            Method::DualQuaternion => SkinMethod::DualQuaternion,
        },
        extrapolation: if args.looped || n > 1 {
            Extrapolation::Loop
        } else {
            Extrapolation::Clamp
        },
        ..ClipOptions::default()
    };
    let stop = Stop::install()?;
    let (mut out, mut normals_out) = plan.open()?;
    let with_normals = args.normals.is_some();
    // Samples per batch: whole instances, at most BATCH_BYTES of results.
    let per_sample = v.max(1) * 12 * if with_normals { 2 } else { 1 };
    let batch = (BATCH_BYTES / per_sample).max(1);
    let mut p = vec![Vec3::ZERO; (batch.min(samples) * v) as usize];
    let mut q = if with_normals { p.clone() } else { Vec::new() };
    let bar = progress(frames, args.quiet);
    let duration = clip.duration();
    let began = std::time::Instant::now();
    let mut s0 = 0u64;
    while s0 < samples {
        if stop.flag.load(Ordering::SeqCst) {
            return Err(stop.interrupted().into());
        }
        let count = batch.min(samples - s0);
        let times: Vec<f32> = (s0..s0 + count)
            .map(|s| {
                let (f, k) = (s / n, s % n);
                start + (f as f64 / args.fps) as f32 + duration * k as f32 / n as f32
            })
            .collect();
        let len = (count * v) as usize;
        if with_normals {
            gpu.evaluate_clip_with_normals_into(&gclip, &skin, &times, opts, &mut p[..len], &mut q[..len])?;
            out.write(&p[..len], Some(&q[..len]))?;
            if let Some(o) = normals_out.as_mut() {
                o.write(bytemuck::cast_slice(&q[..len]))?;
            }
        } else {
            gpu.evaluate_clip_into(&gclip, &skin, &times, opts, &mut p[..len])?;
            out.write(&p[..len], None)?;
        }
        s0 += count;
        bar.set_position(s0 / n);
    }
    let mut files = out.close()?;
    if let Some(o) = normals_out {
        files.push(o.close()?);
    }
    if stop.flag.load(Ordering::SeqCst) {
        return Err(stop.interrupted().into());
    }
    for f in &mut files {
        f.commit()?;
    }
    bar.finish_and_clear();
    if !args.quiet {
        let secs = began.elapsed().as_secs_f64();
        let written = match (kind, plan.ply_paths.first(), plan.ply_paths.last()) {
            (Kind::Ply, Some(a), Some(b)) if frames > 1 => format!("{} .. {}", a.display(), b.display()),
            _ => args.out.display().to_string(),
        };
        eprintln!(
            "{}: clip {:?}, {frames} frames x {n} instance(s) x {v} vertices from {start} s to {end} s at {} fps in {secs:.2} s ({:.1} M vertices/s) -> {written}",
            args.model.display(),
            clip.name().unwrap_or(""),
            args.fps,
            (samples * v) as f64 / secs / 1e6,
        );
    }
    Ok(())
}

fn progress(total: u64, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{wide_bar} {pos}/{len} frames  {per_sec}  ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

#[cfg(test)]
mod tests {
    #[test]
    fn frame_counts_are_checked() {
        assert_eq!(super::frame_count(0.0, 1.0, 30.0), Ok(31));
        assert_eq!(super::frame_count(0.5, 0.5, 30.0), Ok(1));
        assert!(super::frame_count(0.0, 1.0, 1e300)
            .unwrap_err()
            .contains("lower --fps"));
        assert!(super::frame_count(0.0, 1e9, 30.0).is_err());
    }
}
