//! `vkxform animate` and `vkxform info MODEL`: the real binary on a model written by the test.
mod characters;
mod common;
mod files;

use characters::gltf::{write, Write};
use characters::*;
use common::*;
use std::process::{Command, Output};
use vkxform::gltf::Model;
use vkxform::{ClipOptions, Extrapolation};

fn vkxform(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vkxform"))
        .args(args)
        .env("VKXFORM_VALIDATION", "1")
        .output()
        .expect("run vkxform")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Shape and floats of a float32 C-order .npy.
fn read_npy(path: &std::path::Path) -> (Vec<usize>, Vec<f32>) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
    let len = u16::from_le_bytes([b[8], b[9]]) as usize;
    let header = std::str::from_utf8(&b[10..10 + len]).unwrap();
    assert!(
        header.contains("'descr': '<f4'") && header.contains("'fortran_order': False"),
        "{header}"
    );
    let shape = header
        .split("'shape': (")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap();
    let shape: Vec<usize> = shape.split(',').filter_map(|d| d.trim().parse().ok()).collect();
    (shape, bytemuck::pod_collect_to_vec(&b[10 + len..]))
}

const SHAPE: Shape = Shape {
    nodes: 20,
    vertices: 250,
    scale: true,
    interpolations: ALL,
};

#[test]
fn animate_writes_every_frame_as_the_library_evaluates_it() {
    let dir = tempfile::tempdir().unwrap();
    let ch = character(1, SHAPE);
    let path = dir.path().join("walker.glb");
    std::fs::write(&path, write(&ch, Write::default()).glb()).unwrap();
    let out = dir.path().join("frames.npy");
    let normals = dir.path().join("normals.npy");
    let o = vkxform(&[
        "animate".as_ref(),
        path.as_os_str(),
        "--clip".as_ref(),
        "test".as_ref(),
        "--fps".as_ref(),
        "24".as_ref(),
        "--start".as_ref(),
        "0.1".as_ref(),
        "--end".as_ref(),
        "0.6".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "--normals".as_ref(),
        normals.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let (shape, frames) = read_npy(&out);
    assert_eq!(shape, [13, 250, 3]);
    assert_eq!(read_npy(&normals).0, [13, 250, 3]);
    let Some(gpu) = gpu() else { return };
    let model = Model::open(&path).unwrap();
    let times: Vec<f32> = (0..13).map(|f| 0.1 + (f as f64 / 24.0) as f32).collect();
    let skin = gpu
        .upload_skin(model.skeleton(), model.skin(), model.mesh())
        .unwrap();
    let clip = gpu.upload_clip(model.clip("test").unwrap().1).unwrap();
    let want = gpu
        .evaluate_clip(&clip, &skin, &times, ClipOptions::default())
        .unwrap();
    assert_eq!(frames, bytemuck::cast_slice::<_, f32>(&want));
    // Instances: copy k is k/N of the clip ahead, looping.
    let o = vkxform(&[
        "animate".as_ref(),
        path.as_os_str(),
        "--clip".as_ref(),
        "0".as_ref(),
        "--fps".as_ref(),
        "10".as_ref(),
        "--end".as_ref(),
        "0.3".as_ref(),
        "--instances".as_ref(),
        "3".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "--quiet".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let (shape, frames) = read_npy(&out);
    let c = model.clip("0").unwrap().1;
    let f = ((0.3 - c.start()) as f64 * 10.0 + 1e-6).floor() as usize + 1;
    assert_eq!(shape, [f, 3, 250, 3]);
    let t: Vec<f32> = (0..f)
        .flat_map(|i| (0..3).map(move |k| (i, k)))
        .map(|(i, k)| c.start() + (i as f64 / 10.0) as f32 + c.duration() * k as f32 / 3.0)
        .collect();
    let loop_opts = ClipOptions {
        extrapolation: Extrapolation::Loop,
        ..ClipOptions::default()
    };
    assert_eq!(
        frames,
        bytemuck::cast_slice::<_, f32>(&gpu.evaluate_clip(&clip, &skin, &t, loop_opts).unwrap())
    );
}

#[test]
fn animate_and_info_report_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let ch = character(
        2,
        Shape {
            vertices: 20,
            ..SHAPE
        },
    );
    let path = dir.path().join("m.glb");
    std::fs::write(
        &path,
        write(
            &ch,
            Write {
                morph_target: true,
                ..Write::default()
            },
        )
        .glb(),
    )
    .unwrap();
    let out = dir.path().join("f.npy");
    let o = vkxform(&[
        "animate".as_ref(),
        path.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("morph targets"), "{}", text(&o.stderr));
    assert!(!out.exists());
    let o = vkxform(&[
        "animate".as_ref(),
        path.as_os_str(),
        "--ignore-unsupported".as_ref(),
        "--clip".as_ref(),
        "nope".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("no such clip") && text(&o.stderr).contains("0: test"),
        "{}",
        text(&o.stderr)
    );
    let o = vkxform(&[
        "animate".as_ref(),
        path.as_os_str(),
        "--fps".as_ref(),
        "0".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    // info lists clips, joints, vertices and what is unsupported.
    let o = vkxform(&["info".as_ref(), path.as_os_str()]);
    let s = text(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(
        s.contains("clips: 2") && s.contains("\"test\"") && s.contains("\"slide\""),
        "{s}"
    );
    assert!(
        s.contains("vertices: 20") && s.contains("skin joints") && s.contains("morph targets"),
        "{s}"
    );
    let o = vkxform(&["info".as_ref(), path.as_os_str(), "--json".as_ref()]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["vertices"], 20);
    assert_eq!(v["clips"][1]["name"], "slide");
    assert_eq!(v["skin_joints"], ch.skin_joints.len());
    let o = vkxform(&["info".as_ref(), dir.path().join("missing.glb").as_os_str()]);
    assert_eq!(o.status.code(), Some(1));
}

/// A model of `SHAPE` in a new folder; the folder and the model's path.
fn model() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("walker.glb");
    std::fs::write(&path, write(&character(1, SHAPE), Write::default()).glb()).unwrap();
    (dir, path)
}

/// Runs `animate MODEL ARGS`; checks that it failed with `code`, naming `parts`, and that the
/// folder holds only what it held before.
#[track_caller]
fn refused(dir: &std::path::Path, model: &std::path::Path, args: &[&str], code: i32, parts: &[&str]) {
    let before = files::listing(dir);
    let mut all: Vec<&std::ffi::OsStr> = vec!["animate".as_ref(), model.as_os_str()];
    all.extend(args.iter().map(std::ffi::OsStr::new));
    let o = vkxform(&all);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
    for p in parts {
        assert!(err.contains(p), "{args:?}: {p:?} missing in: {err}");
    }
    assert_eq!(files::listing(dir), before, "{args:?}: files left");
}

#[test]
fn sizes_are_checked_before_anything_is_written() {
    let (dir, path) = model();
    let out = dir.path().join("f.npy");
    let out = out.to_str().unwrap();
    // 2^62 instances: the product of the sizes overflows (it used to divide by zero).
    refused(
        dir.path(),
        &path,
        &["--out", out, "--instances", "4611686018427387904"],
        1,
        &["instances"],
    );
    // An allocation that used to abort, leaving the temporary file.
    refused(
        dir.path(),
        &path,
        &["--out", out, "--instances", "1537228672809129302"],
        1,
        &["samples"],
    );
    // A frame count that used to wrap to 0 frames with rc 0.
    refused(
        dir.path(),
        &path,
        &["--out", out, "--fps", "1e300"],
        1,
        &["frames", "--fps"],
    );
    // A clip spanning 1e9 s: more than the free space.
    refused(
        dir.path(),
        &path,
        &["--out", out, "--fps", "1", "--end", "1e9"],
        1,
        &["free", "bytes"],
    );
    // --max-bytes: refused up front, with the size it would have had.
    refused(
        dir.path(),
        &path,
        &["--out", out, "--max-bytes", "10k"],
        1,
        &["more than --max-bytes 10000"],
    );
    refused(
        dir.path(),
        &path,
        &["--out", out, "--max-bytes", "lots"],
        2,
        &["--max-bytes", "500M"],
    );
    let o = vkxform(&[
        "animate".as_ref(),
        path.as_os_str(),
        "--out".as_ref(),
        out.as_ref(),
        "--max-bytes".as_ref(),
        "1MiB".as_ref(),
        "--quiet".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
}

#[test]
fn two_outputs_on_one_file_and_an_output_on_the_model_are_refused() {
    let (dir, path) = model();
    let x = dir.path().join("x.npy");
    std::fs::write(&x, b"keep").unwrap();
    let xs = x.to_str().unwrap();
    refused(
        dir.path(),
        &path,
        &["--out", xs, "--normals", xs],
        1,
        &["same file", "--normals"],
    );
    // Another spelling of the same path, and a link to it.
    let other = format!("{}/./x.npy", dir.path().display());
    refused(
        dir.path(),
        &path,
        &["--out", xs, "--normals", &other],
        1,
        &["same file"],
    );
    let link = dir.path().join("l.npy");
    std::os::unix::fs::symlink("x.npy", &link).unwrap();
    refused(
        dir.path(),
        &path,
        &["--out", link.to_str().unwrap(), "--normals", xs],
        1,
        &["same file"],
    );
    // Two outputs that do not exist yet.
    let new = dir.path().join("new.npy");
    refused(
        dir.path(),
        &path,
        &["--out", new.to_str().unwrap(), "--normals", new.to_str().unwrap()],
        1,
        &["same file"],
    );
    assert_eq!(std::fs::read(&x).unwrap(), b"keep");
    // OUT is the model.
    let before = std::fs::read(&path).unwrap();
    refused(
        dir.path(),
        &path,
        &["--out", path.to_str().unwrap()],
        1,
        &["same file", "MODEL"],
    );
    assert_eq!(std::fs::read(&path).unwrap(), before);
}

#[test]
fn out_extensions_are_checked() {
    let (dir, path) = model();
    let obj = dir.path().join("f.obj");
    refused(
        dir.path(),
        &path,
        &["--out", obj.to_str().unwrap()],
        1,
        &["`.obj`", ".npy", ".ply", ".glb"],
    );
    refused(
        dir.path(),
        &path,
        &["--out", dir.path().join("f").to_str().unwrap()],
        1,
        &["(none)"],
    );
    // Several frames into one .ply name: the pattern is suggested.
    let ply = dir.path().join("f.ply");
    refused(
        dir.path(),
        &path,
        &["--out", ply.to_str().unwrap()],
        1,
        &["f_%04d.ply"],
    );
    // --normals alone needs an OUT that holds normals; --normals FILE must be a .npy.
    let npy = dir.path().join("f.npy");
    refused(
        dir.path(),
        &path,
        &["--out", npy.to_str().unwrap(), "--normals"],
        2,
        &["--normals FILE.npy"],
    );
    refused(
        dir.path(),
        &path,
        &["--out", npy.to_str().unwrap(), "--normals", ply.to_str().unwrap()],
        2,
        &[".npy"],
    );
}
