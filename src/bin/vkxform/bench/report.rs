//! What `vkxform bench` reports: the machine and device first, each scenario's rows as soon as
//! it has run (the ratios to glam on one thread and to a memcpy of the same bytes), the notes
//! and failures at the end, and the same as JSON.

use super::measure::Row;
use serde::Serialize;
use vkxform::Gpu;

/// A scenario and size that failed, and why.
#[derive(Serialize, Clone, Debug)]
pub(crate) struct Failure {
    pub(crate) op: String,
    pub(crate) n: usize,
    pub(crate) error: String,
}

/// Everything one run measured, as written with `--json`.
#[derive(Serialize)]
pub(crate) struct Report {
    pub(crate) device: String,
    pub(crate) driver: String,
    /// Driver name as the device reports it (e.g. `llvmpipe`).
    pub(crate) driver_name: String,
    /// Driver description with its version (e.g. `Mesa 25.0.7 (LLVM 15.0.6)`).
    pub(crate) driver_version: String,
    /// How the kernels reached their buffers: `Descriptors` or `DeviceAddress`.
    pub(crate) access: String,
    pub(crate) cpu: String,
    pub(crate) threads: usize,
    /// 1-, 5- and 15-minute load averages before and after the run (`/proc/loadavg`), to judge
    /// how busy the machine was.
    pub(crate) load_before: Option<[f64; 3]>,
    pub(crate) load_after: Option<[f64; 3]>,
    pub(crate) results: Vec<Row>,
    /// Sizes that ran other than as asked (a scenario's limit, the memory available) or were
    /// skipped, and why.
    pub(crate) notes: Vec<String>,
    /// Scenarios and sizes that failed, with their errors; the other rows stand.
    pub(crate) failures: Vec<Failure>,
    /// With `--sweep`: per operation, the crossover sizes and the slope of the cost above them.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub(crate) sweep: Vec<serde_json::Value>,
}

/// The three load averages of `/proc/loadavg`, where the system has it.
pub(crate) fn load_average() -> Option<[f64; 3]> {
    let s = std::fs::read_to_string("/proc/loadavg").ok()?;
    let mut it = s.split_whitespace().map(|v| v.parse::<f64>());
    Some([it.next()?.ok()?, it.next()?.ok()?, it.next()?.ok()?])
}

/// The CPU's model name (`/proc/cpuinfo`), or the architecture.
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

impl Report {
    /// An empty report of `gpu` on this machine, the load taken now.
    pub(crate) fn new(gpu: &Gpu) -> Report {
        let info = gpu.device_info();
        Report {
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
            load_before: load_average(),
            load_after: None,
            results: Vec::new(),
            notes: Vec::new(),
            failures: Vec::new(),
            sweep: Vec::new(),
        }
    }

    /// Prints the machine, the device and the table's head.
    pub(crate) fn print_head(&self) {
        println!("device: {}", self.device);
        println!("driver: {}", self.driver);
        println!("cpu:    {} ({} threads)", self.cpu, self.threads);
        if let Some(b) = self.load_before {
            println!("load:   {:.2} before (1-minute load average)", b[0]);
        }
        println!();
        println!(
            "| {:<13} | {:>11} | {:<15} | {:>10} | {:>8} | {:>6} | {:>8} | {:>8} | {:>10} |",
            "op", "n", "path", "median ms", "Mpts/s", "GB/s", "vs glam", "% memcpy", "max err"
        );
        println!("|{}|", ["---"; 9].join("|"));
    }

    /// Adds the rows of one scenario and size, and prints them.
    pub(crate) fn add(&mut self, rows: Vec<Row>) {
        for r in &rows {
            let same = |path: &str| {
                rows.iter()
                    .find(|x| x.op == r.op && x.n == r.n && x.path == path)
                    .map(|x| x.median_s)
            };
            println!("{}", row_line(r, same("glam_1t"), same("memcpy")));
        }
        self.results.extend(rows);
    }

    /// Prints the footnotes, the notes, the sweep's summaries and the failures, with the
    /// load taken now.
    pub(crate) fn print_tail(&mut self) {
        self.load_after = load_average();
        println!();
        println!("vs glam: glam 1-thread time / this time (higher is faster). % memcpy: share of a 1-thread memcpy of the same bytes.");
        println!("copy: n points copied between two device buffers (gpu_resident) or two host slices: the bandwidth ceiling.");
        println!("max err: largest |GPU - f64| relative to the operand size (sum|terms| for affine, |v| (+ |t|) for rotations; for spherical the larger of the angle error in rad and the relative error of r), over sampled items; f32 epsilon is 1.19e-7.");
        if let Some(a) = self.load_after {
            println!("load:   {:.2} after (1-minute load average)", a[0]);
        }
        for note in &self.notes {
            println!("note: {note}");
        }
        for s in &self.sweep {
            println!(
                "sweep {}: resident beats glam_1t from n = {}, glam_rayon from n = {}; plain beats glam_1t from n = {}; slope above {:.2}",
                s["op"].as_str().unwrap_or(""),
                s["gpu_resident_beats_glam_1t_from"],
                s["gpu_resident_beats_glam_rayon_from"],
                s["gpu_plain_beats_glam_1t_from"],
                s["gpu_resident_slope_above_crossover"].as_f64().unwrap_or(f64::NAN)
            );
        }
        for f in &self.failures {
            println!("FAILED: {} n = {}: {}", f.op, f.n, f.error);
        }
    }
}

/// One row of the table, with the glam 1-thread and memcpy times of its scenario and size.
fn row_line(r: &Row, glam_1t: Option<f64>, memcpy: Option<f64>) -> String {
    let t = r.median_s;
    let ratio = glam_1t.map_or_else(|| "-".into(), |g| format!("{:.2}x", g / t));
    let ceiling = memcpy.map_or_else(|| "-".into(), |c| format!("{:.0} %", 100.0 * c / t));
    let err = r.max_rel_err.map_or_else(|| "-".into(), |e| format!("{e:.2e}"));
    format!(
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
    )
}
