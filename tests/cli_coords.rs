//! `vkxform apply` with axis conventions, mirrors, coordinate conversions and double files:
//! a closed mesh keeps its faces pointing outward under every mirroring transform, UTM
//! doubles keep their millimetres, spherical and cylindrical columns convert both ways.
mod files;

use files::text;
use glam::{DMat4, DQuat, DVec3, Vec3};
use std::fs;
use std::path::Path;
use std::process::{Command, Output};
use vkxform::cpu::coords::exact;

fn apply(dir: &Path, input: &str, output: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vkxform"))
        .args(["apply", "--quiet"])
        .arg(dir.join(input))
        .arg(dir.join(output))
        .args(args)
        .env("VKXFORM_VALIDATION", "1")
        .output()
        .expect("run vkxform apply")
}

#[track_caller]
fn apply_ok(dir: &Path, input: &str, output: &str, args: &[&str]) -> (Vec<u8>, String) {
    let out = apply(dir, input, output, args);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "apply {args:?} failed:\n{stderr}");
    (fs::read(dir.join(output)).expect("output"), stderr)
}

/// A cube of 8 corners and 12 triangles, every triangle wound counter-clockwise seen from
/// outside, with a per-corner texcoord list. ASCII or binary little-endian.
fn cube(ascii: bool) -> Vec<u8> {
    let v: Vec<[f32; 3]> = (0..8)
        .map(|i| {
            [
                (i & 1) as f32 * 2.0 + 1.0,
                ((i >> 1) & 1) as f32 * 2.0 - 3.0,
                ((i >> 2) & 1) as f32 * 2.0 + 0.5,
            ]
        })
        .collect();
    let f: [[i32; 3]; 12] = [
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    let head = format!(
        "ply\nformat {} 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n\
         element face 12\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\n\
         property uchar flag\nend_header\n",
        if ascii { "ascii" } else { "binary_little_endian" }
    );
    let mut b = head.into_bytes();
    for p in &v {
        if ascii {
            b.extend_from_slice(format!("{} {} {}\n", p[0], p[1], p[2]).as_bytes());
        } else {
            p.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes()));
        }
    }
    for (n, t) in f.iter().enumerate() {
        // texcoord (corner index, 0.5) per corner, so that its order can be checked.
        if ascii {
            let tc: Vec<String> = t.iter().map(|c| format!("{c} 0.5")).collect();
            b.extend_from_slice(
                format!("3 {} {} {}  6 {}  {}\n", t[0], t[1], t[2], tc.join(" "), n).as_bytes(),
            );
        } else {
            b.push(3);
            t.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes()));
            b.push(6);
            for c in t {
                b.extend_from_slice(&(*c as f32).to_le_bytes());
                b.extend_from_slice(&0.5f32.to_le_bytes());
            }
            b.push(n as u8);
        }
    }
    b
}

/// Vertices and (faces, texcoords, flags) of a PLY written by [`cube`] and transformed.
type Mesh = (Vec<Vec3>, Vec<([i32; 3], [f32; 6], u8)>);

fn read_cube(b: &[u8], ascii: bool) -> Mesh {
    let tag = b"end_header\n";
    let at = b.windows(tag.len()).position(|w| w == tag).expect("end_header") + tag.len();
    let body = &b[at..];
    if ascii {
        let t = text(body);
        let lines: Vec<&str> = t.lines().collect();
        let v = lines[..8]
            .iter()
            .map(|l| {
                let n: Vec<f32> = l.split_whitespace().map(|x| x.parse().expect("float")).collect();
                Vec3::new(n[0], n[1], n[2])
            })
            .collect();
        let f = lines[8..20]
            .iter()
            .map(|l| {
                let n: Vec<&str> = l.split_whitespace().collect();
                let idx = [1, 2, 3].map(|k| n[k].parse::<i32>().expect("index"));
                let tc: Vec<f32> = n[5..11].iter().map(|x| x.parse().expect("texcoord")).collect();
                (idx, tc.try_into().expect("6"), n[11].parse().expect("flag"))
            })
            .collect();
        return (v, f);
    }
    let f32_at = |o: usize| f32::from_le_bytes(body[o..o + 4].try_into().expect("4"));
    let v = (0..8)
        .map(|i| Vec3::new(f32_at(12 * i), f32_at(12 * i + 4), f32_at(12 * i + 8)))
        .collect();
    let mut f = Vec::new();
    let mut o = 96;
    for _ in 0..12 {
        assert_eq!(body[o], 3);
        let idx =
            [0, 1, 2].map(|k| i32::from_le_bytes(body[o + 1 + 4 * k..o + 5 + 4 * k].try_into().expect("4")));
        o += 13;
        assert_eq!(body[o], 6);
        let tc = [0, 1, 2, 3, 4, 5].map(|k| f32_at(o + 1 + 4 * k));
        o += 25;
        f.push((idx, tc, body[o]));
        o += 1;
    }
    assert_eq!(o, body.len());
    (v, f)
}

/// Asserts every face's normal (by its vertex order) points away from the mesh's centre, and
/// that each face's texcoords still name its corners in order.
#[track_caller]
fn assert_outward(what: &str, (v, f): &Mesh) {
    let centre = v.iter().copied().sum::<Vec3>() / v.len() as f32;
    for (k, (t, tc, flag)) in f.iter().enumerate() {
        let (a, b, c) = (v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]);
        let normal = (b - a).cross(c - a);
        let out = ((a + b + c) / 3.0 - centre).dot(normal);
        assert!(out > 0.0, "{what}: face {k} {t:?} points inward ({out})");
        let corners = [tc[0], tc[2], tc[4]].map(|x| x as i32);
        assert_eq!(corners, *t, "{what}: texcoords of face {k} follow its corners");
        assert_eq!(*flag as usize, k, "{what}: other properties kept");
    }
}

#[test]
fn mirrors_rewind_faces_so_they_stay_outward() {
    let d = tempfile::tempdir().expect("tempdir");
    for ascii in [true, false] {
        let name = if ascii { "cube_a.ply" } else { "cube_b.ply" };
        fs::write(d.path().join(name), cube(ascii)).expect("write");
        assert_outward("input", &read_cube(&cube(ascii), ascii));
        for (args, mirrors) in [
            (&["--scale", "-1,1,1"][..], true),
            (&["--scale", "-2"][..], true),
            (&["--axes", "gltf:unity"][..], true),
            (&["--axes", "blender:unreal", "--translate", "1,2,3"][..], true),
            (&["--axes", "gltf:blender"][..], false),
            (&["--scale", "-1,-1,1"][..], false),
            (
                &[
                    "--rotate-axis",
                    "1,1,0",
                    "--angle",
                    "75",
                    "--matrix",
                    "1,0,0,0, 0,1,0,0, 0,0,-1,0, 0,0,0,1",
                ][..],
                true,
            ),
        ] {
            let (out, stderr) = apply_ok(d.path(), name, "out.ply", args);
            let what = format!("{name} {args:?}");
            assert_outward(&what, &read_cube(&out, ascii));
            assert_eq!(
                stderr.contains("12 face(s) was reversed"),
                mirrors,
                "{what}: {stderr}"
            );
        }
    }
}

/// A binary little-endian PLY of double positions.
fn ply_f64(points: &[DVec3]) -> Vec<u8> {
    let mut b = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty double x\nproperty double y\n\
         property double z\nend_header\n",
        points.len()
    )
    .into_bytes();
    for p in points {
        p.to_array()
            .iter()
            .for_each(|c| b.extend_from_slice(&c.to_le_bytes()));
    }
    b
}

fn read_f64(b: &[u8]) -> Vec<DVec3> {
    let tag = b"end_header\n";
    let at = b.windows(tag.len()).position(|w| w == tag).expect("end_header") + tag.len();
    b[at..]
        .chunks_exact(24)
        .map(|c| {
            let g = |k: usize| f64::from_le_bytes(c[k..k + 8].try_into().expect("8"));
            DVec3::new(g(0), g(8), g(16))
        })
        .collect()
}

#[test]
fn utm_doubles_keep_millimetres() {
    let d = tempfile::tempdir().expect("tempdir");
    let mut s = 0x1234_5678u64;
    let mut mm = |half: i64| {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((s >> 33) as i64 % (2 * half + 1) - half) as f64 * 1e-3
    };
    let pts: Vec<DVec3> = (0..200_000)
        .map(|_| {
            DVec3::new(
                637_412.0 + mm(100_000),
                9_876_543.0 + mm(100_000),
                120.0 + mm(15_000),
            )
        })
        .collect();
    fs::write(d.path().join("utm.ply"), ply_f64(&pts)).expect("write");
    let args = [
        "--translate",
        "-637000.125,-9876000.5,0",
        "--rotate-axis",
        "0,0,1",
        "--angle",
        "30",
        "--chunk",
        "70000",
    ];
    let m = DMat4::from_quat(DQuat::from_rotation_z(30f64.to_radians()))
        * DMat4::from_translation(DVec3::new(-637_000.125, -9_876_000.5, 0.0));
    for origin in [None, Some("auto"), Some("637412,9876543,120")] {
        let mut a: Vec<&str> = args.to_vec();
        if let Some(o) = origin {
            a.extend(["--origin", o]);
        }
        let (out, _) = apply_ok(d.path(), "utm.ply", "out.ply", &a);
        let got = read_f64(&out);
        let worst = got
            .iter()
            .zip(&pts)
            .map(|(g, p)| (*g - m.transform_point3(*p)).abs().max_element())
            .fold(0.0, f64::max);
        assert!(worst < 5e-5, "--origin {origin:?}: {:.4} mm", worst * 1e3);
    }
    // A translation and an axis change are exact.
    let (out, _) = apply_ok(
        d.path(),
        "utm.ply",
        "out.ply",
        &["--translate", "-637000.125,-9876000.5,0", "--axes", "enu:unity"],
    );
    let c = vkxform::Axes::RIGHT_Z_UP.to(&vkxform::Axes::LEFT_Y_UP);
    let shift = DVec3::new(-637_000.125, -9_876_000.5, 0.0);
    assert!(read_f64(&out)
        .iter()
        .zip(&pts)
        .all(|(g, p)| *g == c.convert_dvec3(*p + shift)));
    // Without a local origin the points go through f32 as they are.
    let (out, _) = apply_ok(
        d.path(),
        "utm.ply",
        "out.ply",
        &[&args[..], &["--origin", "none"]].concat(),
    );
    let worst = read_f64(&out)
        .iter()
        .zip(&pts)
        .map(|(g, p)| (*g - m.transform_point3(*p)).abs().max_element())
        .fold(0.0, f64::max);
    assert!(
        worst > 1e-2,
        "--origin none was expected to lose centimetres: {worst}"
    );
}

fn xyz32(pts: &[Vec3]) -> Vec<u8> {
    pts.iter()
        .flat_map(|p| p.to_array())
        .flat_map(f32::to_le_bytes)
        .collect()
}

fn read_xyz32(b: &[u8]) -> Vec<Vec3> {
    b.chunks_exact(12)
        .map(|c| {
            let g = |k: usize| f32::from_le_bytes(c[k..k + 4].try_into().expect("4"));
            Vec3::new(g(0), g(4), g(8))
        })
        .collect()
}

#[test]
fn spherical_and_cylindrical_columns() {
    let d = tempfile::tempdir().expect("tempdir");
    let pts: Vec<Vec3> = (0..5_000)
        .map(|i| {
            let t = i as f32 * 0.37;
            Vec3::new(t.sin() * 20.0, (t * 1.3).cos() * 15.0, t.cos() * 7.0 - 1.0)
        })
        .chain([Vec3::ZERO, Vec3::Z, Vec3::NEG_X, Vec3::new(-1.0, -0.0, 0.0)])
        .collect();
    fs::write(d.path().join("p.xyz32"), xyz32(&pts)).expect("write");
    let (out, _) = apply_ok(d.path(), "p.xyz32", "s.xyz32", &["--to-spherical"]);
    let s = read_xyz32(&out);
    for (p, s) in pts.iter().zip(&s) {
        let want = exact::to_spherical(p.as_dvec3());
        assert!(
            (s.x as f64 - want.x).abs() <= 1e-6 * want.x.max(1e-30),
            "{p} -> {s}"
        );
        assert!(
            (s.y as f64 - want.y).abs() <= 2e-7
                && vkxform::cpu::coords::bound::angle_diff(s.z as f64, want.z) <= 2e-7
        );
    }
    assert_eq!(s[pts.len() - 4], Vec3::ZERO);
    assert_eq!(
        s[pts.len() - 1].z,
        std::f32::consts::PI,
        "phi of (-1, -0, 0) is +pi"
    );
    // Back, with an axis change in between: spherical in Blender's axes to glTF's Cartesian.
    let (back, _) = apply_ok(
        d.path(),
        "s.xyz32",
        "b.xyz32",
        &["--from-spherical", "--axes", "blender:gltf"],
    );
    let change = vkxform::Axes::RIGHT_Z_UP.to(&vkxform::Axes::RIGHT_Y_UP);
    for (p, b) in pts.iter().zip(read_xyz32(&back)) {
        let want = change.convert_vec3(*p);
        assert!(
            (b - want).abs().max_element() <= 1e-6 * p.length().max(1e-30) * 2.0,
            "{p} -> {b} vs {want}"
        );
    }
    let (c, _) = apply_ok(
        d.path(),
        "p.xyz32",
        "c.xyz32",
        &["--translate", "0,0,1", "--to-cylindrical"],
    );
    for (p, c) in pts.iter().zip(read_xyz32(&c)) {
        let want = exact::to_cylindrical(p.as_dvec3() + DVec3::Z);
        assert!((c.x as f64 - want.x).abs() <= 1e-6 * want.x.max(1.0) && (c.z as f64 - want.z).abs() <= 1e-6);
    }
    // Doubles convert in f64 on the host.
    let dp: Vec<DVec3> = pts.iter().map(|p| p.as_dvec3() * 1.000_000_1).collect();
    fs::write(d.path().join("d.ply"), ply_f64(&dp)).expect("write");
    let (out, _) = apply_ok(d.path(), "d.ply", "ds.ply", &["--to-spherical"]);
    for (p, s) in dp.iter().zip(read_f64(&out)) {
        let want = exact::to_spherical(*p);
        assert!(
            (s - want).abs().max_element() <= 1e-12 * want.x.max(1.0),
            "{p} -> {s}"
        );
    }
}

#[test]
fn bad_coordinate_options_are_refused() {
    let d = tempfile::tempdir().expect("tempdir");
    fs::write(d.path().join("p.xyz32"), xyz32(&[Vec3::X; 4])).expect("write");
    let normals =
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n\
                   property float nx\nproperty float ny\nproperty float nz\nend_header\n1 2 3 0 0 1\n";
    fs::write(d.path().join("n.ply"), normals).expect("write");
    for (input, args, code, parts) in [
        (
            "p.xyz32",
            &["--axes", "blender"][..],
            1,
            &["--axes", "FROM:TO"][..],
        ),
        (
            "p.xyz32",
            &["--axes", "blender:x,x,y"][..],
            1,
            &["TO", "twice"][..],
        ),
        ("p.xyz32", &["--axes", "maya:zup"][..], 1, &["zup", "preset"][..]),
        (
            "p.xyz32",
            &["--translate", "1,0,0", "--origin", "1,2"][..],
            1,
            &["--origin", "X,Y,Z"][..],
        ),
        (
            "p.xyz32",
            &["--to-spherical", "--to-cylindrical"][..],
            2,
            &["--to-cylindrical"][..],
        ),
        (
            "n.ply",
            &["--to-spherical"][..],
            1,
            &["normals", "--to-spherical"][..],
        ),
    ] {
        let out = apply(d.path(), input, "o.ply", args);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{args:?}: {stderr}");
        for p in parts {
            assert!(stderr.contains(p), "{args:?}: `{p}` missing in {stderr}");
        }
        assert!(!d.path().join("o.ply").exists());
    }
    let help = Command::new(env!("CARGO_BIN_EXE_vkxform"))
        .args(["apply", "--help"])
        .output()
        .expect("help");
    let help = text(&help.stdout);
    for p in [
        "--axes",
        "FROM:TO",
        "det < 0",
        "reversed",
        "--origin",
        "ISO 80000-2",
        "--to-spherical",
        "blender",
    ] {
        assert!(help.contains(p), "`{p}` missing in apply --help");
    }
}
