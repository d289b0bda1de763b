//! NPY: strict header parsing (versions 1.0, 2.0, 3.0) of `(N, 3)` float32/float64 arrays
//! in either byte order and memory order (C: row by row; Fortran: column by column), and
//! version 1.0 writing.

use crate::io::error::show_bytes;
use crate::io::raw::{Layout, RawSource};
use crate::io::reader::FormatReader;
use crate::io::{Arithmetic, FileInfo, Format, FormatError, Input, Location, Precision};

const MAGIC: &[u8; 6] = b"\x93NUMPY";
/// Largest header dictionary accepted.
const MAX_HEADER: u64 = 1 << 20;

/// What an NPY header says, beyond [`FileInfo`]'s common fields.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NpyInfo {
    /// Format version (major, minor): (1, 0), (2, 0) or (3, 0).
    pub version: (u8, u8),
    /// The dtype descriptor as written, e.g. `<f4`.
    pub descr: String,
    /// Whether the data is stored big-endian.
    pub big_endian: bool,
    /// Whether the array is in Fortran (column) order: all x, then all y, then all z.
    pub fortran_order: bool,
}

/// A parsed NPY header.
pub(crate) struct NpyHeader {
    info: NpyInfo,
    /// Header bytes verbatim (magic to end of dictionary padding).
    raw: Vec<u8>,
    points: u64,
    precision: Precision,
}

/// A value of the header dictionary.
#[derive(Debug, PartialEq)]
enum Value {
    Str(String),
    Bool(bool),
    Int(u64),
    Tuple(Vec<u64>),
    /// A list, i.e. a structured dtype (contents skipped).
    List,
}

/// A parse error: byte index in the dictionary, expected, found.
type ParseError = (usize, String, String);

/// Recursive-descent parser of the Python literal in an NPY header.
struct Parser<'a> {
    b: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn ws(&mut self) {
        while self.i < self.b.len() && matches!(self.b[self.i], b' ' | b'\t' | b'\r' | b'\n') {
            self.i += 1;
        }
    }

    fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }

    fn found(&self) -> String {
        let rest = &self.b[self.i.min(self.b.len())..];
        if rest.is_empty() {
            "end of header".to_string()
        } else {
            show_bytes(&rest[..rest.len().min(16)])
        }
    }

    fn err<T>(&self, expected: &str) -> Result<T, ParseError> {
        Err((self.i, expected.to_string(), self.found()))
    }

    fn eat(&mut self, c: u8, expected: &str) -> Result<(), ParseError> {
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            self.err(expected)
        }
    }

    fn string(&mut self) -> Result<String, ParseError> {
        let Some(q @ (b'\'' | b'"')) = self.peek() else {
            return self.err("a quoted string");
        };
        let start = self.i + 1;
        let Some(len) = self.b[start..].iter().position(|&c| c == q || c == b'\\') else {
            self.i = self.b.len();
            return self.err("a closing quote");
        };
        if self.b[start + len] == b'\\' {
            self.i = start + len;
            return self.err("a string without escapes");
        }
        self.i = start + len + 1;
        Ok(String::from_utf8_lossy(&self.b[start..start + len]).into_owned())
    }

    fn int(&mut self) -> Result<u64, ParseError> {
        let start = self.i;
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.i += 1;
        }
        let digits = std::str::from_utf8(&self.b[start..self.i]).unwrap_or("");
        let Ok(v) = digits.parse::<u64>() else {
            self.i = start;
            return self.err("a non-negative integer");
        };
        if matches!(self.peek(), Some(b'L' | b'l')) {
            self.i += 1;
        }
        Ok(v)
    }

    fn keyword(&mut self, word: &[u8], v: bool) -> Result<Value, ParseError> {
        if self.b[self.i..].starts_with(word) {
            self.i += word.len();
            Ok(Value::Bool(v))
        } else {
            self.err("a value (string, True, False or tuple)")
        }
    }

    fn value(&mut self) -> Result<Value, ParseError> {
        match self.peek() {
            Some(b'\'' | b'"') => self.string().map(Value::Str),
            Some(b'T') => self.keyword(b"True", true),
            Some(b'F') => self.keyword(b"False", false),
            Some(b'0'..=b'9') => self.int().map(Value::Int),
            Some(b'(') => {
                self.i += 1;
                let mut items = Vec::new();
                let mut trailing_comma = false;
                loop {
                    self.ws();
                    if self.peek() == Some(b')') {
                        self.i += 1;
                        break;
                    }
                    if !self.peek().is_some_and(|c| c.is_ascii_digit()) {
                        return self.err("an integer or `)` in a tuple");
                    }
                    items.push(self.int()?);
                    self.ws();
                    trailing_comma = self.peek() == Some(b',');
                    if trailing_comma {
                        self.i += 1;
                    } else {
                        self.eat(b')', "`,` or `)` in a tuple")?;
                        break;
                    }
                }
                Ok(match items.as_slice() {
                    [one] if !trailing_comma => Value::Int(*one),
                    _ => Value::Tuple(items),
                })
            }
            Some(b'[') => {
                // Structured dtype: skip to the matching bracket.
                let mut depth = 0usize;
                let mut quote = None;
                while let Some(c) = self.peek() {
                    self.i += 1;
                    match (quote, c) {
                        (Some(q), c) if c == q => quote = None,
                        (Some(_), _) => {}
                        (None, b'\'' | b'"') => quote = Some(c),
                        (None, b'[' | b'(') => depth += 1,
                        (None, b']' | b')') => {
                            depth = depth.saturating_sub(1);
                            if depth == 0 {
                                return Ok(Value::List);
                            }
                        }
                        (None, _) => {}
                    }
                }
                self.err("a closing `]`")
            }
            _ => self.err("a value (string, True, False or tuple)"),
        }
    }

    /// Parses `{key: value, ...}` followed only by whitespace.
    fn dict(&mut self) -> Result<Vec<(usize, String, usize, Value)>, ParseError> {
        let mut entries: Vec<(usize, String, usize, Value)> = Vec::new();
        self.ws();
        self.eat(b'{', "`{` starting the header dictionary")?;
        loop {
            self.ws();
            if self.peek() == Some(b'}') {
                self.i += 1;
                break;
            }
            let key_at = self.i;
            let key = self.string()?;
            if entries.iter().any(|e| e.1 == key) {
                self.i = key_at;
                return self.err("each key once");
            }
            self.ws();
            self.eat(b':', "`:` after a key")?;
            self.ws();
            let value_at = self.i;
            let value = self.value()?;
            entries.push((key_at, key, value_at, value));
            self.ws();
            if self.peek() == Some(b',') {
                self.i += 1;
            } else {
                self.eat(b'}', "`,` or `}` in the dictionary")?;
                break;
            }
        }
        self.ws();
        if self.i < self.b.len() {
            return self.err("only padding after the dictionary");
        }
        Ok(entries)
    }
}

/// Byte order and precision of a dtype descriptor.
fn parse_descr(d: &str) -> Result<(bool, Precision), String> {
    let (order, kind) = match d.as_bytes().first() {
        Some(b'<' | b'>' | b'=' | b'|') => (d.as_bytes()[0], &d[1..]),
        _ => (b'=', d),
    };
    let precision = match kind {
        "f4" => Precision::F32,
        "f8" => Precision::F64,
        _ => return Err(format!("'{d}' (expected '<f4', '<f8', '>f4' or '>f8')")),
    };
    match order {
        b'<' => Ok((false, precision)),
        b'>' => Ok((true, precision)),
        b'=' => Ok((cfg!(target_endian = "big"), precision)),
        _ => Err(format!(
            "'{d}' (byte order '|' is not meaningful for floats; expected '<' or '>')"
        )),
    }
}

/// The descriptor written for a precision.
pub(crate) fn descr_for(precision: Precision) -> &'static str {
    match precision {
        Precision::F32 => "<f4",
        Precision::F64 => "<f8",
    }
}

/// Reads and validates an NPY header.
pub(crate) fn read_header(inp: &mut Input) -> Result<NpyHeader, FormatError> {
    let path = inp.path.clone();
    let mut raw = vec![0u8; 6];
    let got = inp.read_full(&mut raw)?;
    if got < 6 || raw[..] != MAGIC[..] {
        if MAGIC.starts_with(&raw[..got]) {
            return Err(FormatError::Truncated {
                path,
                at: Location::Offset(0),
                expected: "the 6-byte NPY magic \"\\x93NUMPY\"".to_string(),
                found: format!("{got} bytes before end of file"),
            });
        }
        return Err(FormatError::BadMagic {
            path,
            offset: 0,
            expected: "\"\\x93NUMPY\"".to_string(),
            found: show_bytes(&raw[..got]),
        });
    }
    let mut ver = [0u8; 2];
    inp.read_exact(&mut ver, &|| "the NPY format version".to_string())?;
    raw.extend_from_slice(&ver);
    let (major, minor) = (ver[0], ver[1]);
    if !(1..=3).contains(&major) || minor != 0 {
        return Err(FormatError::Unsupported {
            path,
            at: Location::Offset(6),
            what: "NPY format version".to_string(),
            found: format!("{major}.{minor} (expected 1.0, 2.0 or 3.0)"),
        });
    }
    let header_len = if major == 1 {
        let mut b = [0u8; 2];
        inp.read_exact(&mut b, &|| "the NPY header length".to_string())?;
        raw.extend_from_slice(&b);
        u64::from(u16::from_le_bytes(b))
    } else {
        let mut b = [0u8; 4];
        inp.read_exact(&mut b, &|| "the NPY header length".to_string())?;
        raw.extend_from_slice(&b);
        u64::from(u32::from_le_bytes(b))
    };
    if header_len > MAX_HEADER {
        return Err(FormatError::Unsupported {
            path,
            at: Location::Offset(8),
            what: "NPY header length".to_string(),
            found: format!("{header_len} bytes (at most {MAX_HEADER} supported)"),
        });
    }
    let start = inp.pos;
    let mut dict = Vec::new();
    inp.read_exact_append(&mut dict, header_len, &|| "the NPY header dictionary".to_string())?;
    raw.extend_from_slice(&dict);
    let bad = |i: usize, expected: String, found: String| FormatError::BadHeader {
        path: path.clone(),
        at: Location::Offset(start + i as u64),
        expected,
        found,
    };
    if major == 3 {
        if let Err(e) = std::str::from_utf8(&dict) {
            return Err(bad(
                e.valid_up_to(),
                "UTF-8 text in a version 3.0 header".to_string(),
                "invalid UTF-8".to_string(),
            ));
        }
    }
    let entries = Parser { b: &dict, i: 0 }
        .dict()
        .map_err(|(i, e, f)| bad(i, e, f))?;

    let mut descr = None;
    let mut fortran = None;
    let mut shape = None;
    for (key_at, key, at, value) in entries {
        let at64 = start + at as u64;
        match key.as_str() {
            "descr" => descr = Some((at64, value)),
            "fortran_order" => fortran = Some((at, value)),
            "shape" => shape = Some((at64, value)),
            _ => {
                return Err(bad(
                    key_at,
                    "only the keys 'descr', 'fortran_order' and 'shape'".to_string(),
                    format!("key '{key}'"),
                ))
            }
        }
    }
    let missing = |k: &str| {
        bad(
            dict.len(),
            format!("a '{k}' key in the header dictionary"),
            "a dictionary without it".to_string(),
        )
    };
    let (descr_at, descr) = descr.ok_or_else(|| missing("descr"))?;
    let (fortran_at, fortran) = fortran.ok_or_else(|| missing("fortran_order"))?;
    let (shape_at, shape) = shape.ok_or_else(|| missing("shape"))?;
    let unsupported = |at: u64, what: &str, found: String| FormatError::Unsupported {
        path: path.clone(),
        at: Location::Offset(at),
        what: what.to_string(),
        found,
    };
    let descr = match descr {
        Value::Str(s) => s,
        Value::List => {
            return Err(unsupported(
                descr_at,
                "NPY dtype",
                "a structured dtype (expected '<f4' or '<f8')".to_string(),
            ))
        }
        other => {
            return Err(bad(
                descr_at as usize - start as usize,
                "a dtype string for 'descr'".to_string(),
                format!("{other:?}"),
            ))
        }
    };
    let (big_endian, precision) =
        parse_descr(&descr).map_err(|found| unsupported(descr_at, "NPY dtype", found))?;
    let fortran_order = match fortran {
        Value::Bool(f) => f,
        other => {
            return Err(bad(
                fortran_at,
                "True or False for 'fortran_order'".to_string(),
                format!("{other:?}"),
            ))
        }
    };
    let points = match shape {
        Value::Tuple(dims) if dims.len() == 2 && dims[1] == 3 => dims[0],
        other => {
            let found = match other {
                Value::Tuple(d) if d.len() == 1 => format!("({},)", d[0]),
                Value::Tuple(d) => {
                    let s: Vec<String> = d.iter().map(u64::to_string).collect();
                    format!("({})", s.join(", "))
                }
                Value::Int(n) => format!("{n} (not a tuple)"),
                v => format!("{v:?}"),
            };
            return Err(FormatError::BadShape {
                path,
                at: Location::Offset(shape_at),
                expected: "shape (N, 3)".to_string(),
                found,
            });
        }
    };
    Ok(NpyHeader {
        info: NpyInfo {
            version: (major, minor),
            descr,
            big_endian,
            fortran_order,
        },
        raw,
        points,
        precision,
    })
}

impl NpyHeader {
    fn record_size(&self) -> u64 {
        3 * self.precision.size() as u64
    }

    /// Checks the file size against the header (where the input has a size).
    pub(crate) fn check_size(&self, inp: &Input) -> Result<(), FormatError> {
        let Some(len) = inp.len else {
            return Ok(());
        };
        let data_start = self.raw.len() as u64;
        let rec = self.record_size();
        let avail = len.saturating_sub(data_start);
        let needed = self.points.checked_mul(rec);
        if needed.is_none_or(|n| avail < n) {
            let idx = avail / rec;
            return Err(FormatError::Truncated {
                path: inp.path.clone(),
                at: Location::Offset(data_start + idx * rec),
                expected: format!(
                    "{} points of {rec} bytes after the {data_start}-byte header",
                    self.points
                ),
                found: format!("{avail} bytes of data (point {idx} is missing or incomplete)"),
            });
        }
        let end = data_start + needed.unwrap_or(0);
        if len > end {
            return Err(FormatError::TrailingData {
                path: inp.path.clone(),
                at: Location::Offset(end),
                found: format!("{} extra bytes after the {} points", len - end, self.points),
            });
        }
        Ok(())
    }

    /// The header as a [`FileInfo`].
    pub(crate) fn file_info(&self) -> FileInfo {
        FileInfo {
            format: Format::Npy,
            points: self.points,
            precision: self.precision,
            has_normals: false,
            data_offset: self.raw.len() as u64,
            ply: None,
            npy: Some(self.info.clone()),
            las: None,
            warnings: Vec::new(),
        }
    }
}

/// A version 1.0 (or 2.0 if needed) header for `points` rows of `descr` in C or Fortran
/// order, padded to a multiple of 64 bytes, as numpy writes it.
pub(crate) fn header_bytes(descr: &str, points: u64, fortran: bool) -> Vec<u8> {
    let order = if fortran { "True" } else { "False" };
    let dict = format!("{{'descr': '{descr}', 'fortran_order': {order}, 'shape': ({points}, 3), }}");
    let mut pre = 10;
    if dict.len() + 1 > usize::from(u16::MAX) - 64 {
        pre = 12;
    }
    let total = (pre + dict.len() + 1).div_ceil(64) * 64;
    let hlen = total - pre;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(MAGIC);
    if pre == 10 {
        out.extend_from_slice(&[1, 0]);
        out.extend_from_slice(&(hlen as u16).to_le_bytes());
    } else {
        out.extend_from_slice(&[2, 0]);
        out.extend_from_slice(&(hlen as u32).to_le_bytes());
    }
    out.extend_from_slice(dict.as_bytes());
    out.resize(total - 1, b' ');
    out.push(b'\n');
    out
}

/// [`FileInfo`] of a file written with [`header_bytes`].
pub(crate) fn written_info(points: u64, precision: Precision) -> FileInfo {
    let descr = descr_for(precision);
    FileInfo {
        format: Format::Npy,
        points,
        precision,
        has_normals: false,
        data_offset: header_bytes(descr, points, false).len() as u64,
        ply: None,
        npy: Some(NpyInfo {
            version: (1, 0),
            descr: descr.to_string(),
            big_endian: false,
            fortran_order: false,
        }),
        las: None,
        warnings: Vec::new(),
    }
}

/// Reads the header of an NPY input and checks its size; returns the reader of its points,
/// which keeps the header. Fortran order needs a seekable input (three column streams).
pub(crate) fn source(inp: &mut Input, arithmetic: Arithmetic) -> Result<Box<dyn FormatReader>, FormatError> {
    let hdr = read_header(inp)?;
    if hdr.info.fortran_order && inp.len.is_none() {
        return Err(FormatError::NeedsSeekable {
            path: inp.path.clone(),
            what: "a Fortran-order NPY array (read as three column streams)".to_string(),
        });
    }
    hdr.check_size(inp)?;
    let info = hdr.file_info();
    let layout = if hdr.info.fortran_order {
        Layout::Columns
    } else {
        Layout::Rows
    };
    let trailing = (true, "extra bytes after the last point");
    let be = hdr.info.big_endian;
    Ok(Box::new(RawSource::new(
        info, hdr.raw, layout, be, arithmetic, trailing,
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Vec<(usize, String, usize, Value)>, ParseError> {
        Parser {
            b: s.as_bytes(),
            i: 0,
        }
        .dict()
    }

    #[test]
    fn parses_numpy_style_headers() {
        let e = parse("{'descr': '<f4', 'fortran_order': False, 'shape': (10, 3), }   \n");
        let Ok(e) = e else {
            panic!("rejected: {:?}", e.err());
        };
        assert_eq!(e[0].3, Value::Str("<f4".into()));
        assert_eq!(e[1].3, Value::Bool(false));
        assert_eq!(e[2].3, Value::Tuple(vec![10, 3]));
        let e = parse("{\"shape\":(5L,3L),\"descr\":\"<f8\",\"fortran_order\":True}");
        assert!(e.is_ok_and(|e| e[0].3 == Value::Tuple(vec![5, 3])));
        let e = parse("{'shape': (5,), 'x': (7)}");
        assert!(e.is_ok_and(|e| e[0].3 == Value::Tuple(vec![5]) && e[1].3 == Value::Int(7)));
        let e = parse("{'descr': [('x', '<f4')]}");
        assert!(e.is_ok_and(|e| e[0].3 == Value::List));
    }

    #[test]
    fn rejects_malformed_dicts() {
        for bad in [
            "",
            "'descr': '<f4'",
            "{'descr' '<f4'}",
            "{'descr': '<f4'",
            "{'descr': '<f4'} junk",
            "{'descr': '<f4', 'descr': '<f4'}",
            "{'descr': <f4}",
            "{'shape': (1, x)}",
            "{'descr': 'a\\'b'}",
        ] {
            assert!(parse(bad).is_err(), "accepted {bad:?}");
        }
    }

    #[test]
    fn descr_forms() {
        assert_eq!(parse_descr("<f4"), Ok((false, Precision::F32)));
        assert_eq!(parse_descr(">f8"), Ok((true, Precision::F64)));
        assert_eq!(
            parse_descr("=f4"),
            Ok((cfg!(target_endian = "big"), Precision::F32))
        );
        assert!(parse_descr("|f4").is_err_and(|m| m.contains("'|f4'")));
        assert!(parse_descr("<i4").is_err_and(|m| m.contains("'<i4'")));
    }

    #[test]
    fn written_header_is_aligned_and_parses() {
        for n in [0u64, 7, u64::MAX] {
            let h = header_bytes("<f8", n, false);
            assert_eq!(h.len() % 64, 0);
            assert_eq!(h[h.len() - 1], b'\n');
            assert_eq!(&h[..8], b"\x93NUMPY\x01\x00");
            let dict = std::str::from_utf8(&h[10..]).unwrap_or("");
            let e = parse(dict);
            assert!(e.is_ok_and(|e| e[2].3 == Value::Tuple(vec![n, 3])));
        }
    }
}
