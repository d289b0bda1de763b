//! Fortran-order NPY, PLY camera poses, values beyond their type's range in ASCII PLY,
//! coordinates handed over as stored (f64), and streams.

use super::common::*;
use crate::io::{
    transcode, Arithmetic, ChunkKind, Coords, Format, FormatError, Location, ReadOptions, Reader, Writer,
};
use std::convert::Infallible;
use std::fs;
use std::path::Path;

/// An NPY file of `pos` in Fortran order, as numpy writes `np.asfortranarray(a)`: the
/// header says `'fortran_order': True`, the data is all x, then all y, then all z.
fn npy_fortran(descr: &str, pos: &[[f32; 3]]) -> Vec<u8> {
    let dict = format!(
        "{{'descr': '{descr}', 'fortran_order': True, 'shape': ({}, 3), }}",
        pos.len()
    );
    let mut out = npy_header(1, &dict);
    for k in 0..3 {
        let column: Vec<[f32; 3]> = pos.iter().map(|p| [p[k], 0.0, 0.0]).collect();
        let bytes = npy_data(descr, &column);
        let size = bytes.len() / pos.len().max(1) / 3;
        for i in 0..pos.len() {
            out.extend_from_slice(&bytes[3 * i * size..(3 * i + 1) * size]);
        }
    }
    out
}

#[test]
fn fortran_npy_is_read_by_column_and_written_back_in_fortran_order() {
    let d = tmp();
    let pos = positions(23);
    for descr in ["<f4", ">f8", "<f8"] {
        let input = write(d.path(), "f.npy", &npy_fortran(descr, &pos));
        let out = d.path().join("g.npy");
        let mut seen = Vec::new();
        let f = |p: Pts, _: Option<Pts>| {
            seen.extend_from_slice(p);
            shift(p, None)
        };
        let info = run(&input, &out, 5, f).expect("fortran npy");
        assert_eq!(seen, pos, "{descr}: points in row order");
        assert_eq!(info.npy.as_ref().map(|n| n.fortran_order), Some(true));
        assert_eq!(
            fs::read(&out).expect("read"),
            npy_fortran(descr, &shifted(&pos)),
            "{descr}"
        );
        // Across formats the rows come out in order.
        let xyz = d.path().join("g.xyz32");
        run(&input, &xyz, 4, identity).expect("fortran npy -> xyz32");
        assert_eq!(read_xyz(&xyz), pos);
    }
    assert_eq!(listing(d.path()), vec!["f.npy", "g.npy", "g.xyz32"]);
}

#[test]
fn fortran_npy_errors_name_the_column_offset() {
    let pos = positions(4);
    let mut b = npy_fortran("<f8", &pos);
    let hlen = b.len() - 4 * 3 * 8;
    // y of point 2: column 1.
    let at = hlen + (4 + 2) * 8;
    b[at..at + 8].copy_from_slice(&1e300f64.to_le_bytes());
    let e = expect_failure("f.npy", &b, "o.npy");
    assert_eq!(e.location(), Some(Location::Offset(at as u64)), "{e}");
    assert!(
        e.to_string().contains("point 2") && e.to_string().contains("1e300"),
        "{e}"
    );
    b.truncate(b.len() - 1);
    let e = expect_failure("f.npy", &b, "o.npy");
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
}

#[test]
fn fortran_npy_from_a_stream_needs_a_file() {
    let bytes = npy_fortran("<f4", &positions(3));
    let r = Reader::from_read(
        Path::new("-"),
        Format::Npy,
        std::io::Cursor::new(bytes),
        ReadOptions::default(),
    );
    let e = r.err().expect("refused");
    assert!(matches!(e, FormatError::NeedsSeekable { .. }), "{e}");
    assert!(e.to_string().contains("Fortran"), "{e}");
}

/// A PLY with a camera element before the vertices, as range scanners write it.
fn ply_with_camera(camera_props: &[&str], enc: Enc) -> Vec<u8> {
    let format = match enc {
        Enc::Ascii => "ascii",
        Enc::Le => "binary_little_endian",
        Enc::Be => "binary_big_endian",
    };
    let mut h = format!("ply\nformat {format} 1.0\nelement camera 1\n");
    for p in camera_props {
        h.push_str(&format!("property float {p}\n"));
    }
    h.push_str("element vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n");
    let mut b = h.into_bytes();
    let cam: Vec<f32> = camera_props
        .iter()
        .map(|p| match *p {
            "view_px" => 1.0,
            "view_py" => 2.0,
            "view_pz" => 3.0,
            "x_axisx" | "y_axisy" | "z_axisz" => 1.0,
            "focal" => 50.0,
            _ => 0.0,
        })
        .collect();
    let pts = [1.0f32, 0.0, 0.0, 0.0, 1.0, 0.0];
    let rows: [&[f32]; 3] = [&cam, &pts[..3], &pts[3..]];
    for row in rows {
        match enc {
            Enc::Ascii => {
                let t: Vec<String> = row.iter().map(f32::to_string).collect();
                b.extend_from_slice(format!("{}\n", t.join(" ")).as_bytes());
            }
            Enc::Le => row.iter().for_each(|v| b.extend_from_slice(&v.to_le_bytes())),
            Enc::Be => row.iter().for_each(|v| b.extend_from_slice(&v.to_be_bytes())),
        }
    }
    b
}

const CAMERA: [&str; 18] = [
    "view_px",
    "view_py",
    "view_pz",
    "x_axisx",
    "x_axisy",
    "x_axisz",
    "y_axisx",
    "y_axisy",
    "y_axisz",
    "z_axisx",
    "z_axisy",
    "z_axisz",
    "focal",
    "scalex",
    "scaley",
    "centerx",
    "centery",
    "viewportx",
];

#[test]
fn ply_camera_pose_is_handed_over_with_the_points() {
    for enc in [Enc::Ascii, Enc::Le, Enc::Be] {
        let bytes = ply_with_camera(&CAMERA, enc);
        let r = Reader::from_bytes(Path::new("cam.ply"), Format::Ply, bytes, ReadOptions::default())
            .expect("camera ply");
        assert!(r.info().warnings.is_empty(), "{:?}", r.info().warnings);
        let mut w = Writer::memory(Format::Ply);
        let mut kinds = Vec::new();
        transcode(
            r,
            &mut w,
            |c| {
                kinds.push(c.kind);
                if let (ChunkKind::Camera, Coords::F32(p), Some(Coords::F32(a))) =
                    (c.kind, c.positions, c.axes)
                {
                    assert_eq!(p, [[1.0, 2.0, 3.0]]);
                    assert_eq!(a, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
                    p[0][0] = 10.0;
                    a[0] = [0.0, 1.0, 0.0];
                }
                Ok::<(), Infallible>(())
            },
            |_, _| {},
        )
        .expect("transcode");
        assert_eq!(kinds, [ChunkKind::Camera, ChunkKind::Points], "{enc:?}");
        let back = w.into_bytes();
        let r = Reader::from_bytes(Path::new("o.ply"), Format::Ply, back, ReadOptions::default());
        let mut r = r.expect("written ply");
        let c = r.next_chunk().expect("read").expect("camera chunk");
        let (Coords::F32(p), Some(Coords::F32(a))) = (c.positions, c.axes) else {
            panic!("camera chunk");
        };
        assert_eq!((p[0], a[0]), ([10.0, 2.0, 3.0], [0.0, 1.0, 0.0]), "{enc:?}");
    }
}

#[test]
fn ply_camera_without_its_pose_fields_is_left_with_a_warning() {
    let bytes = ply_with_camera(&CAMERA[2..], Enc::Ascii);
    let r = Reader::from_bytes(
        Path::new("cam.ply"),
        Format::Ply,
        bytes.clone(),
        ReadOptions::default(),
    );
    let r = r.expect("camera ply");
    let w = &r.info().warnings;
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("cam.ply") && w[0].contains("camera") && w[0].contains("view_px"),
        "{w:?}"
    );
    let mut out = Writer::memory(Format::Ply);
    let mut kinds = Vec::new();
    transcode(
        r,
        &mut out,
        |c| {
            kinds.push(c.kind);
            Ok::<_, Infallible>(())
        },
        |_, _| {},
    )
    .expect("transcode");
    assert_eq!(kinds, [ChunkKind::Points]);
    assert_eq!(out.into_bytes(), bytes);
}

#[test]
fn ascii_values_beyond_their_type_are_errors_not_infinity() {
    for (ty, token, limit) in [
        ("float", "1e400", "f32"),
        ("float", "-1E39", "f32"),
        ("float", "340282366920938463463374607431768211456", "f32"),
        ("double", "1e400", "f64"),
        ("double", "-2e308", "f64"),
    ] {
        let b = format!(
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty {ty} x\nproperty {ty} y\n\
             property {ty} z\nproperty float w\nend_header\n1 2 3 4\n5 {token} 7 8\n"
        );
        for arithmetic in [Arithmetic::AsStored, Arithmetic::F32] {
            let options = ReadOptions {
                arithmetic,
                ..ReadOptions::default()
            };
            let r = Reader::from_bytes(Path::new("big.ply"), Format::Ply, b.clone().into_bytes(), options);
            let mut r = r.expect("header");
            let e = loop {
                match r.next_chunk() {
                    Ok(Some(_)) => {}
                    Ok(None) => panic!("{token} accepted as {ty}"),
                    Err(e) => break e,
                }
            };
            assert_eq!(e.location(), Some(Location::Line(10)), "{e}");
            let msg = e.to_string();
            assert!(
                msg.contains("big.ply") && msg.contains(token) && msg.contains("`y`"),
                "{msg}"
            );
            assert!(msg.contains(&format!("outside the {limit} range")), "{msg}");
        }
        // A non-coordinate float property too.
        let b = format!(
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
             property float z\nproperty {ty} w\nend_header\n1 2 3 {token}\n"
        );
        let e = expect_failure("w.ply", b.as_bytes(), "o.ply");
        assert!(e.to_string().contains("`w`"), "{e}");
    }
    // Infinity spelt out is a value, as NaN is.
    let b = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
             property double z\nend_header\ninf -Infinity nan\n";
    let r = Reader::from_bytes(
        Path::new("i.ply"),
        Format::Ply,
        b.as_bytes().to_vec(),
        ReadOptions::default(),
    );
    let mut r = r.expect("header");
    let c = r.next_chunk().expect("chunk").expect("one");
    let Coords::F64(p) = c.positions else {
        panic!("a double coordinate gives f64");
    };
    assert!(p[0][0] == f64::INFINITY && p[0][1] == f64::NEG_INFINITY && p[0][2].is_nan());
}

#[test]
fn doubles_are_handed_over_as_f64_and_kept_exactly() {
    let v = [0.1f64, 1e300, -123_456_789.123_456_78];
    for (name, format, bytes) in [
        ("a.npy", Format::Npy, {
            let mut b = npy_header(1, "{'descr': '<f8', 'fortran_order': False, 'shape': (1, 3), }");
            v.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
            b
        }),
        ("a.ply", Format::Ply, {
            let mut b = b"ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty double x\n\
                          property double y\nproperty double z\nend_header\n"
                .to_vec();
            v.iter().for_each(|x| b.extend_from_slice(&x.to_be_bytes()));
            b
        }),
    ] {
        let r = Reader::from_bytes(Path::new(name), format, bytes.clone(), ReadOptions::default());
        let mut w = Writer::memory(format);
        transcode(
            r.expect("header"),
            &mut w,
            |c| {
                let Coords::F64(p) = c.positions else {
                    panic!("{name}: f64 expected");
                };
                assert_eq!(p, [v]);
                Ok::<(), Infallible>(())
            },
            |_, _| {},
        )
        .expect("transcode");
        assert_eq!(w.into_bytes(), bytes, "{name}");
    }
}

#[test]
fn streams_read_ply_and_npy_once() {
    let pos = positions(9);
    let ply = build_ply(PlySpec::new(Enc::Le), &pos, &[], &padded);
    let npy = npy_bytes(1, "<f4", &pos);
    for (format, bytes) in [(Format::Ply, ply), (Format::Npy, npy)] {
        let source = std::io::Cursor::new(bytes.clone());
        let options = ReadOptions {
            chunk_points: 4,
            ..ReadOptions::default()
        };
        let r = Reader::from_read(Path::new("-"), format, source, options).expect("stream");
        let mut w = Writer::memory(format);
        let mut n = 0;
        transcode(
            r,
            &mut w,
            |c| {
                n += c.positions.len();
                Ok::<_, Infallible>(())
            },
            |_, _| {},
        )
        .expect("stream");
        assert_eq!(n, 9);
        assert_eq!(w.into_bytes(), bytes);
    }
    let r = Reader::from_read(
        Path::new("-"),
        Format::Xyz32,
        std::io::empty(),
        ReadOptions::default(),
    );
    assert!(matches!(r.err(), Some(FormatError::NeedsSeekable { .. })));
}
