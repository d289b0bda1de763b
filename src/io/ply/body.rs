//! Streaming a PLY body: elements with coordinates (the vertices, a camera pose) in chunks,
//! every other element copied verbatim, in ASCII, binary little- and big-endian.

use super::ascii::{check_ascii_record, tokenize};
use super::header::trim_eol;
use super::winding::{corner_list, reverse_ascii, reverse_binary};
use super::{decode_int, fixed_layout, precision_of, Plan, PlyEncoding, PlyHeader};
use super::{PropertyKind, ScalarType};
use crate::io::chunk::{decode_num, encode_num, format_num, parse_num, range_error, write_range_error};
use crate::io::chunk::{CoordBuf, Num};
use crate::io::error::show_bytes;
use crate::io::input::Line;
use crate::io::reader::FormatReader;
use crate::io::{Arithmetic, Chunk, ChunkKind, FileInfo, FormatError, Input, Location, Output, Precision};

/// Most bytes one ASCII body line (or one binary record) may have.
const MAX_LINE: usize = 1 << 22;

/// Streams a PLY file element by element.
pub(crate) struct PlySource {
    hdr: PlyHeader,
    info: FileInfo,
    arithmetic: Arithmetic,
    /// Record size and property offsets of each element without list properties.
    fixed: Vec<Option<(usize, Vec<usize>)>>,
    /// Last line read (ASCII).
    line: u64,
    /// The element being read, and its instances read so far.
    ei: usize,
    done: u64,
    /// Whether the input was checked for trailing data.
    finished: bool,
    /// The current chunk: its element, first instance, first line and first byte offset.
    chunk_el: usize,
    chunk_first: u64,
    chunk_line: u64,
    /// Raw records (binary) or lines (ASCII) of the current chunk.
    raw: Vec<u8>,
    /// Byte spans in `raw` of each coordinate of each record of the chunk, in record
    /// order, then in the plan's order.
    spans: Vec<(usize, usize)>,
    tokens: Vec<(usize, usize)>,
    prop_tok: Vec<usize>,
    pos: CoordBuf,
    nrm: CoordBuf,
    axes: CoordBuf,
    text: String,
    /// Whether faces are written with their vertex order reversed (see `winding`).
    reverse_faces: bool,
}

impl PlySource {
    /// A source positioned right after the header.
    pub(crate) fn new(hdr: PlyHeader, arithmetic: Arithmetic) -> PlySource {
        let fixed = hdr.info.elements.iter().map(fixed_layout).collect();
        PlySource {
            info: hdr.file_info(),
            line: hdr.lines,
            hdr,
            arithmetic,
            fixed,
            ei: 0,
            done: 0,
            finished: false,
            chunk_el: 0,
            chunk_first: 0,
            chunk_line: 0,
            raw: Vec::new(),
            spans: Vec::new(),
            tokens: Vec::new(),
            prop_tok: Vec::new(),
            pos: CoordBuf::new(Precision::F32),
            nrm: CoordBuf::new(Precision::F32),
            axes: CoordBuf::new(Precision::F32),
            text: String::new(),
            reverse_faces: false,
        }
    }

    fn big_endian(&self) -> bool {
        self.hdr.info.encoding == PlyEncoding::BinaryBigEndian
    }

    fn ascii(&self) -> bool {
        self.hdr.info.encoding == PlyEncoding::Ascii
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
        if self.ascii() {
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
        let mut rewound = Vec::new();
        let corners = self.corners(ei);
        for i in 0..self.hdr.info.elements[ei].count {
            line.clear();
            self.next_line(inp, &mut line, ei, i)?;
            tokenize(&line, 0, &mut toks);
            let el = &self.hdr.info.elements[ei];
            check_ascii_record(&inp.path, self.line, el, i, &line, &toks, &mut prop_tok)?;
            if let Some(o) = out.as_deref_mut() {
                match corners {
                    Some(c) => {
                        rewound.clear();
                        reverse_ascii(el, c, &line, &toks, &prop_tok, &mut rewound);
                        o.write_all(&rewound)?;
                    }
                    None => o.write_all(&line)?,
                }
            }
        }
        Ok(())
    }

    fn copy_binary_element(
        &mut self,
        inp: &mut Input,
        ei: usize,
        mut out: Option<&mut Output>,
    ) -> Result<(), FormatError> {
        let be = self.big_endian();
        if let (Some(c), Some(o)) = (self.corners(ei), out.as_deref_mut()) {
            // Whole records, re-wound: the chunk buffers are free between chunks.
            for i in 0..self.hdr.info.elements[ei].count {
                self.raw.clear();
                self.read_variable_record(inp, ei, i, be)?;
                reverse_binary(&self.hdr.info.elements[ei], c, &mut self.raw, &self.prop_tok, be);
                o.write_all(&self.raw)?;
            }
            self.raw.clear();
            return Ok(());
        }
        let el = &self.hdr.info.elements[ei];
        if let Some((size, _)) = &self.fixed[ei] {
            let size = *size as u64;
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
                        inp.copy_exact(n.saturating_mul(item.size() as u64), out.as_deref_mut(), &items)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// The corner list of element `ei` when its faces are written re-wound.
    fn corners(&self, ei: usize) -> Option<usize> {
        if !self.reverse_faces {
            return None;
        }
        corner_list(&self.hdr.info.elements[ei])
    }

    /// Starts a chunk of element `ei`.
    fn clear_chunk(&mut self, ei: usize) {
        let p = self.arithmetic.of(self.hdr.plans[ei].stored);
        for b in [&mut self.pos, &mut self.nrm, &mut self.axes] {
            if b.precision() == p {
                b.clear();
            } else {
                *b = CoordBuf::new(p);
            }
        }
        self.raw.clear();
        self.spans.clear();
        (self.chunk_el, self.chunk_first, self.chunk_line) = (ei, self.done, self.line + 1);
    }

    /// Stores the coordinates of one record (`vals` in slot order).
    fn take_values(&mut self, vals: &[Num; 12]) {
        let plan = &self.hdr.plans[self.chunk_el];
        self.pos.push([vals[0], vals[1], vals[2]]);
        if plan.normals {
            self.nrm.push([vals[3], vals[4], vals[5]]);
        }
        if plan.kind == Some(ChunkKind::Camera) {
            for k in 0..3 {
                self.axes
                    .push([vals[3 + 3 * k], vals[4 + 3 * k], vals[5 + 3 * k]]);
            }
        }
        self.done += 1;
    }

    /// The error for a binary double coordinate `v` that does not fit the f32 chunk.
    fn narrow_error(&self, inp: &Input, at: Location, prop: usize, v: f64) -> FormatError {
        let el = &self.hdr.info.elements[self.chunk_el];
        let name = &el.properties[prop].name;
        let what = match el.name.as_str() {
            "vertex" => format!("coordinate `{name}` of vertex number {}", self.done),
            other => format!("coordinate `{name}` of {other} number {}", self.done),
        };
        range_error(&inp.path, at, Precision::F32, &what, &format!("{v:e}"))
    }

    fn read_ascii_records(&mut self, inp: &mut Input, ei: usize, n: usize) -> Result<(), FormatError> {
        let mut raw = std::mem::take(&mut self.raw);
        let result = (|| {
            let p = self.pos.precision();
            for _ in 0..n {
                let start = raw.len();
                self.next_line(inp, &mut raw, ei, self.done)?;
                tokenize(&raw[start..], start, &mut self.tokens);
                let el = &self.hdr.info.elements[ei];
                check_ascii_record(
                    &inp.path,
                    self.line,
                    el,
                    self.done,
                    &raw,
                    &self.tokens,
                    &mut self.prop_tok,
                )?;
                let mut vals = [Num::F32(0.0); 12];
                for c in &self.hdr.plans[ei].coords {
                    let t = self.tokens[self.prop_tok[c.prop]];
                    let tok = &raw[t.0..t.1];
                    // The record check parsed every token already.
                    let v = parse_num(tok, precision_of(c.ty)).unwrap_or(Num::F32(f32::NAN));
                    vals[c.slot] = v.to(p).map_err(|_| {
                        let shown = format!("`{}`", tok.escape_ascii());
                        let name = &el.properties[c.prop].name;
                        let what = format!("coordinate `{name}` of {} number {}", el.name, self.done);
                        range_error(
                            &inp.path,
                            Location::Line(self.line),
                            Precision::F32,
                            &what,
                            &shown,
                        )
                    })?;
                    self.spans.push(t);
                }
                self.take_values(&vals);
            }
            Ok(())
        })();
        self.raw = raw;
        result
    }

    fn read_binary_records(&mut self, inp: &mut Input, ei: usize, n: usize) -> Result<(), FormatError> {
        let be = self.big_endian();
        let count = self.hdr.info.elements[ei].count;
        let p = self.pos.precision();
        for _ in 0..n {
            let rec = self.raw.len();
            let idx = self.done;
            if let Some((size, offsets)) = &self.fixed[ei] {
                let name = &self.hdr.info.elements[ei].name;
                let what = || format!("{name} number {idx} (of {count})");
                inp.read_exact_append(&mut self.raw, *size as u64, &what)?;
                self.prop_tok.clear();
                self.prop_tok.extend(offsets.iter().map(|o| rec + o));
            } else {
                self.read_variable_record(inp, ei, idx, be)?;
            }
            let mut vals = [Num::F32(0.0); 12];
            for c in &self.hdr.plans[ei].coords {
                let s = self.prop_tok[c.prop];
                let span = (s, s + c.ty.size());
                let v = decode_num(&self.raw[span.0..span.1], precision_of(c.ty), be);
                vals[c.slot] = match v.to(p) {
                    Ok(v) => v,
                    Err(v) => {
                        // `raw` ends with this record, which ends at `inp.pos`.
                        let at = Location::Offset(inp.pos - (self.raw.len() - s) as u64);
                        return Err(self.narrow_error(inp, at, c.prop, v));
                    }
                };
                self.spans.push(span);
            }
            self.take_values(&vals);
        }
        Ok(())
    }

    /// Reads one record with list properties, recording each property's offset in
    /// `prop_tok`.
    fn read_variable_record(
        &mut self,
        inp: &mut Input,
        ei: usize,
        idx: u64,
        be: bool,
    ) -> Result<(), FormatError> {
        let rec = self.raw.len();
        self.prop_tok.clear();
        let el = &self.hdr.info.elements[ei];
        for p in &el.properties {
            let at = self.raw.len();
            self.prop_tok.push(at);
            let what = || format!("property `{}` of {} number {idx}", p.name, el.name);
            let size = match p.kind {
                PropertyKind::Scalar(t) => t.size() as u64,
                PropertyKind::List { count, item } => {
                    self.raw.resize(at + count.size(), 0);
                    let n = read_list_len(inp, &mut self.raw[at..], count, be, &what)?;
                    n.saturating_mul(item.size() as u64)
                }
            };
            let start = self.raw.len();
            if (start - rec) as u64 + size > MAX_LINE as u64 {
                return Err(FormatError::Unsupported {
                    path: inp.path.clone(),
                    at: Location::Offset(inp.pos),
                    what: format!("{} record size", el.name),
                    found: format!("more than {MAX_LINE} bytes in {} number {idx}", el.name),
                });
            }
            inp.read_exact_append(&mut self.raw, size, &what)?;
        }
        Ok(())
    }

    /// Checks that nothing but whitespace (ASCII) or nothing at all (binary)
    /// follows the last element.
    fn check_trailing(&mut self, inp: &mut Input, mut out: Option<&mut Output>) -> Result<(), FormatError> {
        if !self.ascii() {
            if inp.at_eof()? {
                return Ok(());
            }
            let extra = match inp.remaining() {
                Some(r) => format!("{} extra bytes after the last element", r.max(1)),
                None => "extra bytes after the last element".to_string(),
            };
            return Err(FormatError::TrailingData {
                path: inp.path.clone(),
                at: Location::Offset(inp.pos),
                found: extra,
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

    /// The value in the chunk of coordinate `j` (record `j / k`, the plan's coordinate
    /// `j % k`), with the precision it is stored in.
    fn value(&self, plan: &Plan, j: usize) -> (Num, Precision, usize) {
        let k = plan.coords.len();
        let (r, c) = (j / k, plan.coords[j % k]);
        let v = match c.slot {
            s @ 0..3 => self.pos.get(r, s),
            s if plan.kind == Some(ChunkKind::Points) => self.nrm.get(r, s - 3),
            s => self.axes.get(3 * r + (s - 3) / 3, (s - 3) % 3),
        };
        (v, precision_of(c.ty), c.prop)
    }

    /// The error for a transformed value that no longer fits its float property.
    fn write_error(&self, out: &Output, at: Location, prop: usize, r: usize, v: f64) -> FormatError {
        let el = &self.hdr.info.elements[self.chunk_el];
        let what = format!(
            "float `{}` of {} number {}",
            el.properties[prop].name,
            el.name,
            self.chunk_first + r as u64
        );
        write_range_error(out.path(), at, &what, v)
    }
}

impl FormatReader for PlySource {
    fn info(&self) -> &FileInfo {
        &self.info
    }

    fn set_reverse_faces(&mut self, on: bool) {
        self.reverse_faces = on;
    }

    fn begin(&mut self, out: &mut Output) -> Result<(), FormatError> {
        out.write_all(&self.hdr.raw)
    }

    fn next_chunk(
        &mut self,
        inp: &mut Input,
        mut out: Option<&mut Output>,
        n: usize,
    ) -> Result<bool, FormatError> {
        loop {
            if self.ei == self.hdr.info.elements.len() {
                if !self.finished {
                    self.check_trailing(inp, out)?;
                    self.finished = true;
                }
                return Ok(false);
            }
            let ei = self.ei;
            let count = self.hdr.info.elements[ei].count;
            if self.hdr.plans[ei].kind.is_none() {
                self.copy_element(inp, ei, out.as_deref_mut())?;
                self.done = count;
            }
            if self.done == count {
                (self.ei, self.done) = (ei + 1, 0);
                continue;
            }
            let k = (count - self.done).min(n as u64) as usize;
            self.clear_chunk(ei);
            if self.ascii() {
                self.read_ascii_records(inp, ei, k)?;
            } else {
                self.read_binary_records(inp, ei, k)?;
            }
            return Ok(true);
        }
    }

    fn chunk(&mut self) -> Chunk<'_> {
        let plan = &self.hdr.plans[self.chunk_el];
        let kind = plan.kind.unwrap_or(ChunkKind::Points);
        Chunk {
            kind,
            first: self.chunk_first,
            positions: self.pos.coords(),
            normals: plan.normals.then(|| self.nrm.coords()),
            axes: (kind == ChunkKind::Camera).then(|| self.axes.coords()),
        }
    }

    fn positions(&self) -> &CoordBuf {
        &self.pos
    }

    fn write_chunk(&mut self, out: &mut Output) -> Result<(), FormatError> {
        let plan = self.hdr.plans[self.chunk_el].clone();
        let k = plan.coords.len().max(1);
        if !self.ascii() {
            let be = self.big_endian();
            let base = out.pos;
            let mut raw = std::mem::take(&mut self.raw);
            let mut result = Ok(());
            for j in 0..self.spans.len() {
                let (v, p, prop) = self.value(&plan, j);
                let (s, e) = self.spans[j];
                if let Err(v) = encode_num(v, p, be, &mut raw[s..e]) {
                    result = Err(self.write_error(out, Location::Offset(base + s as u64), prop, j / k, v));
                    break;
                }
            }
            self.raw = raw;
            result?;
            return out.write_all(&self.raw);
        }
        let mut last = 0;
        for j in 0..self.spans.len() {
            let (v, p, prop) = self.value(&plan, j);
            let (s, e) = self.spans[j];
            out.write_all(&self.raw[last..s])?;
            self.text.clear();
            if let Err(v) = format_num(v, p, &mut self.text) {
                let at = Location::Line(self.chunk_line + (j / k) as u64);
                return Err(self.write_error(out, at, prop, j / k, v));
            }
            out.write_all(self.text.as_bytes())?;
            last = e;
        }
        out.write_all(&self.raw[last..])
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
