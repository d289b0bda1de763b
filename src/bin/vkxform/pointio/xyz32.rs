//! xyz32: raw little-endian f32 x, y, z triples without a header.

use crate::pointio::{
    decode_triples, encode_triples, triple_range_error, FileInfo, Format, FormatError, Input, Location,
};
use crate::pointio::{Output, PointSource, Precision};

/// Bytes per point.
const RECORD: u64 = 12;

/// [`FileInfo`] of an xyz32 file of `points` points.
pub(crate) fn info_for(points: u64) -> FileInfo {
    FileInfo {
        format: Format::Xyz32,
        points,
        precision: Precision::F32,
        has_normals: false,
        data_offset: 0,
        ply: None,
        npy: None,
    }
}

/// Point count from the file size, which must be a multiple of 12.
pub(crate) fn file_info(inp: &Input) -> Result<FileInfo, FormatError> {
    let rest = inp.len % RECORD;
    if rest != 0 {
        let idx = inp.len / RECORD;
        return Err(FormatError::Truncated {
            path: inp.path.clone(),
            at: Location::Offset(inp.len - rest),
            expected: format!(
                "{RECORD} bytes for point {idx} (the file size must be a multiple of {RECORD})"
            ),
            found: format!("{rest} bytes before end of file (file size {})", inp.len),
        });
    }
    Ok(info_for(inp.len / RECORD))
}

/// Streams the points of an xyz32 file.
pub(crate) struct XyzSource {
    points: u64,
    done: u64,
    buf: Vec<u8>,
    pos: Vec<[f32; 3]>,
}

impl XyzSource {
    /// A source for a file of the given size information.
    pub(crate) fn new(info: FileInfo) -> XyzSource {
        XyzSource {
            points: info.points,
            done: 0,
            buf: Vec::new(),
            pos: Vec::new(),
        }
    }
}

impl PointSource for XyzSource {
    fn info(&self) -> FileInfo {
        info_for(self.points)
    }

    fn begin(&mut self, _inp: &mut Input, _out: Option<&mut Output>) -> Result<(), FormatError> {
        Ok(())
    }

    fn read_chunk(&mut self, inp: &mut Input, n: usize) -> Result<(), FormatError> {
        self.buf.resize(n * RECORD as usize, 0);
        let start = inp.pos;
        let got = inp.read_full(&mut self.buf)? as u64;
        if got < self.buf.len() as u64 {
            let idx = got / RECORD;
            return Err(FormatError::Truncated {
                path: inp.path.clone(),
                at: Location::Offset(start + idx * RECORD),
                expected: format!("{RECORD} bytes for point {}", self.done + idx),
                found: format!("{} bytes before end of file", got % RECORD),
            });
        }
        self.pos.clear();
        decode_triples(&self.buf, Precision::F32, false, &mut self.pos)
            .map_err(|bad| triple_range_error(&inp.path, start, self.done, bad))?;
        self.done += n as u64;
        Ok(())
    }

    fn points(&mut self) -> (&mut [[f32; 3]], Option<&mut [[f32; 3]]>) {
        (&mut self.pos[..], None)
    }

    fn write_chunk(&mut self, out: &mut Output) -> Result<(), FormatError> {
        self.buf.clear();
        encode_triples(&self.pos, Precision::F32, false, &mut self.buf);
        out.write_all(&self.buf)
    }

    fn finish(&mut self, inp: &mut Input, _out: Option<&mut Output>) -> Result<(), FormatError> {
        if inp.at_eof()? {
            return Ok(());
        }
        Err(FormatError::TrailingData {
            path: inp.path.clone(),
            at: Location::Offset(inp.pos),
            found: "bytes beyond the size the file had when opened".to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn info_counts_points() {
        let i = info_for(4);
        assert_eq!((i.points, i.precision, i.data_offset), (4, Precision::F32, 0));
    }
}
