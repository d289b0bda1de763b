//! Streaming of raw f32 or f64 triples after a header kept byte for byte: the
//! point data of NPY and xyz32 files.

use crate::io::{decode_triples, encode_triples, triple_range_error, FileInfo, FormatError, Input};
use crate::io::{Location, Output, PointSource};

/// Streams the points of a file that is a header followed by raw triples in the
/// precision of its [`FileInfo`].
pub(crate) struct RawSource {
    info: FileInfo,
    /// Header bytes, copied verbatim by [`PointSource::begin`].
    header: Vec<u8>,
    big_endian: bool,
    /// Whether a truncation error names the point count, as in `point 5 (of 9)`.
    show_total: bool,
    /// What a trailing data error says was found.
    trailing: &'static str,
    done: u64,
    buf: Vec<u8>,
    pos: Vec<[f32; 3]>,
}

impl RawSource {
    /// A source positioned right after `header`.
    pub(crate) fn new(
        info: FileInfo,
        header: Vec<u8>,
        big_endian: bool,
        show_total: bool,
        trailing: &'static str,
    ) -> RawSource {
        RawSource {
            info,
            header,
            big_endian,
            show_total,
            trailing,
            done: 0,
            buf: Vec::new(),
            pos: Vec::new(),
        }
    }
}

impl PointSource for RawSource {
    fn info(&self) -> FileInfo {
        self.info.clone()
    }

    fn begin(&mut self, _inp: &mut Input, out: Option<&mut Output>) -> Result<(), FormatError> {
        match out {
            Some(o) if !self.header.is_empty() => o.write_all(&self.header),
            _ => Ok(()),
        }
    }

    fn read_chunk(&mut self, inp: &mut Input, n: usize) -> Result<(), FormatError> {
        let rec = 3 * self.info.precision.size() as u64;
        self.buf.resize(n * rec as usize, 0);
        let start = inp.pos;
        let got = inp.read_full(&mut self.buf)? as u64;
        if got < self.buf.len() as u64 {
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
        self.pos.clear();
        decode_triples(&self.buf, self.info.precision, self.big_endian, &mut self.pos)
            .map_err(|bad| triple_range_error(&inp.path, start, self.done, bad))?;
        self.done += n as u64;
        Ok(())
    }

    fn points(&mut self) -> (&mut [[f32; 3]], Option<&mut [[f32; 3]]>) {
        (&mut self.pos[..], None)
    }

    fn write_chunk(&mut self, out: &mut Output) -> Result<(), FormatError> {
        self.buf.clear();
        encode_triples(&self.pos, self.info.precision, self.big_endian, &mut self.buf);
        out.write_all(&self.buf)
    }

    fn finish(&mut self, inp: &mut Input, _out: Option<&mut Output>) -> Result<(), FormatError> {
        if inp.at_eof()? {
            return Ok(());
        }
        Err(FormatError::TrailingData {
            path: inp.path.clone(),
            at: Location::Offset(inp.pos),
            found: self.trailing.to_string(),
        })
    }
}
