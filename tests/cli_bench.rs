//! `vkxform bench`: the real binary on small sizes, its `--json` schema and its argument errors.

use std::process::{Command, Output};

fn bench(args: &[&str]) -> Output {
    bench_with(args, &[])
}

fn bench_with(args: &[&str], env: &[(&str, &str)]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vkxform"))
        .arg("bench")
        .args(args)
        .env("VKXFORM_VALIDATION", "1")
        .envs(env.iter().copied())
        .output()
        .expect("run vkxform bench")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

const PATHS: [&str; 7] = [
    "gpu_plain",
    "gpu_into",
    "gpu_resident",
    "glam_1t",
    "glam_1t_alloc",
    "glam_rayon",
    "memcpy",
];

/// A copy between device buffers has no plain or `_into` form and nothing to allocate; the
/// round trip of `submit` moves nothing; the character scenarios time the plain and resident
/// forms (and `clip_joints` both hierarchy schemes too).
fn paths(op: &str) -> Vec<&'static str> {
    const CHARACTER: [&str; 5] = ["gpu_plain", "gpu_resident", "glam_1t", "glam_rayon", "memcpy"];
    match op {
        "submit" => vec!["gpu_resident"],
        "skin" | "hierarchy" | "clip" => CHARACTER.to_vec(),
        "clip_joints" => CHARACTER.into_iter().chain(["gpu_walk", "gpu_level"]).collect(),
        "sequence" => vec!["gpu_sequence", "gpu_resident", "gpu_plain", "glam_1t", "memcpy"],
        "sample" | "sample_uneven" => PATHS
            .into_iter()
            .flat_map(|p| {
                if p == "gpu_plain" {
                    vec![p, "gpu_plain_again"]
                } else {
                    vec![p]
                }
            })
            .collect(),
        "copy" => PATHS
            .into_iter()
            .filter(|p| !["gpu_plain", "gpu_into", "glam_1t_alloc"].contains(p))
            .collect(),
        _ => PATHS.to_vec(),
    }
}

#[test]
fn json_has_every_op_and_path_with_errors_within_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("results.json");
    let out = bench(&[
        "--n",
        "1000,2003",
        "--runs",
        "2",
        "--json",
        file.to_str().unwrap(),
    ]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(stdout.contains("| affine"), "no table in:\n{stdout}");

    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    for key in ["device", "driver", "cpu"] {
        assert!(v[key].as_str().is_some_and(|s| !s.is_empty()), "`{key}` in {v}");
    }
    assert!(v["threads"].as_u64().is_some_and(|t| t >= 1), "{v}");
    let results = v["results"].as_array().expect("`results` array");
    // Sampling needs a whole number of times for 1,000 tracks, so it runs 1,000 and 2,000.
    let mut expected = 0;
    for (op, sizes) in [
        ("affine", [1000, 2003]),
        ("affine_vec4", [1000, 2003]),
        ("affine_soa", [1000, 2003]),
        ("rotate", [1000, 2003]),
        ("rotate_vec4", [1000, 2003]),
        ("rotate_soa", [1000, 2003]),
        ("rigid", [1000, 2003]),
        ("slerp", [1000, 2003]),
        ("sample", [1000, 2000]),
        ("sample_uneven", [1000, 2000]),
        ("spherical", [1000, 2003]),
        ("copy", [1000, 2003]),
        ("submit", [1000, 2003]),
        ("skin", [1000, 2003]),
        // Whole poses of 100 joints, or 100 characters.
        ("hierarchy", [1000, 2000]),
        ("clip", [1000, 2000]),
        ("clip_joints", [1000, 2000]),
        // Whole characters of 64 joints.
        ("sequence", [960, 1984]),
    ] {
        for n in sizes {
            for path in paths(op) {
                expected += 1;
                let row = results
                    .iter()
                    .find(|r| r["op"] == op && r["n"] == n && r["path"] == path)
                    .unwrap_or_else(|| panic!("no {op} n={n} {path} row in {v}"));
                let (median, min, max) = (
                    row["median_s"].as_f64().unwrap(),
                    row["min_s"].as_f64().unwrap(),
                    row["max_s"].as_f64().unwrap(),
                );
                assert!(0.0 < min && min <= median && median <= max, "{row}");
                let err = &row["max_rel_err"];
                if op == "copy" && path == "gpu_resident" {
                    assert_eq!(err.as_f64(), Some(0.0), "{row}");
                } else if op == "submit" {
                    assert!(err.is_null(), "{row}");
                } else if path.starts_with("gpu") {
                    // Relative to the operand size: a few f32 epsilons at most.
                    let e = err.as_f64().unwrap_or_else(|| panic!("no error in {row}"));
                    assert!((0.0..1e-6).contains(&e), "{row}");
                } else {
                    assert!(err.is_null(), "{row}");
                }
            }
        }
    }
    assert_eq!(results.len(), expected, "{v}");
    assert_eq!(v["failures"].as_array().map(Vec::len), Some(0), "{v}");
    for key in ["driver_name", "driver_version", "access"] {
        assert!(v[key].as_str().is_some_and(|s| !s.is_empty()), "`{key}` in {v}");
    }
    for key in ["load_before", "load_after"] {
        assert!(v[key].as_array().is_some_and(|a| a.len() == 3), "`{key}` in {v}");
    }
}

#[test]
fn one_op_and_size() {
    let out = bench(&["--op", "rotate", "--n", "1K", "--runs", "1"]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{}", text(&out.stderr));
    assert!(stdout.contains("| rotate"), "{stdout}");
    assert!(!stdout.contains("| affine"), "{stdout}");
}

#[test]
fn bad_arguments_are_errors_that_name_them() {
    for (args, needle) in [
        (&["--op", "spin"][..], "spin"),
        (&["--n", "12Q"][..], "12Q"),
        (&["--op", "sample", "--n", "999"][..], "--n"),
    ] {
        let out = bench(args);
        let stderr = text(&out.stderr);
        assert_ne!(out.status.code(), Some(0), "{args:?} succeeded");
        assert!(stderr.contains(needle), "{args:?}: no {needle:?} in:\n{stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}:\n{stderr}");
    }
}

/// The scenarios of `--op all`, in order, and the size `--n past-binding` runs each at: the
/// fewest items whose largest device buffer exceeds 2^27 bytes (12-byte points, 16-byte
/// quaternions and weights, 4-byte columns, 64-byte matrices), in whole groups (1,000 sample
/// times, poses of 100 joints, 100 characters). `submit` moves nothing; a recorded `sequence`
/// binds each result whole, so it runs at the most one binding holds.
const PAST_BINDING: [(&str, u64); 18] = [
    ("affine", 11_184_811),
    ("rotate", 11_184_811),
    ("affine_vec4", 8_388_609),
    ("affine_soa", 33_554_433),
    ("rotate_vec4", 8_388_609),
    ("rotate_soa", 33_554_433),
    ("rigid", 8_388_609),
    ("slerp", 8_388_609),
    ("sample", 8_389_000),
    ("sample_uneven", 8_389_000),
    ("spherical", 11_184_811),
    ("copy", 11_184_811),
    ("submit", 1),
    ("skin", 8_388_609),
    ("hierarchy", 2_097_200),
    ("clip", 11_184_900),
    ("clip_joints", 2_097_200),
    ("sequence", 2_097_152),
];

/// Every scenario once past one storage binding (128 MiB on lavapipe), one timed run, the
/// device's paths only: each streams past the binding and stays within its error bound, and
/// the rows print as each scenario finishes.
#[test]
fn every_scenario_runs_past_one_binding() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("past.json");
    let out = bench(&[
        "--n",
        "past-binding",
        "--runs",
        "1",
        "--paths",
        "gpu",
        "--json",
        file.to_str().unwrap(),
    ]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "stdout:\n{stdout}\nstderr:\n{stderr}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let results = v["results"].as_array().expect("`results` array");
    for (k, (op, n)) in PAST_BINDING.iter().enumerate() {
        let rows: Vec<_> = results.iter().filter(|r| r["op"] == *op).collect();
        assert!(!rows.is_empty(), "no {op} rows in {v}");
        for r in &rows {
            assert_eq!(r["n"].as_u64(), Some(*n), "{r}");
            let path = r["path"].as_str().unwrap();
            assert!(path.starts_with("gpu"), "{r}");
            if *op != "submit" {
                let e = r["max_rel_err"]
                    .as_f64()
                    .unwrap_or_else(|| panic!("no error in {r}"));
                assert!((0.0..1e-6).contains(&e), "{r}");
            }
        }
        // Each scenario's progress is announced before it runs.
        assert!(
            stderr.contains(&format!("bench {}/18: {op}, n = {n}", k + 1)),
            "{op}: no progress line in:\n{stderr}"
        );
    }
    assert_eq!(results.iter().filter(|r| r["op"] == "sequence").count(), 3);
    let notes: Vec<&str> = v["notes"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|n| n.as_str())
        .collect();
    assert!(
        notes
            .iter()
            .any(|n| n.starts_with("sequence:") && n.contains("binds each result whole")),
        "{notes:?}"
    );
}

/// A scenario that fails (sampling's tracks do not fit a 8 MB budget) is reported at the end
/// with its error and fails the command; the scenario after it still runs, its rows print
/// and reach the JSON.
#[test]
fn a_failing_scenario_leaves_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("partial.json");
    let out = bench_with(
        &[
            "--op",
            "sample,affine",
            "--n",
            "100K",
            "--runs",
            "1",
            "--json",
            file.to_str().unwrap(),
        ],
        &[("VKXFORM_MEMORY_BUDGET", "8M")],
    );
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_ne!(out.status.code(), Some(0), "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stdout.contains("| affine"), "{stdout}");
    assert!(!stdout.contains("| sample"), "{stdout}");
    let failed = stdout
        .find("FAILED: sample n = 100000")
        .expect("the failure at the end");
    assert!(stdout[failed..].contains("memory_budget"), "{stdout}");
    assert!(failed > stdout.rfind("| affine").unwrap(), "{stdout}");
    assert!(
        stderr.contains("1 scenario run(s) failed: sample n = 100000"),
        "{stderr}"
    );
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), paths("affine").len(), "{v}");
    assert!(results.iter().all(|r| r["op"] == "affine"), "{v}");
    let failures = v["failures"].as_array().unwrap();
    assert_eq!(failures.len(), 1, "{v}");
    assert_eq!(failures[0]["op"], "sample");
    assert!(
        failures[0]["error"].as_str().unwrap().contains("memory_budget"),
        "{v}"
    );
}

/// Sizes an operation cannot run are lowered to its limit with a note (a recorded sequence
/// binds each result whole), and `--paths` keeps only the paths it names.
#[test]
fn limits_lower_sizes_with_a_note_and_paths_filter() {
    let out = bench(&[
        "--op",
        "sequence",
        "--n",
        "3M",
        "--runs",
        "1",
        "--paths",
        "gpu_resident",
    ]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(
        stdout.contains("note: sequence: n = 3000000 runs as 2097152"),
        "{stdout}"
    );
    assert!(
        stdout.contains("| sequence      |     2097152 | gpu_resident "),
        "{stdout}"
    );
    let out = bench(&[
        "--op",
        "affine",
        "--n",
        "1K",
        "--runs",
        "1",
        "--paths",
        "gpu_resident,glam",
    ]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{}", text(&out.stderr));
    for path in ["gpu_resident", "glam_1t", "glam_1t_alloc", "glam_rayon"] {
        assert!(stdout.contains(&format!("| {path:<15} |")), "{path}: {stdout}");
    }
    for path in ["gpu_plain", "gpu_into", "memcpy"] {
        assert!(!stdout.contains(&format!("| {path:<15} |")), "{path}: {stdout}");
    }
    let out = bench(&["--op", "affine", "--paths", "cpu"]);
    assert_ne!(out.status.code(), Some(0));
    assert!(text(&out.stderr).contains("--paths"), "{}", text(&out.stderr));
}
