//! Helpers shared by the integration tests: file builders and checks.
#![allow(dead_code)]

use crate::io::{transcode_files, Arithmetic, ChunkKind, Coords, FileInfo, FormatError, ReadOptions};
use crate::io::{TranscodeError, WriteOptions};
use std::convert::Infallible;
use std::fs;
use std::path::{Path, PathBuf};

pub type Pts<'a> = &'a mut [[f32; 3]];

/// A temporary directory.
pub fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("tempdir")
}

/// Writes `bytes` to `dir/name`.
pub fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, bytes).expect("write");
    p
}

/// Sorted file names in `dir`.
pub fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .expect("read_dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Identity transform.
pub fn identity(_: Pts, _: Option<Pts>) -> Result<(), Infallible> {
    Ok(())
}

/// x + 1.
pub fn shift(p: Pts, _: Option<Pts>) -> Result<(), Infallible> {
    for q in p {
        q[0] += 1.0;
    }
    Ok(())
}

/// Transcodes in f32 arithmetic in chunks of `chunk` points, handing `f` the positions and
/// normals of each chunk of points (camera poses pass unchanged).
pub fn transcode<E>(
    input: &Path,
    output: &Path,
    chunk: usize,
    mut f: impl FnMut(Pts, Option<Pts>) -> Result<(), E>,
    progress: impl FnMut(u64, u64),
) -> Result<FileInfo, TranscodeError<E>> {
    let read = ReadOptions {
        chunk_points: chunk,
        arithmetic: Arithmetic::F32,
        cancel: None,
    };
    let g = |c: crate::io::Chunk<'_>| {
        let (Coords::F32(p), ChunkKind::Points) = (c.positions, c.kind) else {
            return Ok(());
        };
        let n = match c.normals {
            Some(Coords::F32(n)) => Some(n),
            _ => None,
        };
        f(p, n)
    };
    transcode_files(input, output, read, WriteOptions::default(), g, progress)
}

/// Transcodes with no progress callback.
pub fn run<E>(
    input: &Path,
    output: &Path,
    chunk: usize,
    f: impl FnMut(Pts, Option<Pts>) -> Result<(), E>,
) -> Result<FileInfo, TranscodeError<E>> {
    transcode(input, output, chunk, f, |_, _| {})
}

/// `n` sample positions, exactly representable in f32 and short in decimal.
pub fn positions(n: usize) -> Vec<[f32; 3]> {
    (0..n)
        .map(|i| {
            let i = i as f32;
            [i * 0.25 - 3.0, 100.0 - i * 0.5, i * 1.75]
        })
        .collect()
}

/// Sample normals for `n` points.
pub fn normals(n: usize) -> Vec<[f32; 3]> {
    (0..n)
        .map(|i| match i % 3 {
            0 => [1.0, 0.0, 0.0],
            1 => [0.0, -1.0, 0.0],
            _ => [0.0, 0.5, -0.5],
        })
        .collect()
}

/// PLY body encoding for the builder.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Enc {
    Ascii,
    Le,
    Be,
}

/// What the PLY builder writes.
#[derive(Clone, Copy, Debug)]
pub struct PlySpec {
    pub enc: Enc,
    /// x, y, z (and nx, ny, nz) as double instead of float.
    pub double: bool,
    pub normals: bool,
    /// Vertex first (then faces), or faces, vertex, edges.
    pub vertex_first: bool,
    /// Lines end in "\r\n" (header and ASCII body).
    pub crlf: bool,
}

impl PlySpec {
    pub fn new(enc: Enc) -> PlySpec {
        PlySpec {
            enc,
            double: false,
            normals: false,
            vertex_first: true,
            crlf: false,
        }
    }
}

/// Shortest round-trip formatting, as the transcoder writes coordinates.
pub fn shortest(v: f32, double: bool) -> String {
    if double {
        format!("{}", f64::from(v))
    } else {
        format!("{v}")
    }
}

/// A different formatting for input files.
pub fn padded(v: f32, _double: bool) -> String {
    format!("{v:.4}")
}

/// Builds a PLY file with vertex properties
/// `x red y z green blue intensity [nx ny nz]`, faces (list uchar int) and,
/// when the vertex is not first, an `edge` element after it.
pub fn build_ply(
    spec: PlySpec,
    pos: &[[f32; 3]],
    nrm: &[[f32; 3]],
    coord: &dyn Fn(f32, bool) -> String,
) -> Vec<u8> {
    let eol = if spec.crlf { "\r\n" } else { "\n" };
    let t = if spec.double { "double" } else { "float" };
    let n = pos.len();
    let faces: Vec<Vec<i32>> = (0..n / 3)
        .map(|k| {
            let k = k as i32;
            if k % 2 == 0 {
                vec![3 * k, 3 * k + 1, 3 * k + 2]
            } else {
                vec![3 * k, 3 * k + 2]
            }
        })
        .collect();
    let edges: Vec<[i32; 2]> = (0..n / 2).map(|k| [k as i32, -(k as i32)]).collect();
    let format = match spec.enc {
        Enc::Ascii => "ascii",
        Enc::Le => "binary_little_endian",
        Enc::Be => "binary_big_endian",
    };
    let mut h = String::new();
    let mut line = |s: &str| {
        h.push_str(s);
        h.push_str(eol);
    };
    line("ply");
    line(&format!("format {format} 1.0"));
    line("comment made by the pointio tests");
    line("obj_info sample object");
    let vertex_decl = |line: &mut dyn FnMut(&str)| {
        line(&format!("element vertex {n}"));
        line(&format!("property {t} x"));
        line("property uchar red");
        line(&format!("property {t} y"));
        line(&format!("property {t} z"));
        line("property uint8 green");
        line("property uchar blue");
        line("property float32 intensity");
        if spec.normals {
            line(&format!("property {t} nx"));
            line(&format!("property {t} ny"));
            line(&format!("property {t} nz"));
        }
    };
    let face_decl = |line: &mut dyn FnMut(&str)| {
        line(&format!("element face {}", faces.len()));
        line("property list uchar int vertex_indices");
    };
    if spec.vertex_first {
        vertex_decl(&mut line);
        face_decl(&mut line);
    } else {
        face_decl(&mut line);
        vertex_decl(&mut line);
        line(&format!("element edge {}", edges.len()));
        line("property int vertex1");
        line("property short vertex2");
    }
    line("end_header");
    let mut out = h.into_bytes();

    let be = spec.enc == Enc::Be;
    let f = |v: f32, out: &mut Vec<u8>| match (spec.double, be) {
        (false, false) => out.extend_from_slice(&v.to_le_bytes()),
        (false, true) => out.extend_from_slice(&v.to_be_bytes()),
        (true, false) => out.extend_from_slice(&f64::from(v).to_le_bytes()),
        (true, true) => out.extend_from_slice(&f64::from(v).to_be_bytes()),
    };
    let i32b = |v: i32| if be { v.to_be_bytes() } else { v.to_le_bytes() };
    let mut vertices = Vec::new();
    for (i, p) in pos.iter().enumerate() {
        let rgb = [(i * 7 % 256) as u8, (i * 13 % 256) as u8, 255 - (i % 256) as u8];
        let intensity = i as f32 / 8.0;
        if spec.enc == Enc::Ascii {
            let mut s = format!(
                "{} {} {} {} {} {}\t{:.3}",
                coord(p[0], spec.double),
                rgb[0],
                coord(p[1], spec.double),
                coord(p[2], spec.double),
                rgb[1],
                rgb[2],
                intensity
            );
            if spec.normals {
                for &v in &nrm[i] {
                    s.push_str("  ");
                    s.push_str(&coord(v, spec.double));
                }
            }
            s.push_str(eol);
            vertices.extend_from_slice(s.as_bytes());
        } else {
            f(p[0], &mut vertices);
            vertices.push(rgb[0]);
            f(p[1], &mut vertices);
            f(p[2], &mut vertices);
            vertices.extend_from_slice(&rgb[1..]);
            vertices.extend_from_slice(&if be {
                intensity.to_be_bytes()
            } else {
                intensity.to_le_bytes()
            });
            if spec.normals {
                for &v in &nrm[i] {
                    f(v, &mut vertices);
                }
            }
        }
    }
    let mut face_bytes = Vec::new();
    for fc in &faces {
        if spec.enc == Enc::Ascii {
            let idx: Vec<String> = fc.iter().map(i32::to_string).collect();
            face_bytes.extend_from_slice(format!("{} {}{eol}", fc.len(), idx.join(" ")).as_bytes());
        } else {
            face_bytes.push(fc.len() as u8);
            for &v in fc {
                face_bytes.extend_from_slice(&i32b(v));
            }
        }
    }
    let mut edge_bytes = Vec::new();
    for e in &edges {
        if spec.enc == Enc::Ascii {
            edge_bytes.extend_from_slice(format!("{} {}{eol}", e[0], e[1]).as_bytes());
        } else {
            edge_bytes.extend_from_slice(&i32b(e[0]));
            let s = e[1] as i16;
            edge_bytes.extend_from_slice(&if be { s.to_be_bytes() } else { s.to_le_bytes() });
        }
    }
    if spec.vertex_first {
        out.extend(vertices);
        out.extend(face_bytes);
    } else {
        out.extend(face_bytes);
        out.extend(vertices);
        out.extend(edge_bytes);
    }
    out
}

/// The header-length-prefixed NPY preamble for `dict` (padded to 64 bytes).
pub fn npy_header(version: u8, dict: &str) -> Vec<u8> {
    let pre = if version == 1 { 10 } else { 12 };
    let total = (pre + dict.len() + 1).div_ceil(64) * 64;
    let hlen = total - pre;
    let mut out = b"\x93NUMPY".to_vec();
    out.extend_from_slice(&[version, 0]);
    if version == 1 {
        out.extend_from_slice(&(hlen as u16).to_le_bytes());
    } else {
        out.extend_from_slice(&(hlen as u32).to_le_bytes());
    }
    out.extend_from_slice(dict.as_bytes());
    out.resize(total - 1, b' ');
    out.push(b'\n');
    out
}

/// An NPY file of `pos` with dtype `descr` (`<f4`, `>f8`...).
pub fn npy_bytes(version: u8, descr: &str, pos: &[[f32; 3]]) -> Vec<u8> {
    let dict = format!(
        "{{'descr': '{descr}', 'fortran_order': False, 'shape': ({}, 3), }}",
        pos.len()
    );
    let mut out = npy_header(version, &dict);
    out.extend(npy_data(descr, pos));
    out
}

/// Data of `pos` in dtype `descr`.
pub fn npy_data(descr: &str, pos: &[[f32; 3]]) -> Vec<u8> {
    let mut out = Vec::new();
    for p in pos {
        for &v in p {
            match descr {
                "<f4" => out.extend_from_slice(&v.to_le_bytes()),
                ">f4" => out.extend_from_slice(&v.to_be_bytes()),
                "<f8" => out.extend_from_slice(&f64::from(v).to_le_bytes()),
                ">f8" => out.extend_from_slice(&f64::from(v).to_be_bytes()),
                _ => panic!("test descr {descr}"),
            }
        }
    }
    out
}

/// An xyz32 file of `pos`.
pub fn xyz_bytes(pos: &[[f32; 3]]) -> Vec<u8> {
    npy_data("<f4", pos)
}

/// Reads an xyz32 file.
pub fn read_xyz(p: &Path) -> Vec<[f32; 3]> {
    fs::read(p)
        .expect("read")
        .chunks_exact(12)
        .map(|c| {
            let g = |k: usize| f32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
            [g(0), g(4), g(8)]
        })
        .collect()
}

/// Positions shifted by x + 1.
pub fn shifted(pos: &[[f32; 3]]) -> Vec<[f32; 3]> {
    pos.iter().map(|p| [p[0] + 1.0, p[1], p[2]]).collect()
}

/// Runs a transcode of `bytes` (as `in_name`) to `out_name` that must fail
/// with a format error; checks that no output or temporary file is left,
/// that an existing output is untouched and that the input is unchanged.
pub fn expect_failure(in_name: &str, bytes: &[u8], out_name: &str) -> FormatError {
    let d = tmp();
    let input = write(d.path(), in_name, bytes);
    let output = d.path().join(out_name);
    let first = match run(&input, &output, 4, identity) {
        Err(TranscodeError::Format(e)) => e,
        Err(TranscodeError::Transform(e)) => match e {},
        Err(TranscodeError::Cancelled) => panic!("cancelled"),
        Ok(info) => panic!("{in_name} -> {out_name} succeeded: {info:?}"),
    };
    assert_eq!(listing(d.path()), vec![in_name.to_string()], "{first}");
    fs::write(&output, b"precious").expect("write");
    let second = match run(&input, &output, 4, identity) {
        Err(TranscodeError::Format(e)) => e,
        other => panic!("second run: {other:?}"),
    };
    assert_eq!(fs::read(&output).expect("read"), b"precious");
    let mut names = vec![in_name.to_string(), out_name.to_string()];
    names.sort();
    assert_eq!(listing(d.path()), names);
    assert_eq!(fs::read(&input).expect("read"), bytes);
    assert_eq!(first.to_string(), second.to_string());
    assert!(
        first.to_string().contains(in_name),
        "message lacks the path: {first}"
    );
    first
}
