//! Measurement: the paths of one scenario and size, warmed up once and then timed in
//! interleaved rounds (round r runs every path once, starting from a different one each round,
//! so that a burst of load from elsewhere on the machine slows all paths alike), with the
//! memcpy of the same bytes as the ceiling.

use super::inputs::host_vec;
use crate::CliResult;
use serde::Serialize;
use std::sync::OnceLock;
use std::time::Instant;

/// Every path a scenario may time.
pub(crate) const PATHS: [&str; 11] = [
    "gpu_plain",
    "gpu_plain_again",
    "gpu_into",
    "gpu_resident",
    "gpu_walk",
    "gpu_level",
    "gpu_sequence",
    "glam_1t",
    "glam_1t_alloc",
    "glam_rayon",
    "memcpy",
];

/// The paths a run times (`--paths`): names or prefixes of [`PATHS`]; every path when unset
/// or empty.
static CHOSEN: OnceLock<Vec<String>> = OnceLock::new();

/// Times only the paths `list` names (comma-separated names or prefixes of [`PATHS`], e.g.
/// `gpu`); the first call decides for the process.
pub(crate) fn choose_paths(list: &str) -> CliResult {
    let chosen: Vec<String> = list
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(str::to_string)
        .collect();
    for p in &chosen {
        if !PATHS.iter().any(|k| k.starts_with(p.as_str())) {
            return Err(format!(
                "--paths: `{p}` is no path or prefix of one (paths: {})",
                PATHS.join(", ")
            )
            .into());
        }
    }
    let _ = CHOSEN.set(chosen);
    Ok(())
}

/// Whether this run times `path`.
fn chosen(path: &str) -> bool {
    CHOSEN
        .get()
        .is_none_or(|c| c.is_empty() || c.iter().any(|p| path.starts_with(p.as_str())))
}

/// One measured path.
#[derive(Serialize, Clone, Debug)]
pub(crate) struct Row {
    pub(crate) op: String,
    pub(crate) n: usize,
    pub(crate) path: &'static str,
    pub(crate) median_s: f64,
    pub(crate) min_s: f64,
    pub(crate) max_s: f64,
    pub(crate) max_rel_err: Option<f64>,
    /// Bytes the operation reads and writes per call.
    #[serde(skip)]
    pub(crate) bytes: u64,
}

/// (median, min, max) of `t` (not empty).
fn summary(mut t: Vec<f64>) -> (f64, f64, f64) {
    t.sort_by(f64::total_cmp);
    (t[t.len() / 2], t[0], t[t.len() - 1])
}

/// Pause before each timed run: lets the previous path's threads (rayon's workers, the
/// driver's) go idle.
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
    /// The paths of `op` at `n` items, moving `bytes` per call, timed `runs` times each; the
    /// rows go to `rows`.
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

    /// A path: its name (one of [`PATHS`]), its largest error (`None` for the CPU baselines)
    /// and one run; left out unless the run times it.
    pub(crate) fn add<F: FnMut() -> CliResult + 'a>(&mut self, path: &'static str, err: Option<f64>, f: F) {
        debug_assert!(PATHS.contains(&path), "unknown path {path}");
        if chosen(path) {
            self.paths.push((path, err, Box::new(f)));
        }
    }

    /// Adds the memcpy ceiling (one thread copying `bytes / 2` bytes: read + write = bytes),
    /// warms every path up once, then runs `runs` interleaved rounds and records each path's
    /// median, min and max.
    pub(crate) fn finish(mut self) -> CliResult {
        let len = (self.bytes / 2) as usize;
        if len > 0 && chosen("memcpy") {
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
