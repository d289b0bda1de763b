//! LAS and LAZ through `vkxform::io` on files built by hand (`files::las`): every version and
//! point format, identity rewrites that are the same bytes, LAS -> LAZ -> LAS, transforms
//! that change only X, Y, Z, offsets planned from the transformed bounding box, no wrap-around,
//! CRS and COPC handling, and the errors for broken files. The transforms run on the host in
//! f64 here: what is tested is the file side.

mod files;

use files::las::{self, Spec};
use glam::{DMat4, DVec3};
use std::convert::Infallible;
use std::path::Path;
use vkxform::io::{
    self, Coords, FileInfo, Format, FormatError, Location, ReadOptions, Reader, TranscodeError, Writer,
};

/// `bytes` (named `name`) through `f` into `to`, in memory, with `plan` given to the reader.
fn run(
    name: &str,
    bytes: Vec<u8>,
    to: Format,
    chunk: usize,
    m: Option<DMat4>,
) -> Result<(Vec<u8>, FileInfo), FormatError> {
    let from = Format::from_path(Path::new(name)).unwrap();
    let options = ReadOptions {
        chunk_points: chunk,
        ..ReadOptions::default()
    };
    let mut reader = Reader::from_bytes(Path::new(name), from, bytes, options)?;
    if let Some(m) = m {
        reader.plan_affine(&m)?;
    }
    let mut w = Writer::memory(to);
    let res = io::transcode(
        reader,
        &mut w,
        |c| {
            if let (Some(m), Coords::F64(p)) = (m, c.positions) {
                for q in p.iter_mut() {
                    *q = m.transform_point3(DVec3::from_array(*q)).to_array();
                }
            }
            Ok::<(), Infallible>(())
        },
        |_, _| {},
    );
    match res {
        Ok(info) => Ok((w.into_bytes(), info)),
        Err(TranscodeError::Format(e)) => Err(e),
        Err(e) => panic!("{e}"),
    }
}

fn specs() -> Vec<Spec> {
    let mut v = Vec::new();
    for minor in 0..=4u8 {
        let formats: &[u8] = match minor {
            0..=2 => &[0, 1, 2, 3],
            3 => &[0, 1, 2, 3, 4, 5],
            _ => &[0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10],
        };
        for &format in formats {
            for extra_bytes in [0u16, 3] {
                v.push(Spec {
                    minor,
                    format,
                    extra_bytes,
                    points: 1000,
                    crs: format % 2 == 0,
                    evlr: minor == 4,
                    gap: usize::from(format % 3),
                    seed: u64::from(minor) * 100 + u64::from(format),
                    ..Spec::default()
                });
            }
        }
    }
    v
}

#[test]
fn identity_is_the_same_bytes_for_every_version_and_point_format() {
    for spec in specs() {
        let b = las::build(&spec);
        for chunk in [1, 7, 1 << 20] {
            let (out, info) = run("a.las", b.clone(), Format::Las, chunk, None).unwrap();
            assert!(out == b, "{spec:?}, chunk {chunk}: the rewrite differs");
            let l = info.las.unwrap();
            assert_eq!(
                (l.version, l.point_format, l.extra_bytes),
                ((1, spec.minor), spec.format, spec.extra_bytes)
            );
        }
    }
}

#[test]
fn las_to_laz_and_back_is_the_same_bytes() {
    for spec in specs() {
        let b = las::build(&spec);
        for chunk in [3, 1 << 20] {
            let (laz, info) = run("a.las", b.clone(), Format::Laz, chunk, None).unwrap();
            assert_eq!(info.format, Format::Laz);
            assert!(info.las.as_ref().unwrap().compressed);
            assert!(laz.len() < b.len(), "{spec:?}: LAZ is not smaller");
            let (back, _) = run("a.laz", laz.clone(), Format::Las, chunk, None).unwrap();
            assert!(back == b, "{spec:?}, chunk {chunk}: LAS -> LAZ -> LAS differs");
            // LAZ -> LAZ is the same bytes too (the same compressor, the same chunks).
            let (again, _) = run("a.laz", laz.clone(), Format::Laz, chunk, None).unwrap();
            assert!(again == laz, "{spec:?}: LAZ -> LAZ differs");
            // The `las` crate, an independent reader, reads the same records.
            let mut r = ::las::Reader::new(std::io::Cursor::new(laz)).unwrap();
            let pd = r.read_all().unwrap();
            let data = u32::from_le_bytes(b[96..100].try_into().unwrap()) as usize;
            assert!(
                pd.raw_bytes() == &b[data..data + pd.raw_bytes().len()],
                "{spec:?}: las crate reads other records"
            );
            assert_eq!(pd.len(), spec.points);
        }
    }
}

#[test]
fn a_transform_changes_x_y_z_only_rounded_to_the_scale() {
    let m = DMat4::from_rotation_z(0.3) * DMat4::from_translation(DVec3::new(12.345, -6.789, 0.1234));
    // Rotating UTM-sized coordinates about the origin: the offset is planned from the box.
    for spec in specs().into_iter().step_by(3) {
        let b = las::build(&spec);
        for to in [Format::Las, Format::Laz] {
            let (out, info) = run("a.las", b.clone(), to, 100, Some(m)).unwrap();
            let out = if to == Format::Laz {
                run("b.laz", out, Format::Las, 1 << 20, None).unwrap().0
            } else {
                out
            };
            let (xyz_in, rest_in) = las::records(&b);
            let (xyz_out, rest_out) = las::records(&out);
            assert!(
                rest_in == rest_out,
                "{spec:?}: a field other than x, y, z changed"
            );
            let (s, o_in) = las::scale_offset(&b);
            let (s2, o) = las::scale_offset(&out);
            assert_eq!(s, s2);
            assert_eq!(info.las.as_ref().unwrap().offset, o);
            let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
            for (a, q) in xyz_in.iter().zip(&xyz_out) {
                let p = DVec3::from_array([0, 1, 2].map(|k| f64::from(a[k]) * s[k] + o_in[k]));
                let want = m.transform_point3(p).to_array();
                for k in 0..3 {
                    let got = f64::from(q[k]) * s[k] + o[k];
                    assert!(
                        (got - want[k]).abs() <= s[k] / 2.0 * (1.0 + 1e-6),
                        "{spec:?}: {got} vs {}",
                        want[k]
                    );
                    lo[k] = lo[k].min(got);
                    hi[k] = hi[k].max(got);
                }
            }
            let f = |at: usize| f64::from_le_bytes(out[at..at + 8].try_into().unwrap());
            for k in 0..3 {
                assert_eq!(f(las::AT_BOUNDS + 16 * k), hi[k], "max {k}");
                assert_eq!(f(las::AT_BOUNDS + 16 * k + 8), lo[k], "min {k}");
            }
            // Everything before the bounds and after the header is as it was, but the offset.
            let hs = usize::from(u16::from_le_bytes([b[94], b[95]]));
            assert_eq!(out[..las::AT_OFFSET], b[..las::AT_OFFSET]);
            if spec.minor < 4 || !spec.evlr {
                assert_eq!(out[las::AT_BOUNDS + 48..hs], b[las::AT_BOUNDS + 48..hs]);
            }
        }
    }
}

#[test]
fn a_far_translation_gets_a_new_offset_and_never_wraps_around() {
    let spec = Spec {
        scale: [0.001; 3],
        offset: [0.0; 3],
        ..Spec::default()
    };
    let b = las::build(&spec);
    let m = DMat4::from_translation(DVec3::new(5.0e6, -3.0e6, 0.0));
    // Without the plan the old offset stays: 5e9 steps do not fit an i32, and say so.
    let options = ReadOptions::default();
    let reader = Reader::from_bytes(Path::new("far.las"), Format::Las, b.clone(), options.clone()).unwrap();
    let mut w = Writer::memory(Format::Las);
    let res = io::transcode(
        reader,
        &mut w,
        |c| {
            if let Coords::F64(p) = c.positions {
                p.iter_mut().for_each(|q| q[0] += 5.0e6);
            }
            Ok::<(), Infallible>(())
        },
        |_, _| {},
    );
    let Err(TranscodeError::Format(e)) = res else {
        panic!("expected a range error")
    };
    assert_eq!(e.location(), Some(Location::Point(0)), "{e}");
    assert!(e.to_string().contains("i32 range"), "{e}");
    // With the plan: a new offset, round, at the box's centre.
    let (out, info) = run("far.las", b.clone(), Format::Las, 4, Some(m)).unwrap();
    let l = info.las.unwrap();
    assert_ne!(l.offset[0], 0.0);
    assert_eq!(
        l.offset[0] % 1.0,
        0.0,
        "offset {} is not a round number",
        l.offset[0]
    );
    assert_eq!(l.offset[2], 0.0);
    let (xyz_in, _) = las::records(&b);
    let (xyz_out, _) = las::records(&out);
    let (_, o) = las::scale_offset(&out);
    assert_eq!(o, l.offset);
    for (a, q) in xyz_in.iter().zip(&xyz_out) {
        let want = f64::from(a[0]) * 0.001 + 5.0e6;
        assert!((f64::from(q[0]) * 0.001 + o[0] - want).abs() <= 0.0005 + 1e-9);
        assert_eq!(a[2], q[2]);
    }
}

#[test]
fn crs_and_copc_are_reported_and_copc_is_dropped() {
    let spec = Spec {
        minor: 4,
        format: 6,
        crs: true,
        copc: true,
        evlr: true,
        ..Spec::default()
    };
    let b = las::build(&spec);
    let reader =
        Reader::from_bytes(Path::new("c.las"), Format::Las, b.clone(), ReadOptions::default()).unwrap();
    let info = reader.info().clone();
    let l = info.las.as_ref().unwrap();
    assert!(l.copc);
    assert_eq!(l.crs, vec!["GeoTIFF keys"]);
    assert_eq!(l.vlrs.len(), 2);
    assert_eq!(l.evlrs.len(), 2);
    assert!(
        info.warnings.iter().any(|w| w.contains("CRS")),
        "{:?}",
        info.warnings
    );
    assert!(
        info.warnings.iter().any(|w| w.contains("COPC")),
        "{:?}",
        info.warnings
    );
    drop(reader);
    for to in [Format::Las, Format::Laz] {
        let (out, written) = run("c.las", b.clone(), to, 5, None).unwrap();
        let w = written.las.unwrap();
        assert!(!w.copc);
        assert!(w.vlrs.iter().all(|v| v.user_id != "copc"));
        assert_eq!(w.evlrs.len(), 1);
        assert_eq!(w.evlrs[0].user_id, "vkxform_test");
        let back = Reader::from_bytes(Path::new("c2.las"), to, out, ReadOptions::default()).unwrap();
        let l2 = back.info().las.clone().unwrap();
        assert!(!l2.copc);
        assert_eq!(l2.crs, vec!["GeoTIFF keys"]);
        assert_eq!(l2.evlrs.len(), 1);
    }
}

/// The error for `bytes`, which must name the file and a place in it.
fn error_of(bytes: Vec<u8>, name: &str) -> FormatError {
    let e = run(name, bytes, Format::Las, 3, None).map(|_| ()).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains(name), "{msg}");
    assert!(e.location().is_some(), "{msg}");
    e
}

#[test]
fn broken_files_are_named_with_the_place() {
    let spec = Spec {
        minor: 4,
        format: 7,
        evlr: true,
        crs: true,
        ..Spec::default()
    };
    let b = las::build(&spec);
    let e = error_of(b"LASX".to_vec(), "m.las");
    assert!(matches!(e, FormatError::BadMagic { .. }), "{e}");
    let mut v = b.clone();
    v[25] = 9;
    assert!(matches!(error_of(v, "v.las"), FormatError::Unsupported { .. }));
    let mut v = b.clone();
    v[las::AT_FORMAT] = 11;
    assert!(matches!(error_of(v, "f.las"), FormatError::Unsupported { .. }));
    let mut v = b.clone();
    v[las::AT_RECORD_LENGTH] = 10;
    assert!(matches!(error_of(v, "r.las"), FormatError::BadHeader { .. }));
    let mut v = b.clone();
    v[las::AT_SCALE..las::AT_SCALE + 8].copy_from_slice(&0f64.to_le_bytes());
    assert!(matches!(error_of(v, "s.las"), FormatError::InvalidValue { .. }));
    // A VLR longer than the room before the points.
    let mut v = b.clone();
    v[375 + 20..375 + 22].copy_from_slice(&60000u16.to_le_bytes());
    let e = error_of(v, "vlr.las");
    assert_eq!(e.location(), Some(Location::Offset(375 + 20)), "{e}");
    // Truncated in the points: the first missing point and its offset.
    let data = u32::from_le_bytes(b[96..100].try_into().unwrap()) as usize;
    let cut = data + 36 * 4 + 10;
    let e = error_of(b[..cut].to_vec(), "t.las");
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    assert_eq!(
        e.location(),
        Some(Location::Offset((data + 36 * 4) as u64)),
        "{e}"
    );
    assert!(e.to_string().contains("point 4"), "{e}");
    // Truncated in the EVLR.
    let e = error_of(b[..b.len() - 3].to_vec(), "e.las");
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    // Bytes after the last EVLR.
    let mut v = b.clone();
    v.extend_from_slice(b"junk");
    assert!(matches!(error_of(v, "j.las"), FormatError::TrailingData { .. }));
    // Every truncation of a LAZ file is an error naming the file (or, cut in the chunk
    // table's last bytes, still reads).
    let (laz, _) = run("a.las", b.clone(), Format::Laz, 1 << 20, None).unwrap();
    for cut in (0..laz.len()).step_by(7) {
        match run("z.laz", laz[..cut].to_vec(), Format::Las, 4, None) {
            Ok((out, _)) => assert!(out == b, "a LAZ file cut at {cut} read as other points"),
            Err(e) => {
                assert!(e.to_string().contains("z.laz"), "{e}");
                assert!(e.location().is_some(), "{e}");
            }
        }
    }
}

#[test]
fn las_needs_files_and_las_input() {
    let b = las::build(&Spec::default());
    // To a stream: refused before anything is written.
    let reader =
        Reader::from_bytes(Path::new("a.las"), Format::Las, b.clone(), ReadOptions::default()).unwrap();
    let res = io::transcode(
        reader,
        &mut Writer::stdout(Format::Las),
        |_| Ok::<(), Infallible>(()),
        |_, _| {},
    );
    assert!(matches!(
        res,
        Err(TranscodeError::Format(FormatError::NeedsSeekable { .. }))
    ));
    // From a stream.
    let r = Reader::from_read(
        Path::new("-"),
        Format::Las,
        std::io::Cursor::new(b.clone()),
        ReadOptions::default(),
    );
    assert!(matches!(r, Err(FormatError::NeedsSeekable { .. })));
    // From another format.
    let ply = b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n";
    let reader = Reader::from_bytes(
        Path::new("a.ply"),
        Format::Ply,
        ply.to_vec(),
        ReadOptions::default(),
    )
    .unwrap();
    let res = io::transcode(
        reader,
        &mut Writer::memory(Format::Laz),
        |_| Ok::<(), Infallible>(()),
        |_, _| {},
    );
    assert!(matches!(
        res,
        Err(TranscodeError::Format(FormatError::Unsupported { .. }))
    ));
    // To another format: the positions, in f64.
    let (npy, info) = run("a.las", b, Format::Npy, 4, None).unwrap();
    assert_eq!(info.points, 9);
    assert!(npy.starts_with(b"\x93NUMPY"));
}

#[test]
fn empty_files_round_trip() {
    for minor in [2u8, 4] {
        let spec = Spec {
            minor,
            points: 0,
            ..Spec::default()
        };
        let b = las::build(&spec);
        let (out, _) = run("e.las", b.clone(), Format::Las, 4, None).unwrap();
        assert!(out == b);
        let (laz, _) = run("e.las", b.clone(), Format::Laz, 4, None).unwrap();
        let (back, _) = run("e.laz", laz, Format::Las, 4, None).unwrap();
        assert!(back == b);
    }
}

#[test]
fn a_header_box_that_does_not_hold_the_points_is_not_planned_from() {
    let spec = Spec {
        scale: [0.001; 3],
        offset: [0.0; 3],
        points: 2000,
        ..Spec::default()
    };
    let b = las::build(&spec);
    // X near 2e6 m (2e9 steps, close to the i32 limit), the header's box zeroed: moved by
    // 1e6 m, the points leave the i32 range of the old offset, although the header's box
    // would not. Then a stale box that plans another offset than the points' own.
    let far = |i: usize| {
        [
            2_000_000_000 + (i as i32 * 997) % 50_000,
            (i as i32 * 31) % 7_000,
            5,
        ]
    };
    let cases = [
        ("zeroed", [0.0; 3], [0.0; 3], DVec3::new(1.0e6, 0.0, 0.0)),
        ("stale", [-100.0; 3], [-50.0; 3], DVec3::new(5.0e6, 0.0, 0.0)),
    ];
    for (name, lo, hi, t) in cases {
        let v = las::with_points(
            b.clone(),
            |i| {
                if name == "zeroed" {
                    far(i)
                } else {
                    [i as i32 * 13, 0, 0]
                }
            },
            (lo, hi),
        );
        let m = DMat4::from_translation(t);
        for to in [Format::Las, Format::Laz] {
            let (out, info) =
                run("w.las", v.clone(), to, 300, Some(m)).unwrap_or_else(|e| panic!("{name}: {e}"));
            let out = if to == Format::Laz {
                run("w.laz", out, Format::Las, 1 << 20, None).unwrap().0
            } else {
                out
            };
            let (xyz_in, _) = las::records(&v);
            let (xyz_out, _) = las::records(&out);
            let (_, o) = las::scale_offset(&out);
            assert_eq!(info.las.as_ref().unwrap().offset, o);
            // The offset planned from the points' own box: its moved centre, rounded to
            // 1000 steps.
            let xs = xyz_in.iter().map(|p| f64::from(p[0]) * 0.001 + t.x);
            let (a, z) = xs.fold((f64::MAX, f64::MIN), |(a, z), x| (a.min(x), z.max(x)));
            assert_eq!(o[0], (0.5 * (a + z) / 1.0).round(), "{name}");
            let mut got_lo = f64::MAX;
            let mut got_hi = f64::MIN;
            for (p, q) in xyz_in.iter().zip(&xyz_out) {
                let want = f64::from(p[0]) * 0.001 + t.x;
                assert_eq!(f64::from(q[0]), ((want - o[0]) / 0.001).round(), "{name}");
                got_lo = got_lo.min(f64::from(q[0]) * 0.001 + o[0]);
                got_hi = got_hi.max(f64::from(q[0]) * 0.001 + o[0]);
                assert_eq!((p[1], p[2]), (q[1], q[2]));
            }
            let f = |at: usize| f64::from_le_bytes(out[at..at + 8].try_into().unwrap());
            assert_eq!(
                (f(las::AT_BOUNDS + 8), f(las::AT_BOUNDS)),
                (got_lo, got_hi),
                "{name}"
            );
        }
    }
}

#[test]
fn las_1_4_counts_that_disagree_are_refused_or_made_consistent() {
    let spec = Spec {
        minor: 4,
        format: 1,
        points: 300,
        evlr: false,
        ..Spec::default()
    };
    let b = las::build(&spec);
    // One EVLR said to start at byte 0.
    let mut v = b.clone();
    v[243..247].copy_from_slice(&1u32.to_le_bytes());
    v[235..243].copy_from_slice(&0u64.to_le_bytes());
    let e = error_of(v, "evlr.las");
    assert_eq!(e.location(), Some(Location::Offset(235)), "{e}");
    assert!(
        e.to_string().contains("first EVLR") && e.to_string().contains("found 0"),
        "{e}"
    );
    // A 64-bit point count of 2^40 beside the legacy count.
    for (name, bytes) in [
        ("big.las", b.clone()),
        (
            "big.laz",
            run("a.las", b.clone(), Format::Laz, 64, None).unwrap().0,
        ),
    ] {
        let mut v = bytes;
        v[247..255].copy_from_slice(&(1u64 << 40).to_le_bytes());
        let from = Format::from_path(Path::new(name)).unwrap();
        let e = match Reader::from_bytes(Path::new(name), from, v, ReadOptions::default()) {
            Err(e) => e,
            Ok(_) => panic!("{name}: a 64-bit count of 2^40 beside a legacy count of 300 was read"),
        };
        assert_eq!(e.location(), Some(Location::Offset(247)), "{e}");
        assert!(
            e.to_string().contains("1099511627776") && e.to_string().contains("300"),
            "{e}"
        );
    }
    // The legacy count alone (the 64-bit one left 0) is read, and written into both.
    let mut v = b.clone();
    v[247..255].fill(0);
    let (out, info) = run("legacy.las", v.clone(), Format::Las, 64, None).unwrap();
    assert_eq!(info.points, 300);
    assert_eq!(u64::from_le_bytes(out[247..255].try_into().unwrap()), 300);
    assert_eq!(u32::from_le_bytes(out[107..111].try_into().unwrap()), 300);
    assert!(out[..247] == v[..247] && out[255..] == v[255..]);
}

#[test]
fn a_laz_point_count_that_differs_from_the_chunks_is_an_error() {
    // Point-wise (format 3) and layered (format 6) chunks.
    for (minor, format) in [(2u8, 3u8), (4, 6)] {
        let spec = Spec {
            minor,
            format,
            points: 1065,
            ..Spec::default()
        };
        let (laz, _) = run("a.las", las::build(&spec), Format::Laz, 1 << 20, None).unwrap();
        let at = if minor >= 4 { 247 } else { 107 };
        for n in [1064u64, 1000, 1066, 0] {
            let mut v = laz.clone();
            if minor >= 4 {
                v[at..at + 8].copy_from_slice(&n.to_le_bytes());
            } else {
                v[at..at + 4].copy_from_slice(&(n as u32).to_le_bytes());
            }
            let name = format!("n{n}.laz");
            match run(&name, v, Format::Las, 100, None) {
                Ok((out, info)) => panic!(
                    "format {format}: a count of {n} for 1065 points was read as {} points ({} bytes)",
                    info.points,
                    out.len()
                ),
                Err(e) => {
                    let msg = e.to_string();
                    assert!(msg.contains(&name) && e.location().is_some(), "{msg}");
                }
            }
        }
    }
}
