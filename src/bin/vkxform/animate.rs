//! `vkxform animate`: a glTF clip played on the device, every frame's skinned vertices written
//! to a `.npy` array of shape (frames, vertices, 3) (or (frames, instances, vertices, 3)).

use crate::npy_out::NpyOut;
use crate::signals::Stop;
use crate::CliResult;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use vkxform::gltf::{LoadOptions, Model};
use vkxform::{ClipOptions, Extrapolation, Gpu, SkinMethod};

/// Arguments of `vkxform animate`.
#[derive(Args)]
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
    /// Copies per frame, copy k playing k/N of the clip ahead (the copies loop the clip); the
    /// output gains an instances axis: (frames, instances, vertices, 3).
    #[arg(long, default_value_t = 1)]
    instances: usize,
    /// Output .npy of skinned positions, float32.
    #[arg(long)]
    out: PathBuf,
    /// Also write skinned normals (renormalised) to this .npy.
    #[arg(long)]
    normals: Option<PathBuf>,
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

/// Most bytes of results one batch of frames holds.
const BATCH_BYTES: usize = 64 << 20;

/// Runs `vkxform animate`.
pub fn run(args: &AnimateArgs) -> CliResult {
    if !(args.fps.is_finite() && args.fps > 0.0) {
        return Err(crate::UsageError(format!("--fps {}: must be a positive number", args.fps)).into());
    }
    if args.instances == 0 {
        return Err(crate::UsageError("--instances must be at least 1".into()).into());
    }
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
        return Err(crate::UsageError(format!(
            "--start {start} --end {end}: need finite times with start <= end"
        ))
        .into());
    }
    let frames = ((f64::from(end) - f64::from(start)) * args.fps + 1e-6).floor() as usize + 1;
    let v = model.mesh().len();
    let n = args.instances;
    let shape: Vec<usize> = if n == 1 {
        vec![frames, v, 3]
    } else {
        vec![frames, n, v, 3]
    };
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
    let mut out = NpyOut::create(&args.out, &shape).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let mut normals_out = match &args.normals {
        Some(p) => Some(NpyOut::create(p, &shape).map_err(|e| format!("{}: {e}", p.display()))?),
        None => None,
    };
    let per_frame = n * v.max(1) * 12 * if normals_out.is_some() { 2 } else { 1 };
    let batch = (BATCH_BYTES / per_frame).clamp(1, 1024);
    let bar = progress(frames as u64, args.quiet);
    let duration = clip.duration();
    let began = std::time::Instant::now();
    for f0 in (0..frames).step_by(batch) {
        if stop.flag.load(Ordering::SeqCst) {
            return Err(stop.interrupted().into());
        }
        let count = batch.min(frames - f0);
        let times: Vec<f32> = (f0..f0 + count)
            .flat_map(|f| {
                let t = start + (f as f64 / args.fps) as f32;
                (0..n).map(move |k| t + duration * k as f32 / n as f32)
            })
            .collect();
        if normals_out.is_some() {
            let (p, q) = gpu.evaluate_clip_with_normals(&gclip, &skin, &times, opts)?;
            out.write(bytemuck::cast_slice(&p))?;
            if let Some(o) = normals_out.as_mut() {
                o.write(bytemuck::cast_slice(&q))?;
            }
        } else {
            let p = gpu.evaluate_clip(&gclip, &skin, &times, opts)?;
            out.write(bytemuck::cast_slice(&p))?;
        }
        bar.inc(count as u64);
    }
    out.finish().map_err(|e| format!("{}: {e}", args.out.display()))?;
    if let (Some(o), Some(p)) = (normals_out, &args.normals) {
        o.finish().map_err(|e| format!("{}: {e}", p.display()))?;
    }
    bar.finish_and_clear();
    if !args.quiet {
        let secs = began.elapsed().as_secs_f64();
        eprintln!(
            "{}: clip {:?}, {frames} frames x {n} instance(s) x {v} vertices from {start} s to {end} s at {} fps in {secs:.2} s ({:.1} M vertices/s) -> {}",
            args.model.display(),
            clip.name().unwrap_or(""),
            args.fps,
            (frames * n * v) as f64 / secs / 1e6,
            args.out.display()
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
