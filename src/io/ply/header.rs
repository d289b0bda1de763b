//! Reading a PLY header: one function per kind of line, then the checks of the whole, which
//! decide how each element is streamed.

use super::{precision_of, Coord, ElementInfo, Plan, PlyEncoding, PlyHeader, PlyInfo, PropertyInfo};
use super::{PropertyKind, ScalarType};
use crate::io::error::show_bytes;
use crate::io::input::Line;
use crate::io::{ChunkKind, FormatError, Input, Location, Precision};
use std::path::{Path, PathBuf};

/// Most bytes a PLY header may have.
const MAX_HEADER: usize = 1 << 20;
/// Names of the vertex coordinate properties, in slot order.
const VERTEX_COORDS: [&str; 6] = ["x", "y", "z", "nx", "ny", "nz"];
/// Names of the pose properties of a `camera` element, in slot order: the viewpoint, then
/// the x, y and z axes.
const CAMERA_POSE: [&str; 12] = [
    "view_px", "view_py", "view_pz", "x_axisx", "x_axisy", "x_axisz", "y_axisx", "y_axisy", "y_axisz",
    "z_axisx", "z_axisy", "z_axisz",
];

/// Strips a trailing `\n` or `\r\n`.
pub(crate) fn trim_eol(b: &[u8]) -> &[u8] {
    let b = b.strip_suffix(b"\n").unwrap_or(b);
    b.strip_suffix(b"\r").unwrap_or(b)
}

/// The header read so far.
struct Parser {
    path: PathBuf,
    /// The header bytes, verbatim.
    raw: Vec<u8>,
    /// Number of the line last read.
    line: u64,
    encoding: Option<PlyEncoding>,
    elements: Vec<ElementInfo>,
    /// Line of each element's declaration.
    element_lines: Vec<u64>,
    /// Line of each property's declaration, per element.
    prop_lines: Vec<Vec<u64>>,
    comments: Vec<String>,
    obj_info: Vec<String>,
}

/// What one header line was.
enum Step {
    More,
    End,
}

impl Parser {
    fn bad(&self, expected: &str, found: String) -> FormatError {
        FormatError::BadHeader {
            path: self.path.clone(),
            at: Location::Line(self.line),
            expected: expected.to_string(),
            found,
        }
    }

    fn unsupported(&self, what: String, found: String) -> FormatError {
        unsupported(&self.path, self.line, what, found)
    }

    /// The first line must be exactly `ply`.
    fn magic(&mut self, inp: &mut Input) -> Result<(), FormatError> {
        let magic = inp.read_line(&mut self.raw, 16)?;
        self.line = 1;
        let raw = &self.raw;
        if !matches!(magic, Line::Read) || trim_eol(raw) != b"ply" || !raw.ends_with(b"\n") {
            return Err(FormatError::BadMagic {
                path: self.path.clone(),
                offset: 0,
                expected: "\"ply\" followed by a newline".to_string(),
                found: show_bytes(raw),
            });
        }
        Ok(())
    }

    /// Reads the next header line; returns its text without the line end.
    fn next_line(&mut self, inp: &mut Input) -> Result<String, FormatError> {
        let start = self.raw.len();
        self.line += 1;
        match inp.read_line(&mut self.raw, MAX_HEADER.saturating_sub(start))? {
            Line::Eof => Err(FormatError::Truncated {
                path: self.path.clone(),
                at: Location::Line(self.line),
                expected: "more header lines ending with `end_header`".to_string(),
                found: "end of file".to_string(),
            }),
            Line::TooLong => Err(self.bad(
                &format!("`end_header` within the first {MAX_HEADER} bytes"),
                "a longer header".to_string(),
            )),
            Line::Read => Ok(String::from_utf8_lossy(trim_eol(&self.raw[start..])).into_owned()),
        }
    }

    /// Handles one line by its keyword.
    fn line(&mut self, text: &str) -> Result<Step, FormatError> {
        let toks: Vec<&str> = text.split_ascii_whitespace().collect();
        let Some(&keyword) = toks.first() else {
            return Ok(Step::More);
        };
        match keyword {
            "format" => self.format(text, &toks)?,
            "comment" => self.comments.push(rest_of(text, keyword)),
            "obj_info" => self.obj_info.push(rest_of(text, keyword)),
            "element" => self.element(text, &toks)?,
            "property" => self.property(text, &toks)?,
            "end_header" => {
                if toks.len() != 1 {
                    return Err(self.bad("`end_header` alone", format!("`{text}`")));
                }
                return Ok(Step::End);
            }
            other => {
                return Err(self.bad(
                    "a header keyword (format, comment, obj_info, element, property, end_header)",
                    format!("`{other}`"),
                ))
            }
        }
        Ok(Step::More)
    }

    /// `format <encoding> 1.0`, once.
    fn format(&mut self, text: &str, toks: &[&str]) -> Result<(), FormatError> {
        if self.encoding.is_some() {
            return Err(self.bad("a single `format` line", text.to_string()));
        }
        if toks.len() != 3 {
            return Err(self.bad("`format <encoding> 1.0`", format!("`{text}`")));
        }
        self.encoding = Some(match toks[1] {
            "ascii" => PlyEncoding::Ascii,
            "binary_little_endian" => PlyEncoding::BinaryLittleEndian,
            "binary_big_endian" => PlyEncoding::BinaryBigEndian,
            other => {
                return Err(self.unsupported(
                    "PLY encoding".to_string(),
                    format!("`{other}` (expected ascii, binary_little_endian or binary_big_endian)"),
                ))
            }
        });
        if toks[2] != "1.0" {
            return Err(self.unsupported("PLY version".to_string(), format!("`{}` (expected 1.0)", toks[2])));
        }
        Ok(())
    }

    /// `element <name> <count>`; one `vertex` at most.
    fn element(&mut self, text: &str, toks: &[&str]) -> Result<(), FormatError> {
        if toks.len() != 3 {
            return Err(self.bad("`element <name> <count>`", format!("`{text}`")));
        }
        let count = toks[2]
            .parse::<u64>()
            .map_err(|_| self.bad("a non-negative integer element count", format!("`{}`", toks[2])))?;
        if toks[1] == "vertex" && self.elements.iter().any(|e| e.name == "vertex") {
            return Err(self.bad("a single `element vertex`", "a second one".to_string()));
        }
        self.elements.push(ElementInfo {
            name: toks[1].to_string(),
            count,
            properties: Vec::new(),
        });
        self.element_lines.push(self.line);
        self.prop_lines.push(Vec::new());
        Ok(())
    }

    /// `property <type> <name>` or `property list <count type> <item type> <name>`, after
    /// an element; a vertex coordinate once.
    fn property(&mut self, text: &str, toks: &[&str]) -> Result<(), FormatError> {
        let Some(el) = self.elements.last() else {
            return Err(self.bad(
                "an `element` line before the first `property`",
                format!("`{text}`"),
            ));
        };
        let type_of = |name: &str, prop: &str| {
            ScalarType::from_name(name).ok_or_else(|| {
                self.unsupported(
                    format!("type of property `{prop}` in element `{}`", el.name),
                    format!(
                        "`{name}` (expected char, uchar, short, ushort, int, uint, float, double or \
                         their int8..float64 aliases)"
                    ),
                )
            })
        };
        let prop = if toks.get(1) == Some(&"list") {
            if toks.len() != 5 {
                return Err(self.bad(
                    "`property list <count type> <item type> <name>`",
                    format!("`{text}`"),
                ));
            }
            let count = type_of(toks[2], toks[4])?;
            let item = type_of(toks[3], toks[4])?;
            if count.is_float() {
                return Err(self.unsupported(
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
                return Err(self.bad("`property <type> <name>`", format!("`{text}`")));
            }
            PropertyInfo {
                name: toks[2].to_string(),
                kind: PropertyKind::Scalar(type_of(toks[1], toks[2])?),
            }
        };
        if el.name == "vertex"
            && VERTEX_COORDS.contains(&prop.name.as_str())
            && el.properties.iter().any(|p| p.name == prop.name)
        {
            return Err(self.bad(
                &format!("a single vertex property `{}`", prop.name),
                "a second one".to_string(),
            ));
        }
        let line = self.line;
        if let (Some(el), Some(lines)) = (self.elements.last_mut(), self.prop_lines.last_mut()) {
            el.properties.push(prop);
            lines.push(line);
        }
        Ok(())
    }

    /// The checks of the whole header: a format, a vertex element with float x, y, z; then
    /// how each element is streamed.
    fn finish(self) -> Result<PlyHeader, FormatError> {
        let Some(encoding) = self.encoding else {
            return Err(self.bad("a `format` line before `end_header`", "none".to_string()));
        };
        let Some(vertex) = self.elements.iter().position(|e| e.name == "vertex") else {
            let names: Vec<&str> = self.elements.iter().map(|e| e.name.as_str()).collect();
            let found = if names.is_empty() {
                "no elements".to_string()
            } else {
                format!("only elements {}", names.join(", "))
            };
            return Err(self.bad("an `element vertex` declaration", found));
        };
        let mut warnings = Vec::new();
        let mut plans = Vec::with_capacity(self.elements.len());
        for (i, el) in self.elements.iter().enumerate() {
            plans.push(if i == vertex {
                self.vertex_plan(vertex)?
            } else if el.name == "camera" {
                camera_plan(el).unwrap_or_else(|why| {
                    warnings.push(format!(
                        "{}: the `camera` element (line {}) is left unchanged: {why}",
                        self.path.display(),
                        self.element_lines[i]
                    ));
                    Plan::copy()
                })
            } else {
                Plan::copy()
            });
        }
        let precision = plans[vertex]
            .coords
            .iter()
            .find(|c| c.slot == 0)
            .map_or(Precision::F32, |c| precision_of(c.ty));
        Ok(PlyHeader {
            info: PlyInfo {
                encoding,
                elements: self.elements,
                comments: self.comments,
                obj_info: self.obj_info,
            },
            raw: self.raw,
            lines: self.line,
            vertex,
            plans,
            precision,
            warnings,
        })
    }

    /// The vertex element's plan: x, y, z must be float or double; nx, ny, nz are normals
    /// when all three are.
    fn vertex_plan(&self, vertex: usize) -> Result<Plan, FormatError> {
        let el = &self.elements[vertex];
        let mut coords = Vec::new();
        for (slot, &name) in VERTEX_COORDS[..3].iter().enumerate() {
            let Some(i) = el.properties.iter().position(|p| p.name == name) else {
                return Err(FormatError::MissingProperty {
                    path: self.path.clone(),
                    at: Location::Line(self.element_lines[vertex]),
                    element: "vertex".to_string(),
                    property: name.to_string(),
                });
            };
            let Some(ty) = float_type(&el.properties[i]) else {
                let found = match el.properties[i].kind {
                    PropertyKind::Scalar(t) => format!("`{}`", t.name()),
                    PropertyKind::List { count, item } => format!("`list {} {}`", count.name(), item.name()),
                };
                return Err(unsupported(
                    &self.path,
                    self.prop_lines[vertex][i],
                    format!("type of vertex property `{name}`"),
                    format!("{found} (expected float or double)"),
                ));
            };
            coords.push(Coord { prop: i, slot, ty });
        }
        let normals = find_floats(el, &VERTEX_COORDS[3..], 3);
        let has_normals = normals.is_ok();
        coords.extend(normals.unwrap_or_default());
        Ok(plan(ChunkKind::Points, coords, has_normals))
    }
}

/// A camera element's plan, or why its pose is not recognised.
fn camera_plan(el: &ElementInfo) -> Result<Plan, String> {
    let coords = find_floats(el, &CAMERA_POSE, 0)
        .map_err(|name| format!("its pose property `{name}` is missing or not a float or double"))?;
    Ok(plan(ChunkKind::Camera, coords, false))
}

fn plan(kind: ChunkKind, mut coords: Vec<Coord>, normals: bool) -> Plan {
    coords.sort_by_key(|c| c.prop);
    let stored = if coords.iter().any(|c| c.ty == ScalarType::Double) {
        Precision::F64
    } else {
        Precision::F32
    };
    Plan {
        kind: Some(kind),
        coords,
        normals,
        stored,
    }
}

/// The float or double scalar properties `names` of `el`, in slots from `first_slot`; `Err`
/// with the first name that is missing or of another type.
fn find_floats<'n>(el: &ElementInfo, names: &[&'n str], first_slot: usize) -> Result<Vec<Coord>, &'n str> {
    names
        .iter()
        .enumerate()
        .map(|(k, &name)| {
            let prop = el.properties.iter().position(|p| p.name == name).ok_or(name)?;
            let ty = float_type(&el.properties[prop]).ok_or(name)?;
            Ok(Coord {
                prop,
                slot: first_slot + k,
                ty,
            })
        })
        .collect()
}

/// The type of a float or double scalar property.
fn float_type(p: &PropertyInfo) -> Option<ScalarType> {
    match p.kind {
        PropertyKind::Scalar(t) if t.is_float() => Some(t),
        _ => None,
    }
}

fn unsupported(path: &Path, line: u64, what: String, found: String) -> FormatError {
    FormatError::Unsupported {
        path: path.to_path_buf(),
        at: Location::Line(line),
        what,
        found,
    }
}

/// The text of a `comment` or `obj_info` line after its keyword and one separator.
fn rest_of(text: &str, keyword: &str) -> String {
    let r = text.trim_start_matches(|c: char| c.is_ascii_whitespace())[keyword.len()..].to_string();
    r.strip_prefix([' ', '\t']).map(str::to_string).unwrap_or(r)
}

/// Reads and validates a PLY header.
pub(crate) fn read_header(inp: &mut Input) -> Result<PlyHeader, FormatError> {
    let mut p = Parser {
        path: inp.path.clone(),
        raw: Vec::new(),
        line: 0,
        encoding: None,
        elements: Vec::new(),
        element_lines: Vec::new(),
        prop_lines: Vec::new(),
        comments: Vec::new(),
        obj_info: Vec::new(),
    };
    p.magic(inp)?;
    loop {
        let text = p.next_line(inp)?;
        if let Step::End = p.line(&text)? {
            return p.finish();
        }
    }
}
