//! xyz32: raw little-endian f32 x, y, z triples without a header.

use crate::io::raw::RawSource;
use crate::io::{FileInfo, Format, FormatError, Input, Location, Precision};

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

/// Streams the points of an xyz32 file of the given size information.
pub(crate) fn source(info: FileInfo) -> RawSource {
    let trailing = "bytes beyond the size the file had when opened";
    RawSource::new(info_for(info.points), Vec::new(), false, false, trailing)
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
