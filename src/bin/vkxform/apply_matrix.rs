//! `--matrix` and `--matrix-file`: a 4x4 affine matrix as the ecosystem writes it, and
//! `--print-matrix`, which shows the composed matrix in both conventions.
//!
//! By default the 16 numbers are the rows of M with p' = M p (column vectors, translation in
//! the last column), as PDAL's `filters.transformation`, numpy, Open3D, trimesh and vkxform's
//! Python package take them. `--row-vectors` reads them as the row-vector convention writes
//! them (p' = p M, translation in the bottom row): the transpose.

use glam::{DMat4, DVec3, DVec4};
use std::path::Path;

/// Which convention the numbers of a matrix follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Convention {
    /// The rows of M, p' = M p (the default).
    ColumnVectors,
    /// The rows of the row-vector matrix, p' = p M (`--row-vectors`).
    RowVectors,
}

impl Convention {
    /// How the convention is named in messages.
    fn describe(self) -> &'static str {
        match self {
            Convention::ColumnVectors => {
                "the rows of M with p' = M p (the default, as PDAL, numpy and Open3D write it)"
            }
            Convention::RowVectors => "the rows of M with p' = p M (--row-vectors)",
        }
    }
}

/// The numbers of a matrix string or text file: commas, whitespace or both between them,
/// `[...]` brackets (also nested rows as numpy prints them, and numpy's `array(...)`), `;`
/// between rows, `#` comments to the end of a line.
fn tokens(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("");
        let line = line.replace("array(", " ");
        for t in line.split(|c: char| c.is_whitespace() || matches!(c, ',' | ';' | '[' | ']' | '(' | ')')) {
            // numpy's repr may end with `dtype=float32)`.
            if !t.is_empty() && !t.starts_with("dtype=") {
                out.push(t.to_string());
            }
        }
    }
    out
}

/// The count error: how many numbers were found, and both conventions.
fn count_error(what: &str, found: usize) -> String {
    format!(
        "{what}: expected 16 numbers (a 4x4 matrix), found {found}: by default the rows of M \
         with p' = M p (translation in the last column, as PDAL, numpy and Open3D write it), \
         with --row-vectors the rows of M with p' = p M (translation in the bottom row)"
    )
}

/// Parses the 16 numbers of a `--matrix` value or a text `--matrix-file`; `what` names the
/// source in errors.
fn numbers(what: &str, text: &str) -> Result<[f64; 16], String> {
    let t = tokens(text);
    if t.len() != 16 {
        return Err(count_error(what, t.len()));
    }
    let mut a = [0f64; 16];
    for (i, (s, v)) in t.iter().zip(a.iter_mut()).enumerate() {
        *v = s
            .parse()
            .map_err(|_| format!("{what}: number {} `{s}` is not a number", i + 1))?;
    }
    Ok(a)
}

/// Checks finiteness and the f32 range, and builds glam's column-vector matrix from 16
/// numbers in `convention`, checking that it is affine; a translation where the other
/// convention keeps it is named as such.
fn to_matrix(what: &str, a: &[f64; 16], convention: Convention) -> Result<DMat4, String> {
    for (i, v) in a.iter().enumerate() {
        if !v.is_finite() {
            return Err(format!("{what}: number {} `{v}` is not finite", i + 1));
        }
        if !(*v as f32).is_finite() {
            return Err(format!("{what}: number {} `{v}` is outside the f32 range", i + 1));
        }
    }
    // Read row by row, `from_cols_array` gives the transpose of what was typed.
    let typed_t = DMat4::from_cols_array(a);
    let m = match convention {
        Convention::ColumnVectors => typed_t.transpose(),
        Convention::RowVectors => typed_t,
    };
    let tol = f64::from(vkxform::AFFINE_TOLERANCE);
    let affine = |m: &DMat4| m.row(3).abs_diff_eq(DVec4::W, tol);
    if !affine(&m) {
        let bottom = m.row(3);
        let (here, there, fix) = match convention {
            Convention::ColumnVectors => (
                "numbers 13, 14, 15, 16 (the bottom row)",
                "numbers 13, 14, 15 (the bottom row), where the row-vector convention (p' = p M) \
                 keeps it: add --row-vectors to read the matrix that way",
                "the translation",
            ),
            Convention::RowVectors => (
                "numbers 4, 8, 12, 16 (the last column)",
                "numbers 4, 8, 12 (the last column), where the default convention (p' = M p, as \
                 PDAL and numpy write it) keeps it: leave out --row-vectors",
                "the translation",
            ),
        };
        let other = match convention {
            Convention::ColumnVectors => typed_t,
            Convention::RowVectors => typed_t.transpose(),
        };
        if affine(&other) {
            return Err(format!(
                "{what}: {here} are {}, {}, {}, {}, expected 0, 0, 0, 1: {fix} sits in {there}",
                bottom.x, bottom.y, bottom.z, bottom.w
            ));
        }
        return Err(format!(
            "{what}: the matrix is not affine: {here} are {}, {}, {}, {}, expected 0, 0, 0, 1 \
             (projective matrices are not supported; numbers read as {})",
            bottom.x,
            bottom.y,
            bottom.z,
            bottom.w,
            convention.describe()
        ));
    }
    // Within tolerance: make the bottom row exact so that composing cannot drift.
    Ok(DMat4::from_cols(
        m.x_axis.truncate().extend(0.0),
        m.y_axis.truncate().extend(0.0),
        m.z_axis.truncate().extend(0.0),
        m.w_axis.truncate().extend(1.0),
    ))
}

/// Parses a `--matrix` value into glam's column-vector matrix.
pub fn parse_matrix(value: &str, convention: Convention) -> Result<DMat4, String> {
    if value.starts_with("--") {
        return Err(format!("--matrix: expected a value, found the option `{value}`"));
    }
    let what = format!("--matrix `{value}`");
    to_matrix(&what, &numbers(&what, value)?, convention)
}

/// Reads a `--matrix-file`: a `.npy` of shape (4, 4) (float32 or float64, either byte order,
/// C or Fortran order), or text (16 numbers, one row a line as PDAL and CloudCompare write
/// them; the separators of `--matrix`).
pub fn read_matrix_file(path: &str, convention: Convention) -> Result<DMat4, String> {
    let what = format!("--matrix-file {path}");
    let bytes = std::fs::read(Path::new(path)).map_err(|e| format!("{what}: {e}"))?;
    let a = if bytes.starts_with(b"\x93NUMPY") {
        npy_matrix(&what, &bytes)?
    } else {
        let text = std::str::from_utf8(&bytes)
            .map_err(|_| format!("{what}: neither a .npy nor text (not UTF-8)"))?;
        numbers(&what, text)?
    };
    to_matrix(&what, &a, convention)
}

/// The 16 numbers of a (4, 4) float `.npy`, in row-major order of the array (`m[i, j]` is
/// number `4 i + j + 1`), whatever its memory order.
fn npy_matrix(what: &str, b: &[u8]) -> Result<[f64; 16], String> {
    let bad = |why: String| format!("{what}: {why}");
    let (len_at, len_size) = match b.get(6) {
        Some(1) => (8, 2),
        Some(2 | 3) => (8, 4),
        v => return Err(bad(format!("unsupported .npy version {v:?}"))),
    };
    let len_bytes = b
        .get(len_at..len_at + len_size)
        .ok_or_else(|| bad("truncated .npy header".into()))?;
    let header_len = len_bytes
        .iter()
        .rev()
        .fold(0usize, |acc, &x| (acc << 8) | usize::from(x));
    let start = len_at + len_size;
    let header = b
        .get(start..start + header_len)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| bad("truncated .npy header".into()))?;
    let field = |key: &str| -> Option<&str> {
        let at = header.find(&format!("'{key}'"))? + key.len() + 2;
        let rest = header[at..].trim_start().strip_prefix(':')?.trim_start();
        Some(rest)
    };
    let descr = field("descr")
        .and_then(|r| r.strip_prefix('\''))
        .and_then(|r| r.split('\'').next())
        .ok_or_else(|| bad("the .npy header has no descr".into()))?;
    let fortran = field("fortran_order").is_some_and(|r| r.starts_with("True"));
    let shape = field("shape")
        .and_then(|r| r.strip_prefix('('))
        .and_then(|r| r.split(')').next())
        .ok_or_else(|| bad("the .npy header has no shape".into()))?;
    let dims: Vec<&str> = shape
        .split(',')
        .map(str::trim)
        .filter(|d| !d.is_empty())
        .collect();
    if dims != ["4", "4"] {
        return Err(bad(format!("the array has shape ({shape}), expected (4, 4)")));
    }
    let (size, big) = match descr {
        "<f8" | "=f8" | "|f8" => (8, false),
        ">f8" => (8, true),
        "<f4" | "=f4" | "|f4" => (4, false),
        ">f4" => (4, true),
        d => {
            return Err(bad(format!(
                "the array's dtype is {d}, expected float32 or float64"
            )))
        }
    };
    let data = &b[start + header_len..];
    if data.len() != 16 * size {
        return Err(bad(format!(
            "the data has {} bytes, expected {} for 16 numbers",
            data.len(),
            16 * size
        )));
    }
    let mut stored = [0f64; 16];
    for (k, c) in data.chunks_exact(size).enumerate() {
        stored[k] = match (size, big) {
            (8, false) => f64::from_le_bytes(c.try_into().unwrap_or_default()),
            (8, true) => f64::from_be_bytes(c.try_into().unwrap_or_default()),
            (_, false) => f64::from(f32::from_le_bytes(c.try_into().unwrap_or_default())),
            (_, true) => f64::from(f32::from_be_bytes(c.try_into().unwrap_or_default())),
        };
    }
    let mut a = [0f64; 16];
    for i in 0..4 {
        for j in 0..4 {
            a[4 * i + j] = if fortran {
                stored[4 * j + i]
            } else {
                stored[4 * i + j]
            };
        }
    }
    Ok(a)
}

/// A number as `--matrix` reads it back exactly.
fn num(v: f64) -> String {
    // `-0` prints as `-0`; it reads back the same, but is noise here.
    if v == 0.0 {
        "0".to_string()
    } else {
        format!("{v}")
    }
}

fn vec3(v: DVec3) -> String {
    format!("({}, {}, {})", num(v.x), num(v.y), num(v.z))
}

/// Rows of `m` as aligned text lines and as one `--matrix` value.
fn rows(m: &DMat4) -> (Vec<String>, String) {
    let cells: Vec<Vec<String>> = (0..4)
        .map(|i| m.row(i).to_array().iter().map(|v| num(*v)).collect())
        .collect();
    let width = cells.iter().flatten().map(String::len).max().unwrap_or(1);
    let lines = cells
        .iter()
        .map(|r| {
            let r: Vec<String> = r.iter().map(|c| format!("{c:>width$}")).collect();
            format!("    [{}]", r.join("  "))
        })
        .collect();
    let flat: Vec<String> = cells.into_iter().flatten().collect();
    (lines, flat.join(" "))
}

/// The text of `--print-matrix`: the composed matrix in both conventions, ready to paste
/// back, and what it does to the unit axes and the origin.
pub fn describe(m: &DMat4, conversions: &[&str]) -> String {
    let mut s = String::new();
    let (cv, cv_flat) = rows(m);
    let (rv, rv_flat) = rows(&m.transpose());
    s.push_str("The transform, composed in the order given:\n\n");
    s.push_str("Column vectors, p' = M p (the default of --matrix; PDAL, numpy, Open3D):\n");
    s.push_str(&cv.join("\n"));
    s.push_str(&format!("\n    --matrix \"{cv_flat}\"\n\n"));
    s.push_str("Row vectors, p' = p M (translation in the bottom row):\n");
    s.push_str(&rv.join("\n"));
    s.push_str(&format!("\n    --row-vectors --matrix \"{rv_flat}\"\n\n"));
    s.push_str("What it does to the origin and the unit axes (as points, and as directions):\n");
    let o = m.transform_point3(DVec3::ZERO);
    s.push_str(&format!("    origin (0, 0, 0) -> {}\n", vec3(o)));
    for (name, axis) in [("x", DVec3::X), ("y", DVec3::Y), ("z", DVec3::Z)] {
        s.push_str(&format!(
            "    {name} {} -> point {}, direction {}\n",
            vec3(axis),
            vec3(m.transform_point3(axis)),
            vec3(m.transform_vector3(axis))
        ));
    }
    let det = m.determinant();
    let hand = if det < 0.0 {
        "flips handedness (a mirror): PLY faces are re-wound"
    } else if det == 0.0 {
        "singular: it flattens space, and files with normals are refused"
    } else {
        "keeps handedness"
    };
    s.push_str(&format!("    determinant {}: {hand}\n", num(det)));
    for c in conversions {
        s.push_str(&format!("    and {c}, which is not a matrix\n"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const RZ: &str = "0 -1 0 0 1 0 0 0 0 0 1 0 0 0 0 1";

    #[test]
    fn pdal_order_rotates_as_pdal_does() {
        let m = parse_matrix(RZ, Convention::ColumnVectors).unwrap();
        assert_eq!(m.transform_point3(DVec3::X), DVec3::Y);
        let r = parse_matrix(RZ, Convention::RowVectors).unwrap();
        assert_eq!(r.transform_point3(DVec3::X), -DVec3::Y);
    }

    #[test]
    fn separators_and_brackets() {
        let want = parse_matrix(RZ, Convention::ColumnVectors).unwrap();
        for s in [
            "0,-1,0,0,1,0,0,0,0,0,1,0,0,0,0,1",
            "0, -1, 0, 0,  1, 0, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1",
            "[0 -1 0 0 1 0 0 0 0 0 1 0 0 0 0 1]",
            "[[ 0. -1.  0.  0.]\n [ 1.  0.  0.  0.]\n [ 0.  0.  1.  0.]\n [ 0.  0.  0.  1.]]",
            "array([[0., -1., 0., 0.], [1., 0., 0., 0.], [0., 0., 1., 0.], [0., 0., 0., 1.]], dtype=float32)",
            "0 -1 0 0; 1 0 0 0; 0 0 1 0; 0 0 0 1",
            "0.0e0\t-1 0 0\n1 0 0 0\n0 0 1 0\n0 0 0 1 # Rz(90)",
        ] {
            assert_eq!(parse_matrix(s, Convention::ColumnVectors), Ok(want), "{s}");
        }
    }

    #[test]
    fn translation_in_the_other_place_is_named() {
        let rows = "1 0 0 5 0 1 0 6 0 0 1 7 0 0 0 1";
        let cols = "1 0 0 0 0 1 0 0 0 0 1 0 5 6 7 1";
        let t = DMat4::from_translation(DVec3::new(5.0, 6.0, 7.0));
        assert_eq!(parse_matrix(rows, Convention::ColumnVectors), Ok(t));
        assert_eq!(parse_matrix(cols, Convention::RowVectors), Ok(t));
        let e = parse_matrix(cols, Convention::ColumnVectors).unwrap_err();
        assert!(e.contains("add --row-vectors"), "{e}");
        let e = parse_matrix(rows, Convention::RowVectors).unwrap_err();
        assert!(e.contains("leave out --row-vectors"), "{e}");
        let e = parse_matrix("1 0 0 0 0 1 0 0 0 0 1 0 0 0 0.5 2", Convention::ColumnVectors).unwrap_err();
        assert!(e.contains("not affine") && e.contains("0.5"), "{e}");
    }

    #[test]
    fn counts_and_values() {
        let e = parse_matrix("1 2 3", Convention::ColumnVectors).unwrap_err();
        assert!(
            e.contains("found 3") && e.contains("--row-vectors") && e.contains("p' = M p"),
            "{e}"
        );
        let e = parse_matrix("1,0,0,0,0,1,0,0,0,0,1,0,0,0,x,1", Convention::ColumnVectors).unwrap_err();
        assert!(e.contains("number 15 `x`"), "{e}");
        let e = parse_matrix("1 0 0 1e39 0 1 0 0 0 0 1 0 0 0 0 1", Convention::ColumnVectors).unwrap_err();
        assert!(e.contains("f32 range"), "{e}");
    }

    #[test]
    fn npy_orders_and_types() {
        let m: [f64; 16] = core::array::from_fn(|k| k as f64 + 0.5);
        let header = |descr: &str, fortran: bool| {
            let mut d = format!(
                "{{'descr': '{descr}', 'fortran_order': {}, 'shape': (4, 4), }}",
                if fortran { "True" } else { "False" }
            );
            while (10 + d.len() + 1) % 64 != 0 {
                d.push(' ');
            }
            d.push('\n');
            let mut b = b"\x93NUMPY\x01\x00".to_vec();
            b.extend_from_slice(&(d.len() as u16).to_le_bytes());
            b.extend_from_slice(d.as_bytes());
            b
        };
        for fortran in [false, true] {
            let order: Vec<f64> = (0..16)
                .map(|k| if fortran { m[4 * (k % 4) + k / 4] } else { m[k] })
                .collect();
            let mut f8 = header("<f8", fortran);
            f8.extend(order.iter().flat_map(|v| v.to_le_bytes()));
            assert_eq!(npy_matrix("t", &f8), Ok(m));
            let mut f4 = header(">f4", fortran);
            f4.extend(order.iter().flat_map(|v| (*v as f32).to_be_bytes()));
            assert_eq!(npy_matrix("t", &f4), Ok(m));
        }
        let mut i8 = header("<i8", false);
        i8.extend([0u8; 128]);
        assert!(npy_matrix("t", &i8).unwrap_err().contains("float32 or float64"));
    }

    #[test]
    fn description_reads_back() {
        let m = parse_matrix("0 -1 0 10 1 0 0 0 0 0 1 0 0 0 0 1", Convention::ColumnVectors).unwrap();
        let d = describe(&m, &[]);
        assert!(
            d.contains("--matrix \"0 -1 0 10 1 0 0 0 0 0 1 0 0 0 0 1\""),
            "{d}"
        );
        assert!(
            d.contains("--row-vectors --matrix \"0 1 0 0 -1 0 0 0 0 0 1 0 10 0 0 1\""),
            "{d}"
        );
        assert!(
            d.contains("x (1, 0, 0) -> point (10, 1, 0), direction (0, 1, 0)"),
            "{d}"
        );
        assert!(d.contains("origin (0, 0, 0) -> (10, 0, 0)"), "{d}");
    }
}
