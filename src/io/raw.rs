//! Streaming of raw f32 or f64 triples after a header kept byte for byte: the point data of
//! NPY and xyz32 files, stored row by row (x, y, z of each point together) or column by
//! column (all x, then all y, then all z: Fortran-order NPY).

use crate::io::chunk::{decode_num, triple_range_error, write_range_error, CoordBuf, Num};
use crate::io::reader::FormatReader;
use crate::io::{Arithmetic, Chunk, ChunkKind, FileInfo, FormatError, Input, Location, Output, Precision};

/// How the triples are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Layout {
    Rows,
    Columns,
}

/// Streams the points of a file that is a header followed by raw triples in the
/// precision of its [`FileInfo`].
pub(crate) struct RawSource {
    info: FileInfo,
    /// Header bytes, copied verbatim by [`FormatReader::begin`].
    header: Vec<u8>,
    layout: Layout,
    big_endian: bool,
    /// Whether a truncation error names the point count, as in `point 5 (of 9)`.
    show_total: bool,
    /// What a trailing data error says was found.
    trailing: &'static str,
    done: u64,
    first: u64,
    buf: Vec<u8>,
    pos: CoordBuf,
}

impl RawSource {
    /// A source positioned right after `header`.
    pub(crate) fn new(
        info: FileInfo,
        header: Vec<u8>,
        layout: Layout,
        big_endian: bool,
        arithmetic: Arithmetic,
        (show_total, trailing): (bool, &'static str),
    ) -> RawSource {
        let pos = CoordBuf::new(arithmetic.of(info.precision));
        RawSource {
            info,
            header,
            layout,
            big_endian,
            show_total,
            trailing,
            done: 0,
            first: 0,
            buf: Vec::new(),
            pos,
        }
    }

    fn stored(&self) -> Precision {
        self.info.precision
    }

    /// Byte offset of value `k` (0: x, 1: y, 2: z) of point `i`, from the file's start.
    fn offset(&self, i: u64, k: u64) -> u64 {
        let size = self.stored().size() as u64;
        self.info.data_offset
            + match self.layout {
                Layout::Rows => (3 * i + k) * size,
                Layout::Columns => (k * self.info.points + i) * size,
            }
    }

    fn read_rows(&mut self, inp: &mut Input, n: usize) -> Result<(), FormatError> {
        let rec = 3 * self.stored().size() as u64;
        let want = n as u64 * rec;
        let start = inp.pos;
        self.buf.clear();
        let got = inp.read_append(&mut self.buf, want)?;
        if got < want {
            let idx = got / rec;
            let total = if self.show_total {
                format!(" (of {})", self.info.points)
            } else {
                String::new()
            };
            return Err(FormatError::Truncated {
                path: inp.path.clone(),
                at: Location::Offset(start + idx * rec),
                expected: format!("{rec} bytes for point {}{total}", self.done + idx),
                found: format!("{} bytes before end of file", got % rec),
            });
        }
        let (stored, be, done) = (self.stored(), self.big_endian, self.done);
        self.pos
            .decode(&self.buf, stored, be)
            .map_err(|bad| triple_range_error(&inp.path, start, stored, done, bad))
    }

    fn read_columns(&mut self, inp: &mut Input, n: usize) -> Result<(), FormatError> {
        let size = self.stored().size();
        self.buf.resize(3 * n * size, 0);
        for k in 0..3 {
            let at = self.offset(self.done, k as u64);
            let col = &mut self.buf[k * n * size..(k + 1) * n * size];
            let done = self.done;
            inp.read_exact_at(col, at, &|| {
                format!("column {k} of points {done}..{}", done + n as u64)
            })?;
        }
        let p = self.pos.precision();
        for i in 0..n {
            let mut t = [Num::F32(0.0); 3];
            for (k, v) in t.iter_mut().enumerate() {
                let b = &self.buf[(k * n + i) * size..];
                *v = decode_num(b, self.stored(), self.big_endian).to(p).map_err(|v| {
                    let at = self.offset(self.done + i as u64, k as u64);
                    let axis = ["x", "y", "z"][k];
                    let what = format!("coordinate {axis} (column {k}) of point {}", self.done + i as u64);
                    crate::io::chunk::range_error(
                        &inp.path,
                        Location::Offset(at),
                        Precision::F32,
                        &what,
                        &format!("{v:e}"),
                    )
                })?;
            }
            self.pos.push(t);
        }
        Ok(())
    }

    fn finish(&mut self, inp: &mut Input) -> Result<(), FormatError> {
        // Column data is read by offset; its size was checked against the header.
        if self.layout == Layout::Columns || inp.at_eof()? {
            return Ok(());
        }
        Err(FormatError::TrailingData {
            path: inp.path.clone(),
            at: Location::Offset(inp.pos),
            found: self.trailing.to_string(),
        })
    }
}

impl FormatReader for RawSource {
    fn info(&self) -> &FileInfo {
        &self.info
    }

    fn begin(&mut self, out: &mut Output) -> Result<(), FormatError> {
        out.write_all(&self.header)
    }

    fn next_chunk(
        &mut self,
        inp: &mut Input,
        _out: Option<&mut Output>,
        n: usize,
    ) -> Result<bool, FormatError> {
        let left = self.info.points - self.done;
        if left == 0 {
            self.finish(inp)?;
            return Ok(false);
        }
        let n = left.min(n as u64) as usize;
        self.pos.clear();
        match self.layout {
            Layout::Rows => self.read_rows(inp, n)?,
            Layout::Columns => self.read_columns(inp, n)?,
        }
        self.first = self.done;
        self.done += n as u64;
        Ok(true)
    }

    fn chunk(&mut self) -> Chunk<'_> {
        Chunk {
            kind: ChunkKind::Points,
            first: self.first,
            positions: self.pos.coords(),
            normals: None,
            axes: None,
        }
    }

    fn positions(&self) -> &CoordBuf {
        &self.pos
    }

    fn write_chunk(&mut self, out: &mut Output) -> Result<(), FormatError> {
        let (stored, be) = (self.stored(), self.big_endian);
        self.buf.clear();
        let at = out.pos;
        self.pos.encode(stored, be, &mut self.buf).map_err(|(k, v)| {
            let what = format!("coordinate {k} of point {}", self.first + k as u64 / 3);
            write_range_error(
                out.path(),
                Location::Offset(at + (k * stored.size()) as u64),
                &what,
                v,
            )
        })?;
        match self.layout {
            Layout::Rows => out.write_all(&self.buf),
            Layout::Columns => {
                let (size, n) = (stored.size(), self.pos.len());
                let mut col = Vec::with_capacity(n * size);
                for k in 0..3 {
                    col.clear();
                    for i in 0..n {
                        col.extend_from_slice(&self.buf[(3 * i + k) * size..(3 * i + k + 1) * size]);
                    }
                    out.write_at(self.offset(self.first, k as u64), &col)?;
                }
                Ok(())
            }
        }
    }
}
