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
