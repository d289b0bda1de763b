//! `vkxform bench`: the real binary on small sizes, its `--json` schema and its argument errors.

use std::process::{Command, Output};

fn bench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vkxform"))
        .arg("bench")
        .args(args)
        .env("VKXFORM_VALIDATION", "1")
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
