//! `vkxform apply` on LAS and LAZ files (built by hand, `files::las`), on the device with
//! validation on: LAS -> LAZ -> LAS, the f64 path's results re-quantised, a new offset
//! reported, CRS and COPC said, and broken input leaving nothing at OUT.

mod files;

use files::las::{self, Spec};
use files::{listing, text};
use std::fs;
use std::path::Path;
use std::process::{Command, Output};

fn apply(input: &Path, output: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vkxform"))
        .args(["apply", "--quiet"])
        .arg(input)
        .arg(output)
        .args(args)
        .env("VKXFORM_VALIDATION", "1")
        .output()
        .expect("run vkxform apply")
}

fn ok(out: &Output) -> (String, String) {
    let (o, e) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "stdout:\n{o}\nstderr:\n{e}");
    (o, e)
}

#[test]
fn las_to_laz_and_back_through_the_device() {
    let dir = tempfile::tempdir().unwrap();
    let spec = Spec {
        minor: 4,
        format: 8,
        extra_bytes: 4,
        points: 5000,
        crs: true,
        evlr: true,
        ..Spec::default()
    };
    let b = las::build(&spec);
    let a = dir.path().join("a.las");
    fs::write(&a, &b).unwrap();
    let z = dir.path().join("b.laz");
    let c = dir.path().join("c.las");
    let (stdout, stderr) = ok(&apply(&a, &z, &["--translate", "0,0,0"]));
    assert!(stdout.contains("LAZ 1.4, point format 8"), "{stdout}");
    assert!(stderr.contains("CRS (GeoTIFF keys)"), "{stderr}");
    ok(&apply(&z, &c, &["--translate", "0,0,0"]));
    assert!(fs::read(&c).unwrap() == b, "LAS -> LAZ -> LAS changed the file");

    // A rotation about the survey's corner, through the f64 path: every field but x, y, z
    // kept, x, y, z within half a step of the f64 result.
    let r = dir.path().join("r.laz");
    let args = [
        "--translate",
        "-637000,-850000,0",
        "--rotate-axis",
        "0,0,1",
        "--angle",
        "30",
    ];
    ok(&apply(&a, &r, &args));
    let back = dir.path().join("r.las");
    ok(&apply(&r, &back, &["--translate", "0,0,0"]));
    let out = fs::read(&back).unwrap();
    let (xyz_in, rest_in) = las::records(&b);
    let (xyz_out, rest_out) = las::records(&out);
    assert!(rest_in == rest_out, "a field other than x, y, z changed");
    let (s, o_in) = las::scale_offset(&b);
    let (_, o) = las::scale_offset(&out);
    let m = glam::DMat4::from_rotation_z(30f64.to_radians())
        * glam::DMat4::from_translation(glam::DVec3::new(-637_000.0, -850_000.0, 0.0));
    for (p, q) in xyz_in.iter().zip(&xyz_out) {
        let v = glam::DVec3::from_array([0, 1, 2].map(|k| f64::from(p[k]) * s[k] + o_in[k]));
        let want = m.transform_point3(v).to_array();
        for k in 0..3 {
            let got = f64::from(q[k]) * s[k] + o[k];
            // Half a step, and the f64 path's bound for a block of ~500 m.
            assert!((got - want[k]).abs() <= s[k] / 2.0 + 1e-4, "{got} vs {}", want[k]);
        }
    }
}

#[test]
fn a_far_move_gets_a_new_offset_said_on_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let spec = Spec {
        scale: [0.001; 3],
        offset: [0.0; 3],
        ..Spec::default()
    };
    let b = las::build(&spec);
    let a = dir.path().join("a.las");
    fs::write(&a, &b).unwrap();
    let out = dir.path().join("o.las");
    let (_, stderr) = ok(&apply(&a, &out, &["--translate", "6000000,0,0"]));
    assert!(stderr.contains("new LAS offset x 5999979 (was 0)"), "{stderr}");
    let o = fs::read(&out).unwrap();
    // The centre of the moved box, rounded to 1000 steps of 1 mm.
    let (_, off) = las::scale_offset(&o);
    assert_eq!(off, [5_999_979.0, 0.0, 0.0]);
    let (xyz_in, _) = las::records(&b);
    let (xyz_out, _) = las::records(&o);
    for (p, q) in xyz_in.iter().zip(&xyz_out) {
        assert_eq!(q[0], p[0] + 21_000, "x moves by a whole number of steps");
        assert_eq!((q[1], q[2]), (p[1], p[2]));
    }
}

#[test]
fn copc_is_written_as_plain_las_and_said() {
    let dir = tempfile::tempdir().unwrap();
    let spec = Spec {
        minor: 4,
        format: 6,
        copc: true,
        ..Spec::default()
    };
    let a = dir.path().join("a.las");
    fs::write(&a, las::build(&spec)).unwrap();
    let out = dir.path().join("o.laz");
    let (_, stderr) = ok(&apply(&a, &out, &["--scale", "2"]));
    assert!(stderr.contains("COPC"), "{stderr}");
    let o = fs::read(&out).unwrap();
    assert!(!o.windows(4).any(|w| w == b"copc"), "a COPC record was kept");
}

#[test]
fn broken_input_leaves_nothing_at_out() {
    let dir = tempfile::tempdir().unwrap();
    let b = las::build(&Spec::default());
    for (name, bytes) in [("t.las", b[..b.len() - 5].to_vec()), ("m.las", b"LASF".to_vec())] {
        let a = dir.path().join(name);
        fs::write(&a, &bytes).unwrap();
        let out = dir.path().join("o.laz");
        let r = apply(&a, &out, &["--translate", "1,0,0"]);
        let e = text(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{e}");
        assert!(e.contains(name) && e.contains("byte offset"), "{e}");
        assert!(!out.exists());
    }
    assert_eq!(listing(dir.path()), vec!["m.las", "t.las"]);
    // LAS to a stream, and a change of coordinates, are refused.
    let a = dir.path().join("a.las");
    fs::write(&a, &b).unwrap();
    let r = apply(&a, Path::new("-"), &["--translate", "1,0,0", "--format", "las"]);
    assert_eq!(r.status.code(), Some(1), "{}", text(&r.stderr));
    let r = apply(&a, &dir.path().join("s.las"), &["--to-spherical"]);
    assert_ne!(r.status.code(), Some(0));
    assert!(text(&r.stderr).contains("scale"), "{}", text(&r.stderr));
    assert!(!dir.path().join("s.las").exists());
}

/// Every X, Y, Z integer of `out` is the one nearest to the f64 transform by `m` of the
/// point `input` holds (in the output's scale and offset), and the output header's box is
/// the written points' own; returns how many coordinates were checked.
fn check_exact(input: &[u8], out: &[u8], m: glam::DMat4, what: &str) -> usize {
    let (xyz_in, rest_in) = las::records(input);
    let (xyz_out, rest_out) = las::records(out);
    assert_eq!(xyz_in.len(), xyz_out.len(), "{what}");
    assert!(rest_in == rest_out, "{what}: a field other than x, y, z changed");
    let (s, o_in) = las::scale_offset(input);
    let (s2, o) = las::scale_offset(out);
    assert_eq!(s, s2, "{what}");
    let mut wrong = Vec::new();
    let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
    for (i, (p, q)) in xyz_in.iter().zip(&xyz_out).enumerate() {
        let v = glam::DVec3::from_array([0, 1, 2].map(|k| f64::from(p[k]) * s[k] + o_in[k]));
        let want = m.transform_point3(v).to_array();
        for k in 0..3 {
            let nearest = ((want[k] - o[k]) / s[k]).round();
            if f64::from(q[k]) != nearest {
                wrong.push((i, k, q[k], nearest));
            }
            let got = f64::from(q[k]) * s[k] + o[k];
            lo[k] = lo[k].min(got);
            hi[k] = hi[k].max(got);
        }
    }
    assert!(
        wrong.is_empty(),
        "{what}: {} coordinates are not the integer nearest to the f64 transform, the first \
         (point, axis, written, nearest): {:?}",
        wrong.len(),
        &wrong[..wrong.len().min(5)]
    );
    let f = |at: usize| f64::from_le_bytes(out[at..at + 8].try_into().unwrap());
    for k in 0..3 {
        assert_eq!(
            f(las::AT_BOUNDS + 16 * k + 8),
            lo[k],
            "{what}: min {k} of the header's box"
        );
        assert_eq!(
            f(las::AT_BOUNDS + 16 * k),
            hi[k],
            "{what}: max {k} of the header's box"
        );
    }
    3 * xyz_in.len()
}

/// The `--matrix` argument of `m`: its rows (p' = M p).
fn matrix_arg(m: glam::DMat4) -> String {
    m.transpose().to_cols_array().map(|v| format!("{v:?}")).join(",")
}

#[test]
fn a_header_box_that_is_wrong_changes_no_coordinate() {
    let dir = tempfile::tempdir().unwrap();
    let spec = Spec {
        points: 100_000,
        ..Spec::default()
    };
    let base = las::build(&spec);
    let (s, o) = las::scale_offset(&base);
    // A 250 m tile, and a 1e5 m span (1e7 steps of 1 cm) of a scan line.
    let tile = |i: usize| {
        let j = i as i64;
        [
            (j * 997 % 50_000 - 25_000) as i32,
            (j * 7919 % 40_000 - 20_000) as i32,
            (j * 31 % 9_000) as i32 - 100,
        ]
    };
    let span = |i: usize| {
        let j = i as i64;
        [
            (j * 100 - 5_000_000 + j * 7 % 13) as i32,
            (j * 37 % 200_000 - 100_000) as i32,
            (j * 31 % 9_000) as i32 - 100,
        ]
    };
    let true_box = |xyz: &dyn Fn(usize) -> [i32; 3]| {
        let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
        for i in 0..spec.points {
            let q = xyz(i);
            for k in 0..3 {
                lo[k] = lo[k].min(f64::from(q[k]) * s[k] + o[k]);
                hi[k] = hi[k].max(f64::from(q[k]) * s[k] + o[k]);
            }
        }
        (lo, hi)
    };
    let m = glam::DMat4::from_translation(glam::DVec3::new(2_345.678, -1_234.567, 10.0))
        * glam::DMat4::from_translation(glam::DVec3::new(637_000.0, 850_000.0, 0.0))
        * glam::DMat4::from_rotation_z(33f64.to_radians())
        * glam::DMat4::from_translation(glam::DVec3::new(-637_000.0, -850_000.0, 0.0));
    let mut checked = 0;
    for (shape, xyz) in [("tile", &tile as &dyn Fn(usize) -> [i32; 3]), ("span", &span)] {
        let (lo, hi) = true_box(xyz);
        let mid = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
        let boxes = [
            ("zeroed", ([0.0; 3], [0.0; 3])),
            (
                "stale",
                (
                    [0, 1, 2].map(|k| lo[k] + 3_000.0),
                    [0, 1, 2].map(|k| hi[k] + 3_000.0),
                ),
            ),
            ("too small", (mid, [0, 1, 2].map(|k| mid[k] + 0.01))),
        ];
        for (name, bounds) in boxes {
            let b = las::with_points(base.clone(), xyz, bounds);
            let a = dir.path().join("a.las");
            fs::write(&a, &b).unwrap();
            for ext in ["las", "laz"] {
                let out = dir.path().join(format!("o.{ext}"));
                ok(&apply(&a, &out, &["--matrix", &matrix_arg(m)]));
                let written = if ext == "laz" {
                    let back = dir.path().join("back.las");
                    ok(&apply(&out, &back, &["--translate", "0,0,0"]));
                    fs::read(&back).unwrap()
                } else {
                    fs::read(&out).unwrap()
                };
                checked += check_exact(&b, &written, m, &format!("{shape}, {name} box, {ext}"));
            }
        }
    }
    assert_eq!(checked, 2 * 3 * 2 * 3 * spec.points);
}

#[test]
fn autzen_with_a_zeroed_box_is_transformed_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let src = las::real_files()
        .into_iter()
        .find(|p| p.ends_with("autzen_trim.laz"))
        .expect("autzen_trim.laz");
    // As LAS with the header's box zeroed.
    let plain = dir.path().join("plain.las");
    ok(&apply(&src, &plain, &["--translate", "0,0,0"]));
    let mut b = fs::read(&plain).unwrap();
    b[las::AT_BOUNDS..las::AT_BOUNDS + 48].fill(0);
    let zeroed_las = dir.path().join("zeroed.las");
    fs::write(&zeroed_las, &b).unwrap();
    let zeroed_laz = dir.path().join("zeroed.laz");
    ok(&apply(&zeroed_las, &zeroed_laz, &["--translate", "0,0,0"]));
    // The LAZ written keeps no zeroed box: zero it there too.
    let mut z = fs::read(&zeroed_laz).unwrap();
    z[las::AT_BOUNDS..las::AT_BOUNDS + 48].fill(0);
    fs::write(&zeroed_laz, &z).unwrap();
    let (_, o) = las::scale_offset(&b);
    let m = glam::DMat4::from_translation(glam::DVec3::new(o[0] + 12.5, o[1] - 7.25, 1.0))
        * glam::DMat4::from_axis_angle(glam::DVec3::new(0.1, 0.2, 1.0).normalize(), 30f64.to_radians())
        * glam::DMat4::from_translation(glam::DVec3::new(-o[0], -o[1], 0.0));
    for input in [&zeroed_las, &zeroed_laz] {
        let out = dir.path().join("out.las");
        ok(&apply(input, &out, &["--matrix", &matrix_arg(m)]));
        let what = format!("{}", input.display());
        assert_eq!(check_exact(&b, &fs::read(&out).unwrap(), m, &what), 3 * 110_000);
    }
}
