//! PLY: the header's types, and what the header says about each element: whether it holds
//! coordinates (the vertices; a `camera` pose) and where they are.

mod ascii;
mod body;
mod header;
mod winding;

pub(crate) use body::PlySource;
pub(crate) use header::read_header;

use crate::io::{ChunkKind, FileInfo, Format, Precision};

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

/// A coordinate property of an element.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Coord {
    /// Index of the property in its element.
    pub(crate) prop: usize,
    /// Vertex: 0..3 position x, y, z, 3..6 normal x, y, z. Camera: 0..3 viewpoint,
    /// 3..12 the x, y and z axes.
    pub(crate) slot: usize,
    /// Its type (float or double).
    pub(crate) ty: ScalarType,
}

/// How an element is streamed.
#[derive(Debug, Clone)]
pub(crate) struct Plan {
    /// `None`: copied verbatim.
    pub(crate) kind: Option<ChunkKind>,
    /// Coordinate properties, sorted by property index.
    pub(crate) coords: Vec<Coord>,
    /// Whether a vertex element has normals (camera: always false).
    pub(crate) normals: bool,
    /// F64 if any coordinate is a double.
    pub(crate) stored: Precision,
}

impl Plan {
    /// An element copied verbatim.
    pub(crate) fn copy() -> Plan {
        Plan {
            kind: None,
            coords: Vec::new(),
            normals: false,
            stored: Precision::F32,
        }
    }
}

/// A parsed PLY header.
pub(crate) struct PlyHeader {
    pub(crate) info: PlyInfo,
    /// The header bytes, verbatim, up to and including `end_header\n`.
    pub(crate) raw: Vec<u8>,
    /// Number of header lines.
    pub(crate) lines: u64,
    /// Index of the vertex element.
    pub(crate) vertex: usize,
    /// One plan per element.
    pub(crate) plans: Vec<Plan>,
    /// The type of `x`.
    pub(crate) precision: Precision,
    /// What the transform will leave unchanged (unrecognised camera poses).
    pub(crate) warnings: Vec<String>,
}

impl PlyHeader {
    /// The header as a [`FileInfo`].
    pub(crate) fn file_info(&self) -> FileInfo {
        FileInfo {
            format: Format::Ply,
            points: self.info.elements[self.vertex].count,
            precision: self.precision,
            has_normals: self.plans[self.vertex].normals,
            data_offset: self.raw.len() as u64,
            ply: Some(self.info.clone()),
            npy: None,
            las: None,
            warnings: self.warnings.clone(),
        }
    }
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
        las: None,
        warnings: Vec::new(),
    }
}

/// Size of one instance of `el` if it has no list properties.
pub(crate) fn fixed_layout(el: &ElementInfo) -> Option<(usize, Vec<usize>)> {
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
pub(crate) fn decode_int(b: &[u8], ty: ScalarType, be: bool) -> i64 {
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
pub(crate) fn precision_of(ty: ScalarType) -> Precision {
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

#[cfg(test)]
mod tests {
    use super::ascii::{check_ascii_record, tokenize};
    use super::*;
    use crate::io::{FormatError, Input, Precision};
    use std::io::Write as _;
    use std::path::Path;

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
        assert!(h.plans[1].normals);
        assert_eq!(h.precision, Precision::F64);
        let slots: Vec<usize> = h.plans[1].coords.iter().map(|c| c.slot).collect();
        assert_eq!(slots, vec![0, 3, 1, 2, 4, 5]);
        assert_eq!(h.lines, 14);
    }

    #[test]
    fn partial_or_integer_normals_are_extra_properties() {
        let h = header_of(
            "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n\
             property float z\nproperty float nx\nproperty float ny\nproperty int nz\nend_header\n",
        );
        assert!(h.is_ok_and(|h| !h.plans[h.vertex].normals && h.plans[h.vertex].coords.len() == 3));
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
            check_ascii_record(Path::new("t.ply"), 9, &el, 0, line, &toks, &mut Vec::new())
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
