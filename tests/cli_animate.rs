//! `vkxform animate` and `vkxform info MODEL`: the real binary on a model written by the test.
mod characters;
mod common;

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
