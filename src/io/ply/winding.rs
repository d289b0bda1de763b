//! Reversing the vertex order of PLY faces, for transforms that flip handedness (det < 0):
//! a mirrored mesh whose triangles keep their order turns inside out.
//!
//! The element named `face` is re-wound: its corner list (`vertex_indices` or
//! `vertex_index`) is written in reverse order, and so is every other list of the same face
//! whose length is a whole multiple of the corner count (per-corner data such as MeshLab's
//! `texcoord`, two numbers per corner), corner by corner. Everything else in the record stays
//! byte for byte; in ASCII the separators between the tokens stay where they were.

use super::{decode_int, ElementInfo, PropertyKind};

/// Whether `el` is re-wound: the `face` element with a corner list.
pub(crate) fn corner_list(el: &ElementInfo) -> Option<usize> {
    if el.name != "face" {
        return None;
    }
    el.properties.iter().position(|p| {
        matches!(p.kind, PropertyKind::List { .. })
            && (p.name == "vertex_indices" || p.name == "vertex_index")
    })
}

/// For each item slot `k` of one list of `len` items, the slot whose item goes there when the
/// list holds `corners` corners of `len / corners` items each and their order is reversed.
fn reversed_slot(k: usize, len: usize, corners: usize) -> usize {
    let per = len / corners;
    let (corner, within) = (k / per, k % per);
    (corners - 1 - corner) * per + within
}

/// Whether a list of `len` items is per-corner data of a face with `corners` corners.
fn per_corner(len: usize, corners: usize) -> bool {
    corners > 1 && len > 0 && len % corners == 0
}

/// Appends the ASCII record `line` with its face re-wound to `out`. `toks` are the spans of
/// its tokens and `prop_tok` the index of each property's first token, as
/// `check_ascii_record` left them (so the record is valid).
pub(crate) fn reverse_ascii(
    el: &ElementInfo,
    corners_prop: usize,
    line: &[u8],
    toks: &[(usize, usize)],
    prop_tok: &[usize],
    out: &mut Vec<u8>,
) {
    let list_items = |i: usize| {
        let first = prop_tok[i] + 1;
        let end = prop_tok.get(i + 1).copied().unwrap_or(toks.len());
        (first, end - first)
    };
    let corners = list_items(corners_prop).1;
    // source[k]: the token written in token k's place.
    let mut source: Vec<usize> = (0..toks.len()).collect();
    for (i, p) in el.properties.iter().enumerate() {
        if !matches!(p.kind, PropertyKind::List { .. }) {
            continue;
        }
        let (first, len) = list_items(i);
        if per_corner(len, corners) {
            for k in 0..len {
                source[first + k] = first + reversed_slot(k, len, corners);
            }
        }
    }
    let mut last = 0;
    for (k, t) in toks.iter().enumerate() {
        out.extend_from_slice(&line[last..t.0]);
        let s = toks[source[k]];
        out.extend_from_slice(&line[s.0..s.1]);
        last = t.1;
    }
    out.extend_from_slice(&line[last..]);
}

/// Re-winds the binary record `rec` in place; `offsets` holds the byte offset of each
/// property in it (as `read_variable_record` left them), `be` the byte order.
pub(crate) fn reverse_binary(
    el: &ElementInfo,
    corners_prop: usize,
    rec: &mut [u8],
    offsets: &[usize],
    be: bool,
) {
    let list = |rec: &[u8], i: usize| match el.properties[i].kind {
        PropertyKind::List { count, item } => {
            let o = offsets[i];
            let len = decode_int(&rec[o..], count, be).max(0) as usize;
            Some((o + count.size(), len, item.size()))
        }
        PropertyKind::Scalar(_) => None,
    };
    let Some((_, corners, _)) = list(rec, corners_prop) else {
        return;
    };
    for i in 0..el.properties.len() {
        let Some((start, len, size)) = list(rec, i) else {
            continue;
        };
        if !per_corner(len, corners) {
            continue;
        }
        let items = rec[start..start + len * size].to_vec();
        for k in 0..len {
            let s = reversed_slot(k, len, corners);
            rec[start + k * size..start + (k + 1) * size].copy_from_slice(&items[s * size..(s + 1) * size]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{PropertyInfo, ScalarType};
    use super::*;

    fn face() -> ElementInfo {
        let list = |name: &str, item| PropertyInfo {
            name: name.into(),
            kind: PropertyKind::List {
                count: ScalarType::UChar,
                item,
            },
        };
        ElementInfo {
            name: "face".into(),
            count: 1,
            properties: vec![
                list("texcoord", ScalarType::Float),
                list("vertex_indices", ScalarType::Int),
                PropertyInfo {
                    name: "flags".into(),
                    kind: PropertyKind::Scalar(ScalarType::UChar),
                },
            ],
        }
    }

    #[test]
    fn ascii_faces_reverse_with_their_corner_data_and_keep_spacing() {
        let el = face();
        assert_eq!(corner_list(&el), Some(1));
        let line = b"6 0 0.5  1 1 2 0.25   3 10 11 12 7\r\n";
        let mut toks = Vec::new();
        super::super::ascii::tokenize(line, 0, &mut toks);
        let mut prop_tok = Vec::new();
        super::super::ascii::check_ascii_record(
            std::path::Path::new("t.ply"),
            1,
            &el,
            0,
            line,
            &toks,
            &mut prop_tok,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let mut out = Vec::new();
        reverse_ascii(&el, 1, line, &toks, &prop_tok, &mut out);
        assert_eq!(out, b"6 2 0.25  1 1 0 0.5   3 12 11 10 7\r\n");
    }

    #[test]
    fn binary_faces_reverse_in_place() {
        let el = face();
        let mut rec = vec![4u8];
        for f in [1.0f32, 2.0, 3.0, 4.0] {
            rec.extend_from_slice(&f.to_be_bytes());
        }
        rec.push(2);
        for i in [7i32, 9] {
            rec.extend_from_slice(&i.to_be_bytes());
        }
        rec.push(5);
        // Two corners but texcoord has 4 items: 2 per corner.
        let offsets = [0, 17, 26];
        reverse_binary(&el, 1, &mut rec, &offsets, true);
        let floats: Vec<f32> = rec[1..17]
            .chunks(4)
            .map(|c| f32::from_be_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        assert_eq!(floats, [3.0, 4.0, 1.0, 2.0]);
        assert_eq!(&rec[18..26], &[0, 0, 0, 9, 0, 0, 0, 7]);
        assert_eq!(rec[26], 5);
    }
}
