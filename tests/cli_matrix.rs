//! `vkxform apply --matrix`, `--matrix-file`, `--row-vectors` and `--print-matrix`: the real
//! binary, the matrix read as PDAL, numpy and Open3D write it (the rows of M, p' = M p) by
//! default and in the row-vector convention with `--row-vectors`, every result checked
//! against glam.

mod files;

use files::{listing, npy_header, text};
use glam::{Mat4, Quat, Vec3};
use std::fs;
use std::path::Path;
use std::process::{Command, Output};

const RZ90: &str = "0 -1 0 0 1 0 0 0 0 0 1 0 0 0 0 1";

fn vkxform(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vkxform"))
        .args(args)
        .env("VKXFORM_VALIDATION", "1")
        .output()
        .expect("run vkxform")
}

fn xyz32(pts: &[Vec3]) -> Vec<u8> {
    pts.iter()
        .flat_map(|p| p.to_array())
        .flat_map(f32::to_le_bytes)
        .collect()
}

fn read_xyz32(b: &[u8]) -> Vec<Vec3> {
    b.chunks_exact(12)
        .map(|c| Vec3::from_slice(&bytemuck::pod_collect_to_vec::<u8, f32>(c)))
        .collect()
}

/// Deterministic points in [-50, 50).
fn points(n: usize) -> Vec<Vec3> {
    let mut s = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((s >> 40) as f32 / (1u64 << 24) as f32) * 100.0 - 50.0
    };
    (0..n).map(|_| Vec3::new(next(), next(), next())).collect()
}

/// Applies `args` to `pts` in `dir`; the transformed points, or the failed run.
fn apply(dir: &Path, pts: &[Vec3], args: &[&str]) -> Result<Vec<Vec3>, Output> {
    let input = dir.join("in.xyz32");
    let output = dir.join("out.xyz32");
    fs::write(&input, xyz32(pts)).expect("write");
    let _ = fs::remove_file(&output);
    let mut all = vec![
        "apply",
        "--quiet",
        input.to_str().unwrap(),
        output.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let o = vkxform(&all);
    if o.status.code() != Some(0) {
        assert!(!output.exists(), "a failed run left OUT");
        return Err(o);
    }
    Ok(read_xyz32(&fs::read(&output).expect("read")))
}

#[track_caller]
fn check(got: &[Vec3], pts: &[Vec3], m: &Mat4) {
    assert_eq!(got.len(), pts.len());
    for (i, (g, p)) in got.iter().zip(pts).enumerate() {
        let want = m.transform_point3(*p);
        assert!(
            (*g - want).abs().max_element() <= 1e-4 * want.abs().max_element().max(1.0),
            "point {i}: got {g}, want {want}"
        );
    }
}

/// The rows of `m` (p' = M p), as PDAL and numpy print them: 16 numbers.
fn rows(m: &Mat4) -> Vec<String> {
    (0..4)
        .flat_map(|i| m.row(i).to_array())
        .map(|v| format!("{v:?}"))
        .collect()
}

fn affine() -> Mat4 {
    Mat4::from_scale_rotation_translation(
        Vec3::new(2.0, 0.5, 1.5),
        Quat::from_rotation_y(0.7) * Quat::from_rotation_x(-0.3),
        Vec3::new(4.0, -3.0, 9.0),
    )
}

#[test]
fn a_pdal_rotation_rotates_as_pdal_does_and_row_vectors_transpose_it() {
    let d = tempfile::tempdir().expect("tempdir");
    let got = apply(d.path(), &[Vec3::X], &["--matrix", RZ90]).expect("apply");
    assert_eq!(got, [Vec3::Y]);
    let got = apply(d.path(), &[Vec3::X], &["--row-vectors", "--matrix", RZ90]).expect("apply");
    assert_eq!(got, [-Vec3::Y]);
    // A general affine matrix with a translation: the default reads its rows, --row-vectors
    // the rows of its transpose.
    let pts = points(200);
    let m = affine();
    let r = rows(&m).join(" ");
    check(
        &apply(d.path(), &pts, &["--matrix", &r]).expect("apply"),
        &pts,
        &m,
    );
    let t = rows(&m.transpose()).join(" ");
    check(
        &apply(d.path(), &pts, &["--matrix", &t, "--row-vectors"]).expect("apply"),
        &pts,
        &m,
    );
    // The old name of the default is accepted; the two conventions cannot be combined.
    check(
        &apply(d.path(), &pts, &["--row-major", "--matrix", &r]).expect("apply"),
        &pts,
        &m,
    );
    let e = apply(d.path(), &pts, &["--row-major", "--row-vectors", "--matrix", &r]).unwrap_err();
    assert_eq!(e.status.code(), Some(2), "{}", text(&e.stderr));
}

#[test]
fn commas_spaces_and_brackets() {
    let d = tempfile::tempdir().expect("tempdir");
    let pts = points(50);
    let m = affine();
    let n = rows(&m);
    let row = |i: usize| n[4 * i..4 * i + 4].to_vec();
    let forms = [
        n.join(","),
        n.join(", "),
        n.join("  "),
        format!("[{}]", n.join(", ")),
        format!(
            "[[{}]\n [{}]\n [{}]\n [{}]]",
            row(0).join(" "),
            row(1).join(" "),
            row(2).join(" "),
            row(3).join(" ")
        ),
        format!(
            "[[{}], [{}], [{}], [{}]]",
            row(0).join(", "),
            row(1).join(", "),
            row(2).join(", "),
            row(3).join(", ")
        ),
    ];
    for f in &forms {
        let got =
            apply(d.path(), &pts, &["--matrix", f]).unwrap_or_else(|o| panic!("{f}: {}", text(&o.stderr)));
        check(&got, &pts, &m);
    }
    // numpy's own printing of an integer-valued matrix: `0.`, `-1.`.
    let np = "[[ 0. -1.  0.  0.]\n [ 1.  0.  0.  0.]\n [ 0.  0.  1.  0.]\n [ 0.  0.  0.  1.]]";
    assert_eq!(
        apply(d.path(), &[Vec3::X], &["--matrix", np]).expect("apply"),
        [Vec3::Y]
    );
}

/// A (4, 4) `.npy` of `m`'s entries (`m[i][j]` is row i, column j) in `descr`, C or Fortran order.
fn npy4x4(m: &[[f64; 4]; 4], descr: &str, fortran: bool) -> Vec<u8> {
    let mut b = npy_header(&format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': (4, 4), }}",
        if fortran { "True" } else { "False" }
    ));
    // Memory order: C runs along a row, Fortran down a column.
    let order: Vec<(usize, usize)> = (0..16)
        .map(|k| if fortran { (k % 4, k / 4) } else { (k / 4, k % 4) })
        .collect();
    for (i, j) in order {
        let v = m[i][j];
        match descr {
            "<f8" => b.extend_from_slice(&v.to_le_bytes()),
            "<f4" => b.extend_from_slice(&(v as f32).to_le_bytes()),
            ">f8" => b.extend_from_slice(&v.to_be_bytes()),
            _ => unreachable!(),
        }
    }
    b
}

#[test]
fn matrix_files_text_and_npy() {
    let d = tempfile::tempdir().expect("tempdir");
    let pts = points(40);
    let m = affine();
    let n = rows(&m);
    // PDAL's and CloudCompare's text: one row a line, spaces (and a trailing space, CRLF).
    let txt = d.path().join("m.txt");
    let lines: Vec<String> = (0..4).map(|i| n[4 * i..4 * i + 4].join(" ") + " ").collect();
    fs::write(&txt, lines.join("\r\n") + "\r\n").expect("write");
    let t = txt.to_str().unwrap();
    check(
        &apply(d.path(), &pts, &["--matrix-file", t]).expect("apply"),
        &pts,
        &m,
    );
    // Commas and a comment.
    fs::write(&txt, format!("# registration\n{}\n", n.join(", "))).expect("write");
    check(
        &apply(d.path(), &pts, &["--matrix-file", t]).expect("apply"),
        &pts,
        &m,
    );
    // The transpose with --row-vectors.
    let tt = rows(&m.transpose());
    fs::write(&txt, tt.join(" ")).expect("write");
    check(
        &apply(d.path(), &pts, &["--row-vectors", "--matrix-file", t]).expect("apply"),
        &pts,
        &m,
    );
    // .npy: float64 and float32, C and Fortran order, either byte order.
    let md = m.as_dmat4();
    let entries: [[f64; 4]; 4] = core::array::from_fn(|i| md.row(i).to_array());
    for (descr, fortran) in [("<f8", false), ("<f8", true), ("<f4", false), (">f8", true)] {
        let p = d.path().join("m.npy");
        fs::write(&p, npy4x4(&entries, descr, fortran)).expect("write");
        let got = apply(d.path(), &pts, &["--matrix-file", p.to_str().unwrap()]).expect("apply");
        check(&got, &pts, &m);
    }
    // In its place among the other transforms.
    let got = apply(
        d.path(),
        &pts,
        &[
            "--translate",
            "1,2,3",
            "--matrix-file",
            d.path().join("m.npy").to_str().unwrap(),
            "--scale",
            "2",
        ],
    )
    .expect("apply");
    let want = Mat4::from_scale(Vec3::splat(2.0)) * m * Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0));
    check(&got, &pts, &want);
    // A (3, 3) .npy, a missing file and a short text file are errors naming the file.
    let bad = d.path().join("bad.npy");
    fs::write(
        &bad,
        npy_header("{'descr': '<f8', 'fortran_order': False, 'shape': (3, 3), }"),
    )
    .expect("write");
    let e = apply(d.path(), &pts, &["--matrix-file", bad.to_str().unwrap()]).unwrap_err();
    assert!(
        text(&e.stderr).contains("bad.npy") && text(&e.stderr).contains("(4, 4)"),
        "{}",
        text(&e.stderr)
    );
    let e = apply(d.path(), &pts, &["--matrix-file", "/no/such/m.txt"]).unwrap_err();
    assert_eq!(e.status.code(), Some(1));
    assert!(text(&e.stderr).contains("/no/such/m.txt"), "{}", text(&e.stderr));
    fs::write(&txt, "1 0 0\n0 1 0\n0 0 1\n").expect("write");
    let e = apply(d.path(), &pts, &["--matrix-file", t]).unwrap_err();
    assert!(text(&e.stderr).contains("found 9"), "{}", text(&e.stderr));
}

#[test]
fn a_translation_where_the_other_convention_keeps_it_names_the_flag() {
    let d = tempfile::tempdir().expect("tempdir");
    let pts = points(5);
    let m = affine();
    // The row-vector form without the flag.
    let t = rows(&m.transpose()).join(" ");
    let e = apply(d.path(), &pts, &["--matrix", &t]).unwrap_err();
    let s = text(&e.stderr);
    assert_eq!(e.status.code(), Some(1), "{s}");
    assert!(s.contains("bottom row") && s.contains("add --row-vectors"), "{s}");
    // The default form with the flag.
    let r = rows(&m).join(" ");
    let e = apply(d.path(), &pts, &["--row-vectors", "--matrix", &r]).unwrap_err();
    let s = text(&e.stderr);
    assert!(
        s.contains("last column") && s.contains("leave out --row-vectors"),
        "{s}"
    );
    // A projective matrix is refused either way, naming the numbers found.
    let proj = "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0.5 2";
    let e = apply(d.path(), &pts, &["--matrix", proj]).unwrap_err();
    assert!(text(&e.stderr).contains("not affine") && text(&e.stderr).contains("0.5"));
    assert_eq!(listing(d.path()), ["in.xyz32"]);
}

#[test]
fn a_wrong_count_says_how_many_and_both_conventions() {
    let d = tempfile::tempdir().expect("tempdir");
    for (value, found) in [
        ("1 2 3", "found 3"),
        ("1,0,0,0 0,1,0,0 0,0,1,0 0,0,0", "found 15"),
        ("", "found 0"),
    ] {
        let e = apply(d.path(), &[Vec3::X], &["--matrix", value]).unwrap_err();
        let s = text(&e.stderr);
        assert_eq!(e.status.code(), Some(1), "{s}");
        for part in [found, "16 numbers", "p' = M p", "--row-vectors", "p' = p M"] {
            assert!(s.contains(part), "`{part}` missing: {s}");
        }
    }
    let e = apply(
        d.path(),
        &[Vec3::X],
        &["--matrix", "1 0 0 0 0 1 0 0 0 0 1 0 0 0 zero 1"],
    )
    .unwrap_err();
    assert!(
        text(&e.stderr).contains("number 15 `zero`"),
        "{}",
        text(&e.stderr)
    );
}

#[test]
fn print_matrix_shows_both_conventions_and_reads_back() {
    let d = tempfile::tempdir().expect("tempdir");
    let o = vkxform(&[
        "apply",
        "--print-matrix",
        "--translate",
        "10,0,0",
        "--matrix",
        RZ90,
    ]);
    let s = text(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    // Translate, then rotate: (1, 0, 0) -> (11, 0, 0) -> (0, 11, 0).
    for part in [
        "p' = M p",
        "p' = p M",
        "--matrix \"0 -1 0 0 1 0 0 10 0 0 1 0 0 0 0 1\"",
        "--row-vectors --matrix \"0 1 0 0 -1 0 0 0 0 0 1 0 0 10 0 1\"",
        "origin (0, 0, 0) -> (0, 10, 0)",
        "x (1, 0, 0) -> point (0, 11, 0), direction (0, 1, 0)",
        "y (0, 1, 0) -> point (-1, 10, 0), direction (-1, 0, 0)",
        "z (0, 0, 1) -> point (0, 10, 1), direction (0, 0, 1)",
        "keeps handedness",
    ] {
        assert!(s.contains(part), "`{part}` missing:\n{s}");
    }
    // Both printed forms apply the same transform as the flags.
    let pts = points(30);
    let flags = apply(d.path(), &pts, &["--translate", "10,0,0", "--matrix", RZ90]).expect("apply");
    let a = apply(d.path(), &pts, &["--matrix", "0 -1 0 0 1 0 0 10 0 0 1 0 0 0 0 1"]).expect("apply");
    let b = apply(
        d.path(),
        &pts,
        &["--row-vectors", "--matrix", "0 1 0 0 -1 0 0 0 0 0 1 0 0 10 0 1"],
    )
    .expect("apply");
    assert_eq!((&flags, &flags), (&a, &b));
    // With IN and OUT it reads and writes nothing; a mirror is named.
    let out = d.path().join("never.xyz32");
    let o = vkxform(&[
        "apply",
        "/no/such/in.ply",
        out.to_str().unwrap(),
        "--print-matrix",
        "--scale",
        "-1,1,1",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains("flips handedness"),
        "{}",
        text(&o.stdout)
    );
    assert!(!out.exists());
    // Without --print-matrix, IN and OUT are required (clap's usage error).
    let o = vkxform(&["apply", "--matrix", RZ90]);
    assert_eq!(o.status.code(), Some(2));
}
