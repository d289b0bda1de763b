//! `vkxform bench`: every operation, on the device and on the CPU, measured in the same run.
//!
//! Paths per operation and size: `gpu_plain` (host slices in, a new `Vec` out), `gpu_resident`
//! (inputs and output in `GpuBuffer`s already on the device; for sampling, the tracks uploaded
//! as `GpuTracks` and the output; for sampling, `gpu_plain` samples a tracks value the device
//! has not seen yet and `gpu_plain_again` the same value again, which binds the device copy
//! the first call kept), `glam_1t` (glam on one thread, into a preallocated buffer),
//! `glam_rayon` (the same on all cores) and `memcpy` (one thread copying as many bytes as the
//! operation reads, into a preallocated buffer: the memory ceiling). Times are medians of `--runs` after one warm-up of every path. The runs are
//! interleaved (round r runs every path once, starting from a different one each round), so a
//! burst of load from elsewhere on the machine slows all paths alike instead of one.

use crate::CliResult;
use clap::Args;
use glam::{Mat4, Quat, Vec3};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;
use vkxform::{cpu, Gpu, RotationTracks, SampleOptions};

/// Arguments of `vkxform bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Operations: affine, affine_vec4, affine_soa, rotate, rotate_vec4, rotate_soa, rigid,
    /// slerp, sample, sample_uneven, spherical, copy, submit, skin, hierarchy, clip, clip_joints,
    /// sequence, all (comma-separated; the registered operation's name, e.g. transform_points, works too).
    /// `submit` times one workgroup of a kernel that does nothing: the floor every call pays.
    /// `sample` samples 1,000 rotation tracks of 1,000 evenly spaced keys
    /// each at n / 1,000 times (n samples in all), `sample_uneven` the same with unevenly spaced
    /// keys; `copy` copies n points between two device buffers, the device's bandwidth ceiling.
    /// `skin`: n vertices x 4 influences of 64 joints; `hierarchy`: n / 100 poses of 100 joints;
    /// `clip`: 100 characters of 64 joints and n / 100 vertices each, one frame (n = 500K is
    /// 5,000 vertices each); `clip_joints`: n / 100 poses of 100 joints, sampled, composed and
    /// times their inverse bind matrices (n = 100K is 1,000 poses); `sequence`: n / 64
    /// characters of 64 joints sampled and composed, as one recorded sequence against the same
    /// calls one by one (n = 6,400 is 100 characters).
    #[arg(long, default_value = "all")]
    op: String,
    /// Sizes, comma-separated, with optional K/M suffix (decimal: 1M = 1,000,000).
    #[arg(long, default_value = "1M,16M")]
    n: String,
    /// Device selector (index or name substring); default: VKXFORM_DEVICE or the preferred one.
    #[arg(long)]
    device: Option<String>,
    /// Timed runs per path, after one warm-up (at least 1).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    runs: u64,
    /// Also write the results as JSON to this file (created before the run, so that a bad
    /// path fails at once).
    #[arg(long)]
    json: Option<std::path::PathBuf>,
    /// Sweep each operation from 1 item to `--max-n` in decade steps (instead of `--n`), and
    /// write log-log plots of the time per call and the items per second to `--plots`,
    /// marking where the device beats glam on one thread and on all cores.
    #[arg(long)]
    sweep: bool,
    /// Largest size of a sweep (sizes that do not fit memory are skipped with a note).
    #[arg(long, default_value = "100M")]
    max_n: String,
    /// Folder for the sweep's SVG plots.
    #[arg(long, default_value = "target/bench-sweep")]
    plots: std::path::PathBuf,
}

/// A benchmark scenario: its name in `--op`, the registered operation it measures (its name
/// is accepted in `--op` too) and the function that measures it.
pub(crate) struct Scenario {
    pub(crate) name: &'static str,
    operation: &'static str,
    pub(crate) run: fn(&Gpu, usize, usize, &mut Vec<Row>) -> CliResult,
}

/// Every scenario, in the order `--op all` runs them. `copy` measures no operation but the
/// device's own copy, the bandwidth ceiling.
const SCENARIOS: &[Scenario] = &[
    Scenario {
        name: "affine",
        operation: "transform_points",
        run: bench_affine,
    },
    Scenario {
        name: "rotate",
        operation: "rotate_vectors",
        run: bench_rotate,
    },
    Scenario {
        name: "affine_vec4",
        operation: "transform_points_a",
        run: crate::bench_layouts::affine_vec4,
    },
    Scenario {
        name: "affine_soa",
        operation: "transform_points_soa",
        run: crate::bench_layouts::affine_soa,
    },
    Scenario {
        name: "rotate_vec4",
        operation: "rotate_vectors_a",
        run: crate::bench_layouts::rotate_vec4,
    },
    Scenario {
        name: "rotate_soa",
        operation: "rotate_vectors_soa",
        run: crate::bench_layouts::rotate_soa,
    },
    Scenario {
        name: "rigid",
        operation: "transform_points_rigid_each",
        run: bench_rigid,
    },
    Scenario {
        name: "slerp",
        operation: "slerp_each",
        run: bench_slerp,
    },
    Scenario {
        name: "sample",
        operation: "sample_tracks",
        run: |g, n, r, rows| bench_sample(g, n, r, rows, false),
    },
    Scenario {
        name: "sample_uneven",
        operation: "sample_tracks",
        run: |g, n, r, rows| bench_sample(g, n, r, rows, true),
    },
    Scenario {
        name: "spherical",
        operation: "cartesian_to_spherical",
        run: crate::bench_spherical::bench_spherical,
    },
    Scenario {
        name: "copy",
        operation: "",
        run: bench_copy,
    },
    Scenario {
        name: "submit",
        operation: "",
        run: bench_submit,
    },
    Scenario {
        name: "skin",
        operation: "skin_uploaded_points",
        run: crate::bench_anim::bench_skin,
    },
    Scenario {
        name: "hierarchy",
        operation: "local_to_model",
        run: crate::bench_anim::bench_hierarchy,
    },
    Scenario {
        name: "clip",
        operation: "evaluate_clip",
        run: crate::bench_anim::bench_clip,
    },
    Scenario {
        name: "clip_joints",
        operation: "evaluate_clip_joints",
        run: crate::bench_anim::bench_clip_joints,
    },
    Scenario {
        name: "sequence",
        operation: "",
        run: crate::bench_anim::bench_sequence,
    },
];

/// The scenarios `--op` names (scenario or operation names, comma-separated, or `all`).
fn scenarios(op: &str) -> CliResult<Vec<&'static Scenario>> {
    if op == "all" {
        return Ok(SCENARIOS.iter().collect());
    }
    op.split(',')
        .map(str::trim)
        .map(|name| {
            SCENARIOS
                .iter()
                .find(|s| s.name == name || (!s.operation.is_empty() && s.operation == name))
                .ok_or_else(|| {
                    let known: Vec<&str> = SCENARIOS.iter().map(|s| s.name).collect();
                    format!(
                        "--op: unknown operation `{name}` (known: {}, all)",
                        known.join(", ")
                    )
                    .into()
                })
        })
        .collect()
}

/// One measured path.
#[derive(Serialize, Clone)]
pub(crate) struct Row {
    pub(crate) op: String,
    pub(crate) n: usize,
    pub(crate) path: &'static str,
    pub(crate) median_s: f64,
    pub(crate) min_s: f64,
    pub(crate) max_s: f64,
    pub(crate) max_rel_err: Option<f64>,
    #[serde(skip)]
    pub(crate) bytes: u64,
}

#[derive(Serialize)]
struct Report {
    device: String,
    driver: String,
    /// Driver name as the device reports it (e.g. `llvmpipe`).
    driver_name: String,
    /// Driver description with its version (e.g. `Mesa 25.0.7 (LLVM 15.0.6)`).
    driver_version: String,
    /// How the kernels reached their buffers: `Descriptors` or `DeviceAddress`.
    access: String,
    cpu: String,
    threads: usize,
    /// 1-, 5- and 15-minute load averages before and after the run (`/proc/loadavg`), to judge
    /// how busy the machine was.
    load_before: Option<[f64; 3]>,
    load_after: Option<[f64; 3]>,
    results: Vec<Row>,
    /// With `--sweep`: per operation, the crossover sizes and the slope of the cost above them.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    sweep: Vec<serde_json::Value>,
}

/// The three load averages of `/proc/loadavg`, where the system has it.
fn load_average() -> Option<[f64; 3]> {
    let s = std::fs::read_to_string("/proc/loadavg").ok()?;
    let mut it = s.split_whitespace().map(|v| v.parse::<f64>());
    Some([it.next()?.ok()?, it.next()?.ok()?, it.next()?.ok()?])
}

/// Parses "1M,16M,500K,1000" (decimal suffixes).
fn parse_sizes(s: &str) -> CliResult<Vec<usize>> {
    s.split(',')
        .map(|t| {
            let t = t.trim();
            let (num, mul) = match t.chars().last() {
                Some('k' | 'K') => (&t[..t.len() - 1], 1_000),
                Some('m' | 'M') => (&t[..t.len() - 1], 1_000_000),
                Some('g' | 'G') => (&t[..t.len() - 1], 1_000_000_000),
                _ => (t, 1),
            };
            let v: f64 = num
                .parse()
                .map_err(|_| format!("--n: `{t}` is not a size like 1M or 500K"))?;
            if !v.is_finite() || v < 0.0 {
                return Err(format!("--n: `{t}` must be a finite, non-negative number").into());
            }
            let n = v * mul as f64;
            if !(1.0..=4e9).contains(&n) {
                return Err(format!("--n: `{t}` must be between 1 and 4G").into());
            }
            Ok(n as usize)
        })
        .collect()
}

fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

/// (median, min, max) of `t` (not empty).
fn summary(mut t: Vec<f64>) -> (f64, f64, f64) {
    t.sort_by(f64::total_cmp);
    (t[t.len() / 2], t[0], t[t.len() - 1])
}

/// Host memory one item of each operation needs at the peak of its run, in bytes: inputs,
/// the device result, the two glam outputs, the memcpy ceiling's buffers and the device
/// buffers (host memory too on a CPU device such as lavapipe).
fn bytes_per_item(op: &str) -> u64 {
    match op {
        "rigid" => 180,
        "slerp" => 188,
        "sample" | "sample_uneven" => 112,
        "skin" => 160,
        "hierarchy" => 400,
        "clip" => 120,
        "clip_joints" => 800,
        "sequence" => 400,
        _ => 96,
    }
}

/// Memory the sampling benchmark's tracks need whatever `n` is (1,000 x 1,000 keys).
const SAMPLE_TRACKS_BYTES: u64 = 64_000_000;

/// The memory available to this process (`MemAvailable` of `/proc/meminfo`), where known.
fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Refuses a run whose largest operation and size would not fit the available memory.
pub(crate) fn check_memory(ops: &[&str], sizes: &[usize]) -> CliResult {
    let Some(avail) = available_memory() else {
        return Ok(());
    };
    let max_n = sizes.iter().copied().max().unwrap_or(0) as u64;
    for op in ops {
        let mut need = bytes_per_item(op).saturating_mul(max_n);
        if op.starts_with("sample") {
            need = need.saturating_add(SAMPLE_TRACKS_BYTES);
        }
        if need > avail {
            return Err(format!(
                "--n {max_n}: `{op}` needs about {:.1} GB of memory, but {:.1} GB is available \
                 (MemAvailable in /proc/meminfo); choose a smaller --n",
                need as f64 / 1e9,
                avail as f64 / 1e9
            )
            .into());
        }
    }
    Ok(())
}

/// A host vector of `n` copies of `v`, or an error instead of an abort when memory is short.
pub(crate) fn host_vec<T: Clone>(n: usize, v: T) -> CliResult<Vec<T>> {
    let mut out = Vec::new();
    out.try_reserve_exact(n).map_err(|e| {
        format!(
            "out of host memory for {n} items of {} bytes: {e}",
            std::mem::size_of::<T>()
        )
    })?;
    out.resize(n, v);
    Ok(out)
}

/// Deterministic pseudo-random points in [-scale, scale)^3 (xorshift; no dependency).
pub fn points(n: usize, seed: u64, scale: f32) -> CliResult<Vec<Vec3>> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    };
    let mut out = Vec::new();
    out.try_reserve_exact(n)
        .map_err(|e| format!("out of host memory for {n} points: {e}"))?;
    out.extend((0..n).map(|_| Vec3::new(next(), next(), next()) * scale));
    Ok(out)
}

/// Items the error checks of the element-wise operations sample (about; every item below it).
pub(crate) const ERR_SAMPLES: usize = 1_000_000;

/// The largest `err(i)` (0 when none is larger) over every `(len / cap).max(1)`-th index of
/// `0..len`: about `cap` items at most.
pub(crate) fn max_sampled(len: usize, cap: usize, err: impl Fn(usize) -> f64) -> f64 {
    let step = (len / cap).max(1);
    (0..len).step_by(step).map(err).fold(0.0, f64::max)
}

/// Largest |got - exact| / sum|terms| over up to ~1M sampled items (a multiple of f32::EPSILON).
pub(crate) fn affine_rel_err(m: &Mat4, p: &[Vec3], got: &[Vec3]) -> f64 {
    max_sampled(p.len(), ERR_SAMPLES, |i| {
        let exact = cpu::exact::transform_point(m, p[i]);
        let scale = (cpu::bound::point(m, p[i]) / (4.0 * f32::EPSILON)).as_dvec3();
        let d = (got[i].as_dvec3() - exact).abs() / scale;
        d.max_element()
    })
}

/// Pause before each timed run.
const PAUSE: std::time::Duration = std::time::Duration::from_millis(20);

/// One measured path: its name, its largest error, and one run of it.
type Path<'a> = (&'static str, Option<f64>, Box<dyn FnMut() -> CliResult + 'a>);

/// The paths of one operation and size, timed together by [`Measured::finish`].
pub(crate) struct Measured<'a> {
    rows: &'a mut Vec<Row>,
    op: &'static str,
    n: usize,
    bytes: u64,
    runs: usize,
    paths: Vec<Path<'a>>,
}

impl<'a> Measured<'a> {
    pub(crate) fn new(rows: &'a mut Vec<Row>, op: &'static str, n: usize, bytes: u64, runs: usize) -> Self {
        Measured {
            rows,
            op,
            n,
            bytes,
            runs,
            paths: Vec::new(),
        }
    }

    pub(crate) fn add<F: FnMut() -> CliResult + 'a>(&mut self, path: &'static str, err: Option<f64>, f: F) {
        self.paths.push((path, err, Box::new(f)));
    }

    /// Adds the memcpy ceiling (one thread copying `bytes / 2` bytes: read + write = bytes),
    /// warms every path up once, then runs `runs` interleaved rounds and records each path's
    /// median, min and max.
    pub(crate) fn finish(mut self) -> CliResult {
        let len = (self.bytes / 2) as usize;
        if len > 0 {
            let src = host_vec(len, 1u8)?;
            let mut dst = host_vec(len, 0u8)?;
            self.add("memcpy", None, move || {
                dst.copy_from_slice(&src);
                std::hint::black_box(&mut dst);
                Ok(())
            });
        }
        for (_, _, f) in &mut self.paths {
            f()?;
        }
        let count = self.paths.len();
        let runs = self.runs.max(1);
        let mut times = vec![Vec::with_capacity(runs); count];
        for round in 0..runs {
            for k in 0..count {
                let p = (round + k) % count;
                // Lets the previous path's threads (rayon's workers, the driver's) go idle.
                std::thread::sleep(PAUSE);
                let start = Instant::now();
                (self.paths[p].2)()?;
                times[p].push(start.elapsed().as_secs_f64());
            }
        }
        for ((path, err, _), t) in self.paths.into_iter().zip(times) {
            let (median, min, max) = summary(t);
            self.rows.push(Row {
                op: self.op.into(),
                n: self.n,
                path,
                median_s: median,
                min_s: min,
                max_s: max,
                max_rel_err: err,
                bytes: self.bytes,
            });
        }
        Ok(())
    }
}

fn bench_affine(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let m = Mat4::from_scale_rotation_translation(
        Vec3::new(1.5, 0.5, 2.0),
        Quat::from_rotation_y(0.7),
        Vec3::new(10.0, -5.0, 2.5),
    );
    let p = points(n, 1, 100.0)?;
    let got = gpu.transform_points(&m, &p)?;
    let err = affine_rel_err(&m, &p, &got);
    drop(got);
    let mut out = host_vec(n, Vec3::ZERO)?;
    let mut out_par = host_vec(n, Vec3::ZERO)?;
    let src = gpu.buffer_from(&p)?;
    let mut dst = gpu.buffer::<Vec3>(n)?;
    let mut into = host_vec(n, Vec3::ZERO)?;
    let mut ms = Measured::new(rows, "affine", n, 24 * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box(gpu.transform_points(&m, &p)?);
        Ok(())
    });
    ms.add("gpu_into", Some(err), || {
        Ok(gpu.transform_points_into(&m, &p, &mut into)?)
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(gpu.transform_points_buf(&m, &src, &mut dst)?)
    });
    ms.add("glam_1t", None, || {
        for (o, q) in out.iter_mut().zip(&p) {
            *o = m.transform_point3(*q);
        }
        std::hint::black_box(&mut out);
        Ok(())
    });
    ms.add("glam_1t_alloc", None, || {
        let v: Vec<Vec3> = p.iter().map(|q| m.transform_point3(*q)).collect();
        std::hint::black_box(v);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        out_par
            .par_chunks_mut(1 << 14)
            .zip(p.par_chunks(1 << 14))
            .for_each(|(o, q)| {
                for (o, q) in o.iter_mut().zip(q) {
                    *o = m.transform_point3(*q);
                }
            });
        std::hint::black_box(&mut out_par);
        Ok(())
    });
    ms.finish()
}

/// Largest |got - exact| / |v| over up to ~1M sampled items.
pub(crate) fn rotate_rel_err(q: &[Quat], t: Option<&[Vec3]>, p: &[Vec3], got: &[Vec3]) -> f64 {
    max_sampled(p.len(), ERR_SAMPLES, |i| {
        let qi = if q.len() == 1 { q[0] } else { q[i] };
        let mut exact = cpu::quat::exact::rotate(qi, p[i]);
        let mut scale = f64::from(p[i].length()).max(f64::MIN_POSITIVE);
        if let Some(t) = t {
            exact += t[i].as_dvec3();
            scale += f64::from(t[i].length());
        }
        (got[i].as_dvec3() - exact).abs().max_element() / scale
    })
}

fn bench_rotate(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let q = Quat::from_axis_angle(Vec3::new(1.0, 2.0, 3.0).normalize(), 0.9);
    let p = points(n, 2, 100.0)?;
    let got = gpu.rotate_vectors(q, &p)?;
    let err = rotate_rel_err(&[q], None, &p, &got);
    drop(got);
    let mut out = host_vec(n, Vec3::ZERO)?;
    let mut out_par = host_vec(n, Vec3::ZERO)?;
    let src = gpu.buffer_from(&p)?;
    let mut dst = gpu.buffer::<Vec3>(n)?;
    let mut into = host_vec(n, Vec3::ZERO)?;
    let mut ms = Measured::new(rows, "rotate", n, 24 * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box(gpu.rotate_vectors(q, &p)?);
        Ok(())
    });
    ms.add("gpu_into", Some(err), || {
        Ok(gpu.rotate_vectors_into(q, &p, &mut into)?)
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(gpu.rotate_vectors_buf(q, &src, &mut dst)?)
    });
    ms.add("glam_1t", None, || {
        for (o, v) in out.iter_mut().zip(&p) {
            *o = q * *v;
        }
        std::hint::black_box(&mut out);
        Ok(())
    });
    ms.add("glam_1t_alloc", None, || {
        let v: Vec<Vec3> = p.iter().map(|v| q * *v).collect();
        std::hint::black_box(v);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        out_par
            .par_chunks_mut(1 << 14)
            .zip(p.par_chunks(1 << 14))
            .for_each(|(o, v)| {
                for (o, v) in o.iter_mut().zip(v) {
                    *o = q * *v;
                }
            });
        std::hint::black_box(&mut out_par);
        Ok(())
    });
    ms.finish()
}

fn bench_rigid(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let p = points(n, 3, 100.0)?;
    let t = points(n, 4, 10.0)?;
    let q: Vec<Quat> = points(n, 5, 1.0)?
        .iter()
        .map(|v| Quat::from_axis_angle((*v + Vec3::new(0.0, 0.0, 1.5)).normalize(), v.x * 3.0))
        .collect();
    let got = gpu.transform_points_rigid_each(&q, &t, &p)?;
    let err = rotate_rel_err(&q, Some(&t), &p, &got);
    drop(got);
    let mut out = host_vec(n, Vec3::ZERO)?;
    let mut out_par = host_vec(n, Vec3::ZERO)?;
    let (qb, tb, pb) = (gpu.buffer_from(&q)?, gpu.buffer_from(&t)?, gpu.buffer_from(&p)?);
    let mut dst = gpu.buffer::<Vec3>(n)?;
    let mut into = host_vec(n, Vec3::ZERO)?;
    let mut ms = Measured::new(rows, "rigid", n, (12 + 16 + 12 + 12) * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box(gpu.transform_points_rigid_each(&q, &t, &p)?);
        Ok(())
    });
    ms.add("gpu_into", Some(err), || {
        Ok(gpu.transform_points_rigid_each_into(&q, &t, &p, &mut into)?)
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(gpu.transform_points_rigid_each_buf(&qb, &tb, &pb, &mut dst)?)
    });
    ms.add("glam_1t", None, || {
        for i in 0..n {
            out[i] = q[i] * p[i] + t[i];
        }
        std::hint::black_box(&mut out);
        Ok(())
    });
    ms.add("glam_1t_alloc", None, || {
        let v: Vec<Vec3> = (0..n).map(|i| q[i] * p[i] + t[i]).collect();
        std::hint::black_box(v);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        out_par
            .par_iter_mut()
            .enumerate()
            .with_min_len(1 << 14)
            .for_each(|(i, o)| {
                *o = q[i] * p[i] + t[i];
            });
        std::hint::black_box(&mut out_par);
        Ok(())
    });
    ms.finish()
}

/// Largest component of |got - want| between `got` and `want` or `-want` (the same rotation).
fn quat_dist(got: Quat, want: glam::DQuat) -> f64 {
    let g = glam::Vec4::from(got).as_dvec4();
    let w = glam::DVec4::new(want.x, want.y, want.z, want.w);
    (g - w).abs().max_element().min((g + w).abs().max_element())
}

/// Largest [`quat_dist`] over up to ~1M sampled items.
fn quat_err(got: &[Quat], want: impl Fn(usize) -> glam::DQuat) -> f64 {
    max_sampled(got.len(), ERR_SAMPLES, |i| quat_dist(got[i], want(i)))
}

fn unit_quats(n: usize, seed: u64) -> CliResult<Vec<Quat>> {
    let axes = points(n, seed, 1.0)?;
    let angles = points(n, seed + 1, 3.0)?;
    Ok(axes
        .iter()
        .zip(&angles)
        .map(|(a, g)| Quat::from_axis_angle((*a + Vec3::new(0.0, 0.0, 1.01)).normalize(), g.x))
        .collect())
}

fn bench_slerp(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let a = unit_quats(n, 6)?;
    let b = unit_quats(n, 8)?;
    let t: Vec<f32> = points(n, 10, 0.5)?.iter().map(|v| v.x + 0.5).collect();
    let got = gpu.slerp_each(&a, &b, &t)?;
    let err = quat_err(&got, |i| {
        cpu::slerp::slerp_f64(a[i].as_dquat(), b[i].as_dquat(), f64::from(t[i]))
    });
    drop(got);
    let mut out = host_vec(n, Quat::IDENTITY)?;
    let mut out_par = host_vec(n, Quat::IDENTITY)?;
    let (ab, bb, tb) = (gpu.buffer_from(&a)?, gpu.buffer_from(&b)?, gpu.buffer_from(&t)?);
    let mut dst = gpu.buffer::<Quat>(n)?;
    let mut into = host_vec(n, Quat::IDENTITY)?;
    let mut ms = Measured::new(rows, "slerp", n, (16 + 16 + 4 + 16) * n as u64, runs);
    ms.add("gpu_plain", Some(err), || {
        std::hint::black_box(gpu.slerp_each(&a, &b, &t)?);
        Ok(())
    });
    ms.add("gpu_into", Some(err), || {
        Ok(gpu.slerp_each_into(&a, &b, &t, &mut into)?)
    });
    ms.add("gpu_resident", Some(err), || {
        Ok(gpu.slerp_each_buf(&ab, &bb, &tb, &mut dst)?)
    });
    ms.add("glam_1t", None, || {
        for i in 0..n {
            out[i] = a[i].slerp(b[i], t[i]);
        }
        std::hint::black_box(&mut out);
        Ok(())
    });
    ms.add("glam_1t_alloc", None, || {
        let v: Vec<Quat> = (0..n).map(|i| a[i].slerp(b[i], t[i])).collect();
        std::hint::black_box(v);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        out_par
            .par_iter_mut()
            .enumerate()
            .with_min_len(1 << 14)
            .for_each(|(i, o)| *o = a[i].slerp(b[i], t[i]));
        std::hint::black_box(&mut out_par);
        Ok(())
    });
    ms.finish()
}

/// 1,000 tracks of 1,000 keys, sampled at n / 1,000 times spread over (and past) their range.
/// Keys are 0.04 s apart (25 fps), or with `uneven` each track's key times are moved by up to
/// 0.03 s, so that the spacing guess of the key search mostly fails and the binary search runs.
fn bench_sample(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>, uneven: bool) -> CliResult {
    let op = if uneven { "sample_uneven" } else { "sample" };
    let (ntracks, nkeys) = (1000usize, 1000usize);
    if n < ntracks {
        return Err(format!("--n: {op} needs at least {ntracks} samples (one time for every track)").into());
    }
    let keys = unit_quats(ntracks * nkeys, 12)?;
    let jitter = points(ntracks * nkeys, 13, 0.015)?;
    let times: Vec<Vec<f32>> = (0..ntracks)
        .map(|i| {
            (0..nkeys)
                .map(|k| {
                    let moved = if uneven {
                        0.015 + jitter[i * nkeys + k].x
                    } else {
                        0.0
                    };
                    k as f32 * 0.04 + moved
                })
                .collect()
        })
        .collect();
    let tracks =
        RotationTracks::new((0..ntracks).map(|i| (&times[i][..], &keys[i * nkeys..(i + 1) * nkeys])))?;
    let nt = n / ntracks;
    let sample_times: Vec<f32> = (0..nt).map(|j| -1.0 + 42.0 * j as f32 / nt as f32).collect();
    let n = nt * ntracks;
    let opts = SampleOptions::default();
    let got = gpu.sample_tracks(&tracks, &sample_times, opts)?;
    let want = cpu::sample::sample_tracks_f64(&tracks, &sample_times, opts)?;
    let err = max_sampled(n, 200_000, |k| quat_dist(got[k], want[k]));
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

/// The device's copy bandwidth: n points from one resident buffer into another
/// (`gpu_resident`), against a one-thread and an all-core copy of the same slice on the CPU.
fn bench_copy(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    let p = points(n, 11, 100.0)?;
    let src = gpu.buffer_from(&p)?;
    let mut dst = gpu.buffer::<Vec3>(n)?;
    dst.copy_from(&src)?;
    if dst.read()? != p {
        return Err("copy: the device copy differs from its source".into());
    }
    let mut out = host_vec(n, Vec3::ZERO)?;
    let mut out_par = host_vec(n, Vec3::ZERO)?;
    let mut ms = Measured::new(rows, "copy", n, 24 * n as u64, runs);
    ms.add("gpu_resident", Some(0.0), || Ok(dst.copy_from(&src)?));
    ms.add("glam_1t", None, || {
        out.copy_from_slice(&p);
        std::hint::black_box(&mut out);
        Ok(())
    });
    ms.add("glam_rayon", None, || {
        out_par
            .par_chunks_mut(1 << 14)
            .zip(p.par_chunks(1 << 14))
            .for_each(|(o, q)| o.copy_from_slice(q));
        std::hint::black_box(&mut out_par);
        Ok(())
    });
    ms.finish()
}

/// The floor of every call: one workgroup of a kernel that does nothing, submitted and
/// waited for (`n` is ignored: nothing moves). Read every operation's time at small n against it.
fn bench_submit(gpu: &Gpu, n: usize, runs: usize, rows: &mut Vec<Row>) -> CliResult {
    gpu.round_trip()?;
    let mut ms = Measured::new(rows, "submit", n, 0, runs);
    ms.add("gpu_resident", None, || Ok(gpu.round_trip()?));
    ms.finish()
}

fn print_table(report: &Report) {
    println!("device: {}", report.device);
    println!("driver: {}", report.driver);
    println!("cpu:    {} ({} threads)", report.cpu, report.threads);
    if let (Some(b), Some(a)) = (report.load_before, report.load_after) {
        println!(
            "load:   {:.2} before, {:.2} after (1-minute load average)",
            b[0], a[0]
        );
    }
    println!();
    println!(
        "| {:<13} | {:>11} | {:<15} | {:>10} | {:>8} | {:>6} | {:>8} | {:>8} | {:>10} |",
        "op", "n", "path", "median ms", "Mpts/s", "GB/s", "vs glam", "% memcpy", "max err"
    );
    println!(
        "|{}|",
        ["---"; 9]
            .map(|s| format!("{s:-<10}"))
            .join("|")
            .replace("----------", "---")
    );
    for r in &report.results {
        let same = |path: &str| {
            report
                .results
                .iter()
                .find(|x| x.op == r.op && x.n == r.n && x.path == path)
                .map(|x| x.median_s)
        };
        let t = r.median_s;
        let ratio = same("glam_1t")
            .map(|g| format!("{:.2}x", g / t))
            .unwrap_or_else(|| "-".into());
        let ceiling = same("memcpy")
            .map(|c| format!("{:.0} %", 100.0 * c / t))
            .unwrap_or_else(|| "-".into());
        let err = r
            .max_rel_err
            .map(|e| format!("{e:.2e}"))
            .unwrap_or_else(|| "-".into());
        println!(
            "| {:<13} | {:>11} | {:<15} | {:>10.2} | {:>8.1} | {:>6.2} | {:>8} | {:>8} | {:>10} |",
            r.op,
            r.n,
            r.path,
            t * 1e3,
            r.n as f64 / t / 1e6,
            r.bytes as f64 / t / 1e9,
            ratio,
            ceiling,
            err
        );
    }
    println!();
    println!("vs glam: glam 1-thread time / this time (higher is faster). % memcpy: share of a 1-thread memcpy of the same bytes.");
    println!("copy: n points copied between two device buffers (gpu_resident) or two host slices: the bandwidth ceiling.");
    println!("max err: largest |GPU - f64| relative to the operand size (sum|terms| for affine, |v| (+ |t|) for rotations; for spherical the larger of the angle error in rad and the relative error of r), over sampled items; f32 epsilon is 1.19e-7.");
}

/// Runs `vkxform bench`.
pub fn run(args: &BenchArgs) -> CliResult {
    let sizes = if args.sweep {
        let max = parse_sizes(&args.max_n)?.into_iter().max().unwrap_or(1);
        crate::sweep::sizes(max)
    } else {
        parse_sizes(&args.n)?
    };
    let ops = scenarios(&args.op)?;
    let names: Vec<&str> = ops.iter().map(|s| s.name).collect();
    if !args.sweep {
        check_memory(&names, &sizes)?;
    }
    let json = match &args.json {
        Some(path) => Some((
            path,
            std::fs::File::create(path).map_err(|e| format!("--json {}: {e}", path.display()))?,
        )),
        None => None,
    };
    let runs = usize::try_from(args.runs).unwrap_or(usize::MAX);
    let gpu = Gpu::with_options(crate::gpu_options(args.device.as_deref())?)?;
    let info = gpu.device_info();
    let load_before = load_average();
    let bar = ProgressBar::new((ops.len() * sizes.len()) as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed}] {bar:30} {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut rows = Vec::new();
    let mut sweep = Vec::new();
    if args.sweep {
        let max = sizes.last().copied().unwrap_or(1);
        sweep = crate::sweep::run(&gpu, &ops, max, runs, &mut rows, &args.plots, &bar)?;
    } else {
        for op in &ops {
            for &n in &sizes {
                bar.set_message(format!("{} n={n}", op.name));
                (op.run)(&gpu, n, runs, &mut rows)?;
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    let report = Report {
        device: format!(
            "{} ({}, {:?} shaders, {:?}, {} memory)",
            info.name,
            info.device_type,
            gpu.shader_variant(),
            gpu.access_path(),
            if gpu.uses_direct_memory() {
                "direct"
            } else {
                "staged"
            }
        ),
        driver: format!(
            "{} {}",
            info.driver_name.as_deref().unwrap_or("?"),
            info.driver_info.as_deref().unwrap_or("")
        ),
        driver_name: info.driver_name.clone().unwrap_or_default(),
        driver_version: info.driver_info.clone().unwrap_or_default(),
        access: format!("{:?}", gpu.access_path()),
        cpu: cpu_name(),
        threads: rayon::current_num_threads(),
        load_before,
        load_after: load_average(),
        results: rows,
        sweep,
    };
    print_table(&report);
    for s in &report.sweep {
        println!(
            "sweep {}: resident beats glam_1t from n = {}, glam_rayon from n = {}; plain beats glam_1t from n = {}; slope above {:.2}",
            s["op"].as_str().unwrap_or(""),
            s["gpu_resident_beats_glam_1t_from"],
            s["gpu_resident_beats_glam_rayon_from"],
            s["gpu_plain_beats_glam_1t_from"],
            s["gpu_resident_slope_above_crossover"].as_f64().unwrap_or(f64::NAN)
        );
    }
    if args.sweep {
        println!("plots: {}", args.plots.display());
    }
    if let Some((path, mut file)) = json {
        use std::io::Write as _;
        file.write_all(serde_json::to_string_pretty(&report)?.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::SCENARIOS;

    /// Every scenario measures a registered operation (by its registry name), and every name is
    /// unique.
    #[test]
    fn scenarios_measure_registered_operations() {
        for s in SCENARIOS {
            assert!(
                s.operation.is_empty() || vkxform::OPERATIONS.iter().any(|o| o.name == s.operation),
                "scenario `{}` names `{}`, which is not registered",
                s.name,
                s.operation
            );
            assert_eq!(SCENARIOS.iter().filter(|t| t.name == s.name).count(), 1);
        }
    }
}
