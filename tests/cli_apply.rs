//! `vkxform apply`: the real binary on files written by hand, every result checked against glam
//! on the CPU, every failure checked to leave no output and the input untouched.

mod files;

use files::{listing, npy_header, text};
use glam::{Mat3, Mat4, Vec3};
use std::fs;
use std::path::Path;
use std::process::{Command, Output};

const ROT_ARGS: &[&str] = &["--translate", "1,2,3", "--rotate-axis", "0,0,1", "--angle", "90"];

/// glam's composition of `ROT_ARGS`: translate first, then rotate.
fn rot_matrix() -> Mat4 {
    Mat4::from_axis_angle(Vec3::Z, 90f32.to_radians()) * Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0))
}

/// Runs `vkxform apply --quiet IN OUT ARGS...` with validation on.
fn apply(input: &Path, output: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_vkxform"));
    cmd.args(["apply", "--quiet"])
        .arg(input)
        .arg(output)
        .args(args)
        .env("VKXFORM_VALIDATION", "1");
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("run vkxform apply")
}

/// Writes `bytes` as `dir/in_name`, applies `args` into `dir/out_name`, checks success, the
/// summary line, that IN is unchanged and that no temporary file is left; returns OUT's bytes.
fn apply_ok(dir: &Path, in_name: &str, bytes: &[u8], out_name: &str, args: &[&str]) -> Vec<u8> {
    apply_ok_env(dir, in_name, bytes, out_name, args, &[])
}

fn apply_ok_env(
    dir: &Path,
    in_name: &str,
    bytes: &[u8],
    out_name: &str,
    args: &[&str],
    env: &[(&str, &str)],
) -> Vec<u8> {
    let input = dir.join(in_name);
    fs::write(&input, bytes).expect("write input");
    let output = dir.join(out_name);
    let _ = fs::remove_file(&output);
    let out = apply(&input, &output, args, env);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(
        out.status.code(),
        Some(0),
        "apply {args:?} failed\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    let want = format!("wrote {}: ", output.display());
    assert!(stdout.starts_with(&want), "summary line: {stdout}");
    assert!(stdout.trim_end().ends_with(" s"), "summary line: {stdout}");
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    assert_eq!(fs::read(&input).expect("read input"), bytes, "IN must not change");
    let names = listing(dir);
    assert!(
        names.iter().all(|n| !n.starts_with('.')),
        "temporary file left: {names:?}"
    );
    fs::read(&output).expect("read output")
}

/// Runs an apply that must fail with `code`; checks that the message names `parts`, that no
/// OUT (or temporary) is left, that an existing OUT survives a second failing run untouched and
/// that IN is unchanged. Returns stderr.
fn apply_fails(in_name: &str, bytes: &[u8], args: &[&str], code: i32, parts: &[&str]) -> String {
    let d = tempfile::tempdir().expect("tempdir");
    let input = d.path().join(in_name);
    fs::write(&input, bytes).expect("write input");
    let out_name = format!("out.{}", in_name.rsplit('.').next().unwrap_or("ply"));
    let output = d.path().join(&out_name);
    let out = apply(&input, &output, args, &[]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{args:?}: stderr:\n{stderr}");
    for p in parts {
        assert!(stderr.contains(p), "{args:?}: `{p}` missing in:\n{stderr}");
    }
    assert!(out.stdout.is_empty(), "stdout: {}", text(&out.stdout));
    assert_eq!(listing(d.path()), vec![in_name.to_string()], "no OUT may be left");

    fs::write(&output, b"precious").expect("write out");
    let again = apply(&input, &output, args, &[]);
    assert_eq!(again.status.code(), Some(code), "second run");
    assert_eq!(
        fs::read(&output).expect("read out"),
        b"precious",
        "existing OUT touched"
    );
    let mut names = vec![in_name.to_string(), out_name];
    names.sort();
    assert_eq!(listing(d.path()), names);
    assert_eq!(fs::read(&input).expect("read input"), bytes, "IN must not change");
    stderr
}

/// Deterministic sample points in [-100, 100).
fn points(n: usize) -> Vec<[f32; 3]> {
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((s >> 40) as f32 / (1u64 << 24) as f32) * 200.0 - 100.0
    };
    (0..n).map(|_| [next(), next(), next()]).collect()
}

/// Deterministic unit normals.
fn normals(n: usize) -> Vec<[f32; 3]> {
    points(n + 1)[1..]
        .iter()
        .map(|p| Vec3::from_array(*p).normalize_or(Vec3::Z).to_array())
        .collect()
}

fn close(got: [f32; 3], want: Vec3, what: &str) {
    for k in 0..3 {
        let (a, b) = (got[k], want[k]);
        assert!(
            (a - b).abs() <= 1e-4 * b.abs().max(1.0),
            "{what}: got {got:?}, want {want}"
        );
    }
}

/// Checks `got` against `m` applied to `pts` by glam.
fn check_points(got: &[[f32; 3]], pts: &[[f32; 3]], m: &Mat4) {
    assert_eq!(got.len(), pts.len());
    for (i, (g, p)) in got.iter().zip(pts).enumerate() {
        close(
            *g,
            m.transform_point3(Vec3::from_array(*p)),
            &format!("point {i}"),
        );
    }
}

/// Checks `got` against the normals `nrm` under `m`: inverse transpose, unit length.
fn check_normals(got: &[[f32; 3]], nrm: &[[f32; 3]], m: &Mat4) {
    let nm = Mat3::from_mat4(*m).inverse().transpose();
    assert_eq!(got.len(), nrm.len());
    for (i, (g, n)) in got.iter().zip(nrm).enumerate() {
        let len = Vec3::from_array(*g).length();
        assert!((len - 1.0).abs() < 1e-5, "normal {i} has length {len}");
        close(
            *g,
            (nm * Vec3::from_array(*n)).normalize(),
            &format!("normal {i}"),
        );
    }
}

fn f32s(b: &[u8]) -> Vec<[f32; 3]> {
    b.chunks_exact(12)
        .map(|c| {
            let g = |k: usize| f32::from_le_bytes(c[k..k + 4].try_into().expect("4 bytes"));
            [g(0), g(4), g(8)]
        })
        .collect()
}

fn f64s(b: &[u8]) -> Vec<[f32; 3]> {
    b.chunks_exact(24)
        .map(|c| {
            let g = |k: usize| f64::from_le_bytes(c[k..k + 8].try_into().expect("8 bytes")) as f32;
            [g(0), g(8), g(16)]
        })
        .collect()
}

fn xyz32(pts: &[[f32; 3]]) -> Vec<u8> {
    pts.iter().flatten().flat_map(|v| v.to_le_bytes()).collect()
}

/// Splits a PLY file after `end_header\n`.
fn split_header(b: &[u8]) -> (&[u8], &[u8]) {
    let tag = b"end_header\n";
    let at = b.windows(tag.len()).position(|w| w == tag).expect("end_header") + tag.len();
    b.split_at(at)
}

/// Binary little-endian PLY: x, y, z, red, green, blue; faces as `list uchar int`.
fn ply_binary_rgb(pts: &[[f32; 3]]) -> (Vec<u8>, Vec<u8>) {
    let n = pts.len();
    let faces = n / 3;
    let mut b = format!(
        "ply\nformat binary_little_endian 1.0\ncomment by cli_apply\nelement vertex {n}\n\
         property float x\nproperty float y\nproperty float z\nproperty uchar red\n\
         property uchar green\nproperty uchar blue\nelement face {faces}\n\
         property list uchar int vertex_indices\nend_header\n"
    )
    .into_bytes();
    for (i, p) in pts.iter().enumerate() {
        for v in p {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&[(i * 7) as u8, (i * 13) as u8, 255 - i as u8]);
    }
    let mut face_bytes = Vec::new();
    for f in 0..faces as i32 {
        face_bytes.push(3u8);
        for k in 0..3 {
            face_bytes.extend_from_slice(&(3 * f + k).to_le_bytes());
        }
    }
    b.extend_from_slice(&face_bytes);
    (b, face_bytes)
}

#[test]
fn ply_ascii_round_trip() {
    let d = tempfile::tempdir().expect("tempdir");
    let pts = points(10);
    let mut b = String::from(
        "ply\nformat ascii 1.0\nelement vertex 10\nproperty float x\nproperty int label\n\
         property float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\n\
         end_header\n",
    );
    for (i, p) in pts.iter().enumerate() {
        b.push_str(&format!("{} {} {} {}\n", p[0], i * 11, p[1], p[2]));
    }
    let faces = "3 0 1 2\n4 3 4 5 6\n";
    b.push_str(faces);
    let out = apply_ok(d.path(), "in.ply", b.as_bytes(), "out.ply", ROT_ARGS);
    let (head, body) = split_header(&out);
    assert_eq!(head, split_header(b.as_bytes()).0, "header kept");
    let body = text(body);
    let lines: Vec<&str> = body.lines().collect();
    assert_eq!(lines.len(), 12);
    let mut got = Vec::new();
    for (i, l) in lines[..10].iter().enumerate() {
        let t: Vec<&str> = l.split_whitespace().collect();
        assert_eq!(t.len(), 4, "{l}");
        assert_eq!(t[1], (i * 11).to_string(), "label kept");
        let f = |s: &str| s.parse::<f32>().expect("number");
        got.push([f(t[0]), f(t[2]), f(t[3])]);
    }
    check_points(&got, &pts, &rot_matrix());
    assert_eq!(format!("{}\n{}\n", lines[10], lines[11]), faces, "faces kept");
}

#[test]
fn ply_binary_extras_and_faces_round_trip() {
    let d = tempfile::tempdir().expect("tempdir");
    let pts = points(30);
    let (input, faces) = ply_binary_rgb(&pts);
    let out = apply_ok(d.path(), "in.ply", &input, "out.ply", ROT_ARGS);
    let (head, body) = split_header(&out);
    let (in_head, in_body) = split_header(&input);
    assert_eq!(head, in_head, "header kept");
    assert_eq!(body.len(), in_body.len());
    let mut got = Vec::new();
    for i in 0..pts.len() {
        let rec = &body[i * 15..i * 15 + 15];
        assert_eq!(rec[12..], in_body[i * 15 + 12..i * 15 + 15], "rgb of vertex {i}");
        got.extend(f32s(&rec[..12]));
    }
    check_points(&got, &pts, &rot_matrix());
    assert_eq!(&body[pts.len() * 15..], &faces[..], "faces byte-identical");
}

#[test]
fn ply_normals_are_transformed_and_unit() {
    let d = tempfile::tempdir().expect("tempdir");
    let (pts, nrm) = (points(20), normals(20));
    let mut input = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\n\
         property float y\nproperty float z\nproperty float nx\nproperty float ny\n\
         property float nz\nend_header\n",
        pts.len()
    )
    .into_bytes();
    for (p, n) in pts.iter().zip(&nrm) {
        input.extend(xyz32(&[*p, *n]));
    }
    // A pure rotation and translation first: normals are simply rotated.
    let out = apply_ok(d.path(), "in.ply", &input, "out.ply", ROT_ARGS);
    let all = f32s(split_header(&out).1);
    let (got_p, got_n): (Vec<_>, Vec<_>) = all.chunks_exact(2).map(|c| (c[0], c[1])).unzip();
    check_points(&got_p, &pts, &rot_matrix());
    check_normals(&got_n, &nrm, &rot_matrix());
    let rotated: Vec<Vec3> = nrm
        .iter()
        .map(|n| Mat3::from_mat4(rot_matrix()) * Vec3::from_array(*n))
        .collect();
    for (g, r) in got_n.iter().zip(&rotated) {
        close(*g, *r, "rotated normal");
    }
    // Then with a non-uniform scale: inverse transpose, renormalised.
    let mut args = ROT_ARGS.to_vec();
    args.extend(["--scale", "1,2,0.5"]);
    let out = apply_ok(d.path(), "in.ply", &input, "out.ply", &args);
    let m = Mat4::from_scale(Vec3::new(1.0, 2.0, 0.5)) * rot_matrix();
    let all = f32s(split_header(&out).1);
    let (got_p, got_n): (Vec<_>, Vec<_>) = all.chunks_exact(2).map(|c| (c[0], c[1])).unzip();
    check_points(&got_p, &pts, &m);
    check_normals(&got_n, &nrm, &m);
}

#[test]
fn ply_normals_with_singular_transform_fail() {
    let mut input = b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
property float z\nproperty float nx\nproperty float ny\nproperty float nz\nend_header\n1 2 3 0 0 1\n"
        .to_vec();
    apply_fails(
        "in.ply",
        &input,
        &["--scale", "1,0,1"],
        1,
        &["in.ply", "normals", "singular"],
    );
    // Without normals a degenerate scale is fine.
    input = b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
property float z\nend_header\n1 2 3\n"
        .to_vec();
    let d = tempfile::tempdir().expect("tempdir");
    let out = apply_ok(d.path(), "in.ply", &input, "out.ply", &["--scale", "1,0,1"]);
    assert!(text(&out).ends_with("end_header\n1 0 3\n"), "{}", text(&out));
}

/// An NPY v1.0 file of `pts` as `<f4` or `<f8`.
fn npy(pts: &[[f32; 3]], f8: bool) -> Vec<u8> {
    let descr = if f8 { "<f8" } else { "<f4" };
    npy_with(pts, f8, &format!("({}, 3)", pts.len()), descr)
}

/// An NPY v1.0 file of `pts` with the given shape and dtype in its header.
fn npy_with(pts: &[[f32; 3]], f8: bool, shape: &str, descr: &str) -> Vec<u8> {
    let mut b = npy_header(&format!(
        "{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}"
    ));
    for v in pts.iter().flatten() {
        if f8 {
            b.extend_from_slice(&f64::from(*v).to_le_bytes());
        } else {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    b
}

#[test]
fn npy_f4_and_f8_round_trip() {
    let d = tempfile::tempdir().expect("tempdir");
    let pts = points(50);
    for f8 in [false, true] {
        let input = npy(&pts, f8);
        let head = input.len() - pts.len() * if f8 { 24 } else { 12 };
        let out = apply_ok(d.path(), "in.npy", &input, "out.npy", ROT_ARGS);
        assert_eq!(out.len(), input.len());
        assert_eq!(out[..head], input[..head], "header kept");
        let got = if f8 {
            f64s(&out[head..])
        } else {
            f32s(&out[head..])
        };
        check_points(&got, &pts, &rot_matrix());
    }
    // The summary names the precision.
    fs::write(d.path().join("in.npy"), npy(&pts, true)).expect("write");
    let o = apply(
        &d.path().join("in.npy"),
        &d.path().join("o.npy"),
        &["--scale", "2"],
        &[],
    );
    assert!(
        text(&o.stdout).contains("50 points (NPY, f64)"),
        "{}",
        text(&o.stdout)
    );
}

#[test]
fn xyz32_round_trip() {
    let d = tempfile::tempdir().expect("tempdir");
    let pts = points(1000);
    let out = apply_ok(d.path(), "in.xyz32", &xyz32(&pts), "out.xyz32", ROT_ARGS);
    check_points(&f32s(&out), &pts, &rot_matrix());
}

#[test]
fn cross_format_keeps_positions() {
    let d = tempfile::tempdir().expect("tempdir");
    let pts = points(9);
    let (input, _) = ply_binary_rgb(&pts);
    let out = apply_ok(d.path(), "in.ply", &input, "out.xyz32", ROT_ARGS);
    check_points(&f32s(&out), &pts, &rot_matrix());
}

#[test]
fn order_matters() {
    let d = tempfile::tempdir().expect("tempdir");
    let pts = points(100);
    let input = xyz32(&pts);
    let a = apply_ok(
        d.path(),
        "in.xyz32",
        &input,
        "a.xyz32",
        &["--translate", "1,0,0", "--scale", "2"],
    );
    let b = apply_ok(
        d.path(),
        "in.xyz32",
        &input,
        "b.xyz32",
        &["--scale", "2", "--translate", "1,0,0"],
    );
    let t = Mat4::from_translation(Vec3::X);
    let s = Mat4::from_scale(Vec3::splat(2.0));
    check_points(&f32s(&a), &pts, &(s * t));
    check_points(&f32s(&b), &pts, &(t * s));
    assert_ne!(a, b);
    // Repeated options, other options in between, negative values.
    let args = [
        "--quat",
        "0,0,1,1",
        "--chunk",
        "7",
        "--translate=-1,0.5,2",
        "--scale",
        "1,-2,3",
        "--quat",
        "1,0,0,0",
        "--translate",
        "-4,-5,-6",
    ];
    let c = apply_ok(d.path(), "in.xyz32", &input, "c.xyz32", &args);
    let q1 = Mat4::from_quat(glam::Quat::from_xyzw(0.0, 0.0, 1.0, 1.0).normalize());
    let t1 = Mat4::from_translation(Vec3::new(-1.0, 0.5, 2.0));
    let s1 = Mat4::from_scale(Vec3::new(1.0, -2.0, 3.0));
    let q2 = Mat4::from_quat(glam::Quat::from_xyzw(1.0, 0.0, 0.0, 0.0));
    let t2 = Mat4::from_translation(Vec3::new(-4.0, -5.0, -6.0));
    check_points(&f32s(&c), &pts, &(t2 * q2 * s1 * t1 * q1));
}

#[test]
fn bad_transforms_are_refused() {
    let input = xyz32(&points(5));
    let ident15 = "1,0,0,0,0,1,0,0,0,0,1,0,0,0,0";
    let proj = "1,0,0,0,0,1,0,0,0,0,1,0,0,0,0.5,2";
    let cases: &[(&[&str], &[&str])] = &[
        (&["--matrix", proj], &["--matrix", "not affine", "0.5"]),
        (&["--matrix", ident15], &["--matrix", "16", "found 15"]),
        (
            &["--translate", "1,abc,3"],
            &["--translate", "`abc`", "not a number"],
        ),
        (
            &["--matrix", "1,0,0,0,0,1,0,0,0,0,1,0,0,0,x,1"],
            &["--matrix", "`x`"],
        ),
        (&["--angle", "90"], &["--angle", "--rotate-axis"]),
        (&["--rotate-axis", "0,0,1"], &["--rotate-axis", "--angle"]),
        (
            &["--angle", "90", "--rotate-axis", "0,0,1"],
            &["--angle", "does not follow"],
        ),
        (
            &["--rotate-axis", "0,0,0", "--angle", "5"],
            &["--rotate-axis", "zero"],
        ),
        (&["--quat", "0,0,0,0"], &["--quat", "zero"]),
        (&["--quat", "0,0,1"], &["--quat", "4"]),
        (&["--scale", "inf"], &["--scale", "not finite"]),
        (&["--scale", "1e39"], &["--scale", "f32 range"]),
        (
            &["--translate", "1,2,3", "--scale", "2,3"],
            &["--scale", "found 2"],
        ),
        (&[], &["no transform"]),
    ];
    for (args, parts) in cases {
        apply_fails("in.xyz32", &input, args, 1, parts);
    }
    // clap's own usage errors keep clap's exit code 2.
    apply_fails("in.xyz32", &input, &["--translate"], 2, &["--translate"]);
    let e = apply_fails(
        "in.xyz32",
        &input,
        &["--translate", "--row-major"],
        1,
        &["--translate"],
    );
    assert!(
        e.contains("expected a value, found the option `--row-major`"),
        "{e}"
    );
    apply_fails(
        "in.xyz32",
        &input,
        &["--scale", "2", "--chunk", "0"],
        2,
        &["--chunk"],
    );
    apply_fails("in.xyz32", &input, &["--scale", "2", "--bogus"], 2, &["--bogus"]);
}

#[test]
fn malformed_files_are_refused() {
    let (ply, _) = ply_binary_rgb(&points(6));
    let truncated = &ply[..ply.len() - 20];
    let e = apply_fails(
        "in.ply",
        truncated,
        ROT_ARGS,
        1,
        &["in.ply", "truncated", "byte offset"],
    );
    assert!(e.starts_with("vkxform: "), "{e}");
    let wrong = b"ply\nformat ascii 1.0\nelement vertex 1\nproperty flaot x\nend_header\n1\n";
    apply_fails("in.ply", wrong, ROT_ARGS, 1, &["in.ply", "line 4"]);
    apply_fails(
        "in.ply",
        b"plx\nformat ascii 1.0\n",
        ROT_ARGS,
        1,
        &["in.ply", "byte offset 0"],
    );
    // 8 triples are 24 numbers: the size of a (6, 4) array.
    let npy4 = npy_with(&points(8), false, "(6, 4)", "<f4");
    apply_fails(
        "in.npy",
        &npy4,
        ROT_ARGS,
        1,
        &["in.npy", "shape", "byte offset", "(6, 4)"],
    );
    apply_fails(
        "in.xyz32",
        &[0u8; 13],
        ROT_ARGS,
        1,
        &["in.xyz32", "byte offset 12"],
    );
    apply_fails("in.txt", b"1 2 3\n", ROT_ARGS, 1, &["in.txt", "extension"]);
    let d = tempfile::tempdir().expect("tempdir");
    let input = d.path().join("in.xyz32");
    fs::write(&input, xyz32(&points(2))).expect("write");
    let out = apply(&input, &d.path().join("out.csv"), ROT_ARGS, &[]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("out.csv: unknown file extension"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(listing(d.path()), vec!["in.xyz32"]);
}

#[test]
fn same_file_is_refused() {
    let d = tempfile::tempdir().expect("tempdir");
    let p = d.path().join("a.xyz32");
    let bytes = xyz32(&points(3));
    fs::write(&p, &bytes).expect("write");
    let out = apply(&p, &p, ROT_ARGS, &[]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("same file"), "{}", text(&out.stderr));
    assert_eq!(fs::read(&p).expect("read"), bytes);
}

#[test]
fn large_file_over_small_memory_budget() {
    let d = tempfile::tempdir().expect("tempdir");
    let pts = points(200_000);
    let env = [("VKXFORM_MEMORY_BUDGET", "262144")];
    let args = [
        "--chunk",
        "1000",
        "--rotate-axis",
        "1,1,0",
        "--angle",
        "-30",
        "--translate",
        "5,6,7",
    ];
    let out = apply_ok_env(d.path(), "in.xyz32", &xyz32(&pts), "out.xyz32", &args, &env);
    let m = Mat4::from_translation(Vec3::new(5.0, 6.0, 7.0))
        * Mat4::from_axis_angle(Vec3::new(1.0, 1.0, 0.0).normalize(), (-30f32).to_radians());
    check_points(&f32s(&out), &pts, &m);
}

#[test]
fn no_device_exits_2_and_writes_nothing() {
    let d = tempfile::tempdir().expect("tempdir");
    let input = d.path().join("in.xyz32");
    fs::write(&input, xyz32(&points(3))).expect("write");
    let env = [
        ("VK_DRIVER_FILES", "/nonexistent.json"),
        ("VK_ICD_FILENAMES", "/nonexistent.json"),
    ];
    let out = apply(&input, &d.path().join("out.xyz32"), ROT_ARGS, &env);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("mesa-vulkan-drivers"), "{stderr}");
    assert_eq!(listing(d.path()), vec!["in.xyz32"]);
}

#[test]
fn help_documents_order_and_matrix_layout() {
    let out = Command::new(env!("CARGO_BIN_EXE_vkxform"))
        .args(["apply", "--help"])
        .output()
        .expect("run");
    let s = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0));
    for p in [
        "order given",
        "--row-vectors",
        "p' = M p",
        "PDAL",
        "--matrix-file",
        "--print-matrix",
        "B * A",
        "renormalised",
    ] {
        assert!(s.contains(p), "`{p}` missing in help:\n{s}");
    }
}
