//! What a transform sees: chunks of coordinates in the precision they are handed over in, and
//! the value codecs that move them between file bytes or text and those chunks.

use crate::io::{FormatError, Location, Precision};
use std::path::Path;

/// A slice of x, y, z triples in the precision a [`Chunk`] hands them over in.
#[derive(Debug)]
pub enum Coords<'a> {
    /// Single-precision triples.
    F32(&'a mut [[f32; 3]]),
    /// Double-precision triples (stored as double and read with [`Arithmetic::AsStored`]).
    F64(&'a mut [[f64; 3]]),
}

impl Coords<'_> {
    /// Number of triples.
    pub fn len(&self) -> usize {
        match self {
            Coords::F32(v) => v.len(),
            Coords::F64(v) => v.len(),
        }
    }

    /// Whether there are no triples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The precision of the triples.
    pub fn precision(&self) -> Precision {
        match self {
            Coords::F32(_) => Precision::F32,
            Coords::F64(_) => Precision::F64,
        }
    }
}

/// What the items of a [`Chunk`] are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ChunkKind {
    /// Points (PLY vertices, NPY rows, xyz32 triples), with normals where the file has them.
    Points,
    /// PLY `camera` poses: the viewpoint in `positions` and three axes per camera in `axes`.
    Camera,
}

/// One chunk of a file's items, for a transform to change in place.
///
/// Points are moved by the whole affine transform; normals are unit vectors that belong to
/// the points; camera axes are unit directions that turn with the rotation part only.
#[derive(Debug)]
pub struct Chunk<'a> {
    /// What the items are.
    pub kind: ChunkKind,
    /// Index of the chunk's first item within its element (points or cameras).
    pub first: u64,
    /// One position per item.
    pub positions: Coords<'a>,
    /// One normal per point, where the file has `nx`, `ny`, `nz` and the output keeps them.
    pub normals: Option<Coords<'a>>,
    /// Three axes (x, y, z) per camera, one after the other; `None` for points.
    pub axes: Option<Coords<'a>>,
}

/// The precision chunks are handed over in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Arithmetic {
    /// As stored: f32 files give [`Coords::F32`], files with any double coordinate
    /// [`Coords::F64`].
    #[default]
    AsStored,
    /// Always f32: doubles are narrowed on reading (a finite value beyond the f32 range is a
    /// [`FormatError::InvalidValue`] naming file and offset or line) and widened on writing.
    F32,
}

impl Arithmetic {
    /// The precision of a chunk of coordinates stored in `stored`.
    pub(crate) fn of(self, stored: Precision) -> Precision {
        match self {
            Arithmetic::AsStored => stored,
            Arithmetic::F32 => Precision::F32,
        }
    }
}

/// One coordinate value as read from a file or held in a chunk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Num {
    F32(f32),
    F64(f64),
}

impl Num {
    /// The value in precision `p`; `Err` with the value when it is finite but beyond the f32
    /// range and `p` is f32 (a plain cast would silently make it infinite).
    pub(crate) fn to(self, p: Precision) -> Result<Num, f64> {
        match (self, p) {
            (Num::F32(v), Precision::F32) => Ok(Num::F32(v)),
            (Num::F32(v), Precision::F64) => Ok(Num::F64(f64::from(v))),
            (Num::F64(v), Precision::F64) => Ok(Num::F64(v)),
            (Num::F64(v), Precision::F32) => {
                if v.is_finite() && v.abs() > f64::from(f32::MAX) {
                    Err(v)
                } else {
                    Ok(Num::F32(v as f32))
                }
            }
        }
    }

    /// The value as f64, for messages.
    pub(crate) fn as_f64(self) -> f64 {
        match self {
            Num::F32(v) => f64::from(v),
            Num::F64(v) => v,
        }
    }
}

/// Decodes a value of precision `p` from the first `p.size()` bytes of `b`.
pub(crate) fn decode_num(b: &[u8], p: Precision, be: bool) -> Num {
    match p {
        Precision::F32 => {
            let a = [b[0], b[1], b[2], b[3]];
            Num::F32(if be {
                f32::from_be_bytes(a)
            } else {
                f32::from_le_bytes(a)
            })
        }
        Precision::F64 => {
            let mut a = [0u8; 8];
            a.copy_from_slice(&b[..8]);
            Num::F64(if be {
                f64::from_be_bytes(a)
            } else {
                f64::from_le_bytes(a)
            })
        }
    }
}

/// Encodes `v` in precision `p` into the first `p.size()` bytes of `dst`; `Err` with the
/// value when it does not fit (see [`Num::to`]).
pub(crate) fn encode_num(v: Num, p: Precision, be: bool, dst: &mut [u8]) -> Result<(), f64> {
    match v.to(p)? {
        Num::F32(x) => dst[..4].copy_from_slice(&if be { x.to_be_bytes() } else { x.to_le_bytes() }),
        Num::F64(x) => dst[..8].copy_from_slice(&if be { x.to_be_bytes() } else { x.to_le_bytes() }),
    }
    Ok(())
}

/// Whether an ASCII number spells infinity (`inf`, `-Infinity`...) rather than overflowing.
fn spells_infinity(s: &str) -> bool {
    let t = s.strip_prefix(['+', '-']).unwrap_or(s);
    t.eq_ignore_ascii_case("inf") || t.eq_ignore_ascii_case("infinity")
}

/// Why an ASCII number was refused.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum BadNumber {
    /// The token is not a number.
    NotANumber,
    /// The number is finite but beyond the range of the precision it is stored in.
    OutOfRange,
}

/// Parses an ASCII number stored in precision `p`. A finite spelling whose value is beyond
/// the range of `p` (`1e400`, or `1e39` for a float) is [`BadNumber::OutOfRange`], never
/// infinity; `inf` and `nan` spelt out pass.
pub(crate) fn parse_num(tok: &[u8], p: Precision) -> Result<Num, BadNumber> {
    let s = std::str::from_utf8(tok).map_err(|_| BadNumber::NotANumber)?;
    let v = match p {
        Precision::F32 => Num::F32(s.parse::<f32>().map_err(|_| BadNumber::NotANumber)?),
        Precision::F64 => Num::F64(s.parse::<f64>().map_err(|_| BadNumber::NotANumber)?),
    };
    if v.as_f64().is_infinite() && !spells_infinity(s) {
        return Err(BadNumber::OutOfRange);
    }
    Ok(v)
}

/// Appends `v` in precision `p` with Rust's shortest round-trip formatting; `Err` with the
/// value when it does not fit (see [`Num::to`]).
pub(crate) fn format_num(v: Num, p: Precision, out: &mut String) -> Result<(), f64> {
    use std::fmt::Write as _;
    // Writing to a String cannot fail.
    let _ = match v.to(p)? {
        Num::F32(x) => write!(out, "{x}"),
        Num::F64(x) => write!(out, "{x}"),
    };
    Ok(())
}

/// A growable buffer of triples in one precision, behind the [`Coords`] of a chunk.
#[derive(Debug)]
pub(crate) enum CoordBuf {
    F32(Vec<[f32; 3]>),
    F64(Vec<[f64; 3]>),
}

impl CoordBuf {
    /// An empty buffer of precision `p`.
    pub(crate) fn new(p: Precision) -> CoordBuf {
        match p {
            Precision::F32 => CoordBuf::F32(Vec::new()),
            Precision::F64 => CoordBuf::F64(Vec::new()),
        }
    }

    pub(crate) fn precision(&self) -> Precision {
        match self {
            CoordBuf::F32(_) => Precision::F32,
            CoordBuf::F64(_) => Precision::F64,
        }
    }

    pub(crate) fn clear(&mut self) {
        match self {
            CoordBuf::F32(v) => v.clear(),
            CoordBuf::F64(v) => v.clear(),
        }
    }

    pub(crate) fn len(&self) -> usize {
        match self {
            CoordBuf::F32(v) => v.len(),
            CoordBuf::F64(v) => v.len(),
        }
    }

    /// Appends a triple already converted to the buffer's precision (see [`Num::to`]).
    pub(crate) fn push(&mut self, t: [Num; 3]) {
        match self {
            CoordBuf::F32(v) => v.push(t.map(|n| match n {
                Num::F32(x) => x,
                Num::F64(x) => x as f32,
            })),
            CoordBuf::F64(v) => v.push(t.map(Num::as_f64)),
        }
    }

    /// Component `k` of triple `i`.
    pub(crate) fn get(&self, i: usize, k: usize) -> Num {
        match self {
            CoordBuf::F32(v) => Num::F32(v[i][k]),
            CoordBuf::F64(v) => Num::F64(v[i][k]),
        }
    }

    pub(crate) fn coords(&mut self) -> Coords<'_> {
        match self {
            CoordBuf::F32(v) => Coords::F32(v),
            CoordBuf::F64(v) => Coords::F64(v),
        }
    }

    /// Decodes whole triples of precision `stored` from `bytes`, converting them to the
    /// buffer's precision. A value that does not fit stops with `Err((k, v))`: `k` is the
    /// value's index in `bytes` (in values), `v` the value.
    pub(crate) fn decode(&mut self, bytes: &[u8], stored: Precision, be: bool) -> Result<(), (usize, f64)> {
        let size = stored.size();
        let p = self.precision();
        for (i, rec) in bytes.chunks_exact(3 * size).enumerate() {
            let mut t = [Num::F32(0.0); 3];
            for (k, c) in rec.chunks_exact(size).enumerate() {
                t[k] = decode_num(c, stored, be).to(p).map_err(|v| (3 * i + k, v))?;
            }
            self.push(t);
        }
        Ok(())
    }

    /// Appends the triples encoded in precision `stored`; a value that does not fit stops
    /// with `Err((k, v))` as in [`CoordBuf::decode`].
    pub(crate) fn encode(&self, stored: Precision, be: bool, out: &mut Vec<u8>) -> Result<(), (usize, f64)> {
        let (start, size) = (out.len(), stored.size());
        out.resize(start + self.len() * 3 * size, 0);
        for (k, dst) in out[start..].chunks_exact_mut(size).enumerate() {
            encode_num(self.get(k / 3, k % 3), stored, be, dst).map_err(|v| (k, v))?;
        }
        Ok(())
    }
}

/// The error for a coordinate that does not fit `limit`: `what` names the coordinate and
/// its item, `found` is the value as shown to the user.
pub(crate) fn range_error(
    path: &Path,
    at: Location,
    limit: Precision,
    what: &str,
    found: &str,
) -> FormatError {
    let (expected, name) = match limit {
        Precision::F32 => (
            format!(
                "{what} within the f32 range (magnitude at most {:e}) that vkxform computes in",
                f32::MAX
            ),
            "f32",
        ),
        Precision::F64 => (
            format!("{what} within the f64 range (magnitude at most {:e})", f64::MAX),
            "f64",
        ),
    };
    FormatError::InvalidValue {
        path: path.to_path_buf(),
        at,
        expected,
        found: format!("{found}, which is outside the {name} range"),
    }
}

/// The error for the `Err((k, v))` of [`CoordBuf::decode`] on triples of precision `stored`
/// read from `path` at byte offset `start`, whose first point has index `first`.
pub(crate) fn triple_range_error(
    path: &Path,
    start: u64,
    stored: Precision,
    first: u64,
    (k, v): (usize, f64),
) -> FormatError {
    let axis = ["x", "y", "z"][k % 3];
    let point = first + (k / 3) as u64;
    range_error(
        path,
        Location::Offset(start + k as u64 * stored.size() as u64),
        Precision::F32,
        &format!("coordinate {axis} (column {}) of point {point}", k % 3),
        &format!("{v:e}"),
    )
}

/// The error for a transformed value that does not fit the f32 property it is written to in
/// the output `path` at `at`.
pub(crate) fn write_range_error(path: &Path, at: Location, what: &str, v: f64) -> FormatError {
    FormatError::InvalidValue {
        path: path.to_path_buf(),
        at,
        expected: format!("{what} within the f32 range of the output after the transform"),
        found: format!("{v:e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triples_round_trip_in_both_byte_orders() {
        let pts = [[1.5f32, -2.0, 3.25], [0.0, 1e-3, -7.0]];
        for stored in [Precision::F32, Precision::F64] {
            for held in [Precision::F32, Precision::F64] {
                for be in [false, true] {
                    let mut a = CoordBuf::new(held);
                    for p in pts {
                        a.push(p.map(Num::F32).map(|n| n.to(held).unwrap_or(n)));
                    }
                    let mut buf = Vec::new();
                    assert_eq!(a.encode(stored, be, &mut buf), Ok(()));
                    assert_eq!(buf.len(), 2 * 3 * stored.size());
                    let mut back = CoordBuf::new(held);
                    assert_eq!(back.decode(&buf, stored, be), Ok(()));
                    assert_eq!(format!("{back:?}"), format!("{a:?}"));
                }
            }
        }
    }

    #[test]
    fn ascii_numbers_beyond_their_range_are_refused() {
        let f = Precision::F32;
        let d = Precision::F64;
        assert_eq!(parse_num(b"1e400", f), Err(BadNumber::OutOfRange));
        assert_eq!(parse_num(b"-1e39", f), Err(BadNumber::OutOfRange));
        assert_eq!(parse_num(b"1e400", d), Err(BadNumber::OutOfRange));
        assert_eq!(parse_num(b"-0.1e310", d), Err(BadNumber::OutOfRange));
        assert_eq!(parse_num(b"1e39", d), Ok(Num::F64(1e39)));
        assert_eq!(parse_num(b"-inf", f), Ok(Num::F32(f32::NEG_INFINITY)));
        assert_eq!(parse_num(b"Infinity", d), Ok(Num::F64(f64::INFINITY)));
        assert!(parse_num(b"nan", f).is_ok_and(|n| n.as_f64().is_nan()));
        assert_eq!(parse_num(b"1e-400", d), Ok(Num::F64(0.0)));
        assert_eq!(parse_num(b"x", d), Err(BadNumber::NotANumber));
        assert_eq!(Num::F64(1e300).to(f), Err(1e300));
        assert_eq!(Num::F64(f64::INFINITY).to(f), Ok(Num::F32(f32::INFINITY)));
    }
}
