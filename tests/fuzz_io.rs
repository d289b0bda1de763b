//! Fuzzing every reader of `vkxform::io` in process: valid PLY (ASCII, little- and
//! big-endian, with normals, faces and a camera), NPY (C and Fortran order, f4 and f8, both
//! byte orders), xyz32, LAS (1.2 and 1.4 with VLRs, an EVLR and extra bytes) and LAZ files,
//! mutated with a fixed seed (bit flips, truncation at every
//! structural boundary, header lies, missing `end_header`, unknown types, NUL bytes, very
//! long lines, spliced bytes).
//!
//! Every case must end in `Ok` with output that matches the input (byte for byte for binary
//! files; the same values and a fixed point of a second pass for ASCII, whose numbers are
//! re-formatted; for LAS the same bytes but the recomputed bounding box, for LAZ the same
//! records as the input decompressed) or in a `FormatError` naming the file and a byte offset or line; never a
//! panic, never an allocation larger than the input justifies, never a case of 1 s or more.
//!
//! `VKXFORM_FUZZ_DUMP=DIR` writes the bytes of each failing case into DIR.
//!
//! `make test` runs 20,000 cases. A longer run: `VKXFORM_FUZZ_CASES=1000000 cargo test
//! --release --test fuzz_io -- --nocapture`, or `cargo test --release --test fuzz_io --
//! --ignored --nocapture` for 500,000.

mod files;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::BTreeMap;
use std::convert::Infallible;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::time::{Duration, Instant};
use vkxform::io::{self, Arithmetic, Coords, Format, FormatError, ReadOptions, Reader, Writer};

/// Counts the largest single allocation of the current thread.
struct Counting;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded to `System` unchanged; the thread-local counter is a
// const-initialised `Cell` without destructor, so touching it never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST.with(|l| l.set(l.get().max(layout.size())));
        // SAFETY: the caller's contract for `alloc` is passed on as it is.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System` with `layout` (see `alloc`).
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST.with(|l| l.set(l.get().max(new_size)));
        // SAFETY: as for `alloc` and `dealloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Cases `make test` runs.
const DEFAULT_CASES: u64 = 20_000;
/// Most bytes one case may allocate at once, beyond [`ALLOC_PER_BYTE`] per input byte:
/// buffers of fixed size (the 64 KiB input buffer among them).
const ALLOC_BASE: usize = 1 << 20;
/// Bytes one case may allocate at once per input byte: ASCII output may re-format a short
/// token (`1e-300`) into a long one, and vectors grow by doubling.
const ALLOC_PER_BYTE: usize = 64;

/// One valid file and where its structure has boundaries (line ends, record ends).
struct Seed {
    name: &'static str,
    format: Format,
    bytes: Vec<u8>,
    boundaries: Vec<usize>,
    ascii: bool,
}

fn f32s(v: &[f32], be: bool) -> Vec<u8> {
    v.iter()
        .flat_map(|x| if be { x.to_be_bytes() } else { x.to_le_bytes() })
        .collect()
}

fn f64s(v: &[f64], be: bool) -> Vec<u8> {
    v.iter()
        .flat_map(|x| if be { x.to_be_bytes() } else { x.to_le_bytes() })
        .collect()
}

fn values(n: usize, k: usize) -> Vec<f32> {
    (0..n * k)
        .map(|i| (i as f32 * 0.37 - 5.0) * if i % 7 == 0 { 1e-3 } else { 1.0 })
        .collect()
}

/// A PLY with a camera, vertices `x y z red nx ny nz`, and faces, in `enc`.
fn ply_seed(name: &'static str, enc: &str, n: usize) -> Seed {
    let mut h = format!("ply\nformat {enc} 1.0\ncomment fuzz seed\nelement camera 1\n");
    for p in [
        "view_px", "view_py", "view_pz", "x_axisx", "x_axisy", "x_axisz", "y_axisx", "y_axisy", "y_axisz",
        "z_axisx", "z_axisy", "z_axisz", "focal",
    ] {
        h.push_str(&format!("property float {p}\n"));
    }
    h.push_str(&format!(
        "element vertex {n}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n\
         property float nx\nproperty float ny\nproperty float nz\nelement face 2\n\
         property list uchar int vertex_indices\nend_header\n"
    ));
    let mut b = h.into_bytes();
    let mut boundaries: Vec<usize> = b
        .iter()
        .enumerate()
        .filter(|(_, &c)| c == b'\n')
        .map(|(i, _)| i + 1)
        .collect();
    let cam = values(1, 13);
    let v = values(n, 6);
    let be = enc == "binary_big_endian";
    let ascii = enc == "ascii";
    let mut record = |b: &mut Vec<u8>, text: String, bin: Vec<u8>| {
        b.extend(if ascii { text.into_bytes() } else { bin });
        boundaries.push(b.len());
    };
    let t: Vec<String> = cam.iter().map(f32::to_string).collect();
    record(&mut b, format!("{}\n", t.join(" ")), f32s(&cam, be));
    for i in 0..n {
        let p = &v[6 * i..6 * i + 6];
        let text = format!(
            "{} {} {} {} {} {} {}\n",
            p[0],
            p[1],
            p[2],
            i % 256,
            p[3],
            p[4],
            p[5]
        );
        let mut bin = f32s(&p[..3], be);
        bin.push((i % 256) as u8);
        bin.extend(f32s(&p[3..], be));
        record(&mut b, text, bin);
    }
    for f in [[0i32, 1, 2], [2, 1, 0]] {
        let mut bin = vec![3u8];
        f.iter()
            .for_each(|x| bin.extend(if be { x.to_be_bytes() } else { x.to_le_bytes() }));
        record(&mut b, format!("3 {} {} {}\n", f[0], f[1], f[2]), bin);
    }
    Seed {
        name,
        format: Format::Ply,
        bytes: b,
        boundaries,
        ascii,
    }
}

/// An NPY of `n` points with `descr`, in C or Fortran order.
fn npy_seed(name: &'static str, descr: &str, fortran: bool, n: usize) -> Seed {
    let order = if fortran { "True" } else { "False" };
    let mut b = files::npy_header(&format!(
        "{{'descr': '{descr}', 'fortran_order': {order}, 'shape': ({n}, 3), }}"
    ));
    let total = b.len();
    let mut boundaries = vec![6, 8, 10, total];
    let v = values(n, 3);
    let be = descr.starts_with('>');
    let data = if descr.ends_with("f8") {
        f64s(
            &v.iter().map(|&x| f64::from(x) * 1.000_000_1).collect::<Vec<_>>(),
            be,
        )
    } else {
        f32s(&v, be)
    };
    let size = data.len() / (3 * n);
    for i in 0..3 * n {
        boundaries.push(total + (i + 1) * size);
    }
    b.extend(data);
    Seed {
        name,
        format: Format::Npy,
        bytes: b,
        boundaries,
        ascii: false,
    }
}

/// A LAS file built by `files::las`, with its header, VLR, record and EVLR boundaries; as LAZ
/// (compressed by `vkxform::io`) where `laz`.
fn las_seed(name: &'static str, spec: files::las::Spec, laz: bool) -> Seed {
    let las = files::las::build(&spec);
    let data = u32::from_le_bytes(las[96..100].try_into().unwrap()) as usize;
    let hs = usize::from(u16::from_le_bytes([las[94], las[95]]));
    let rl = usize::from(u16::from_le_bytes([las[105], las[106]]));
    // The header fields the output depends on (counts, scale, bounds; in 1.4 the EVLR start
    // and count and the 64-bit point count), the VLRs, the points.
    let mut boundaries = vec![4, 24, 94, 96, 100, 104, 107, 131, 179, 227, hs, hs + 54, data];
    if spec.minor >= 4 {
        boundaries.extend([235, 243, 247, 255]);
    }
    if laz {
        let bytes = identity("s.las", Format::Las, las, 1 << 20).expect("LAZ seed");
        let reader =
            Reader::from_bytes(Path::new("s.las"), Format::Las, bytes, ReadOptions::default()).unwrap();
        let mut w = Writer::memory(Format::Laz);
        io::transcode(reader, &mut w, |_| Ok::<(), Infallible>(()), |_, _| {}).expect("LAZ seed");
        let bytes = w.into_bytes();
        let data = u32::from_le_bytes(bytes[96..100].try_into().unwrap()) as usize;
        boundaries.extend([data, data + 8, bytes.len() - 8, bytes.len() - 4]);
        boundaries.retain(|&b| b <= bytes.len());
        return Seed {
            name,
            format: Format::Laz,
            bytes,
            boundaries,
            ascii: false,
        };
    }
    boundaries.extend((0..=spec.points).map(|i| data + i * rl));
    boundaries.push(las.len());
    Seed {
        name,
        format: Format::Las,
        bytes: las,
        boundaries,
        ascii: false,
    }
}

fn las_specs() -> [files::las::Spec; 2] {
    let old = files::las::Spec {
        minor: 2,
        format: 1,
        points: 9,
        crs: true,
        ..Default::default()
    };
    let new = files::las::Spec {
        minor: 4,
        format: 7,
        extra_bytes: 2,
        points: 9,
        crs: true,
        evlr: true,
        gap: 2,
        ..Default::default()
    };
    [old, new]
}

fn seeds() -> Vec<Seed> {
    let v = values(9, 3);
    let [old, new] = las_specs();
    vec![
        las_seed("s12.las", old.clone(), false),
        las_seed("s14.las", new.clone(), false),
        las_seed("s12.laz", old, true),
        las_seed("s14.laz", new, true),
        ply_seed("a.ply", "ascii", 9),
        ply_seed("l.ply", "binary_little_endian", 9),
        ply_seed("b.ply", "binary_big_endian", 9),
        npy_seed("c4.npy", "<f4", false, 9),
        npy_seed("c8.npy", ">f8", false, 9),
        npy_seed("f4.npy", "<f4", true, 9),
        npy_seed("f8.npy", ">f8", true, 9),
        Seed {
            name: "x.xyz32",
            format: Format::Xyz32,
            bytes: f32s(&v, false),
            boundaries: (1..=9).map(|i| 12 * i).collect(),
            ascii: false,
        },
    ]
}

/// Replaces the first `from` in `b` by `to`.
fn replace(b: &[u8], from: &str, to: &str) -> Vec<u8> {
    let Some(i) = b.windows(from.len()).position(|w| w == from.as_bytes()) else {
        return b.to_vec();
    };
    [&b[..i], to.as_bytes(), &b[i + from.len()..]].concat()
}

/// One mutation of `seed`, and its name for the report.
fn mutate(seed: &Seed, r: &mut Pcg64) -> (Vec<u8>, &'static str) {
    let b = &seed.bytes;
    let at = r.gen_range(0..=b.len());
    match r.gen_range(0..100) {
        0..=29 => {
            let mut m = b.clone();
            for _ in 0..r.gen_range(1..=8) {
                let i = r.gen_range(0..m.len());
                m[i] ^= 1 << r.gen_range(0..8);
            }
            (m, "bit flips")
        }
        30..=44 => {
            let cut = if r.gen_bool(0.7) {
                seed.boundaries[r.gen_range(0..seed.boundaries.len())] + r.gen_range(0..3) - 1
            } else {
                at
            };
            (b[..cut.min(b.len())].to_vec(), "truncation")
        }
        45..=59 => {
            let lies: [(&str, &str); 10] = [
                ("element vertex 9", "element vertex 999999999999"),
                ("element vertex 9", "element vertex -1"),
                ("element vertex 9", "element vertex 18446744073709551616"),
                ("element face 2", "element face 999999999999"),
                ("element camera 1", "element camera 4000000000"),
                ("(9, 3)", "(999999999999, 3)"),
                ("(9, 3)", "(-9, 3)"),
                ("(9, 3)", "(9, 3, 1)"),
                ("'fortran_order': False", "'fortran_order': True"),
                ("uchar int vertex", "uint int vertex"),
            ];
            let (from, to) = lies[r.gen_range(0..lies.len())];
            let mut m = replace(b, from, to);
            if from.starts_with("uchar") && !seed.ascii {
                // A huge list count in the body, as the lie declares.
                if let Some(&end) = seed.boundaries.last() {
                    let rec = end.min(m.len()).saturating_sub(17);
                    m.splice(rec..rec.min(m.len()), [0xff, 0xff, 0xff]);
                }
            }
            (m, "header lie")
        }
        60..=64 => (replace(b, "end_header\n", ""), "missing end_header"),
        65..=72 => {
            let types: [(&str, &str); 5] = [
                ("float x", "float128 x"),
                ("uchar red", "int64 red"),
                ("list uchar int", "list float int"),
                ("'<f4'", "'<f16'"),
                ("format ascii", "format utf8"),
            ];
            let (from, to) = types[r.gen_range(0..types.len())];
            (replace(b, from, to), "unknown type")
        }
        73..=82 => {
            let mut m = b.clone();
            let n = r.gen_range(1..=4);
            m.splice(at..at, std::iter::repeat_n(0u8, n));
            (m, "NUL bytes")
        }
        83..=88 => {
            let len = if r.gen_bool(0.2) {
                r.gen_range(1 << 22..5 << 20)
            } else {
                r.gen_range(1 << 10..1 << 17)
            };
            let fill = [b'7', b' ', b'e', b'\t'][r.gen_range(0..4)];
            let mut m = b.clone();
            m.splice(at..at, std::iter::repeat_n(fill, len));
            (m, "long line")
        }
        _ => {
            let mut m = b.clone();
            let s = r.gen_range(0..b.len());
            let e = r.gen_range(s..=b.len().min(s + 64));
            let piece = b[s..e].to_vec();
            m.splice(at..at, piece);
            (m, "spliced bytes")
        }
    }
}

/// What one case came to.
enum Outcome {
    Ok,
    Err(String),
}

/// Every coordinate read from `bytes`, as f64 bits (NaN as one value).
fn coordinates(name: &str, format: Format, bytes: Vec<u8>) -> Result<Vec<u64>, FormatError> {
    let mut r = Reader::from_bytes(Path::new(name), format, bytes, ReadOptions::default())?;
    let mut out = Vec::new();
    let mut push = |c: &Coords<'_>| match c {
        Coords::F32(v) => out.extend(v.iter().flatten().map(|&x| bits(f64::from(x)))),
        Coords::F64(v) => out.extend(v.iter().flatten().map(|&x| bits(x))),
    };
    while let Some(c) = r.next_chunk()? {
        push(&c.positions);
        c.normals.iter().for_each(&mut push);
        c.axes.iter().for_each(&mut push);
    }
    Ok(out)
}

fn bits(x: f64) -> u64 {
    if x.is_nan() {
        f64::NAN.to_bits()
    } else {
        x.to_bits()
    }
}

/// Transcodes `bytes` with the identity into memory.
fn identity(name: &str, format: Format, bytes: Vec<u8>, chunk: usize) -> Result<Vec<u8>, FormatError> {
    transcoded(name, format, bytes, chunk, false)
}

/// Transcodes `bytes` with the identity into memory, faces re-wound where `rewind`.
fn transcoded(
    name: &str,
    format: Format,
    bytes: Vec<u8>,
    chunk: usize,
    rewind: bool,
) -> Result<Vec<u8>, FormatError> {
    let options = ReadOptions {
        chunk_points: chunk,
        arithmetic: Arithmetic::AsStored,
        cancel: None,
    };
    let mut reader = Reader::from_bytes(Path::new(name), format, bytes, options)?;
    reader.reverse_faces(rewind);
    let mut w = Writer::memory(format);
    match io::transcode(reader, &mut w, |_| Ok::<(), Infallible>(()), |_, _| {}) {
        Ok(_) => Ok(w.into_bytes()),
        Err(io::TranscodeError::Format(e)) => Err(e),
        Err(e) => panic!("{e}"),
    }
}

/// Runs one case; panics (caught by the caller) on a broken contract.
fn case(seed: &Seed, bytes: &[u8], chunk: usize) -> Outcome {
    match identity(seed.name, seed.format, bytes.to_vec(), chunk) {
        Ok(out) if seed.format.is_las() => {
            // LAS: the same bytes but the bounding box, which is recomputed.
            let mask = |b: &[u8]| {
                let mut v = b.to_vec();
                v[179..227].fill(0);
                v
            };
            if seed.format == Format::Las {
                assert!(mask(&out) == mask(bytes), "LAS output differs from the input");
            }
            // LAZ: the records of the input, which a second pass keeps as they are.
            let again = identity(seed.name, seed.format, out.clone(), chunk).expect("output reads back");
            assert!(again == out, "LAS/LAZ output is not a fixed point");
            let a = coordinates(seed.name, seed.format, bytes.to_vec()).expect("input reads");
            let b = coordinates(seed.name, seed.format, out).expect("output reads");
            assert!(a == b, "LAS/LAZ output has other coordinates than the input");
            Outcome::Ok
        }
        Ok(out) => {
            if seed.ascii {
                let again = identity(seed.name, seed.format, out.clone(), chunk).expect("output reads back");
                assert!(again == out, "ASCII output is not a fixed point");
                let a = coordinates(seed.name, seed.format, bytes.to_vec()).expect("input reads");
                let b = coordinates(seed.name, seed.format, out.clone()).expect("output reads");
                assert!(a == b, "ASCII output has other values than the input");
            } else {
                assert!(out == bytes, "binary output differs from the input");
            }
            // Faces re-wound twice are the faces as they were.
            let once = transcoded(seed.name, seed.format, bytes.to_vec(), chunk, true).expect("re-winds");
            let twice = transcoded(seed.name, seed.format, once, chunk, true).expect("re-winds back");
            assert!(twice == out, "faces re-wound twice differ from the input");
            Outcome::Ok
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(seed.name), "error without the file name: {msg}");
            assert!(e.location().is_some(), "error without offset or line: {msg}");
            let kind = format!("{e:?}");
            Outcome::Err(kind.split([' ', '{']).next().unwrap_or("?").to_string())
        }
    }
}

fn fuzz(cases: u64) {
    let seeds = seeds();
    for s in &seeds {
        assert!(
            matches!(case(s, &s.bytes, 4), Outcome::Ok),
            "seed {} must read",
            s.name
        );
    }
    let mut r = Pcg64::seed_from_u64(0x5eed_f1e5);
    let (mut ok, mut errors) = (0u64, BTreeMap::<String, u64>::new());
    let mut mutations = BTreeMap::<&str, u64>::new();
    let mut worst = (Duration::ZERO, String::new());
    let mut failures = Vec::new();
    let start = Instant::now();
    // Panics are caught and reported below, each with its case.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    for i in 0..cases {
        let seed = &seeds[(i % seeds.len() as u64) as usize];
        let (bytes, how) = mutate(seed, &mut r);
        *mutations.entry(how).or_default() += 1;
        let chunk = [1, 3, 64, 1 << 20][r.gen_range(0..4)];
        LARGEST.with(|l| l.set(0));
        let t = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| case(seed, &bytes, chunk)));
        let took = t.elapsed();
        let largest = LARGEST.with(Cell::get);
        let what = format!(
            "case {i} ({}, {how}, {} bytes, chunk {chunk})",
            seed.name,
            bytes.len()
        );
        if took > worst.0 {
            worst = (took, what.clone());
        }
        let allowed = ALLOC_BASE + ALLOC_PER_BYTE * bytes.len();
        let failed = !matches!(result, Ok(Outcome::Ok | Outcome::Err(_)))
            || largest > allowed
            || took >= Duration::from_secs(1);
        if let (true, Some(dir)) = (failed, std::env::var_os("VKXFORM_FUZZ_DUMP")) {
            // The failing case's bytes, to run again by hand.
            let _ = std::fs::write(Path::new(&dir).join(format!("case-{i}-{}", seed.name)), &bytes);
        }
        match result {
            Ok(_) if largest > allowed => failures.push(format!("{what}: allocated {largest} bytes at once")),
            Ok(_) if took >= Duration::from_secs(1) => failures.push(format!("{what}: took {took:?}")),
            Ok(Outcome::Ok) => ok += 1,
            Ok(Outcome::Err(kind)) => *errors.entry(kind).or_default() += 1,
            Err(p) => {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                failures.push(format!("{what}: panicked: {msg}"));
            }
        }
    }
    std::panic::set_hook(hook);
    eprintln!(
        "fuzz: {cases} cases in {:.1} s: {ok} Ok, {} errors {errors:?}; mutations {mutations:?}; \
         worst {:.1} ms ({})",
        start.elapsed().as_secs_f64(),
        errors.values().sum::<u64>(),
        worst.0.as_secs_f64() * 1e3,
        worst.1
    );
    assert!(
        failures.is_empty(),
        "{} failures, the first 20:\n{}",
        failures.len(),
        failures[..failures.len().min(20)].join("\n")
    );
}

#[test]
fn fuzz_readers() {
    let cases = std::env::var("VKXFORM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_CASES);
    fuzz(cases);
}

#[test]
#[ignore = "long run: cargo test --release --test fuzz_io -- --ignored"]
fn fuzz_readers_long() {
    fuzz(500_000);
}
