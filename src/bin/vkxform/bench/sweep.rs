//! `vkxform bench --sweep`: every chosen scenario (the character ones included) from 1 item to
//! `--max-n` in decade steps, every path, with the crossover sizes where the device beats glam
//! on one thread and on all cores, the slope of the cost above them, and log-log plots of the
//! time per call and of the items per second (SVG).

use super::measure::Row;
use super::plot::{log_log, Mark, Series};
use super::report::Report;
use super::runner::run_one;
use super::scenarios::Scenario;
use super::sizes::{available_memory, Shortfall, Size};
use crate::CliResult;
use std::path::Path;
use vkxform::Gpu;

/// The sizes of a sweep up to `max`: 1, 10, 100, ... (decades).
pub(crate) fn sizes(max: usize) -> Vec<usize> {
    let mut v = Vec::new();
    let mut n = 1usize;
    while n <= max {
        v.push(n);
        match n.checked_mul(10) {
            Some(m) => n = m,
            None => break,
        }
    }
    v
}

/// The smallest swept size from which `path` is faster than `base` at every larger size too.
fn crossover(rows: &[&Row], path: &str, base: &str) -> Option<usize> {
    let time = |n: usize, p: &str| rows.iter().find(|r| r.n == n && r.path == p).map(|r| r.median_s);
    let mut ns: Vec<usize> = rows.iter().map(|r| r.n).collect();
    ns.sort_unstable();
    ns.dedup();
    let mut from = None;
    for n in ns.into_iter().rev() {
        match (time(n, path), time(n, base)) {
            (Some(t), Some(b)) if t < b => from = Some(n),
            (Some(_), Some(_)) => break,
            _ => {}
        }
    }
    from
}

/// Least-squares slope of log(time) against log(n) over the sizes from `from` on: 1.0 is a
/// cost linear in the work.
fn slope(rows: &[&Row], path: &str, from: usize) -> Option<f64> {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.path == path && r.n >= from && r.median_s > 0.0)
        .map(|r| ((r.n as f64).ln(), r.median_s.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let k = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / k,
        pts.iter().map(|p| p.1).sum::<f64>() / k,
    );
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Runs the sweep of `ops` up to `max_n`, adding rows (and failures) to `report`; returns one
/// JSON summary per operation and writes its plots into `plots`. Sizes outside a scenario's
/// limits or the memory available are skipped with a note.
pub(crate) fn run(
    gpu: &Gpu,
    ops: &[&'static Scenario],
    max_n: usize,
    runs: usize,
    report: &mut Report,
    plots: &Path,
) -> CliResult<Vec<serde_json::Value>> {
    std::fs::create_dir_all(plots).map_err(|e| format!("--plots {}: {e}", plots.display()))?;
    let mut plan = Vec::new();
    for &op in ops {
        let mut skipped = Vec::new();
        let mut ns = Vec::new();
        for n in sizes(max_n) {
            if n < op.granule {
                skipped.push(format!("{n}: fewer items than one group of {}", op.granule));
                continue;
            }
            match op.resolve(Size::Items(n), false, available_memory(), Shortfall::Refuse) {
                Ok(Some((m, None))) => ns.push(m),
                Ok(Some((_, Some(note)))) => skipped.push(format!("{n}: {note}")),
                Ok(None) => skipped.push(format!("{n}: fewer than {} items", op.min_n.map_or(1, |m| m.0))),
                Err(e) => skipped.push(format!("{n}: {e}")),
            }
        }
        plan.push((op, ns, skipped));
    }
    let total: usize = plan.iter().map(|p| p.1.len()).sum();
    let mut step = 0;
    let mut summaries = Vec::new();
    for (op, ns, skipped) in plan {
        for n in ns {
            step += 1;
            match run_one(gpu, op, n, runs, (step, total)) {
                Ok(rows) => report.add(rows),
                Err(f) => report.failures.push(f),
            }
        }
        for s in &skipped {
            report.notes.push(format!("sweep: {}: skipped n = {s}", op.name));
        }
        let rows = &report.results;
        let mine: Vec<&Row> = rows.iter().filter(|r| r.op == op.name).collect();
        let mut summary = serde_json::json!({ "op": op.name, "skipped": skipped });
        let mut marks = Vec::new();
        for path in ["gpu_plain", "gpu_resident"] {
            for base in ["glam_1t", "glam_rayon"] {
                let c = crossover(&mine, path, base);
                summary[format!("{path}_beats_{base}_from")] = serde_json::json!(c);
                if let Some(c) = c {
                    if path == "gpu_resident" {
                        marks.push(Mark {
                            x: c as f64,
                            label: format!("resident beats {base} from {c}"),
                        });
                    }
                }
            }
        }
        let from = crossover(&mine, "gpu_resident", "glam_1t")
            .unwrap_or(100_000)
            .max(10_000);
        summary["gpu_resident_slope_above_crossover"] = serde_json::json!(slope(&mine, "gpu_resident", from));
        let mut paths: Vec<&str> = mine.iter().map(|r| r.path).collect();
        paths.dedup();
        paths.sort_unstable();
        paths.dedup();
        let line = |path: &str, f: &dyn Fn(&Row) -> f64| Series {
            name: path.to_string(),
            points: mine
                .iter()
                .filter(|r| r.path == path)
                .map(|r| (r.n as f64, f(r)))
                .collect(),
        };
        let per_call: Vec<Series> = paths.iter().map(|p| line(p, &|r| r.median_s * 1e3)).collect();
        let rate: Vec<Series> = paths
            .iter()
            .map(|p| line(p, &|r| r.n as f64 / r.median_s))
            .collect();
        for (file, svg) in [
            (
                format!("{}-time.svg", op.name),
                log_log(
                    &format!("{}: time per call", op.name),
                    "items per call",
                    "ms per call",
                    &per_call,
                    &marks,
                ),
            ),
            (
                format!("{}-rate.svg", op.name),
                log_log(
                    &format!("{}: items per second", op.name),
                    "items per call",
                    "items / s",
                    &rate,
                    &marks,
                ),
            ),
        ] {
            let path = plots.join(file);
            std::fs::write(&path, svg).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        summaries.push(summary);
    }
    Ok(summaries)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(n: usize, path: &'static str, t: f64) -> Row {
        Row {
            op: "affine".into(),
            n,
            path,
            median_s: t,
            min_s: t,
            max_s: t,
            max_rel_err: None,
            bytes: 0,
        }
    }

    #[test]
    fn crossover_is_where_the_device_stays_ahead() {
        let rows = [
            row(1, "gpu_resident", 1e-4),
            row(1, "glam_1t", 1e-8),
            row(10, "gpu_resident", 1e-4),
            row(10, "glam_1t", 1e-3),
            row(100, "gpu_resident", 2e-3),
            row(100, "glam_1t", 1e-3),
            row(1000, "gpu_resident", 1e-3),
            row(1000, "glam_1t", 1e-2),
            row(10000, "gpu_resident", 1e-2),
            row(10000, "glam_1t", 1e-1),
        ];
        let refs: Vec<&Row> = rows.iter().collect();
        assert_eq!(crossover(&refs, "gpu_resident", "glam_1t"), Some(1000));
        let s = slope(&refs, "gpu_resident", 1000).unwrap();
        assert!((s - 1.0).abs() < 1e-9, "{s}");
        assert_eq!(sizes(1000), [1, 10, 100, 1000]);
    }
}
