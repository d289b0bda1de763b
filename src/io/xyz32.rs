//! xyz32: raw little-endian f32 x, y, z triples without a header.

use crate::io::raw::{Layout, RawSource};
use crate::io::{Arithmetic, FileInfo, Format, FormatError, Input, Location, Precision};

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
        las: None,
        warnings: Vec::new(),
    }
}

/// Point count from the file size, which must be a multiple of 12.
fn file_info(inp: &Input) -> Result<FileInfo, FormatError> {
    let Some(len) = inp.len else {
        return Err(FormatError::NeedsSeekable {
            path: inp.path.clone(),
            what: "an xyz32 input (its point count is its size)".to_string(),
        });
    };
    let rest = len % RECORD;
    if rest != 0 {
        let idx = len / RECORD;
        return Err(FormatError::Truncated {
            path: inp.path.clone(),
            at: Location::Offset(len - rest),
            expected: format!(
                "{RECORD} bytes for point {idx} (the file size must be a multiple of {RECORD})"
            ),
            found: format!("{rest} bytes before end of file (file size {len})"),
        });
    }
    Ok(info_for(len / RECORD))
}

/// Streams the points of an xyz32 input, whose size gives the point count.
pub(crate) fn source(inp: &Input, arithmetic: Arithmetic) -> Result<RawSource, FormatError> {
    let info = file_info(inp)?;
    let trailing = (false, "bytes beyond the size the file had when opened");
    Ok(RawSource::new(
        info,
        Vec::new(),
        Layout::Rows,
        false,
        arithmetic,
        trailing,
    ))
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
