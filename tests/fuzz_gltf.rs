//! Fuzzing the glTF loader in process: small valid models (skinned GLB with u16 joints, GLB
//! with u8 joints, normalised weights, sparse positions and a rigid mesh, CUBICSPLINE clips, a
//! `.gltf` with a `data:` URI, a `.gltf` with its buffer in a folder, a model without skins)
//! mutated with a fixed seed: JSON mutations (indices, types, counts, strides, offsets,
//! missing and added fields, huge numbers, URIs), GLB container mutations (lengths, chunk
//! types, versions, truncation at every boundary, extra chunks) and byte mutations (bit flips
//! in the JSON and the binary data, truncation, splices).
//!
//! Every case must end in a loaded model (whose mesh, skin and clips are consistent, and which
//! `Overview` describes too) or in a `LoadError` that names the file; never a panic, never an
//! allocation larger than the input justifies, never a case of 1 s or more (a watchdog stops
//! the run if one blocks).
//!
//! `make test` runs 5,000 cases (a few seconds). A longer run: `VKXFORM_FUZZ_GLTF_CASES=100000 cargo test
//! --release --test fuzz_gltf -- --nocapture`. `VKXFORM_FUZZ_DUMP=DIR` writes the bytes of each
//! failing case into DIR.
mod characters;
mod fuzz_harness;
mod largest_alloc;

use characters::gltf::{write, Write};
use characters::rigid::{rigid, Rigid};
use characters::*;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use vkxform::gltf::{LoadError, LoadOptions, Model, Overview};

/// Cases `make test` runs.
const DEFAULT_CASES: u64 = 5_000;
/// Most bytes one case may allocate at once, beyond [`ALLOC_PER_BYTE`] per input byte.
const ALLOC_BASE: usize = 2 << 20;
/// Bytes one case may allocate at once per input byte: an accessor without a buffer view may
/// expand to 1 MiB + 64 bytes per byte of the file and its buffers (a GLB's buffer is inside
/// it, so up to 128 per file byte), and a rigid vertex's weight (16 bytes) is 4/3 of its
/// position.
const ALLOC_PER_BYTE: usize = 192;

#[derive(Clone, Copy, PartialEq)]
enum Container {
    Glb,
    /// `.gltf` with the buffer in a `data:` URI.
    Embedded,
    /// `.gltf` with the buffer in `model.bin` of the fuzz folder.
    External,
}

/// One valid model.
struct Seed {
    name: &'static str,
    json: Value,
    bin: Vec<u8>,
    container: Container,
}

impl Seed {
    /// The file of `json` (the seed's or a mutation of it) in the seed's container.
    fn bytes(&self, json: &Value) -> Vec<u8> {
        let uri = match self.container {
            Container::Glb => return characters::gltf::glb_bytes(json, &self.bin),
            Container::Embedded => {
                let data = base64::Engine::encode(&base64::engine::general_purpose::STANDARD, &self.bin);
                format!("data:application/octet-stream;base64,{data}")
            }
            Container::External => "model.bin".to_string(),
        };
        // The buffer's URI, unless the mutation left none or put one there.
        if json["buffers"][0].is_object() && json["buffers"][0]["uri"].is_null() {
            let mut j = json.clone();
            j["buffers"][0]["uri"] = json!(uri);
            serde_json::to_vec(&j).unwrap()
        } else {
            serde_json::to_vec(json).unwrap()
        }
    }
}

const SMALL: Shape = Shape {
    nodes: 8,
    vertices: 16,
    scale: true,
    interpolations: ALL,
};

fn seeds() -> Vec<Seed> {
    let seed = |name, ch: &Character, w: Write, container| {
        let f = write(ch, w);
        Seed {
            name,
            json: f.json,
            bin: f.bin,
            container,
        }
    };
    let a = character(31, SMALL);
    let b = character(32, SMALL);
    let cubic = character(
        33,
        Shape {
            interpolations: &[vkxform::Interpolation::CubicSpline],
            ..SMALL
        },
    );
    let r = rigid(Rigid {
        meshes: true,
        animation: true,
    });
    vec![
        seed("skinned.glb", &a, Write::default(), Container::Glb),
        seed(
            "mixed.glb",
            &b,
            Write {
                u8_joints: true,
                u8_weights: true,
                sparse_positions: true,
                rigid_on: Some(b.skin_joints[0]),
                ..Write::default()
            },
            Container::Glb,
        ),
        seed("cubic.glb", &cubic, Write::default(), Container::Glb),
        seed("embedded.gltf", &a, Write::default(), Container::Embedded),
        seed("external.gltf", &b, Write::default(), Container::External),
        Seed {
            name: "rigid.glb",
            json: r.json,
            bin: r.bin,
            container: Container::Glb,
        },
    ]
}

/// Every path in `v` (object keys and array positions), depth first, and whether a number
/// is there.
fn paths(v: &Value, at: &mut Vec<String>, out: &mut Vec<(Vec<String>, bool)>) {
    out.push((at.clone(), v.is_number()));
    match v {
        Value::Object(o) => o.iter().for_each(|(k, x)| {
            at.push(k.clone());
            paths(x, at, out);
            at.pop();
        }),
        Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| {
            at.push(i.to_string());
            paths(x, at, out);
            at.pop();
        }),
        _ => {}
    }
}

fn get_mut<'v>(v: &'v mut Value, path: &[String]) -> Option<&'v mut Value> {
    path.iter().try_fold(v, |v, k| match v {
        Value::Object(o) => o.get_mut(k),
        Value::Array(a) => a.get_mut(k.parse::<usize>().ok()?),
        _ => None,
    })
}

const NUMBERS: &[f64] = &[
    0.0,
    1.0,
    -1.0,
    2.0,
    3.0,
    4.0,
    8.0,
    12.0,
    16.0,
    63.0,
    64.0,
    252.0,
    256.0,
    1.5,
    0.1,
    255.0,
    65535.0,
    65536.0,
    2147483647.0,
    2147483648.0,
    4294967295.0,
    4294967296.0,
    9007199254740992.0,
    1e19,
    1e300,
    -1e300,
    1e39,
    5120.0,
    5121.0,
    5122.0,
    5123.0,
    5125.0,
    5126.0,
    34962.0,
    34963.0,
];
const STRINGS: &[&str] = &[
    "",
    "SCALAR",
    "VEC2",
    "VEC3",
    "VEC4",
    "MAT2",
    "MAT3",
    "MAT4",
    "LINEAR",
    "STEP",
    "CUBICSPLINE",
    "translation",
    "rotation",
    "scale",
    "weights",
    "POSITION",
    "JOINTS_0",
    "data:,",
    "data:application/octet-stream;base64,AAAA",
    "model.bin",
    "../model.bin",
    "/dev/zero",
    "fifo.bin",
    "sub",
    "up/model.bin",
    "zero.bin",
    "%2e%2e/model.bin",
    "model.bin#x",
    "https://example.com/a.bin",
    "KHR_mesh_quantization",
];
const FIELDS: &[&str] = &[
    "byteStride",
    "byteOffset",
    "byteLength",
    "count",
    "bufferView",
    "buffer",
    "children",
    "mesh",
    "skin",
    "skeleton",
    "inverseBindMatrices",
    "camera",
    "matrix",
    "sparse",
    "normalized",
    "indices",
    "material",
    "targets",
    "extensionsRequired",
    "extensionsUsed",
    "scene",
    "uri",
];

fn number(r: &mut Pcg64, was: Option<f64>) -> Value {
    let x = match (r.gen_range(0..20), was) {
        (0..=6, Some(w)) => w + [1.0, -1.0, 2.0, 4.0][r.gen_range(0..4)],
        (7..=9, Some(w)) => w * 2.0,
        (10..=15, _) => f64::from(r.gen_range(0..40u32)),
        _ => NUMBERS[r.gen_range(0..NUMBERS.len())],
    };
    if x.fract() == 0.0 && x.abs() < 1.8e19 {
        if x < 0.0 {
            json!(x as i64)
        } else {
            json!(x as u64)
        }
    } else {
        json!(x)
    }
}

fn any_value(r: &mut Pcg64) -> Value {
    match r.gen_range(0..8) {
        0 => Value::Null,
        1 => json!(r.gen_bool(0.5)),
        2 => number(r, None),
        3 => json!(STRINGS[r.gen_range(0..STRINGS.len())]),
        4 => json!([]),
        5 => json!({}),
        6 => json!([0, 1, 2]),
        _ => json!([number(r, None), number(r, None), number(r, None)]),
    }
}

/// One to three structured mutations of the JSON; `all` are the paths of the seed's JSON
/// (a path a mutation removed is skipped).
fn mutate_json(json: &Value, all: &[(Vec<String>, bool)], r: &mut Pcg64) -> (Value, &'static str) {
    let mut j = json.clone();
    let mut what = "json";
    let numbers: Vec<&Vec<String>> = all.iter().filter(|p| p.1).map(|p| &p.0).collect();
    for _ in 0..r.gen_range(1..=3) {
        // Numbers are indices, counts, offsets and strides: most mutations go to them.
        let path = if r.gen_bool(0.7) {
            numbers[r.gen_range(0..numbers.len())]
        } else {
            &all[r.gen_range(0..all.len())].0
        };
        let Some(v) = get_mut(&mut j, path) else { continue };
        let roll = r.gen_range(0..100);
        what = match v {
            Value::Number(n) if roll < 85 => {
                let was = n.as_f64();
                *v = number(r, was);
                "json number"
            }
            Value::String(_) if roll < 80 => {
                *v = json!(STRINGS[r.gen_range(0..STRINGS.len())]);
                "json string"
            }
            Value::Object(o) if roll < 40 && !o.is_empty() => {
                let k = o.keys().nth(r.gen_range(0..o.len())).cloned().unwrap_or_default();
                o.remove(&k);
                "json field removed"
            }
            Value::Object(o) if roll < 90 => {
                let k = FIELDS[r.gen_range(0..FIELDS.len())];
                let value = match k {
                    "matrix" => json!([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]),
                    "children" => json!([number(r, None)]),
                    "extensionsRequired" | "extensionsUsed" => json!([STRINGS[29]]),
                    "sparse" => {
                        json!({"count": 1, "indices": {"bufferView": 0, "componentType": 5121}, "values": {"bufferView": 1}})
                    }
                    "uri" => json!(STRINGS[r.gen_range(17..29)]),
                    "normalized" => json!(true),
                    _ => number(r, None),
                };
                o.insert(k.to_string(), value);
                "json field added"
            }
            Value::Array(a) if roll < 80 && !a.is_empty() => {
                match r.gen_range(0..4) {
                    0 => {
                        a.remove(r.gen_range(0..a.len()));
                    }
                    1 => {
                        let x = a[r.gen_range(0..a.len())].clone();
                        a.push(x);
                    }
                    2 => a.clear(),
                    _ => a.reverse(),
                }
                "json array"
            }
            _ => {
                *v = any_value(r);
                "json type"
            }
        };
    }
    (j, what)
}

/// GLB chunk boundaries: header fields, chunk headers, chunk ends.
fn glb_boundaries(b: &[u8]) -> Vec<usize> {
    let mut out = vec![0, 4, 8, 12];
    let mut at = 12;
    while at + 8 <= b.len() {
        let len = u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize;
        out.extend([at, at + 4, at + 8]);
        at += 8 + len;
        out.push(at.min(b.len()));
    }
    out
}

/// One mutation of a GLB container.
fn mutate_glb(b: &[u8], r: &mut Pcg64) -> (Vec<u8>, &'static str) {
    let mut m = b.to_vec();
    let bounds = glb_boundaries(b);
    let put = |m: &mut Vec<u8>, at: usize, v: u32| {
        if at + 4 <= m.len() {
            m[at..at + 4].copy_from_slice(&v.to_le_bytes());
        }
    };
    let json_len = u32::from_le_bytes(b[12..16].try_into().unwrap());
    let bin_at = 20 + json_len as usize;
    let lengths = [0u32, 1, 3, 4, u32::MAX, u32::MAX - 3, 1 << 31, b.len() as u32];
    match r.gen_range(0..9) {
        0 => {
            let v = lengths[r.gen_range(0..lengths.len())]
                .wrapping_add([0, 1, 4][r.gen_range(0..3)])
                .wrapping_sub(r.gen_range(0..2) * 8);
            put(&mut m, 8, v);
            (m, "glb length")
        }
        1 => {
            let at = if r.gen_bool(0.5) { 12 } else { bin_at };
            let was = b
                .get(at..at + 4)
                .map_or(0, |w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]));
            let v = match r.gen_range(0..3) {
                0 => lengths[r.gen_range(0..lengths.len())],
                1 => was.wrapping_add(4),
                _ => was.wrapping_sub(4),
            };
            put(&mut m, at, v);
            (m, "chunk length")
        }
        2 => {
            let at = if r.gen_bool(0.5) { 16 } else { bin_at + 4 };
            let types: [&[u8; 4]; 4] = [b"JSON", b"BIN\0", b"XTRA", b"json"];
            if at + 4 <= m.len() {
                m[at..at + 4].copy_from_slice(types[r.gen_range(0..4)]);
            }
            (m, "chunk type")
        }
        3 => {
            put(&mut m, 4, [0, 1, 3, u32::MAX][r.gen_range(0..4)]);
            (m, "glb version")
        }
        4 | 5 => {
            let cut = if r.gen_bool(0.7) {
                (bounds[r.gen_range(0..bounds.len())] + r.gen_range(0..3)).saturating_sub(1)
            } else {
                r.gen_range(0..=b.len())
            };
            m.truncate(cut.min(b.len()));
            (m, "glb truncation")
        }
        6 => {
            // An extra chunk (unknown, or a second JSON or BIN), the total length fixed.
            let ty: [&[u8; 4]; 3] = [b"XTRA", b"JSON", b"BIN\0"];
            let n = 4 * r.gen_range(0..4);
            m.extend_from_slice(&(n as u32).to_le_bytes());
            m.extend_from_slice(ty[r.gen_range(0..3)]);
            m.extend(std::iter::repeat_n(0x20u8, n));
            let len = m.len() as u32;
            put(&mut m, 8, len);
            (m, "extra chunk")
        }
        7 => {
            // No BIN chunk.
            m.truncate(bin_at.min(m.len()));
            let len = m.len() as u32;
            put(&mut m, 8, len);
            (m, "no bin chunk")
        }
        _ => {
            for _ in 0..r.gen_range(1..=4) {
                let i = r.gen_range(0..28.min(m.len()));
                m[i] ^= 1 << r.gen_range(0..8);
            }
            (m, "glb header bits")
        }
    }
}

/// Bit flips (mostly in a GLB's binary chunk), a truncation or a splice.
fn mutate_bytes(b: &[u8], glb: bool, r: &mut Pcg64) -> (Vec<u8>, &'static str) {
    let mut m = b.to_vec();
    let data = if glb {
        20 + u32::from_le_bytes([b[12], b[13], b[14], b[15]]) as usize + 8
    } else {
        0
    };
    match r.gen_range(0..6) {
        0..=3 => {
            let binary = glb && data < m.len() && r.gen_bool(0.8);
            for _ in 0..r.gen_range(1..=6) {
                let i = if binary {
                    r.gen_range(data..m.len())
                } else {
                    r.gen_range(0..m.len())
                };
                m[i] ^= 1 << r.gen_range(0..8);
            }
            (m, if binary { "bit flips in BIN" } else { "bit flips" })
        }
        4 => {
            m.truncate(r.gen_range(0..b.len()));
            (m, "truncation")
        }
        _ => {
            let s = r.gen_range(0..b.len());
            let e = r.gen_range(s..=b.len().min(s + 64));
            let at = r.gen_range(0..=b.len());
            let piece = b[s..e].to_vec();
            m.splice(at..at, piece);
            (m, "splice")
        }
    }
}

/// The fuzz folder of the external seed (`m/`): its buffer, and things a URI must not reach.
fn external_folder(seeds: &[Seed]) -> tempfile::TempDir {
    let bin = &seeds
        .iter()
        .find(|s| s.container == Container::External)
        .expect("an external seed")
        .bin;
    let d = tempfile::tempdir().unwrap();
    let m = d.path().join("m");
    std::fs::create_dir_all(m.join("sub")).unwrap();
    std::fs::write(m.join("model.bin"), bin).unwrap();
    std::fs::write(d.path().join("model.bin"), bin).unwrap();
    std::os::unix::fs::symlink("/dev/zero", m.join("zero.bin")).unwrap();
    std::os::unix::fs::symlink(d.path(), m.join("up")).unwrap();
    let fifo = std::process::Command::new("mkfifo")
        .arg(m.join("fifo.bin"))
        .status()
        .unwrap();
    assert!(fifo.success());
    d
}

/// Runs one case: `Ok` for a model that loads, the error's kind for one that does not;
/// panics (caught by the caller) on a broken contract.
fn case(bytes: &[u8], base: Option<&Path>, opts: LoadOptions) -> Result<(), &'static str> {
    let overview = Overview::from_slice(bytes, base);
    match Model::from_slice(bytes, base, opts) {
        Ok(model) => {
            let s = model.summary();
            let mesh = model.mesh();
            assert_eq!(mesh.len(), s.skinned_vertices + s.rigid_vertices, "vertex counts");
            assert_eq!(model.skin().len(), s.joints, "joint counts");
            assert!(mesh.positions().iter().all(|p| p.is_finite()), "positions finite");
            for c in model.clips() {
                assert!(c.start().is_finite() && c.end() >= c.start(), "clip range");
            }
            let o = overview.expect("a model that loads is described");
            assert_eq!(o.nodes, s.nodes, "node counts");
            assert_eq!(o.mesh_instances(), s.meshes, "mesh instances");
            Ok(())
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.starts_with("<memory>: "), "error without the file: {msg}");
            Err(match e {
                LoadError::Io { .. } => "Io",
                LoadError::Malformed { .. } => "Malformed",
                LoadError::BadIndex { .. } => "BadIndex",
                LoadError::Invalid { .. } => "Invalid",
                LoadError::Unsupported { .. } => "Unsupported",
                _ => "other",
            })
        }
    }
}

fn fuzz(cases: u64) {
    let seeds = seeds();
    let all_paths: Vec<Vec<(Vec<String>, bool)>> = seeds
        .iter()
        .map(|s| {
            let mut out = Vec::new();
            paths(&s.json, &mut Vec::new(), &mut out);
            out
        })
        .collect();
    let dir = external_folder(&seeds);
    let base: PathBuf = dir.path().join("m");
    for s in &seeds {
        let b = s.bytes(&s.json);
        if let Err(kind) = case(&b, Some(&base), LoadOptions::default()) {
            panic!("seed {} must load, not end in {kind}", s.name);
        }
    }
    let originals: Vec<Vec<u8>> = seeds.iter().map(|s| s.bytes(&s.json)).collect();
    let mut r = Pcg64::seed_from_u64(0x9175_f022);
    let mut run = fuzz_harness::Run::start();
    for i in 0..cases {
        let k = (i % seeds.len() as u64) as usize;
        let seed = &seeds[k];
        let pick = r.gen_range(0..100);
        let (bytes, how) = if seed.container == Container::External && pick < 15 {
            let mut j = seed.json.clone();
            j["buffers"][0]["uri"] = json!(STRINGS[r.gen_range(17..29)]);
            (seed.bytes(&j), "uri")
        } else if pick < 60 || (pick < 85 && seed.container != Container::Glb) {
            let (j, how) = mutate_json(&seed.json, &all_paths[k], &mut r);
            (seed.bytes(&j), how)
        } else if pick < 85 {
            mutate_glb(&originals[k], &mut r)
        } else {
            mutate_bytes(&originals[k], seed.container == Container::Glb, &mut r)
        };
        let opts = LoadOptions {
            ignore_unsupported: r.gen_bool(0.3),
        };
        let base = [None, Some(base.as_path())].choose(&mut r).copied().flatten();
        run.case(
            format!("case {i} ({}, {how}, {} bytes)", seed.name, bytes.len()),
            how,
            &format!("case-{i}-{}", seed.name),
            &bytes,
            ALLOC_BASE + ALLOC_PER_BYTE * bytes.len(),
            || case(&bytes, base, opts),
        );
    }
    run.finish("fuzz_gltf", "loaded");
}

#[test]
fn fuzz_gltf_loader() {
    let cases = std::env::var("VKXFORM_FUZZ_GLTF_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_CASES);
    fuzz(cases);
}

/// Loads one dumped case again, with the panic's backtrace: `VKXFORM_FUZZ_REPLAY=FILE cargo
/// test --release --test fuzz_gltf -- --ignored replay --nocapture` (a folder for external
/// buffers is made as the fuzz makes it).
#[test]
#[ignore = "replays the case named by VKXFORM_FUZZ_REPLAY"]
fn replay() {
    let file = std::env::var_os("VKXFORM_FUZZ_REPLAY").expect("VKXFORM_FUZZ_REPLAY=FILE");
    let bytes = std::fs::read(&file).unwrap();
    let seeds = seeds();
    let dir = external_folder(&seeds);
    let base = dir.path().join("m");
    for b in [None, Some(base.as_path())] {
        for ignore_unsupported in [false, true] {
            let outcome = case(&bytes, b, LoadOptions { ignore_unsupported });
            eprintln!(
                "base {b:?}, ignore_unsupported {ignore_unsupported}: {}",
                outcome.err().unwrap_or("loaded")
            );
        }
    }
}
