//! `vkxform animate --out` in each format its extension names: the `.ply` frames and the
//! `.glb` are parsed here (independently of the writer) and checked against the `.npy` of
//! the same run, which `cli_animate` checks against the library; the faces against the
//! model's triangles, written by the test as indexed triangles and a triangle strip.

mod characters;
mod files;

use characters::gltf::{write, Write};
use characters::{character, Shape, ALL};
use files::text;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SHAPE: Shape = Shape {
    nodes: 12,
    vertices: 90,
    scale: true,
    interpolations: ALL,
};

fn vkxform(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vkxform"))
        .args(args)
        .env("VKXFORM_VALIDATION", "1")
        .output()
        .expect("run vkxform")
}

/// A model whose first primitive has u16 TRIANGLES indices and whose second is a u32
/// TRIANGLE_STRIP (with a degenerate join); returns the file and the merged triangles the
/// outputs must hold.
fn indexed_model(dir: &Path) -> (PathBuf, Vec<[u32; 3]>) {
    let mut files = write(&character(4, SHAPE), Write::default());
    let half = (SHAPE.vertices / 2) as u32;
    let rest = SHAPE.vertices as u32 - half;
    let tris: Vec<u16> = (0..half - 2)
        .step_by(2)
        .flat_map(|i| [i, i + 2, i + 1])
        .map(|i| i as u16)
        .collect();
    let mut strip: Vec<u32> = (0..rest / 2).collect();
    strip.extend([rest / 2 - 1, rest / 2 - 1]);
    strip.extend(rest / 2..rest);
    let mut want: Vec<[u32; 3]> = tris
        .chunks(3)
        .map(|t| [t[0], t[1], t[2]].map(u32::from))
        .collect();
    for i in 2..strip.len() {
        let t = if i % 2 == 0 {
            [strip[i - 2], strip[i - 1], strip[i]]
        } else {
            [strip[i - 1], strip[i - 2], strip[i]]
        };
        if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
            want.push(t.map(|v| v + half));
        }
    }
    let mut add = |bytes: &[u8], component: u32, count: usize| {
        while files.bin.len() % 4 != 0 {
            files.bin.push(0);
        }
        let at = files.bin.len();
        files.bin.extend_from_slice(bytes);
        let views = files.json["bufferViews"].as_array_mut().unwrap();
        views.push(json!({"buffer": 0, "byteOffset": at, "byteLength": bytes.len()}));
        let view = views.len() - 1;
        let accessors = files.json["accessors"].as_array_mut().unwrap();
        accessors
            .push(json!({"bufferView": view, "componentType": component, "count": count, "type": "SCALAR"}));
        accessors.len() - 1
    };
    let a = add(bytemuck::cast_slice(&tris), 5123, tris.len());
    let b = add(bytemuck::cast_slice(&strip), 5125, strip.len());
    files.json["buffers"][0]["byteLength"] = json!(files.bin.len());
    let prims = &mut files.json["meshes"][0]["primitives"];
    prims[0]["indices"] = json!(a);
    prims[1]["indices"] = json!(b);
    prims[1]["mode"] = json!(5);
    let path = dir.join("indexed.glb");
    std::fs::write(&path, files.glb()).unwrap();
    (path, want)
}

/// Shape and floats of a float32 C-order .npy.
fn read_npy(path: &Path) -> (Vec<usize>, Vec<f32>) {
    let b = std::fs::read(path).unwrap();
    let len = u16::from_le_bytes([b[8], b[9]]) as usize;
    let header = std::str::from_utf8(&b[10..10 + len]).unwrap();
    let shape = header
        .split("'shape': (")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap();
    let shape = shape.split(',').filter_map(|d| d.trim().parse().ok()).collect();
    (shape, bytemuck::pod_collect_to_vec(&b[10 + len..]))
}

/// A binary little-endian PLY as this test reads it: the header's lines, the vertex floats
/// (x, y, z[, nx, ny, nz] each) and the faces.
struct Ply {
    header: Vec<String>,
    vertices: Vec<f32>,
    faces: Vec<[u32; 3]>,
}

fn read_ply(path: &Path) -> Ply {
    let b = std::fs::read(path).unwrap();
    let end = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let header: Vec<String> = text(&b[..end]).lines().map(str::to_string).collect();
    let count = |what: &str| -> usize {
        let line = header
            .iter()
            .find(|l| l.starts_with(&format!("element {what} ")))
            .unwrap();
        line.rsplit(' ').next().unwrap().parse().unwrap()
    };
    let (nv, nf) = (count("vertex"), count("face"));
    let props = header.iter().filter(|l| l.starts_with("property float")).count();
    let vbytes = nv * props * 4;
    let vertices = bytemuck::pod_collect_to_vec(&b[end..end + vbytes]);
    let mut faces = Vec::new();
    let mut at = end + vbytes;
    for _ in 0..nf {
        assert_eq!(b[at], 3, "a face of three corners");
        let i = |k: usize| i32::from_le_bytes(b[at + 1 + 4 * k..at + 5 + 4 * k].try_into().unwrap()) as u32;
        faces.push([i(0), i(1), i(2)]);
        at += 13;
    }
    assert_eq!(at, b.len(), "{}: bytes after the faces", path.display());
    Ply {
        header,
        vertices,
        faces,
    }
}

#[test]
fn ply_frames_hold_the_npy_vertices_and_the_model_faces() {
    let dir = tempfile::tempdir().unwrap();
    let (model, want) = indexed_model(dir.path());
    let m = model.to_str().unwrap();
    let d = dir.path().display().to_string();
    let common = ["--fps", "12", "--end", "0.5", "--instances", "2"];
    let npy = format!("{d}/ref.npy");
    let nrm = format!("{d}/ref_n.npy");
    let mut args = vec!["animate", m, "--out", &npy, "--normals", &nrm, "--quiet"];
    args.extend(common);
    let o = vkxform(&args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let (shape, pos) = read_npy(Path::new(&npy));
    let (_, nor) = read_npy(Path::new(&nrm));
    let (frames, v) = (shape[0], shape[2]);
    assert_eq!(shape[1], 2);
    let pattern = format!("{d}/walk_%03d.ply");
    let mut args = vec!["animate", m, "--out", &pattern, "--normals", "--quiet"];
    args.extend(common);
    let o = vkxform(&args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    for f in 0..frames {
        let p = read_ply(&dir.path().join(format!("walk_{f:03}.ply")));
        assert_eq!(p.header[1], "format binary_little_endian 1.0");
        assert!(p
            .header
            .contains(&"property list uchar int vertex_indices".to_string()));
        assert!(p
            .header
            .iter()
            .any(|l| l.starts_with("comment") && l.contains(&format!("frame {f}"))));
        let frame = 2 * v * 3;
        for i in 0..2 * v {
            let got = &p.vertices[6 * i..6 * i + 6];
            assert_eq!(
                got[..3],
                pos[f * frame + 3 * i..f * frame + 3 * i + 3],
                "frame {f} vertex {i}"
            );
            assert_eq!(
                got[3..],
                nor[f * frame + 3 * i..f * frame + 3 * i + 3],
                "frame {f} normal {i}"
            );
        }
        let mut faces = want.clone();
        faces.extend(want.iter().map(|t| t.map(|i| i + v as u32)));
        assert_eq!(p.faces, faces, "frame {f}");
    }
    assert!(!dir.path().join(format!("walk_{frames:03}.ply")).exists());
    // One frame may go to a plain name; without --normals the vertices are x, y, z only.
    let one = format!("{d}/one.ply");
    let o = vkxform(&[
        "animate", m, "--out", &one, "--start", "0.25", "--end", "0.25", "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let p = read_ply(Path::new(&one));
    assert_eq!(p.vertices.len(), 3 * v);
    assert_eq!(p.faces, want);
}

/// The JSON and BIN chunks of a GLB, checked as the container specification says.
fn read_glb(path: &Path) -> (Value, Vec<u8>) {
    let b = std::fs::read(path).unwrap();
    let u32_at = |at: usize| u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize;
    assert_eq!(&b[..4], b"glTF");
    assert_eq!(u32_at(4), 2);
    assert_eq!(u32_at(8), b.len());
    let jl = u32_at(12);
    assert_eq!(&b[16..20], b"JSON");
    assert_eq!(jl % 4, 0);
    let json: Value = serde_json::from_slice(&b[20..20 + jl]).unwrap();
    let bl = u32_at(20 + jl);
    assert_eq!(&b[24 + jl..28 + jl], b"BIN\0");
    assert_eq!(28 + jl + bl, b.len());
    assert_eq!(json["buffers"][0]["byteLength"].as_u64(), Some(bl as u64));
    (json, b[28 + jl..].to_vec())
}

/// Accessor `i` of `json` over `bin` as little-endian 4-byte values.
fn accessor(json: &Value, bin: &[u8], i: usize) -> Vec<[u8; 4]> {
    let a = &json["accessors"][i];
    let view = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let comps = match a["type"].as_str().unwrap() {
        "SCALAR" => 1,
        "VEC3" => 3,
        t => panic!("type {t}"),
    };
    let start =
        view["byteOffset"].as_u64().unwrap_or(0) as usize + a["byteOffset"].as_u64().unwrap_or(0) as usize;
    let n = a["count"].as_u64().unwrap() as usize * comps;
    assert!(
        start + 4 * n
            <= view["byteOffset"].as_u64().unwrap_or(0) as usize
                + view["byteLength"].as_u64().unwrap() as usize
    );
    bin[start..start + 4 * n]
        .chunks_exact(4)
        .map(|c| c.try_into().unwrap())
        .collect()
}

fn floats(v: &[[u8; 4]]) -> Vec<f32> {
    v.iter().map(|b| f32::from_le_bytes(*b)).collect()
}

#[test]
fn glb_holds_a_static_mesh_per_frame_shown_in_turn() {
    let dir = tempfile::tempdir().unwrap();
    let (model, want) = indexed_model(dir.path());
    let m = model.to_str().unwrap();
    let d = dir.path().display().to_string();
    let (npy, nrm, glb) = (
        format!("{d}/r.npy"),
        format!("{d}/n.npy"),
        format!("{d}/clip.glb"),
    );
    let common = ["--fps", "8", "--end", "0.6", "--quiet"];
    let mut args = vec!["animate", m, "--out", &glb, "--normals", &nrm];
    args.extend(common);
    let o = vkxform(&args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let mut args = vec!["animate", m, "--out", &npy];
    args.extend(common);
    assert_eq!(vkxform(&args).status.code(), Some(0));
    let (shape, pos) = read_npy(Path::new(&npy));
    let (_, nor) = read_npy(Path::new(&nrm));
    let (frames, v) = (shape[0], shape[1]);
    assert!(frames > 2);
    let (json, bin) = read_glb(Path::new(&glb));
    assert_eq!(json["asset"]["version"], "2.0");
    assert_eq!(json["scenes"][0]["nodes"].as_array().unwrap().len(), frames);
    let samplers = json["animations"][0]["samplers"].as_array().unwrap();
    let channels = json["animations"][0]["channels"].as_array().unwrap();
    assert_eq!(channels.len(), frames);
    for f in 0..frames {
        let node = &json["nodes"][f];
        assert_eq!(node["scale"], if f == 0 { Value::Null } else { json!([0, 0, 0]) });
        let prim = &json["meshes"][node["mesh"].as_u64().unwrap() as usize]["primitives"][0];
        assert_eq!(prim["mode"], 4);
        let idx: Vec<u32> = accessor(&json, &bin, prim["indices"].as_u64().unwrap() as usize)
            .iter()
            .map(|b| u32::from_le_bytes(*b))
            .collect();
        assert_eq!(idx, want.concat(), "frame {f} indices");
        let pa = prim["attributes"]["POSITION"].as_u64().unwrap() as usize;
        let p = floats(&accessor(&json, &bin, pa));
        assert_eq!(p, pos[f * v * 3..(f + 1) * v * 3], "frame {f} positions");
        let n = floats(&accessor(
            &json,
            &bin,
            prim["attributes"]["NORMAL"].as_u64().unwrap() as usize,
        ));
        assert_eq!(n, nor[f * v * 3..(f + 1) * v * 3], "frame {f} normals");
        // POSITION's bounds are the frame's.
        for k in 0..3 {
            let lo = p.iter().skip(k).step_by(3).fold(f32::INFINITY, |a, &b| a.min(b));
            let hi = p
                .iter()
                .skip(k)
                .step_by(3)
                .fold(f32::NEG_INFINITY, |a, &b| a.max(b));
            assert_eq!(
                json["accessors"][pa]["min"][k].as_f64().map(|x| x as f32),
                Some(lo)
            );
            assert_eq!(
                json["accessors"][pa]["max"][k].as_f64().map(|x| x as f32),
                Some(hi)
            );
        }
        // Node f is shown (scale 1) from its frame's time to the next frame's, by STEP keys.
        let c = &channels[f];
        assert_eq!(c["target"]["node"], f);
        assert_eq!(c["target"]["path"], "scale");
        let s = &samplers[c["sampler"].as_u64().unwrap() as usize];
        assert_eq!(s["interpolation"], "STEP");
        let times = floats(&accessor(&json, &bin, s["input"].as_u64().unwrap() as usize));
        let scales = floats(&accessor(&json, &bin, s["output"].as_u64().unwrap() as usize));
        let t = |k: usize| (k as f64 / 8.0) as f32;
        let shown = |at: f32| {
            let k = times.iter().rposition(|&x| x <= at).unwrap();
            scales[3 * k]
        };
        assert!(times.windows(2).all(|w| w[0] < w[1]));
        for g in 0..frames {
            assert_eq!(
                shown(t(g)),
                if g == f { 1.0 } else { 0.0 },
                "node {f} at frame {g}"
            );
        }
    }
}
