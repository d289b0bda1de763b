//! Round trips, same-format and cross-format conversions, chunking, empty
//! files and transform errors.

use super::common::*;
use crate::io::{inspect, Format, PlyEncoding, Precision, PropertyKind, ScalarType};
use crate::io::{FormatError, TranscodeError};
use std::convert::Infallible;
use std::fs;

/// Transcodes a PLY built from `spec` with identity and with x + 1 (and
/// negated normals) and compares every output byte with the builder's.
fn ply_round_trip(spec: PlySpec, n: usize, chunk: usize) {
    let d = tmp();
    let pos = positions(n);
    let nrm = normals(n);
    let input_bytes = build_ply(spec, &pos, &nrm, &padded);
    let input = write(d.path(), "in.ply", &input_bytes);
    let out = d.path().join("out.ply");

    let info = run(&input, &out, chunk, identity).expect("identity");
    assert_eq!(info.points, n as u64);
    assert_eq!(info.has_normals, spec.normals);
    let want = build_ply(spec, &pos, &nrm, &shortest);
    assert_eq!(fs::read(&out).expect("read"), want, "identity {spec:?}");
    if spec.enc != Enc::Ascii {
        assert_eq!(want, input_bytes, "binary identity must be byte-identical");
    }

    let mut seen = 0;
    let f = |p: Pts, normals: Option<Pts>| {
        assert_eq!(normals.is_some(), spec.normals);
        if let Some(nm) = normals {
            assert_eq!(nm.len(), p.len());
            for (k, v) in nm.iter_mut().enumerate() {
                assert_eq!(*v, nrm[seen + k], "normals passed to f");
                *v = [-v[0], -v[1], -v[2]];
            }
        }
        for (k, q) in p.iter_mut().enumerate() {
            assert_eq!(*q, pos[seen + k], "positions passed to f");
            q[0] += 1.0;
        }
        seen += p.len();
        Ok::<(), Infallible>(())
    };
    run(&input, &out, chunk, f).expect("shift");
    let neg: Vec<[f32; 3]> = nrm.iter().map(|v| [-v[0], -v[1], -v[2]]).collect();
    let want = build_ply(spec, &shifted(&pos), &neg, &shortest);
    assert_eq!(fs::read(&out).expect("read"), want, "shift {spec:?}");
    assert_eq!(fs::read(&input).expect("read"), input_bytes, "input untouched");
    assert_eq!(listing(d.path()), vec!["in.ply", "out.ply"]);
}

#[test]
fn ply_ascii_extras_and_faces_round_trip() {
    ply_round_trip(PlySpec::new(Enc::Ascii), 12, 5);
}

#[test]
fn ply_binary_le_extras_and_faces_round_trip() {
    ply_round_trip(PlySpec::new(Enc::Le), 12, 5);
}

#[test]
fn ply_binary_be_extras_and_faces_round_trip() {
    ply_round_trip(PlySpec::new(Enc::Be), 12, 5);
    let d = tmp();
    let spec = PlySpec::new(Enc::Be);
    let input = write(d.path(), "in.ply", &build_ply(spec, &positions(3), &[], &padded));
    let info = run(&input, &d.path().join("o.ply"), 2, shift).expect("be");
    assert_eq!(info.ply.map(|p| p.encoding), Some(PlyEncoding::BinaryBigEndian));
}

#[test]
fn ply_normals_are_seen_and_written() {
    for enc in [Enc::Ascii, Enc::Le, Enc::Be] {
        let spec = PlySpec {
            normals: true,
            ..PlySpec::new(enc)
        };
        ply_round_trip(spec, 10, 3);
    }
}

#[test]
fn ply_vertex_not_first() {
    for enc in [Enc::Ascii, Enc::Le, Enc::Be] {
        let spec = PlySpec {
            vertex_first: false,
            normals: enc == Enc::Le,
            ..PlySpec::new(enc)
        };
        ply_round_trip(spec, 11, 4);
    }
}

#[test]
fn ply_double_precision() {
    for enc in [Enc::Ascii, Enc::Le, Enc::Be] {
        let spec = PlySpec {
            double: true,
            normals: true,
            ..PlySpec::new(enc)
        };
        ply_round_trip(spec, 9, 4);
        let d = tmp();
        let p = write(
            d.path(),
            "d.ply",
            &build_ply(spec, &positions(2), &normals(2), &padded),
        );
        let info = inspect(&p).expect("inspect");
        assert_eq!(info.precision, Precision::F64);
    }
}

#[test]
fn ply_crlf_lines_are_kept() {
    for enc in [Enc::Ascii, Enc::Le] {
        let spec = PlySpec {
            crlf: true,
            vertex_first: false,
            ..PlySpec::new(enc)
        };
        ply_round_trip(spec, 7, 2);
    }
}

#[test]
fn ply_vertex_with_list_property() {
    // ASCII: vertex = list uchar float w, x, y, z; then another element.
    let header = "ply\nformat ascii 1.0\nelement vertex 2\nproperty list uchar float w\n\
                  property float x\nproperty float y\nproperty float z\n\
                  element other 1\nproperty uchar a\nproperty list uchar uchar b\nend_header\n";
    let d = tmp();
    let body = "2 1.5 7.0 -1 0.25 3\n0 2 2.5 0\n5 1 7\n";
    let input = write(d.path(), "v.ply", format!("{header}{body}").as_bytes());
    let out = d.path().join("o.ply");
    run(&input, &out, 1, shift).expect("list vertex ascii");
    let want = format!("{header}2 1.5 7.0 0 0.25 3\n0 3 2.5 0\n5 1 7\n");
    assert_eq!(fs::read_to_string(&out).expect("read"), want);
    // Binary, little- and big-endian: vertex = list uchar short w, float x,
    // double y, float z.
    for be in [false, true] {
        let header = format!(
            "ply\nformat binary_{}_endian 1.0\nelement vertex 2\n\
             property list uchar short w\nproperty float x\nproperty double y\n\
             property float z\nend_header\n",
            if be { "big" } else { "little" }
        );
        let rec = |w: &[i16], x: f32, y: f64, z: f32| {
            let mut b = vec![w.len() as u8];
            for v in w {
                b.extend_from_slice(&if be { v.to_be_bytes() } else { v.to_le_bytes() });
            }
            b.extend_from_slice(&if be { x.to_be_bytes() } else { x.to_le_bytes() });
            b.extend_from_slice(&if be { y.to_be_bytes() } else { y.to_le_bytes() });
            b.extend_from_slice(&if be { z.to_be_bytes() } else { z.to_le_bytes() });
            b
        };
        let mut input_bytes = header.clone().into_bytes();
        input_bytes.extend(rec(&[1, -2, 3], 0.5, 2.25, -1.0));
        input_bytes.extend(rec(&[], 4.0, 8.0, 16.0));
        let mut want = header.into_bytes();
        want.extend(rec(&[1, -2, 3], 1.5, 2.25, -1.0));
        want.extend(rec(&[], 5.0, 8.0, 16.0));
        let d = tmp();
        let input = write(d.path(), "v.ply", &input_bytes);
        let out = d.path().join("o.ply");
        let info = run(&input, &out, 1, shift).expect("list vertex binary");
        assert_eq!(info.precision, Precision::F32);
        assert_eq!(fs::read(&out).expect("read"), want);
    }
}

#[test]
fn ply_info_from_inspect() {
    let d = tmp();
    let spec = PlySpec {
        normals: true,
        vertex_first: false,
        ..PlySpec::new(Enc::Le)
    };
    let bytes = build_ply(spec, &positions(6), &normals(6), &padded);
    let p = write(d.path(), "a.PLY", &bytes);
    let info = inspect(&p).expect("inspect");
    assert_eq!(info.format, Format::Ply);
    assert_eq!(info.points, 6);
    assert!(info.has_normals);
    assert_eq!(info.precision, Precision::F32);
    let ply = info.ply.expect("ply info");
    assert_eq!(ply.encoding, PlyEncoding::BinaryLittleEndian);
    assert_eq!(ply.comments, vec!["made by the pointio tests"]);
    assert_eq!(ply.obj_info, vec!["sample object"]);
    let names: Vec<&str> = ply.elements.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, vec!["face", "vertex", "edge"]);
    assert_eq!(
        ply.elements[0].properties[0].kind,
        PropertyKind::List {
            count: ScalarType::UChar,
            item: ScalarType::Int
        }
    );
    assert_eq!(
        ply.elements[1].properties[4].kind,
        PropertyKind::Scalar(ScalarType::UChar)
    );
    let header_len = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .expect("end_header")
        + 11;
    assert_eq!(info.data_offset, header_len as u64);
}

#[test]
fn xyz32_round_trip() {
    let d = tmp();
    let pos = positions(20);
    let input = write(d.path(), "in.xyz32", &xyz_bytes(&pos));
    let out = d.path().join("out.XYZ32");
    let info = run(&input, &out, 6, identity).expect("identity");
    assert_eq!((info.format, info.points), (Format::Xyz32, 20));
    assert_eq!(read_xyz(&out), pos);
    run(&input, &out, 6, shift).expect("shift");
    assert_eq!(read_xyz(&out), shifted(&pos));
    assert_eq!(inspect(&out).expect("inspect").points, 20);
}

#[test]
fn npy_round_trip_all_dtypes_and_versions() {
    for descr in ["<f4", "<f8", ">f4", ">f8"] {
        for version in [1u8, 2, 3] {
            let d = tmp();
            let pos = positions(13);
            let bytes = npy_bytes(version, descr, &pos);
            let input = write(d.path(), "in.npy", &bytes);
            let out = d.path().join("out.npy");
            let info = run(&input, &out, 5, identity).expect("identity");
            assert_eq!(fs::read(&out).expect("read"), bytes, "{descr} v{version}");
            let npy = info.npy.expect("npy info");
            assert_eq!(npy.version, (version, 0));
            assert_eq!(npy.descr, descr);
            assert_eq!(npy.big_endian, descr.starts_with('>'));
            let want_prec = if descr.ends_with('8') {
                Precision::F64
            } else {
                Precision::F32
            };
            assert_eq!(info.precision, want_prec);

            run(&input, &out, 5, shift).expect("shift");
            let mut want = npy_bytes(version, descr, &shifted(&pos));
            // Same header, shifted data.
            want.truncate(bytes.len());
            assert_eq!(fs::read(&out).expect("read"), want, "{descr} v{version}");
        }
    }
}

#[test]
fn npy_accepts_native_order_and_keeps_header_verbatim() {
    let d = tmp();
    let pos = positions(3);
    let dict = "{\"descr\":\"=f4\",\"shape\":(3,3),\"fortran_order\":False}";
    let mut bytes = npy_header(1, dict);
    bytes.extend(npy_data("<f4", &pos));
    let input = write(d.path(), "in.npy", &bytes);
    let out = d.path().join("out.npy");
    if cfg!(target_endian = "little") {
        run(&input, &out, 2, identity).expect("identity");
        assert_eq!(fs::read(&out).expect("read"), bytes);
    }
}

#[test]
fn cross_format_conversions() {
    let d = tmp();
    let pos = positions(10);
    let nrm = normals(10);
    let spec = PlySpec {
        normals: true,
        vertex_first: false,
        ..PlySpec::new(Enc::Ascii)
    };
    let ply = write(d.path(), "a.ply", &build_ply(spec, &pos, &nrm, &padded));
    let no_normals = |p: Pts, n: Option<Pts>| {
        assert!(n.is_none(), "normals are dropped across formats");
        shift(p, None)
    };

    // PLY (float) -> npy <f4, -> xyz32.
    let npy = d.path().join("b.npy");
    let info = run(&ply, &npy, 3, no_normals).expect("ply->npy");
    assert_eq!(info.format, Format::Npy);
    assert_eq!(info.precision, Precision::F32);
    assert!(!info.has_normals);
    assert_eq!(fs::read(&npy).expect("read"), npy_bytes(1, "<f4", &shifted(&pos)));
    assert_eq!(inspect(&npy).expect("inspect"), info);
    let xyz = d.path().join("c.xyz32");
    let info = run(&ply, &xyz, 3, identity).expect("ply->xyz32");
    assert_eq!(info, inspect(&xyz).expect("inspect"));
    assert_eq!(read_xyz(&xyz), pos);

    // Double PLY -> npy <f8; npy <f8 -> PLY double.
    let spec = PlySpec {
        double: true,
        ..PlySpec::new(Enc::Be)
    };
    let dply = write(d.path(), "d.ply", &build_ply(spec, &pos, &nrm, &padded));
    let dnpy = d.path().join("e.npy");
    let info = run(&dply, &dnpy, 4, identity).expect("ply->npy f8");
    assert_eq!(info.npy.as_ref().map(|n| n.descr.as_str()), Some("<f8"));
    assert_eq!(fs::read(&dnpy).expect("read"), npy_bytes(1, "<f8", &pos));
    let back = d.path().join("f.ply");
    let info = run(&dnpy, &back, 4, shift).expect("npy->ply");
    assert_eq!(info, inspect(&back).expect("inspect"));
    let mut want = b"ply\nformat binary_little_endian 1.0\nelement vertex 10\n\
property double x\nproperty double y\nproperty double z\nend_header\n"
        .to_vec();
    want.extend(npy_data("<f8", &shifted(&pos)));
    assert_eq!(fs::read(&back).expect("read"), want);

    // xyz32 -> PLY float, xyz32 -> npy, npy f8 (big-endian) -> xyz32.
    let x = write(d.path(), "g.xyz32", &xyz_bytes(&pos));
    let xply = d.path().join("h.ply");
    let info = run(&x, &xply, 4, identity).expect("xyz->ply");
    assert_eq!(info.precision, Precision::F32);
    let mut want = b"ply\nformat binary_little_endian 1.0\nelement vertex 10\n\
property float x\nproperty float y\nproperty float z\nend_header\n"
        .to_vec();
    want.extend(xyz_bytes(&pos));
    assert_eq!(fs::read(&xply).expect("read"), want);
    let xnpy = d.path().join("i.npy");
    run(&x, &xnpy, 4, identity).expect("xyz->npy");
    assert_eq!(fs::read(&xnpy).expect("read"), npy_bytes(1, "<f4", &pos));
    let bnpy = write(d.path(), "j.npy", &npy_bytes(2, ">f8", &pos));
    let bxyz = d.path().join("k.xyz32");
    let info = run(&bnpy, &bxyz, 4, shift).expect("npy->xyz");
    assert_eq!(info.precision, Precision::F32);
    assert_eq!(read_xyz(&bxyz), shifted(&pos));
}

#[test]
fn empty_files() {
    let d = tmp();
    let mut inputs = vec![
        write(d.path(), "e.xyz32", b""),
        write(d.path(), "e.npy", &npy_bytes(1, "<f8", &[])),
    ];
    for (k, enc) in [Enc::Ascii, Enc::Le, Enc::Be].into_iter().enumerate() {
        let spec = PlySpec {
            vertex_first: k != 1,
            ..PlySpec::new(enc)
        };
        inputs.push(write(
            d.path(),
            &format!("e{k}.ply"),
            &build_ply(spec, &[], &[], &padded),
        ));
    }
    for input in &inputs {
        for ext in ["ply", "npy", "xyz32"] {
            let out = d.path().join(format!("out.{ext}"));
            let f =
                |_: Pts, _: Option<Pts>| -> Result<(), Infallible> { panic!("f called for an empty file") };
            let info = transcode(input, &out, 3, f, |_, _| panic!("progress for empty file"))
                .expect("empty transcode");
            assert_eq!(info.points, 0);
            assert_eq!(inspect(&out).expect("inspect").points, 0);
            if input.extension() == out.extension() {
                assert_eq!(fs::read(&out).expect("read"), fs::read(input).expect("read"));
            }
        }
    }
}

#[test]
fn chunks_of_seven_for_hundred_points() {
    let d = tmp();
    let pos = positions(100);
    let inputs = [
        write(d.path(), "a.xyz32", &xyz_bytes(&pos)),
        write(d.path(), "b.npy", &npy_bytes(1, "<f8", &pos)),
        write(
            d.path(),
            "c.ply",
            &build_ply(PlySpec::new(Enc::Ascii), &pos, &[], &padded),
        ),
        write(
            d.path(),
            "d.ply",
            &build_ply(PlySpec::new(Enc::Be), &pos, &[], &padded),
        ),
    ];
    for input in &inputs {
        let out = d.path().join("out.xyz32");
        let mut sizes = Vec::new();
        let mut calls = Vec::new();
        transcode(
            input,
            &out,
            7,
            |p: Pts, _: Option<Pts>| {
                sizes.push(p.len());
                shift(p, None)
            },
            |done, total| calls.push((done, total)),
        )
        .expect("chunked");
        let mut want: Vec<usize> = vec![7; 14];
        want.push(2);
        assert_eq!(sizes, want);
        let want_calls: Vec<(u64, u64)> = (1..=15).map(|k| ((k * 7).min(100), 100)).collect();
        assert_eq!(calls, want_calls);
        assert_eq!(read_xyz(&out), shifted(&pos));
    }
    // chunk_points 0 behaves as 1.
    let out = d.path().join("z.npy");
    let mut n = 0;
    run(&inputs[0], &out, 0, |p: Pts, _: Option<Pts>| {
        assert_eq!(p.len(), 1);
        n += 1;
        Ok::<(), Infallible>(())
    })
    .expect("chunk 0");
    assert_eq!(n, 100);
}

#[test]
fn transform_error_aborts_and_leaves_no_output() {
    let d = tmp();
    let pos = positions(50);
    let spec = PlySpec {
        normals: true,
        ..PlySpec::new(Enc::Le)
    };
    let inputs = [
        write(d.path(), "a.ply", &build_ply(spec, &pos, &normals(50), &padded)),
        write(d.path(), "b.npy", &npy_bytes(1, "<f4", &pos)),
        write(d.path(), "c.xyz32", &xyz_bytes(&pos)),
    ];
    for input in &inputs {
        for out_name in ["o.ply", "o.npy", "o.xyz32"] {
            let out = d.path().join(out_name);
            let mut calls = 0;
            let f = |_: Pts, _: Option<Pts>| {
                calls += 1;
                if calls == 3 {
                    Err(std::io::Error::other("boom"))
                } else {
                    Ok(())
                }
            };
            let err = run(input, &out, 4, f).expect_err("must fail");
            assert!(matches!(&err, TranscodeError::Transform(e) if e.to_string() == "boom"));
            assert!(err.to_string().contains("boom"));
            assert!(std::error::Error::source(&err).is_some());
            assert!(!out.exists());
            assert_eq!(listing(d.path()), vec!["a.ply", "b.npy", "c.xyz32"]);

            fs::write(&out, b"keep me").expect("write");
            let mut calls = 0;
            let f = |_: Pts, _: Option<Pts>| {
                calls += 1;
                if calls == 2 {
                    Err("nope")
                } else {
                    Ok(())
                }
            };
            assert!(matches!(
                run(input, &out, 4, f),
                Err(TranscodeError::Transform("nope"))
            ));
            assert_eq!(fs::read(&out).expect("read"), b"keep me");
            fs::remove_file(&out).expect("rm");
        }
    }
}

#[test]
fn existing_output_is_replaced_on_success() {
    let d = tmp();
    let pos = positions(4);
    let input = write(d.path(), "a.xyz32", &xyz_bytes(&pos));
    let out = write(d.path(), "b.xyz32", b"old content");
    run(&input, &out, 10, identity).expect("ok");
    assert_eq!(read_xyz(&out), pos);
    assert_eq!(listing(d.path()), vec!["a.xyz32", "b.xyz32"]);
}

#[test]
fn same_file_is_refused() {
    let d = tmp();
    let bytes = xyz_bytes(&positions(3));
    let input = write(d.path(), "a.xyz32", &bytes);
    let check = |out: &std::path::Path| {
        let e = run(&input, out, 2, identity).expect_err("same file");
        assert!(
            matches!(&e, TranscodeError::Format(FormatError::SameFile { .. })),
            "{e}"
        );
        assert!(e.to_string().contains("same file"));
        assert_eq!(fs::read(&input).expect("read"), bytes);
    };
    check(&input);
    check(&d.path().join(".").join("a.xyz32"));
    fs::hard_link(&input, d.path().join("hard.xyz32")).expect("hard link");
    check(&d.path().join("hard.xyz32"));
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(&input, d.path().join("sym.xyz32")).expect("symlink");
        check(&d.path().join("sym.xyz32"));
    }
}

#[test]
fn f64_nan_and_infinities_pass_through() {
    let d = tmp();
    let max = f64::from(f32::MAX);
    let vals = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, max, -max, 0.5];
    let want = |got: &[[f32; 3]]| {
        assert_eq!(got.len(), 2);
        let flat: Vec<f32> = got.iter().flatten().copied().collect();
        assert!(flat[0].is_nan(), "{flat:?}");
        assert_eq!(
            &flat[1..],
            &[f32::INFINITY, f32::NEG_INFINITY, f32::MAX, -f32::MAX, 0.5]
        );
    };
    let decode = |b: &[u8], be: bool| -> Vec<[f32; 3]> {
        b.chunks_exact(24)
            .map(|c| {
                let g = |k: usize| {
                    let a: [u8; 8] = c[k..k + 8].try_into().expect("8 bytes");
                    (if be {
                        f64::from_be_bytes(a)
                    } else {
                        f64::from_le_bytes(a)
                    }) as f32
                };
                [g(0), g(8), g(16)]
            })
            .collect()
    };
    let seen = |p: Pts, _: Option<Pts>| -> Result<(), Infallible> {
        want(p);
        Ok(())
    };

    // Binary little-endian PLY.
    let h = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\n\
             property double y\nproperty double z\nend_header\n";
    let mut b = h.as_bytes().to_vec();
    for v in vals {
        b.extend_from_slice(&v.to_le_bytes());
    }
    let input = write(d.path(), "le.ply", &b);
    run(&input, &d.path().join("le_out.ply"), 4, seen).expect("binary ply");
    let out = fs::read(d.path().join("le_out.ply")).expect("read");
    want(&decode(&out[h.len()..], false));
    run(&input, &d.path().join("le.xyz32"), 1, identity).expect("to xyz32");
    want(&read_xyz(&d.path().join("le.xyz32")));

    // ASCII PLY.
    let h = "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\n\
             property double z\nend_header\n";
    let body = format!("nan inf -inf\n{max:e} {:e} 0.5\n", -max);
    let input = write(d.path(), "a.ply", format!("{h}{body}").as_bytes());
    run(&input, &d.path().join("a_out.ply"), 4, seen).expect("ascii ply");
    let text = fs::read_to_string(d.path().join("a_out.ply")).expect("read");
    let toks: Vec<f64> = text[h.len()..]
        .split_whitespace()
        .map(|t| t.parse().expect("number"))
        .collect();
    want(&[
        [toks[0] as f32, toks[1] as f32, toks[2] as f32],
        [toks[3] as f32, toks[4] as f32, toks[5] as f32],
    ]);

    // NPY <f8 and >f8.
    for descr in ["<f8", ">f8"] {
        let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': (2, 3), }}");
        let mut b = npy_header(1, &dict);
        let hlen = b.len();
        for v in vals {
            b.extend_from_slice(&if descr == "<f8" {
                v.to_le_bytes()
            } else {
                v.to_be_bytes()
            });
        }
        let input = write(d.path(), "p.npy", &b);
        run(&input, &d.path().join("p_out.npy"), 2, seen).expect("npy");
        let out = fs::read(d.path().join("p_out.npy")).expect("read");
        want(&decode(&out[hlen..], descr == ">f8"));
    }
}
