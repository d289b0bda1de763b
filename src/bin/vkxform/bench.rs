//! `vkxform bench`: every operation, on the device and on the CPU, measured in the same run.
//!
//! Paths per operation and size: `gpu_plain` (host slices in, a new `Vec` out), `gpu_resident`
//! (inputs and output in `GpuBuffer`s already on the device; for sampling, the tracks uploaded
//! as `GpuTracks` and the output; for sampling, `gpu_plain` samples a tracks value the device
//! has not seen yet and `gpu_plain_again` the same value again, which binds the device copy
//! the first call kept), `glam_1t` (glam on one thread, into a preallocated buffer),
//! `glam_rayon` (the same on all cores) and `memcpy` (one thread copying as many bytes as the
//! operation reads, into a preallocated buffer: the memory ceiling). Times are medians of
//! `--runs` after one warm-up of every path, the paths interleaved ([`measure`]).
//!
//! The jobs, each in its own module: the scenario table ([`scenarios`]) and the scenarios
//! ([`transforms`], [`layouts`], [`spherical`], [`sampling`], [`device`], [`character`]) on
//! shared inputs, error measures and timing ([`inputs`], [`accuracy`], [`elementwise`],
//! [`measure`]); the sizes each scenario runs ([`sizes`]); running one scenario with its
//! failure kept ([`runner`]); the report ([`report`]) and the sweep with its plots ([`sweep`],
//! [`plot`]). The scenario modules never import the ones above them.

mod accuracy;
mod character;
mod device;
mod elementwise;
mod inputs;
mod layouts;
mod measure;
mod plot;
mod report;
mod runner;
mod sampling;
mod scenarios;
mod sizes;
mod spherical;
mod sweep;
mod transforms;

use crate::CliResult;
use clap::Args;
use report::Report;
use scenarios::Scenario;
use sizes::{Shortfall, Size};
use vkxform::Gpu;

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
    /// Sizes, comma-separated, with optional K/M/G suffix (decimal: 1M = 1,000,000), or
    /// `past-binding`: for each operation the fewest items whose largest buffer exceeds the
    /// 2^27 bytes every device can bind at once [default: 1M,16M]. A size past an operation's
    /// own limit runs at that limit, with a note; one the memory available cannot hold is
    /// refused before anything runs (the default sizes are lowered to what fits instead).
    #[arg(long)]
    n: Option<String>,
    /// Paths to time, comma-separated names or prefixes (e.g. `gpu` for the device's paths
    /// only, `gpu_resident,glam`); default: all (gpu_plain, gpu_plain_again, gpu_into,
    /// gpu_resident, gpu_walk, gpu_level, gpu_sequence, glam_1t, glam_1t_alloc, glam_rayon,
    /// memcpy, where a scenario has them).
    #[arg(long, default_value = "")]
    paths: String,
    /// Device selector (index or name substring); default: VKXFORM_DEVICE or the preferred one.
    #[arg(long)]
    device: Option<String>,
    /// Timed runs per path, after one warm-up (at least 1).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    runs: u64,
    /// Also write the results as JSON to this file (created before the run, so that a bad
    /// path fails at once; written even when some operations fail).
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

/// The sizes of a run without `--n`.
const DEFAULT_SIZES: &str = "1M,16M";

/// The steps of a run: each scenario and the size it runs, in order.
type Steps = Vec<(&'static Scenario, usize)>;

/// The scenarios and sizes of a run without `--sweep`, in order, and the notes on sizes that
/// run other than as asked. A size below a scenario's minimum is an error where the scenario
/// was named, and skipped with a note under `all`; one past the memory available does what
/// `shortfall` says.
fn plan(
    ops: &[&'static Scenario],
    named: bool,
    sizes: &[Size],
    shortfall: Shortfall,
) -> CliResult<(Steps, Vec<String>)> {
    let available = sizes::available_memory();
    let mut steps = Vec::new();
    let mut notes = Vec::new();
    for &op in ops {
        let mut seen = Vec::new();
        for &size in sizes {
            match op.resolve(size, named, available, shortfall)? {
                Some((n, note)) => {
                    notes.extend(note);
                    if !seen.contains(&n) {
                        seen.push(n);
                        steps.push((op, n));
                    }
                }
                None => notes.push(format!(
                    "{}: skipped {size}: it needs at least {} items",
                    op.name,
                    op.min_n.map_or(1, |m| m.0)
                )),
            }
        }
    }
    Ok((steps, notes))
}

/// Runs `vkxform bench`. Each scenario's rows print as it finishes; a scenario that fails
/// leaves the others to run and is reported at the end, and the command then fails.
pub fn run(args: &BenchArgs) -> CliResult {
    let (ops, named) = scenarios::chosen(&args.op)?;
    measure::choose_paths(&args.paths)?;
    let runs = usize::try_from(args.runs).unwrap_or(usize::MAX);
    let (steps, notes, max_n) = if args.sweep {
        let max = sizes::parse(&args.max_n)?
            .into_iter()
            .map(|s| match s {
                Size::Items(n) => Ok(n),
                Size::PastBinding => Err("--max-n: a sweep needs a number of items"),
            })
            .collect::<Result<Vec<_>, _>>()?;
        (Vec::new(), Vec::new(), max.into_iter().max().unwrap_or(1))
    } else {
        let (sizes, shortfall) = match &args.n {
            Some(n) => (sizes::parse(n)?, Shortfall::Refuse),
            None => (sizes::parse(DEFAULT_SIZES)?, Shortfall::Lower),
        };
        let (steps, notes) = plan(&ops, named, &sizes, shortfall)?;
        (steps, notes, 0)
    };
    let json = match &args.json {
        Some(path) => Some((
            path,
            std::fs::File::create(path).map_err(|e| format!("--json {}: {e}", path.display()))?,
        )),
        None => None,
    };
    let gpu = Gpu::with_options(crate::gpu_options(args.device.as_deref())?)?;
    let mut report = Report::new(&gpu);
    report.notes = notes;
    for note in &report.notes {
        eprintln!("bench: {note}");
    }
    report.print_head();
    if args.sweep {
        report.sweep = sweep::run(&gpu, &ops, max_n, runs, &mut report, &args.plots)?;
    } else {
        for (k, &(op, n)) in steps.iter().enumerate() {
            match runner::run_one(&gpu, op, n, runs, (k + 1, steps.len())) {
                Ok(rows) => report.add(rows),
                Err(f) => report.failures.push(f),
            }
        }
    }
    report.print_tail();
    if args.sweep {
        println!("plots: {}", args.plots.display());
    }
    if let Some((path, mut file)) = json {
        use std::io::Write as _;
        file.write_all(serde_json::to_string_pretty(&report)?.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    match report.failures.len() {
        0 => Ok(()),
        k => Err(format!(
            "{k} scenario run(s) failed: {} (the other results stand)",
            report
                .failures
                .iter()
                .map(|f| format!("{} n = {}", f.op, f.n))
                .collect::<Vec<_>>()
                .join(", ")
        )
        .into()),
    }
}
