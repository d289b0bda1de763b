//! PLY: header parsing, streaming of the vertex element and verbatim copying
//! of everything else, in ASCII, binary little-endian and binary big-endian.

use crate::io::error::show_bytes;
use crate::io::{decode_value, encode_value, f64_to_f32, range_error};
use crate::io::{FileInfo, Format, FormatError, Input, Line, Location};
use crate::io::{Output, PointSource, Precision};
use std::path::Path;

/// Most bytes a PLY header may have.
const MAX_HEADER: usize = 1 << 20;
/// Most bytes one ASCII body line (or one binary vertex record) may have.
const MAX_LINE: usize = 1 << 22;
/// Names of the coordinate properties, in slot order.
const COORD_NAMES: [&str; 6] = ["x", "y", "z", "nx", "ny", "nz"];

/// Encoding of a PLY body, from the `format` line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlyEncoding {
    /// `format ascii 1.0`.
    Ascii,
    /// `format binary_little_endian 1.0`.
    BinaryLittleEndian,
    /// `format binary_big_endian 1.0`.
    BinaryBigEndian,
}

/// A PLY scalar type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ScalarType {
    /// `char` / `int8`.
    Char,
    /// `uchar` / `uint8`.
    UChar,
    /// `short` / `int16`.
    Short,
    /// `ushort` / `uint16`.
    UShort,
    /// `int` / `int32`.
    Int,
    /// `uint` / `uint32`.
    UInt,
    /// `float` / `float32`.
    Float,
    /// `double` / `float64`.
    Double,
}

impl ScalarType {
    /// Parses a type name, including the sized aliases (`int8`, `float32`...).
    pub fn from_name(s: &str) -> Option<ScalarType> {
        Some(match s {
            "char" | "int8" => ScalarType::Char,
            "uchar" | "uint8" => ScalarType::UChar,
            "short" | "int16" => ScalarType::Short,
            "ushort" | "uint16" => ScalarType::UShort,
            "int" | "int32" => ScalarType::Int,
            "uint" | "uint32" => ScalarType::UInt,
            "float" | "float32" => ScalarType::Float,
            "double" | "float64" => ScalarType::Double,
            _ => return None,
        })
    }

    /// The classic name of the type (`uchar`, `float`...).
    pub fn name(self) -> &'static str {
        match self {
            ScalarType::Char => "char",
            ScalarType::UChar => "uchar",
            ScalarType::Short => "short",
            ScalarType::UShort => "ushort",
            ScalarType::Int => "int",
            ScalarType::UInt => "uint",
            ScalarType::Float => "float",
            ScalarType::Double => "double",
        }
    }

    /// Size in bytes in binary files.
    pub fn size(self) -> usize {
        match self {
            ScalarType::Char | ScalarType::UChar => 1,
            ScalarType::Short | ScalarType::UShort => 2,
            ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
            ScalarType::Double => 8,
        }
    }

    /// Whether this is `float` or `double`.
    pub fn is_float(self) -> bool {
        matches!(self, ScalarType::Float | ScalarType::Double)
    }

    /// Range of an integer type.
    fn int_range(self) -> Option<(i64, i64)> {
        Some(match self {
            ScalarType::Char => (i8::MIN.into(), i8::MAX.into()),
            ScalarType::UChar => (0, u8::MAX.into()),
            ScalarType::Short => (i16::MIN.into(), i16::MAX.into()),
            ScalarType::UShort => (0, u16::MAX.into()),
            ScalarType::Int => (i32::MIN.into(), i32::MAX.into()),
            ScalarType::UInt => (0, u32::MAX.into()),
            ScalarType::Float | ScalarType::Double => return None,
        })
    }
}

/// The type of a PLY property.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PropertyKind {
    /// `property <type> <name>`.
    Scalar(ScalarType),
    /// `property list <count type> <item type> <name>`.
    List {
        /// Type of the length prefix (an integer type).
        count: ScalarType,
        /// Type of the items.
        item: ScalarType,
    },
}

/// One property of a PLY element.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PropertyInfo {
    /// The property's name.
    pub name: String,
    /// The property's type.
    pub kind: PropertyKind,
}

/// One element (`element <name> <count>`) of a PLY header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ElementInfo {
    /// The element's name, e.g. `vertex` or `face`.
    pub name: String,
    /// How many instances the body holds.
    pub count: u64,
    /// Its properties, in declaration (and storage) order.
    pub properties: Vec<PropertyInfo>,
}

/// What a PLY header says, beyond [`FileInfo`]'s common fields.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlyInfo {
    /// The body encoding.
    pub encoding: PlyEncoding,
    /// All elements, in file order.
    pub elements: Vec<ElementInfo>,
    /// Text of the `comment` lines.
    pub comments: Vec<String>,
    /// Text of the `obj_info` lines.
    pub obj_info: Vec<String>,
}

/// A coordinate property of the vertex element.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Coord {
    /// Index of the property in the vertex element.
    prop: usize,
    /// 0..3: position x, y, z; 3..6: normal x, y, z.
    slot: usize,
    /// Its type (float or double).
    ty: ScalarType,
}

/// A parsed PLY header.
pub(crate) struct PlyHeader {
    pub(crate) info: PlyInfo,
    /// The header bytes, verbatim, up to and including `end_header\n`.
    raw: Vec<u8>,
    /// Number of header lines.
    lines: u64,
    /// Index of the vertex element.
    vertex: usize,
    /// Coordinate properties, sorted by property index.
    coords: Vec<Coord>,
    has_normals: bool,
    precision: Precision,
}

impl PlyHeader {
    /// The header as a [`FileInfo`].
    pub(crate) fn file_info(&self) -> FileInfo {
        FileInfo {
            format: Format::Ply,
            points: self.info.elements[self.vertex].count,
            precision: self.precision,
            has_normals: self.has_normals,
            data_offset: self.raw.len() as u64,
            ply: Some(self.info.clone()),
            npy: None,
        }
    }
}

/// Strips a trailing `\n` or `\r\n`.
fn trim_eol(b: &[u8]) -> &[u8] {
    let b = b.strip_suffix(b"\n").unwrap_or(b);
    b.strip_suffix(b"\r").unwrap_or(b)
}

/// Reads and validates a PLY header.
pub(crate) fn read_header(inp: &mut Input) -> Result<PlyHeader, FormatError> {
    let path = inp.path.clone();
    let bad = |line: u64, expected: &str, found: String| FormatError::BadHeader {
        path: path.clone(),
        at: Location::Line(line),
        expected: expected.to_string(),
        found,
    };
    let unsupported = |line: u64, what: String, found: String| FormatError::Unsupported {
        path: path.clone(),
        at: Location::Line(line),
        what,
        found,
    };

    let mut raw = Vec::new();
    let magic = inp.read_line(&mut raw, 16)?;
    if !matches!(magic, Line::Read) || trim_eol(&raw) != b"ply" || !raw.ends_with(b"\n") {
        return Err(FormatError::BadMagic {
            path: path.clone(),
            offset: 0,
            expected: "\"ply\" followed by a newline".to_string(),
            found: show_bytes(&raw),
        });
    }

    let mut encoding = None;
    let mut elements: Vec<ElementInfo> = Vec::new();
    let mut element_lines = Vec::new();
    let mut prop_lines: Vec<Vec<u64>> = Vec::new();
    let mut comments = Vec::new();
    let mut obj_info = Vec::new();
    let mut line_no = 1u64;
    loop {
        let start = raw.len();
        line_no += 1;
        match inp.read_line(&mut raw, MAX_HEADER.saturating_sub(start))? {
            Line::Eof => {
                return Err(FormatError::Truncated {
                    path: path.clone(),
                    at: Location::Line(line_no),
                    expected: "more header lines ending with `end_header`".to_string(),
                    found: "end of file".to_string(),
                })
            }
            Line::TooLong => {
                return Err(bad(
                    line_no,
                    &format!("`end_header` within the first {MAX_HEADER} bytes"),
                    "a longer header".to_string(),
                ))
            }
            Line::Read => {}
        }
        let text = String::from_utf8_lossy(trim_eol(&raw[start..])).into_owned();
        let toks: Vec<&str> = text.split_ascii_whitespace().collect();
        let Some(&keyword) = toks.first() else {
            continue;
        };
        let rest = || {
            let r = text.trim_start_matches(|c: char| c.is_ascii_whitespace())[keyword.len()..].to_string();
            r.strip_prefix([' ', '\t']).map(str::to_string).unwrap_or(r)
        };
        match keyword {
            "format" => {
                if encoding.is_some() {
                    return Err(bad(line_no, "a single `format` line", text.clone()));
                }
                if toks.len() != 3 {
                    return Err(bad(line_no, "`format <encoding> 1.0`", format!("`{text}`")));
                }
                encoding = Some(match toks[1] {
                    "ascii" => PlyEncoding::Ascii,
                    "binary_little_endian" => PlyEncoding::BinaryLittleEndian,
                    "binary_big_endian" => PlyEncoding::BinaryBigEndian,
                    other => {
                        return Err(unsupported(
                            line_no,
                            "PLY encoding".to_string(),
                            format!(
                                "`{other}` (expected ascii, binary_little_endian or \
                                 binary_big_endian)"
                            ),
                        ))
                    }
                });
                if toks[2] != "1.0" {
                    return Err(unsupported(
                        line_no,
                        "PLY version".to_string(),
                        format!("`{}` (expected 1.0)", toks[2]),
                    ));
                }
            }
            "comment" => comments.push(rest()),
            "obj_info" => obj_info.push(rest()),
            "element" => {
                if toks.len() != 3 {
                    return Err(bad(line_no, "`element <name> <count>`", format!("`{text}`")));
                }
                let count = toks[2].parse::<u64>().map_err(|_| {
                    bad(
                        line_no,
                        "a non-negative integer element count",
                        format!("`{}`", toks[2]),
                    )
                })?;
                if toks[1] == "vertex" && elements.iter().any(|e| e.name == "vertex") {
                    return Err(bad(
                        line_no,
                        "a single `element vertex`",
                        "a second one".to_string(),
                    ));
                }
                elements.push(ElementInfo {
                    name: toks[1].to_string(),
                    count,
                    properties: Vec::new(),
                });
                element_lines.push(line_no);
                prop_lines.push(Vec::new());
            }
            "property" => {
                let (Some(el), Some(lines)) = (elements.last_mut(), prop_lines.last_mut()) else {
                    return Err(bad(
                        line_no,
                        "an `element` line before the first `property`",
                        format!("`{text}`"),
                    ));
                };
                let type_of = |name: &str, prop: &str| {
                    ScalarType::from_name(name).ok_or_else(|| {
                        unsupported(
                            line_no,
                            format!("type of property `{prop}` in element `{}`", el.name),
                            format!(
                                "`{name}` (expected char, uchar, short, ushort, int, uint, \
                                 float, double or their int8..float64 aliases)"
                            ),
                        )
                    })
                };
                let prop = if toks.get(1) == Some(&"list") {
                    if toks.len() != 5 {
                        return Err(bad(
                            line_no,
                            "`property list <count type> <item type> <name>`",
                            format!("`{text}`"),
                        ));
                    }
                    let count = type_of(toks[2], toks[4])?;
                    let item = type_of(toks[3], toks[4])?;
                    if count.is_float() {
                        return Err(unsupported(
                            line_no,
                            format!("list length type of property `{}`", toks[4]),
                            format!("`{}` (expected an integer type)", toks[2]),
                        ));
                    }
                    PropertyInfo {
                        name: toks[4].to_string(),
                        kind: PropertyKind::List { count, item },
                    }
                } else {
                    if toks.len() != 3 {
                        return Err(bad(line_no, "`property <type> <name>`", format!("`{text}`")));
                    }
                    PropertyInfo {
                        name: toks[2].to_string(),
                        kind: PropertyKind::Scalar(type_of(toks[1], toks[2])?),
                    }
                };
                if el.name == "vertex"
                    && COORD_NAMES.contains(&prop.name.as_str())
                    && el.properties.iter().any(|p| p.name == prop.name)
                {
                    return Err(bad(
                        line_no,
                        &format!("a single vertex property `{}`", prop.name),
                        "a second one".to_string(),
                    ));
                }
                el.properties.push(prop);
                lines.push(line_no);
            }
            "end_header" => {
                if toks.len() != 1 {
                    return Err(bad(line_no, "`end_header` alone", format!("`{text}`")));
                }
                break;
            }
            other => {
                return Err(bad(
                    line_no,
                    "a header keyword (format, comment, obj_info, element, property, end_header)",
                    format!("`{other}`"),
                ))
            }
        }
    }

    let Some(encoding) = encoding else {
        return Err(bad(
            line_no,
            "a `format` line before `end_header`",
            "none".to_string(),
        ));
    };
    let Some(vertex) = elements.iter().position(|e| e.name == "vertex") else {
        let names: Vec<&str> = elements.iter().map(|e| e.name.as_str()).collect();
        return Err(bad(
            line_no,
            "an `element vertex` declaration",
            if names.is_empty() {
                "no elements".to_string()
            } else {
                format!("only elements {}", names.join(", "))
            },
        ));
    };

    let el = &elements[vertex];
    let find = |name: &str| el.properties.iter().position(|p| p.name == name);
    let float_type = |i: usize| match el.properties[i].kind {
        PropertyKind::Scalar(t) if t.is_float() => Some(t),
        _ => None,
    };
    let mut coords = Vec::new();
    for (slot, &name) in COORD_NAMES[..3].iter().enumerate() {
        let Some(i) = find(name) else {
            return Err(FormatError::MissingProperty {
                path: path.clone(),
                at: Location::Line(element_lines[vertex]),
                element: "vertex".to_string(),
                property: name.to_string(),
            });
        };
        let Some(ty) = float_type(i) else {
            let found = match el.properties[i].kind {
                PropertyKind::Scalar(t) => format!("`{}`", t.name()),
                PropertyKind::List { count, item } => {
                    format!("`list {} {}`", count.name(), item.name())
                }
            };
            return Err(unsupported(
                prop_lines[vertex][i],
                format!("type of vertex property `{name}`"),
                format!("{found} (expected float or double)"),
            ));
        };
        coords.push(Coord { prop: i, slot, ty });
    }
    let normals: Vec<Option<(usize, ScalarType)>> = COORD_NAMES[3..]
        .iter()
        .map(|n| find(n).and_then(|i| float_type(i).map(|t| (i, t))))
        .collect();
    let has_normals = normals.iter().all(Option::is_some);
    if has_normals {
        for (k, n) in normals.into_iter().enumerate() {
            if let Some((prop, ty)) = n {
                coords.push(Coord {
                    prop,
                    slot: 3 + k,
                    ty,
                });
            }
        }
    }
    coords.sort_by_key(|c| c.prop);
    let precision = coords
        .iter()
        .find(|c| c.slot == 0)
        .map_or(Precision::F32, |c| precision_of(c.ty));

    Ok(PlyHeader {
        info: PlyInfo {
            encoding,
            elements,
            comments,
            obj_info,
        },
        raw,
        lines: line_no,
        vertex,
        coords,
        has_normals,
        precision,
    })
}

/// Header of a minimal binary little-endian PLY with only x, y, z.
pub(crate) fn minimal_header(points: u64, precision: Precision) -> Vec<u8> {
    let t = float_type_of(precision).name();
    format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {points}\n\
         property {t} x\nproperty {t} y\nproperty {t} z\nend_header\n"
    )
    .into_bytes()
}

/// [`FileInfo`] of a file written with [`minimal_header`].
pub(crate) fn minimal_info(points: u64, precision: Precision) -> FileInfo {
    let t = float_type_of(precision);
    FileInfo {
        format: Format::Ply,
        points,
        precision,
        has_normals: false,
        data_offset: minimal_header(points, precision).len() as u64,
        ply: Some(PlyInfo {
            encoding: PlyEncoding::BinaryLittleEndian,
            elements: vec![ElementInfo {
                name: "vertex".to_string(),
                count: points,
                properties: ["x", "y", "z"]
                    .iter()
                    .map(|n| PropertyInfo {
                        name: n.to_string(),
                        kind: PropertyKind::Scalar(t),
                    })
                    .collect(),
            }],
            comments: Vec::new(),
            obj_info: Vec::new(),
        }),
        npy: None,
    }
}

/// Size of one instance of `el` if it has no list properties.
fn fixed_layout(el: &ElementInfo) -> Option<(usize, Vec<usize>)> {
    let mut offsets = Vec::with_capacity(el.properties.len());
    let mut size = 0;
    for p in &el.properties {
        offsets.push(size);
        match p.kind {
            PropertyKind::Scalar(t) => size += t.size(),
            PropertyKind::List { .. } => return None,
        }
    }
    Some((size, offsets))
}

/// Decodes an integer of type `ty` (floats give -1, which callers reject).
fn decode_int(b: &[u8], ty: ScalarType, be: bool) -> i64 {
    let mut a = [0u8; 4];
    let n = ty.size().min(4);
    a[..n].copy_from_slice(&b[..n]);
    let (two, four) = ([a[0], a[1]], a);
    match (ty, be) {
        (ScalarType::Char, _) => i64::from(a[0] as i8),
        (ScalarType::UChar, _) => i64::from(a[0]),
        (ScalarType::Short, false) => i64::from(i16::from_le_bytes(two)),
        (ScalarType::Short, true) => i64::from(i16::from_be_bytes(two)),
        (ScalarType::UShort, false) => i64::from(u16::from_le_bytes(two)),
        (ScalarType::UShort, true) => i64::from(u16::from_be_bytes(two)),
        (ScalarType::Int, false) => i64::from(i32::from_le_bytes(four)),
        (ScalarType::Int, true) => i64::from(i32::from_be_bytes(four)),
        (ScalarType::UInt, false) => i64::from(u32::from_le_bytes(four)),
        (ScalarType::UInt, true) => i64::from(u32::from_be_bytes(four)),
        (ScalarType::Float | ScalarType::Double, _) => -1,
    }
}

/// The precision of a coordinate of type `ty` (`double` is f64, anything else f32).
fn precision_of(ty: ScalarType) -> Precision {
    match ty {
        ScalarType::Double => Precision::F64,
        _ => Precision::F32,
    }
}

/// The PLY type (`float` or `double`) of coordinates of the given precision.
fn float_type_of(precision: Precision) -> ScalarType {
    match precision {
        Precision::F32 => ScalarType::Float,
        Precision::F64 => ScalarType::Double,
    }
}

/// Reads a list length of type `count` into `buf` (exactly `count.size()` bytes) and
/// rejects a negative one; `what` names the list's property.
fn read_list_len(
    inp: &mut Input,
    buf: &mut [u8],
    count: ScalarType,
    be: bool,
    what: &dyn Fn() -> String,
) -> Result<u64, FormatError> {
    let start = inp.pos;
    inp.read_exact(buf, &|| format!("the list length of {}", what()))?;
    let n = decode_int(buf, count, be);
    if n < 0 {
        return Err(FormatError::InvalidValue {
            path: inp.path.clone(),
            at: Location::Offset(start),
            expected: format!("a non-negative list length for {}", what()),
            found: n.to_string(),
        });
    }
    Ok(n as u64)
}

/// Byte spans of the whitespace-separated tokens of `line`, offset by `base`.
fn tokenize(line: &[u8], base: usize, out: &mut Vec<(usize, usize)>) {
    out.clear();
    let mut i = 0;
    while i < line.len() {
        while i < line.len() && line[i].is_ascii_whitespace() {
            i += 1;
        }
        if i == line.len() {
            break;
        }
        let s = i;
        while i < line.len() && !line[i].is_ascii_whitespace() {
            i += 1;
        }
        out.push((base + s, base + i));
    }
}

/// Parses an ASCII integer token of type `ty`.
fn parse_int(tok: &[u8], ty: ScalarType) -> Option<i64> {
    let (lo, hi) = ty.int_range()?;
    let v = std::str::from_utf8(tok).ok()?.parse::<i64>().ok()?;
    (lo..=hi).contains(&v).then_some(v)
}

/// Why an ASCII coordinate token was refused.
#[derive(Debug, PartialEq, Eq)]
enum BadCoord {
    /// The token is not a number.
    NotANumber,
    /// A double outside the f32 range (see [`f64_to_f32`]).
    OutOfRange,
}

/// Parses an ASCII coordinate token of type float or double.
fn parse_coord(tok: &[u8], ty: ScalarType) -> Result<f32, BadCoord> {
    let s = std::str::from_utf8(tok).map_err(|_| BadCoord::NotANumber)?;
    match ty {
        ScalarType::Double => {
            let v = s.parse::<f64>().map_err(|_| BadCoord::NotANumber)?;
            f64_to_f32(v).ok_or(BadCoord::OutOfRange)
        }
        _ => {
            let v = s.parse::<f32>().map_err(|_| BadCoord::NotANumber)?;
            // A finite token that overflows f32 (e.g. `1e300`) is out of range, not infinity.
            if v.is_infinite() && s.parse::<f64>().is_ok_and(f64::is_finite) {
                return Err(BadCoord::OutOfRange);
            }
            Ok(v)
        }
    }
}

/// Whether an ASCII token is a valid value of type `ty`.
fn valid_token(tok: &[u8], ty: ScalarType) -> bool {
    if ty.is_float() {
        std::str::from_utf8(tok).is_ok_and(|s| s.parse::<f64>().is_ok())
    } else {
        parse_int(tok, ty).is_some()
    }
}

/// Checks the tokens of one ASCII line against `el`'s properties, and
/// records in `prop_tok` the index of each property's first token.
fn check_ascii_record(
    path: &Path,
    line_no: u64,
    el: &ElementInfo,
    buf: &[u8],
    toks: &[(usize, usize)],
    prop_tok: &mut Vec<usize>,
) -> Result<(), FormatError> {
    let invalid = |expected: String, t: (usize, usize)| FormatError::InvalidValue {
        path: path.to_path_buf(),
        at: Location::Line(line_no),
        expected,
        found: format!("`{}`", buf[t.0..t.1].escape_ascii()),
    };
    prop_tok.clear();
    let mut need = 0usize;
    let mut at_least = false;
    for p in &el.properties {
        prop_tok.push(need);
        match p.kind {
            PropertyKind::Scalar(_) => need += 1,
            PropertyKind::List { count, .. } => {
                let Some(&t) = toks.get(need) else {
                    need += 1;
                    at_least = true;
                    break;
                };
                let n = parse_int(&buf[t.0..t.1], count).filter(|&n| n >= 0);
                let Some(n) = n else {
                    return Err(invalid(
                        format!(
                            "a non-negative {} list length for property `{}` (value {})",
                            count.name(),
                            p.name,
                            need + 1
                        ),
                        t,
                    ));
                };
                need = need.saturating_add(1).saturating_add(n as usize);
            }
        }
    }
    if at_least || need != toks.len() {
        return Err(FormatError::TokenCount {
            path: path.to_path_buf(),
            at: Location::Line(line_no),
            expected: format!(
                "{}{need} values for element `{}`",
                if at_least { "at least " } else { "" },
                el.name
            ),
            found: toks.len().to_string(),
        });
    }
    for (i, p) in el.properties.iter().enumerate() {
        let first = prop_tok[i];
        let (ty, range) = match p.kind {
            PropertyKind::Scalar(t) => (t, first..first + 1),
            PropertyKind::List { item, .. } => {
                let end = prop_tok.get(i + 1).copied().unwrap_or(toks.len());
                (item, first + 1..end)
            }
        };
        for k in range {
            let t = toks[k];
            if !valid_token(&buf[t.0..t.1], ty) {
                return Err(invalid(
                    format!(
                        "a {} value for property `{}` (value {})",
                        ty.name(),
                        p.name,
                        k + 1
                    ),
                    t,
                ));
            }
        }
    }
    Ok(())
}

/// Streams a PLY file: elements before the vertices, the vertices in chunks,
/// and the elements after them.
pub(crate) struct PlySource {
    hdr: PlyHeader,
    /// Last line read (ASCII).
    line: u64,
    /// Vertices read so far.
    done: u64,
    /// Raw records (binary) or lines (ASCII) of the current chunk.
    raw: Vec<u8>,
    /// Byte spans in `raw` of each coordinate of each record of the chunk,
    /// in record order, then in `hdr.coords` order.
    spans: Vec<(usize, usize)>,
    tokens: Vec<(usize, usize)>,
    prop_tok: Vec<usize>,
    pos: Vec<[f32; 3]>,
    nrm: Vec<[f32; 3]>,
    /// Record size and property offsets, if vertices have no list property.
    fixed: Option<(usize, Vec<usize>)>,
    text: String,
}

impl PlySource {
    /// A source positioned right after the header.
    pub(crate) fn new(hdr: PlyHeader) -> PlySource {
        let fixed = fixed_layout(&hdr.info.elements[hdr.vertex]);
        PlySource {
            line: hdr.lines,
            hdr,
            done: 0,
            raw: Vec::new(),
            spans: Vec::new(),
            tokens: Vec::new(),
            prop_tok: Vec::new(),
            pos: Vec::new(),
            nrm: Vec::new(),
            fixed,
            text: String::new(),
        }
    }

    fn big_endian(&self) -> bool {
        self.hdr.info.encoding == PlyEncoding::BinaryBigEndian
    }

    /// Reads one ASCII line of element `ei` (instance `i`) into `buf`.
    fn next_line(
        &mut self,
        inp: &mut Input,
        buf: &mut Vec<u8>,
        ei: usize,
        i: u64,
    ) -> Result<(), FormatError> {
        let el = &self.hdr.info.elements[ei];
        match inp.read_line(buf, MAX_LINE)? {
            Line::Read => {
                self.line += 1;
                Ok(())
            }
            Line::Eof => Err(FormatError::Truncated {
                path: inp.path.clone(),
                at: Location::Line(self.line + 1),
                expected: format!("{} lines for element `{}`", el.count, el.name),
                found: format!("end of file after {i} of them"),
            }),
            Line::TooLong => Err(FormatError::Unsupported {
                path: inp.path.clone(),
                at: Location::Line(self.line + 1),
                what: "line length".to_string(),
                found: format!("more than {MAX_LINE} bytes"),
            }),
        }
    }

    /// Reads (and copies to `out`, if given) every instance of element `ei`.
    fn copy_element(
        &mut self,
        inp: &mut Input,
        ei: usize,
        out: Option<&mut Output>,
    ) -> Result<(), FormatError> {
        if self.hdr.info.encoding == PlyEncoding::Ascii {
            self.copy_ascii_element(inp, ei, out)
        } else {
            self.copy_binary_element(inp, ei, out)
        }
    }

    fn copy_ascii_element(
        &mut self,
        inp: &mut Input,
        ei: usize,
        mut out: Option<&mut Output>,
    ) -> Result<(), FormatError> {
        let mut line = Vec::new();
        let mut toks = Vec::new();
        let mut prop_tok = Vec::new();
        for i in 0..self.hdr.info.elements[ei].count {
            line.clear();
            self.next_line(inp, &mut line, ei, i)?;
            tokenize(&line, 0, &mut toks);
            let el = &self.hdr.info.elements[ei];
            check_ascii_record(&inp.path, self.line, el, &line, &toks, &mut prop_tok)?;
            if let Some(o) = out.as_deref_mut() {
                o.write_all(&line)?;
            }
        }
        Ok(())
    }

    fn copy_binary_element(
        &self,
        inp: &mut Input,
        ei: usize,
        mut out: Option<&mut Output>,
    ) -> Result<(), FormatError> {
        let el = &self.hdr.info.elements[ei];
        let be = self.big_endian();
        if let Some((size, _)) = fixed_layout(el) {
            let size = size as u64;
            let start = inp.pos;
            let want = el.count.saturating_mul(size);
            let got = inp.copy(want, out)?;
            if got < want {
                let idx = got / size;
                return Err(FormatError::Truncated {
                    path: inp.path.clone(),
                    at: Location::Offset(start + idx * size),
                    expected: format!(
                        "{size} bytes for element `{}` number {idx} (of {})",
                        el.name, el.count
                    ),
                    found: format!("{} bytes before end of file", got % size),
                });
            }
            return Ok(());
        }
        for i in 0..el.count {
            for p in &el.properties {
                let what = || format!("property `{}` of element `{}` number {i}", p.name, el.name);
                match p.kind {
                    PropertyKind::Scalar(t) => {
                        inp.copy_exact(t.size() as u64, out.as_deref_mut(), &what)?;
                    }
                    PropertyKind::List { count, item } => {
                        let mut b = [0u8; 4];
                        let cb = &mut b[..count.size()];
                        let n = read_list_len(inp, cb, count, be, &what)?;
                        if let Some(o) = out.as_deref_mut() {
                            o.write_all(cb)?;
                        }
                        let items = || format!("the {n} items of {}", what());
                        inp.copy_exact(n * item.size() as u64, out.as_deref_mut(), &items)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Starts a new chunk.
    fn clear_chunk(&mut self, n: usize) {
        self.raw.clear();
        self.spans.clear();
        self.pos.clear();
        self.nrm.clear();
        // Bounded by the chunk size, not by what the header claims.
        self.pos.reserve(n.min(1 << 16));
    }

    /// Stores the coordinates whose spans were just pushed for one record.
    fn take_values(&mut self, vals: [f32; 6]) {
        self.pos.push([vals[0], vals[1], vals[2]]);
        if self.hdr.has_normals {
            self.nrm.push([vals[3], vals[4], vals[5]]);
        }
        self.done += 1;
    }

    fn read_ascii_vertices(&mut self, inp: &mut Input, n: usize) -> Result<(), FormatError> {
        let vi = self.hdr.vertex;
        let mut raw = std::mem::take(&mut self.raw);
        let result = (|| {
            for _ in 0..n {
                let start = raw.len();
                self.next_line(inp, &mut raw, vi, self.done)?;
                tokenize(&raw[start..], start, &mut self.tokens);
                let el = &self.hdr.info.elements[vi];
                check_ascii_record(&inp.path, self.line, el, &raw, &self.tokens, &mut self.prop_tok)?;
                let mut vals = [0f32; 6];
                for c in &self.hdr.coords {
                    let t = self.tokens[self.prop_tok[c.prop]];
                    let tok = &raw[t.0..t.1];
                    vals[c.slot] = match parse_coord(tok, c.ty) {
                        Ok(v) => v,
                        Err(BadCoord::NotANumber) => {
                            return Err(FormatError::InvalidValue {
                                path: inp.path.clone(),
                                at: Location::Line(self.line),
                                expected: format!("a {} coordinate", c.ty.name()),
                                found: format!("`{}`", tok.escape_ascii()),
                            });
                        }
                        Err(BadCoord::OutOfRange) => {
                            let name = &el.properties[c.prop].name;
                            return Err(range_error(
                                &inp.path,
                                Location::Line(self.line),
                                &format!("coordinate `{name}` of vertex number {}", self.done),
                                &format!("`{}`", tok.escape_ascii()),
                            ));
                        }
                    };
                    self.spans.push(t);
                }
                self.take_values(vals);
            }
            Ok(())
        })();
        self.raw = raw;
        result
    }

    fn read_binary_vertices(&mut self, inp: &mut Input, n: usize) -> Result<(), FormatError> {
        let be = self.big_endian();
        let count = self.hdr.info.elements[self.hdr.vertex].count;
        for _ in 0..n {
            let rec = self.raw.len();
            let idx = self.done;
            if let Some((size, offsets)) = &self.fixed {
                self.raw.resize(rec + size, 0);
                inp.read_exact(&mut self.raw[rec..], &|| {
                    format!("vertex number {idx} (of {count})")
                })?;
                self.prop_tok.clear();
                self.prop_tok.extend(offsets.iter().map(|o| rec + o));
            } else {
                self.read_variable_vertex(inp, idx, be)?;
            }
            let mut vals = [0f32; 6];
            for c in &self.hdr.coords {
                let s = self.prop_tok[c.prop];
                let span = (s, s + c.ty.size());
                vals[c.slot] = match decode_value(&self.raw[span.0..span.1], precision_of(c.ty), be) {
                    Ok(v) => v,
                    Err(v) => {
                        // `raw` ends with this record, which ends at `inp.pos`.
                        let offset = inp.pos - (self.raw.len() - s) as u64;
                        let name = &self.hdr.info.elements[self.hdr.vertex].properties[c.prop].name;
                        return Err(range_error(
                            &inp.path,
                            Location::Offset(offset),
                            &format!("coordinate `{name}` of vertex number {idx}"),
                            &format!("{v:e}"),
                        ));
                    }
                };
                self.spans.push(span);
            }
            self.take_values(vals);
        }
        Ok(())
    }

    /// Reads one vertex record with list properties, recording each
    /// property's offset in `prop_tok`.
    fn read_variable_vertex(&mut self, inp: &mut Input, idx: u64, be: bool) -> Result<(), FormatError> {
        let rec = self.raw.len();
        self.prop_tok.clear();
        let el = &self.hdr.info.elements[self.hdr.vertex];
        for p in &el.properties {
            let at = self.raw.len();
            self.prop_tok.push(at);
            let what = || format!("property `{}` of vertex number {idx}", p.name);
            let size = match p.kind {
                PropertyKind::Scalar(t) => t.size(),
                PropertyKind::List { count, item } => {
                    self.raw.resize(at + count.size(), 0);
                    let n = read_list_len(inp, &mut self.raw[at..], count, be, &what)?;
                    (n as usize).saturating_mul(item.size())
                }
            };
            let start = self.raw.len();
            if start - rec + size > MAX_LINE {
                return Err(FormatError::Unsupported {
                    path: inp.path.clone(),
                    at: Location::Offset(inp.pos),
                    what: "vertex record size".to_string(),
                    found: format!("more than {MAX_LINE} bytes in vertex number {idx}"),
                });
            }
            self.raw.resize(start + size, 0);
            inp.read_exact(&mut self.raw[start..], &what)?;
        }
        Ok(())
    }

    /// Checks that nothing but whitespace (ASCII) or nothing at all (binary)
    /// follows the last element.
    fn check_trailing(&mut self, inp: &mut Input, mut out: Option<&mut Output>) -> Result<(), FormatError> {
        if self.hdr.info.encoding != PlyEncoding::Ascii {
            if inp.at_eof()? {
                return Ok(());
            }
            return Err(FormatError::TrailingData {
                path: inp.path.clone(),
                at: Location::Offset(inp.pos),
                found: format!(
                    "{} extra bytes after the last element",
                    inp.len.saturating_sub(inp.pos).max(1)
                ),
            });
        }
        let mut line = Vec::new();
        loop {
            line.clear();
            let r = inp.read_line(&mut line, MAX_LINE)?;
            if matches!(r, Line::Eof) {
                return Ok(());
            }
            self.line += 1;
            if matches!(r, Line::TooLong) || !line.iter().all(u8::is_ascii_whitespace) {
                return Err(FormatError::TrailingData {
                    path: inp.path.clone(),
                    at: Location::Line(self.line),
                    found: format!("{} after the last element", show_bytes(trim_eol(&line))),
                });
            }
            if let Some(o) = out.as_deref_mut() {
                o.write_all(&line)?;
            }
        }
    }
}

impl PointSource for PlySource {
    fn info(&self) -> FileInfo {
        self.hdr.file_info()
    }

    fn begin(&mut self, inp: &mut Input, mut out: Option<&mut Output>) -> Result<(), FormatError> {
        if let Some(o) = out.as_deref_mut() {
            o.write_all(&self.hdr.raw)?;
        }
        for ei in 0..self.hdr.vertex {
            self.copy_element(inp, ei, out.as_deref_mut())?;
        }
        Ok(())
    }

    fn read_chunk(&mut self, inp: &mut Input, n: usize) -> Result<(), FormatError> {
        self.clear_chunk(n);
        if self.hdr.info.encoding == PlyEncoding::Ascii {
            self.read_ascii_vertices(inp, n)
        } else {
            self.read_binary_vertices(inp, n)
        }
    }

    fn points(&mut self) -> (&mut [[f32; 3]], Option<&mut [[f32; 3]]>) {
        let normals = if self.hdr.has_normals {
            Some(&mut self.nrm[..])
        } else {
            None
        };
        (&mut self.pos[..], normals)
    }

    fn write_chunk(&mut self, out: &mut Output) -> Result<(), FormatError> {
        let k = self.hdr.coords.len();
        let value = |j: usize| {
            let (r, c) = (j / k, self.hdr.coords[j % k]);
            let v = if c.slot < 3 {
                self.pos[r][c.slot]
            } else {
                self.nrm[r][c.slot - 3]
            };
            (v, c.ty)
        };
        if self.hdr.info.encoding != PlyEncoding::Ascii {
            let be = self.big_endian();
            for j in 0..self.spans.len() {
                let (v, ty) = value(j);
                let (s, e) = self.spans[j];
                encode_value(v, precision_of(ty), be, &mut self.raw[s..e]);
            }
            return out.write_all(&self.raw);
        }
        use std::fmt::Write as _;
        let mut last = 0;
        for (j, &(s, e)) in self.spans.iter().enumerate() {
            let (v, ty) = value(j);
            out.write_all(&self.raw[last..s])?;
            self.text.clear();
            // Writing to a String cannot fail.
            let _ = match ty {
                ScalarType::Double => write!(self.text, "{}", f64::from(v)),
                _ => write!(self.text, "{v}"),
            };
            out.write_all(self.text.as_bytes())?;
            last = e;
        }
        out.write_all(&self.raw[last..])
    }

    fn finish(&mut self, inp: &mut Input, mut out: Option<&mut Output>) -> Result<(), FormatError> {
        for ei in self.hdr.vertex + 1..self.hdr.info.elements.len() {
            self.copy_element(inp, ei, out.as_deref_mut())?;
        }
        self.check_trailing(inp, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write as _;

    fn header_of(text: &str) -> Result<PlyHeader, FormatError> {
        let dir = tempfile::tempdir().map_err(|e| crate::io::error::io_error(Path::new("."), "", e))?;
        let p = dir.path().join("h.ply");
        let mut f = std::fs::File::create(&p).map_err(|e| crate::io::error::io_error(&p, "", e))?;
        f.write_all(text.as_bytes())
            .map_err(|e| crate::io::error::io_error(&p, "", e))?;
        drop(f);
        read_header(&mut Input::open(&p)?)
    }

    #[test]
    fn scalar_type_aliases() {
        assert_eq!(ScalarType::from_name("uint8"), Some(ScalarType::UChar));
        assert_eq!(ScalarType::from_name("float64"), Some(ScalarType::Double));
        assert_eq!(ScalarType::from_name("int64"), None);
        assert_eq!(ScalarType::Short.size(), 2);
    }

    #[test]
    fn header_keeps_comments_and_finds_normals() {
        let h = header_of(
            "ply\r\nformat binary_big_endian 1.0\r\ncomment made  by hand\r\nobj_info v1\r\n\
             element face 1\r\nproperty list uchar int vertex_indices\r\n\
             element vertex 2\r\nproperty double x\r\nproperty float nx\r\nproperty float y\r\n\
             property float z\r\nproperty float ny\r\nproperty float nz\r\nend_header\r\n",
        );
        let Ok(h) = h else {
            panic!("header rejected: {:?}", h.err());
        };
        assert_eq!(h.info.comments, vec!["made  by hand".to_string()]);
        assert_eq!(h.info.obj_info, vec!["v1".to_string()]);
        assert_eq!(h.vertex, 1);
        assert!(h.has_normals);
        assert_eq!(h.precision, Precision::F64);
        let slots: Vec<usize> = h.coords.iter().map(|c| c.slot).collect();
        assert_eq!(slots, vec![0, 3, 1, 2, 4, 5]);
        assert_eq!(h.lines, 14);
    }

    #[test]
    fn partial_or_integer_normals_are_extra_properties() {
        let h = header_of(
            "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n\
             property float z\nproperty float nx\nproperty float ny\nproperty int nz\nend_header\n",
        );
        assert!(h.is_ok_and(|h| !h.has_normals && h.coords.len() == 3));
    }

    #[test]
    fn ascii_record_checks() {
        let el = ElementInfo {
            name: "face".into(),
            count: 1,
            properties: vec![
                PropertyInfo {
                    name: "vertex_indices".into(),
                    kind: PropertyKind::List {
                        count: ScalarType::UChar,
                        item: ScalarType::Int,
                    },
                },
                PropertyInfo {
                    name: "flag".into(),
                    kind: PropertyKind::Scalar(ScalarType::UChar),
                },
            ],
        };
        let check = |line: &[u8]| {
            let mut toks = Vec::new();
            tokenize(line, 0, &mut toks);
            check_ascii_record(Path::new("t.ply"), 9, &el, line, &toks, &mut Vec::new())
        };
        assert!(check(b"3 0 1 2 7\n").is_ok());
        assert!(matches!(check(b"3 0 1 2\n"), Err(FormatError::TokenCount { .. })));
        assert!(matches!(
            check(b"3 0 1 2 7 8\n"),
            Err(FormatError::TokenCount { .. })
        ));
        assert!(matches!(
            check(b"3 0 1 2 256\n"),
            Err(FormatError::InvalidValue { .. })
        ));
        assert!(matches!(check(b"-1 5\n"), Err(FormatError::InvalidValue { .. })));
        let e = check(b"2 0 x 1\n").err().map(|e| e.to_string());
        assert!(e.is_some_and(|m| m.contains("line 9") && m.contains("`x`")));
    }

    #[test]
    fn decode_int_types() {
        assert_eq!(decode_int(&[0xff], ScalarType::Char, false), -1);
        assert_eq!(decode_int(&[0xff], ScalarType::UChar, false), 255);
        assert_eq!(decode_int(&[0, 1], ScalarType::UShort, true), 1);
        assert_eq!(decode_int(&[1, 0, 0, 0], ScalarType::Int, false), 1);
        assert_eq!(
            decode_int(&[0xff, 0xff, 0xff, 0xff], ScalarType::UInt, false),
            i64::from(u32::MAX)
        );
    }
}
