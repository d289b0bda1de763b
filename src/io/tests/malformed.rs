//! Every malformed input gives its typed error with the offset or line, and
//! leaves no output, no temporary file, an existing output untouched and the
//! input unchanged (checked by `expect_failure`).

use super::common::*;
use crate::io::{inspect, FormatError, Location, TranscodeError};
use std::fs;

/// Checks the error's location and that its message shows it.
fn at(e: &FormatError, loc: Location) {
    assert_eq!(e.location(), Some(loc), "{e}");
    assert!(e.to_string().contains(&loc.to_string()), "{e}");
}

fn contains(e: &FormatError, parts: &[&str]) {
    let m = e.to_string();
    for p in parts {
        assert!(m.contains(p), "message lacks {p:?}: {m}");
    }
}

// ---------- PLY header ----------

const ASCII_HEADER: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n\
property float y\nproperty float z\nproperty uchar red\nelement face 1\n\
property list uchar int vertex_indices\nend_header\n";

/// `ASCII_HEADER` with `from` replaced by `to`.
fn header_with(from: &str, to: &str) -> Vec<u8> {
    assert!(ASCII_HEADER.contains(from));
    let mut s = ASCII_HEADER.replace(from, to);
    s.push_str("1 2 3 4\n5 6 7 8\n9 10 11 12\n3 0 1 2\n");
    s.into_bytes()
}

#[test]
fn ply_ascii_header_parses_as_given() {
    let d = tmp();
    let p = write(d.path(), "ok.ply", &header_with("ply\n", "ply\n"));
    let out = d.path().join("o.ply");
    run(&p, &out, 2, identity).expect("valid file");
    assert_eq!(fs::read(&out).expect("read"), fs::read(&p).expect("read"));
}

#[test]
fn ply_bad_magic() {
    let e = expect_failure("a.ply", b"plyx\nformat ascii 1.0\n", "o.ply");
    assert!(matches!(e, FormatError::BadMagic { .. }), "{e}");
    at(&e, Location::Offset(0));
    contains(&e, &["\"plyx\\n\""]);
    let e = expect_failure("a.ply", b"", "o.npy");
    assert!(matches!(e, FormatError::BadMagic { .. }), "{e}");
    let e = expect_failure("a.ply", b"\x93NUMPY\x01\x00", "o.ply");
    assert!(matches!(e, FormatError::BadMagic { .. }), "{e}");
}

#[test]
fn ply_header_syntax_errors() {
    let cases: [(&str, &str, u64, &[&str]); 7] = [
        ("element vertex 3", "elemnt vertex 3", 3, &["`elemnt`"]),
        ("element vertex 3", "element vertex -3", 3, &["`-3`"]),
        (
            "element vertex 3",
            "element vertex",
            3,
            &["element <name> <count>"],
        ),
        (
            "property float y",
            "property float",
            5,
            &["property <type> <name>"],
        ),
        ("end_header\n", "end_header now\n", 10, &["end_header"]),
        (
            "ply\nformat ascii 1.0\n",
            "ply\nproperty float w\nformat ascii 1.0\n",
            2,
            &["`element`"],
        ),
        (
            "format ascii 1.0\n",
            "format ascii 1.0\nformat ascii 1.0\n",
            3,
            &["single `format`"],
        ),
    ];
    for (from, to, line, parts) in cases {
        let e = expect_failure("h.ply", &header_with(from, to), "o.ply");
        assert!(matches!(e, FormatError::BadHeader { .. }), "{e}");
        at(&e, Location::Line(line));
        contains(&e, parts);
    }
    // No format line: reported at end_header.
    let e = expect_failure("h.ply", &header_with("format ascii 1.0\n", ""), "o.ply");
    assert!(matches!(e, FormatError::BadHeader { .. }), "{e}");
    at(&e, Location::Line(9));
    contains(&e, &["`format`"]);
    // No vertex element.
    let e = expect_failure(
        "h.ply",
        b"ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int v\nend_header\n",
        "o.ply",
    );
    assert!(matches!(e, FormatError::BadHeader { .. }), "{e}");
    contains(&e, &["element vertex", "face"]);
}

#[test]
fn ply_header_without_end_is_truncated() {
    let e = expect_failure(
        "h.ply",
        b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n",
        "o.ply",
    );
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    at(&e, Location::Line(5));
    contains(&e, &["end_header", "end of file"]);
}

#[test]
fn ply_unsupported_header_content() {
    let cases: [(&str, &str, u64, &[&str]); 7] = [
        (
            "property uchar red",
            "property int64 red",
            7,
            &["`int64`", "`red`"],
        ),
        (
            "property float x",
            "property int x",
            4,
            &["`x`", "`int`", "float or double"],
        ),
        ("property float z", "property uint8 z", 6, &["`z`", "`uchar`"]),
        (
            "property float y",
            "property list uchar float y",
            5,
            &["`y`", "list"],
        ),
        (
            "format ascii 1.0",
            "format binary_middle_endian 1.0",
            2,
            &["binary_middle_endian"],
        ),
        ("format ascii 1.0", "format ascii 2.0", 2, &["`2.0`"]),
        (
            "property list uchar int vertex_indices",
            "property list float int vertex_indices",
            9,
            &["`float`", "integer"],
        ),
    ];
    for (from, to, line, parts) in cases {
        let e = expect_failure("u.ply", &header_with(from, to), "o.ply");
        assert!(matches!(e, FormatError::Unsupported { .. }), "{e}");
        at(&e, Location::Line(line));
        contains(&e, parts);
    }
}

#[test]
fn ply_missing_coordinate() {
    for (name, line) in [("x", 3u64), ("y", 3), ("z", 3)] {
        let from = format!("property float {name}\n");
        let e = expect_failure("m.ply", &header_with(&from, ""), "o.xyz32");
        match &e {
            FormatError::MissingProperty {
                element, property, ..
            } => assert_eq!((element.as_str(), property.as_str()), ("vertex", name)),
            other => panic!("{other}"),
        }
        at(&e, Location::Line(line));
        contains(&e, &[&format!("`{name}`")]);
    }
}

// ---------- PLY binary body ----------

fn bin_header(count_type: &str) -> String {
    format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n\
         property float y\nproperty float z\nelement face 1\n\
         property list {count_type} int vertex_indices\nend_header\n"
    )
}

fn bin_vertices() -> Vec<u8> {
    xyz_bytes(&positions(3))
}

fn face(count: u8, idx: &[i32]) -> Vec<u8> {
    let mut b = vec![count];
    for i in idx {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

#[test]
fn ply_binary_valid_baseline() {
    let mut b = bin_header("uchar").into_bytes();
    b.extend(bin_vertices());
    b.extend(face(3, &[0, 1, 2]));
    let d = tmp();
    let p = write(d.path(), "ok.ply", &b);
    run(&p, &d.path().join("o.ply"), 2, identity).expect("valid");
}

#[test]
fn ply_binary_truncated_vertex() {
    let h = bin_header("uchar");
    let mut b = h.clone().into_bytes();
    b.extend(&bin_vertices()[..29]);
    for out in ["o.ply", "o.npy"] {
        let e = expect_failure("t.ply", &b, out);
        assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
        at(&e, Location::Offset(h.len() as u64 + 24));
        contains(&e, &["12 bytes", "vertex number 2", "5 bytes"]);
    }
}

#[test]
fn ply_binary_truncated_faces() {
    let h = bin_header("uchar");
    let base = h.len() as u64 + 36;
    // Items missing.
    let mut b = h.clone().into_bytes();
    b.extend(bin_vertices());
    b.extend(face(3, &[0, 1]));
    let e = expect_failure("t.ply", &b, "o.ply");
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    at(&e, Location::Offset(base + 1));
    contains(&e, &["12 bytes", "vertex_indices", "8 bytes"]);
    // List length missing.
    let mut b = h.into_bytes();
    b.extend(bin_vertices());
    let e = expect_failure("t.ply", &b, "o.xyz32");
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    at(&e, Location::Offset(base));
}

#[test]
fn ply_binary_truncated_fixed_element() {
    let h = "ply\nformat binary_big_endian 1.0\nelement edge 3\nproperty int a\n\
             property int b\nelement vertex 0\nproperty double x\nproperty double y\n\
             property double z\nend_header\n";
    let mut b = h.as_bytes().to_vec();
    b.extend_from_slice(&[0u8; 19]);
    let e = expect_failure("t.ply", &b, "o.ply");
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    at(&e, Location::Offset(h.len() as u64 + 16));
    contains(&e, &["8 bytes for element `edge` number 2", "3 bytes"]);
}

#[test]
fn ply_binary_negative_list_length() {
    let h = bin_header("char");
    let mut b = h.clone().into_bytes();
    b.extend(bin_vertices());
    b.extend(face(0xff, &[0]));
    let e = expect_failure("n.ply", &b, "o.ply");
    assert!(matches!(e, FormatError::InvalidValue { .. }), "{e}");
    at(&e, Location::Offset(h.len() as u64 + 36));
    contains(&e, &["non-negative", "-1"]);
}

#[test]
fn ply_binary_trailing_garbage() {
    let h = bin_header("uchar");
    let mut b = h.clone().into_bytes();
    b.extend(bin_vertices());
    b.extend(face(3, &[0, 1, 2]));
    b.extend_from_slice(b"junk");
    for out in ["o.ply", "o.xyz32"] {
        let e = expect_failure("g.ply", &b, out);
        assert!(matches!(e, FormatError::TrailingData { .. }), "{e}");
        at(&e, Location::Offset(h.len() as u64 + 36 + 13));
        contains(&e, &["4 extra bytes"]);
    }
}

// ---------- PLY ASCII body ----------

fn ascii(body: &str) -> Vec<u8> {
    format!("{ASCII_HEADER}{body}").into_bytes()
}

#[test]
fn ply_ascii_too_few_lines() {
    let e = expect_failure("l.ply", &ascii("1 2 3 4\n5 6 7 8\n"), "o.ply");
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    at(&e, Location::Line(13));
    contains(&e, &["3 lines for element `vertex`", "after 2"]);
    let e = expect_failure("l.ply", &ascii("1 2 3 4\n5 6 7 8\n9 1 1 1\n"), "o.npy");
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    at(&e, Location::Line(14));
    contains(&e, &["`face`"]);
}

#[test]
fn ply_ascii_wrong_token_counts() {
    for (body, line, parts) in [
        (
            "1 2 3 4\n1 2\n9 1 1 1\n3 0 1 2\n",
            12,
            &["4 values", "found 2"][..],
        ),
        (
            "1 2 3 4\n5 6 7 8 9\n9 1 1 1\n3 0 1 2\n",
            12,
            &["4 values", "found 5"],
        ),
        ("1 2 3 4\n\n9 1 1 1\n3 0 1 2\n", 12, &["found 0"]),
        (
            "1 2 3 4\n5 6 7 8\n9 1 1 1\n3 0 1\n",
            14,
            &["4 values for element `face`"],
        ),
        (
            "1 2 3 4\n5 6 7 8\n9 1 1 1\n2 0 1 2\n",
            14,
            &["3 values", "found 4"],
        ),
    ] {
        let e = expect_failure("c.ply", &ascii(body), "o.ply");
        assert!(matches!(e, FormatError::TokenCount { .. }), "{e}");
        at(&e, Location::Line(line));
        contains(&e, parts);
    }
}

#[test]
fn ply_ascii_non_numeric_values() {
    for (body, line, parts) in [
        (
            "1 2 3 4\n5 abc 7 8\n9 1 1 1\n3 0 1 2\n",
            12,
            &["`abc`", "`y`"][..],
        ),
        (
            "1 2 3 4\n5 6 7 1.5\n9 1 1 1\n3 0 1 2\n",
            12,
            &["`1.5`", "uchar", "`red`"],
        ),
        ("1 2 3 4\n5 6 7 256\n9 1 1 1\n3 0 1 2\n", 12, &["`256`"]),
        ("1 2 3 4\n5 6 7 8\n9 1 1 1\n3 0 x 2\n", 14, &["`x`", "int"]),
        (
            "1 2 3 4\n5 6 7 8\n9 1 1 1\nthree 0 1 2\n",
            14,
            &["`three`", "list length"],
        ),
        ("1 2 3 4\n5 6 7 8\n9 1 1 1\n-1\n", 14, &["non-negative", "`-1`"]),
    ] {
        let e = expect_failure("v.ply", &ascii(body), "o.ply");
        assert!(matches!(e, FormatError::InvalidValue { .. }), "{e}");
        at(&e, Location::Line(line));
        contains(&e, parts);
    }
}

#[test]
fn ply_ascii_trailing_garbage() {
    let body = "1 2 3 4\n5 6 7 8\n9 1 1 1\n3 0 1 2\n\nhello\n";
    for out in ["o.ply", "o.xyz32"] {
        let e = expect_failure("g.ply", &ascii(body), out);
        assert!(matches!(e, FormatError::TrailingData { .. }), "{e}");
        at(&e, Location::Line(16));
        contains(&e, &["hello"]);
    }
    // Trailing whitespace only is fine and kept.
    let d = tmp();
    let bytes = ascii("1 2 3 4\n5 6 7 8\n9 1 1 1\n3 0 1 2\n\n  \n");
    let p = write(d.path(), "w.ply", &bytes);
    let out = d.path().join("o.ply");
    run(&p, &out, 2, identity).expect("whitespace tail");
    assert_eq!(fs::read(&out).expect("read"), bytes);
}

// ---------- NPY ----------

const GOOD_DICT: &str = "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 3), }";

/// An NPY file with `dict` (with `from` replaced by `to`) and 3 f4 points.
fn npy_with(from: &str, to: &str) -> (Vec<u8>, u64) {
    assert!(GOOD_DICT.contains(from));
    let dict = GOOD_DICT.replace(from, to);
    let mut b = npy_header(1, &dict);
    b.extend(npy_data("<f4", &positions(3)));
    let pos = dict.find(to).map_or(0, |i| 10 + i as u64);
    (b, pos)
}

#[test]
fn npy_valid_baseline() {
    let d = tmp();
    let (b, _) = npy_with("'<f4'", "'<f4'");
    let p = write(d.path(), "ok.npy", &b);
    run(&p, &d.path().join("o.npy"), 2, identity).expect("valid");
}

#[test]
fn npy_bad_magic_and_version() {
    let e = expect_failure("m.npy", b"\x93NUMPX\x01\x00\x00\x00", "o.npy");
    assert!(matches!(e, FormatError::BadMagic { .. }), "{e}");
    at(&e, Location::Offset(0));
    let e = expect_failure("m.npy", b"", "o.npy");
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    at(&e, Location::Offset(0));
    let (mut b, _) = npy_with("'<f4'", "'<f4'");
    b[6] = 4;
    let e = expect_failure("m.npy", &b, "o.ply");
    assert!(matches!(e, FormatError::Unsupported { .. }), "{e}");
    at(&e, Location::Offset(6));
    contains(&e, &["4.0"]);
}

#[test]
fn npy_truncated_header() {
    let (b, _) = npy_with("'<f4'", "'<f4'");
    let e = expect_failure("t.npy", &b[..40], "o.npy");
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    at(&e, Location::Offset(10));
    contains(&e, &["118 bytes for the NPY header dictionary", "30 bytes"]);
    let e = expect_failure("t.npy", &b[..9], "o.npy");
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    at(&e, Location::Offset(8));
}

#[test]
fn npy_malformed_dicts() {
    for (from, to, parts) in [
        ("'shape': (3, 3), ", "", &["'shape'"][..]),
        ("'descr'", "'extra': 1, 'descr'", &["'extra'"]),
        ("'fortran_order': False", "'fortran_order': Nope", &["True"]),
        (
            "'fortran_order': False",
            "'fortran_order': 0",
            &["'fortran_order'"],
        ),
        ("{'descr'", "['descr'", &["`{`"]),
        ("(3, 3), }", "(3, 3), } trailing", &["padding"]),
        ("(3, 3)", "(3, 3", &["`)`"]),
        ("'descr': '<f4'", "'descr' '<f4'", &["`:`"]),
    ] {
        let (b, _) = npy_with(from, to);
        let e = expect_failure("d.npy", &b, "o.npy");
        assert!(matches!(e, FormatError::BadHeader { .. }), "{to}: {e}");
        let Some(Location::Offset(o)) = e.location() else {
            panic!("no offset: {e}");
        };
        assert!((10..b.len() as u64).contains(&o), "{e}");
        contains(&e, parts);
    }
    // The offset of an unknown key points at it.
    let (b, pos) = npy_with("'descr'", "'extra': 1, 'descr'");
    at(&expect_failure("d.npy", &b, "o.npy"), Location::Offset(pos));
}

#[test]
fn npy_unsupported_dtypes() {
    for (from, to, parts) in [
        ("'<f4'", "'<i4'", &["'<i4'", "dtype"][..]),
        ("'<f4'", "'|f4'", &["'|f4'"]),
        ("'<f4'", "'<f2'", &["'<f2'"]),
        ("'<f4'", "[('x', '<f4'), ('y', '<f4')]", &["structured"]),
    ] {
        let (b, pos) = npy_with(from, to);
        let e = expect_failure("u.npy", &b, "o.npy");
        assert!(matches!(e, FormatError::Unsupported { .. }), "{to}: {e}");
        at(&e, Location::Offset(pos));
        contains(&e, parts);
    }
}

#[test]
fn npy_wrong_shapes() {
    for (to, found) in [
        ("(3,)", "(3,)"),
        ("(3, 4)", "(3, 4)"),
        ("(1, 3, 3)", "(1, 3, 3)"),
        ("()", "()"),
        ("(3)", "3 (not a tuple)"),
        ("'x'", "Str"),
    ] {
        let (b, pos) = npy_with("(3, 3)", to);
        let e = expect_failure("s.npy", &b, "o.xyz32");
        assert!(matches!(e, FormatError::BadShape { .. }), "{to}: {e}");
        at(&e, Location::Offset(pos));
        contains(&e, &["(N, 3)", found]);
    }
}

#[test]
fn npy_truncated_and_trailing_data() {
    let (b, _) = npy_with("'<f4'", "'<f4'");
    let data = 128u64;
    assert_eq!(b.len() as u64, data + 36);
    let e = expect_failure("t.npy", &b[..b.len() - 7], "o.npy");
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    at(&e, Location::Offset(data + 24));
    contains(&e, &["point 2"]);
    let mut long = b.clone();
    long.extend_from_slice(b"xy");
    let e = expect_failure("t.npy", &long, "o.ply");
    assert!(matches!(e, FormatError::TrailingData { .. }), "{e}");
    at(&e, Location::Offset(data + 36));
    contains(&e, &["2 extra bytes"]);
    // inspect sees the same.
    let d = tmp();
    let p = write(d.path(), "t.npy", &b[..b.len() - 7]);
    assert!(matches!(inspect(&p), Err(FormatError::Truncated { .. })));
}

#[test]
fn npy_v3_header_must_be_utf8() {
    let mut dict = GOOD_DICT.as_bytes().to_vec();
    dict.splice(1..1, *b"\xff");
    let dict = unsafe_free_latin1(&dict);
    let mut b = npy_header(3, &dict);
    // npy_header wrote the UTF-8 encoding of U+00FF; put the raw byte back.
    let i = b.windows(2).position(|w| w == [0xc3, 0xbf]).expect("marker");
    b.splice(i..i + 2, [0xff, b' ']);
    let e = expect_failure("u8.npy", &b, "o.npy");
    assert!(matches!(e, FormatError::BadHeader { .. }), "{e}");
    at(&e, Location::Offset(13));
}

fn unsafe_free_latin1(b: &[u8]) -> String {
    b.iter().map(|&c| c as char).collect()
}

// ---------- xyz32 ----------

#[test]
fn xyz32_size_not_multiple_of_12() {
    let b = xyz_bytes(&positions(3));
    for out in ["o.xyz32", "o.ply"] {
        let e = expect_failure("x.xyz32", &b[..25], out);
        assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
        at(&e, Location::Offset(24));
        contains(&e, &["multiple of 12", "1 bytes"]);
    }
    let d = tmp();
    let p = write(d.path(), "x.xyz32", &b[..25]);
    assert!(matches!(inspect(&p), Err(FormatError::Truncated { .. })));
}

// ---------- paths ----------

#[test]
fn unknown_extensions() {
    let d = tmp();
    let good = write(d.path(), "a.xyz32", &xyz_bytes(&positions(2)));
    let bad_in = write(d.path(), "a.txt", b"1 2 3\n");
    let e = run(&bad_in, &d.path().join("o.ply"), 2, identity).expect_err("bad in");
    let TranscodeError::Format(e) = e else {
        panic!("not a format error: {e}");
    };
    assert!(matches!(e, FormatError::UnknownExtension { .. }), "{e}");
    contains(&e, &["a.txt", "`.txt`", ".ply, .npy, .xyz32, .las or .laz"]);
    for name in ["o.txt", "noext"] {
        let e = run(&good, &d.path().join(name), 2, identity).expect_err("bad out");
        assert!(
            matches!(&e, TranscodeError::Format(FormatError::UnknownExtension { .. })),
            "{e}"
        );
        assert!(e.to_string().contains(name));
    }
    assert_eq!(listing(d.path()), vec!["a.txt", "a.xyz32"]);
    assert!(matches!(
        inspect(&bad_in),
        Err(FormatError::UnknownExtension { .. })
    ));
}

#[test]
fn io_errors_name_the_path() {
    let d = tmp();
    let missing = d.path().join("missing.ply");
    let e = run(&missing, &d.path().join("o.ply"), 2, identity).expect_err("missing");
    let TranscodeError::Format(e) = e else {
        panic!("not a format error: {e}");
    };
    assert!(matches!(e, FormatError::Io { .. }), "{e}");
    assert!(std::error::Error::source(&e).is_some());
    contains(&e, &["missing.ply"]);
    assert!(matches!(inspect(&missing), Err(FormatError::Io { .. })));

    let good = write(d.path(), "a.xyz32", &xyz_bytes(&positions(2)));
    let no_dir = d.path().join("nodir").join("o.xyz32");
    let e = run(&good, &no_dir, 2, identity).expect_err("no dir");
    assert!(
        matches!(&e, TranscodeError::Format(FormatError::Io { .. })),
        "{e}"
    );
    assert!(e.to_string().contains("nodir"));
    let e = run(&good, d.path(), 2, identity).expect_err("dir as output");
    assert!(matches!(
        &e,
        TranscodeError::Format(FormatError::UnknownExtension { .. })
    ));
    let sub = d.path().join("sub.ply");
    fs::create_dir(&sub).expect("mkdir");
    let e = run(&good, &sub, 2, identity).expect_err("dir as output");
    assert!(
        matches!(&e, TranscodeError::Format(FormatError::OutputRefused { .. })),
        "{e}"
    );
    assert!(e.to_string().contains("directory"), "{e}");
    assert_eq!(listing(d.path()), vec!["a.xyz32", "sub.ply"]);
}

// ---------- f64 values beyond the f32 range ----------

/// The parts every out-of-f32-range message has.
const OUT_OF_RANGE: [&str; 3] = [
    "outside the f32 range",
    "that vkxform computes in",
    "3.4028235e38",
];

fn out_of_range(e: &FormatError, loc: Location, parts: &[&str]) {
    assert!(matches!(e, FormatError::InvalidValue { .. }), "{e}");
    at(e, loc);
    contains(e, &OUT_OF_RANGE);
    contains(e, parts);
}

/// Binary little-endian PLY of doubles (x red y z): point 0 is in range,
/// point 1 has `bad` in `prop`.
fn ply_le_doubles(bad: f64, prop: usize) -> (Vec<u8>, u64) {
    let h = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\n\
             property uchar red\nproperty double y\nproperty double z\nend_header\n";
    let mut b = h.as_bytes().to_vec();
    for p in 0..2 {
        for k in 0..3 {
            let v = if p == 1 && k == prop {
                bad
            } else {
                (p * 3 + k) as f64
            };
            b.extend_from_slice(&v.to_le_bytes());
            if k == 0 {
                b.push(7);
            }
        }
    }
    let in_rec = [0, 9, 17][prop];
    (b, h.len() as u64 + 25 + in_rec)
}

#[test]
fn ply_binary_double_beyond_f32_range() {
    let (b, off) = ply_le_doubles(1e300, 0);
    for out in ["o.ply", "o.npy", "o.xyz32"] {
        let e = expect_failure("big.ply", &b, out);
        out_of_range(&e, Location::Offset(off), &["1e300", "`x`", "vertex number 1"]);
    }
    let (b, off) = ply_le_doubles(-3.5e38, 1);
    let e = expect_failure("big.ply", &b, "o.ply");
    out_of_range(&e, Location::Offset(off), &["-3.5e38", "`y`", "vertex number 1"]);
    let (b, off) = ply_le_doubles(f64::MAX, 2);
    let e = expect_failure("big.ply", &b, "o.ply");
    out_of_range(&e, Location::Offset(off), &["`z`", "vertex number 1"]);
}

#[test]
fn ply_binary_variable_record_double_beyond_f32_range() {
    let h = "ply\nformat binary_big_endian 1.0\nelement vertex 2\n\
             property list uchar int idx\nproperty double x\nproperty double y\n\
             property double z\nend_header\n";
    let mut b = h.as_bytes().to_vec();
    // Point 0: 2 list items; point 1: 1 item, then z = 1e300.
    b.push(2);
    b.extend_from_slice(&[0u8; 8]);
    for v in [1.0f64, 2.0, 3.0] {
        b.extend_from_slice(&v.to_be_bytes());
    }
    b.push(1);
    b.extend_from_slice(&[0u8; 4]);
    for v in [4.0f64, 5.0, 1e300] {
        b.extend_from_slice(&v.to_be_bytes());
    }
    let off = h.len() as u64 + (1 + 8 + 24) + (1 + 4 + 16);
    let e = expect_failure("var.ply", &b, "o.ply");
    out_of_range(&e, Location::Offset(off), &["1e300", "`z`", "vertex number 1"]);
}

#[test]
fn ply_ascii_double_beyond_f32_range() {
    let h = "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n\
             property double z\nproperty uchar red\nend_header\n";
    for (body, line, parts) in [
        (
            "1 2 3 4\n5 1e300 7 8\n9 1 1 1\n",
            10,
            &["`1e300`", "`y`", "vertex number 1"][..],
        ),
        (
            "1 2 3 4\n5 6 7 8\n9 1 -3.5e38 1\n",
            11,
            &["`-3.5e38`", "`z`", "vertex number 2"],
        ),
    ] {
        let b = format!("{h}{body}").into_bytes();
        for out in ["o.ply", "o.npy"] {
            let e = expect_failure("big.ply", &b, out);
            out_of_range(&e, Location::Line(line), parts);
        }
    }
}

#[test]
fn ply_ascii_float_beyond_f32_range() {
    let h = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
             property float z\nend_header\n";
    let b = format!("{h}1 2 3\n4 5e38 6\n").into_bytes();
    let e = expect_failure("bigf.ply", &b, "o.ply");
    out_of_range(&e, Location::Line(9), &["`5e38`", "`y`", "vertex number 1"]);
}

#[test]
fn npy_f8_beyond_f32_range() {
    for descr in ["<f8", ">f8"] {
        let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': (3, 3), }}");
        let mut b = npy_header(1, &dict);
        let hlen = b.len() as u64;
        let mut vals = [0f64; 9];
        vals[5] = 1e300;
        for v in vals {
            b.extend_from_slice(&if descr == "<f8" {
                v.to_le_bytes()
            } else {
                v.to_be_bytes()
            });
        }
        for out in ["o.npy", "o.ply", "o.xyz32"] {
            let e = expect_failure("big.npy", &b, out);
            out_of_range(&e, Location::Offset(hlen + 5 * 8), &["1e300", "point 1", "z"]);
        }
    }
}
