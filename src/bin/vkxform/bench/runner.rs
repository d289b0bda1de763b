//! Runs one scenario at one size: announces it on stderr, and returns its rows, or its error
//! (a panic included) as a [`Failure`], so that one failing scenario leaves the others to run.

use super::measure::Row;
use super::report::Failure;
use super::scenarios::Scenario;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;
use vkxform::Gpu;

/// Runs `scenario` at `n` items, `runs` timed runs per path; `step` is `(k, of)` for the
/// progress line.
pub(crate) fn run_one(
    gpu: &Gpu,
    scenario: &Scenario,
    n: usize,
    runs: usize,
    step: (usize, usize),
) -> Result<Vec<Row>, Failure> {
    eprintln!("bench {}/{}: {}, n = {n}", step.0, step.1, scenario.name);
    let start = Instant::now();
    let mut rows = Vec::new();
    let outcome = catch_unwind(AssertUnwindSafe(|| (scenario.run)(gpu, n, runs, &mut rows)));
    let error = match outcome {
        Ok(Ok(())) => {
            eprintln!(
                "bench {}/{}: {}, n = {n}: {:.1} s",
                step.0,
                step.1,
                scenario.name,
                start.elapsed().as_secs_f64()
            );
            return Ok(rows);
        }
        Ok(Err(e)) => e.to_string(),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            format!("panicked: {what}")
        }
    };
    eprintln!(
        "bench {}/{}: {}, n = {n}: FAILED: {error}",
        step.0, step.1, scenario.name
    );
    Err(Failure {
        op: scenario.name.to_string(),
        n,
        error,
    })
}
