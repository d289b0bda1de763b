//! LAS 1.0-1.4 and LAZ (LASzip-compressed LAS): LiDAR point records, streamed so that only the
//! coordinates change.
//!
//! Every point record is kept as the bytes it was read as: a chunk hands out x, y, z in f64
//! (`X * scale + offset`), and writing it back patches only the three i32 coordinates of each
//! record, re-quantised with the file's scale (round to nearest; a coordinate the transform
//! left as it was read keeps its stored integer, so an identity is exact however large the
//! offset; a result close enough to a midpoint between two integers that the f32 offsets of
//! the f64 path could round it the wrong way is computed again in f64 from the integers read,
//! so every coordinate is the integer nearest to the f64 transform). Intensity, return numbers,
//! classification and its flags (synthetic, key-point, withheld, overlap), scanner channel,
//! scan angle (rank or scaled), user data, point source id, GPS time, RGB, NIR, wave packet
//! data and extra bytes are so written back bit for bit, whatever the point format (0-10).
//! The `las` crate's `Point` type is not used for the records: it converts fields into typed
//! values, and a byte copy is the one conversion that cannot lose any.
//!
//! The header is kept byte for byte (version, point format, GUID, software, dates, point
//! counts by return, any bytes beyond its standard size) except for what the output
//! changes: the bounding box, recomputed from the quantised points; the offset, when a new
//! one is needed (below); the compression bit of the point format; the offset to the point
//! data, the VLR count and the EVLR or waveform positions, where VLRs or EVLRs were added or
//! dropped. VLRs (with any bytes between them and the point data) and EVLRs are copied
//! byte for byte, but for the LASzip VLR (written afresh for LAZ output, dropped for LAS
//! output) and the COPC info VLR and hierarchy EVLR (dropped: a transformed COPC file is
//! written as plain LAS or LAZ, since its octree no longer holds; [`crate::io::FileInfo`]'s
//! `warnings` say so).
//!
//! The offset. Points are stored as `round((x - offset) / scale)` in an i32, so a transform
//! can move them out of that range: 2^31 steps of a 1 mm scale are only 2,147 km. Since the
//! output is written in one pass, the offset must be known before the first point is: when
//! [`crate::io::Reader::plan_affine`] is given the transform, the header's bounding box is
//! mapped by it (an affine map sends the box's 8 corners to a box that holds every moved
//! point), and when that box does not fit the i32 range with the old offset, the output gets
//! a new one: the box's centre rounded to a multiple of 1000 scale steps (a round number,
//! and on the file's grid where the old offset was), axis by axis. [`LasInfo::offset`] of
//! what [`crate::io::transcode`] returns tells which offset was written.
//!
//! Nothing in the header is trusted for correctness. The points' own box is measured as they
//! stream by. A header box that cannot be the points' (not finite, beyond the i32 range) is
//! replaced by theirs from a first pass over the records before anything is written. One that
//! turns out not to hold the points (zeroed, stale, too small: common in files from other
//! writers) is not planned from either: when the points' own box gives other offsets, or a
//! point does not fit those planned, the output is written again from the start, planned
//! from the points' box (a second pass, only for such files). The bound of exact rounding
//! (see above) is taken from each chunk's own points, and the written box is the box of the
//! written points. A point that still does not fit is an error naming the point; a
//! coordinate is never wrapped around.
//!
//! A CRS (a GeoTIFF key directory or an OGC WKT VLR or EVLR) is kept as it is, with a
//! warning that the transform may no longer match it.
//!
//! LAZ is read and written through the `laz` crate, chunk by chunk: a batch of LAZ chunks is
//! decompressed and compressed on all cores (`par_decompress`, `par_compress`), and the
//! output is written in chunks of 50,000 points, LASzip's default. Memory is bounded by the
//! reader's chunk size plus one batch of LAZ chunks. What a corrupt LAZ file could make the
//! decompressor set aside is checked first: the chunk table against the point count and the
//! file's size, the layer sizes of each layered chunk (point formats 6-10) against the chunk,
//! and a chunk that claims far more points than its bytes usually hold is decompressed a
//! piece at a time, its output growing only with what decodes. Every chunk must hold the
//! points the header's count gives it, no fewer and no more (a layered chunk's own count; a
//! point-wise chunk decoded to its last byte), so a lowered count is an error, as it is in
//! plain LAS. LAS 1.4 counts must agree: a 64-bit point count beside a different legacy one,
//! or EVLRs counted but said to start inside the file's front, are errors naming the field. LAS and LAZ need a file on both sides
//! (the chunk table, EVLRs and the header's bounding box are read or written by position),
//! not a stream.

mod header;
mod laz_chunks;
mod quantise;
mod sink;
mod source;

pub(crate) use source::open;

use std::fmt;

/// A VLR or EVLR, as [`LasInfo`] lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VlrInfo {
    /// The user id (e.g. `LASF_Projection`), trailing NULs removed.
    pub user_id: String,
    /// The record id (e.g. 2112 for a WKT CRS).
    pub record_id: u16,
    /// The description, trailing NULs removed.
    pub description: String,
    /// Bytes after the record's header.
    pub data_len: u64,
}

/// What a LAS or LAZ header says, for [`crate::io::FileInfo`].
#[derive(Debug, Clone)]
pub struct LasInfo {
    /// Version, major and minor (1.0 to 1.4).
    pub version: (u8, u8),
    /// Point data record format, 0 to 10 (without LASzip's compression bits).
    pub point_format: u8,
    /// Bytes per point record (the format's own fields and any extra bytes).
    pub record_length: u16,
    /// Bytes per record beyond the format's own fields.
    pub extra_bytes: u16,
    /// Whether the points are LASzip-compressed.
    pub compressed: bool,
    /// Scale factors of x, y, z.
    pub scale: [f64; 3],
    /// Offsets of x, y, z.
    pub offset: [f64; 3],
    /// Smallest x, y, z of the header's bounding box.
    pub min: [f64; 3],
    /// Largest x, y, z of the header's bounding box.
    pub max: [f64; 3],
    /// The VLRs (the LASzip VLR included).
    pub vlrs: Vec<VlrInfo>,
    /// The EVLRs (LAS 1.3 waveform data and 1.4 extended records).
    pub evlrs: Vec<VlrInfo>,
    /// The kinds of CRS records found (`GeoTIFF keys`, `WKT`), empty when none.
    pub crs: Vec<&'static str>,
    /// Whether the file is COPC (a COPC info VLR).
    pub copc: bool,
}

/// Compares the floating-point fields bit for bit, so that the relation is an equivalence.
impl PartialEq for LasInfo {
    fn eq(&self, o: &Self) -> bool {
        let bits = |a: &[f64; 3], b: &[f64; 3]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        self.version == o.version
            && self.point_format == o.point_format
            && self.record_length == o.record_length
            && self.extra_bytes == o.extra_bytes
            && self.compressed == o.compressed
            && bits(&self.scale, &o.scale)
            && bits(&self.offset, &o.offset)
            && bits(&self.min, &o.min)
            && bits(&self.max, &o.max)
            && self.vlrs == o.vlrs
            && self.evlrs == o.evlrs
            && self.crs == o.crs
            && self.copc == o.copc
    }
}

impl Eq for LasInfo {}

impl fmt::Display for LasInfo {
    /// E.g. `LAZ 1.4, point format 6`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kind = if self.compressed { "LAZ" } else { "LAS" };
        write!(
            f,
            "{kind} {}.{}, point format {}",
            self.version.0, self.version.1, self.point_format
        )
    }
}

/// Points per LAZ chunk of the output: LASzip's default.
pub(crate) const LAZ_CHUNK_POINTS: u32 = 50_000;

/// The offsets the output gets when the points go through `m` (column-vector convention,
/// `m[col][row]`): the old offset of each axis whose moved bounding box still fits the i32
/// range, else the moved box's centre rounded to a multiple of 1000 scale steps. The moved
/// box is the box of the 8 moved corners of `min`..`max`; a header box that cannot be the
/// points' (see [`box_holds`]) leaves the offsets as they are.
pub(crate) fn plan_offsets(
    scale: [f64; 3],
    offset: [f64; 3],
    min: [f64; 3],
    max: [f64; 3],
    m: &[[f64; 4]; 4],
) -> [f64; 3] {
    if !(0..3).all(|k| box_holds(scale[k], offset[k], min[k], max[k])) {
        return offset;
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for c in 0..8 {
        let p = [0, 1, 2].map(|k| if c >> k & 1 == 0 { min[k] } else { max[k] });
        for r in 0..3 {
            let v = m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r];
            lo[r] = lo[r].min(v);
            hi[r] = hi[r].max(v);
        }
    }
    let mut out = offset;
    for k in 0..3 {
        if !(lo[k].is_finite() && hi[k].is_finite()) || fits(lo[k], hi[k], scale[k], offset[k]) {
            continue;
        }
        let step = 1000.0 * scale[k];
        let centre = 0.5 * (lo[k] + hi[k]);
        let rounded = (centre / step).round() * step;
        out[k] = if rounded.is_finite() { rounded } else { centre };
    }
    out
}

/// Whether `min..=max` can be the bounding box of points stored with `scale` and `offset`:
/// finite, ordered, and within the i32 range (some writers store the integers there).
pub(crate) fn box_holds(scale: f64, offset: f64, min: f64, max: f64) -> bool {
    min.is_finite() && max.is_finite() && min <= max && fits(min, max, scale, offset)
}

/// Whether `lo..=hi` quantises into the i32 range with `scale` and `offset`, with a margin of
/// 1024 steps for points a little outside the header's box.
pub(crate) fn fits(lo: f64, hi: f64, scale: f64, offset: f64) -> bool {
    let q = |v: f64| ((v - offset) / scale).round();
    let limit = f64::from(i32::MAX) - 1024.0;
    let (a, b) = (q(lo), q(hi));
    a.abs() <= limit && b.abs() <= limit
}

#[cfg(test)]
mod tests {
    use super::*;

    const IDENTITY: [[f64; 4]; 4] = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];

    #[test]
    fn offsets_stay_while_the_box_fits() {
        let s = [0.01; 3];
        let o = [637_000.0, 850_000.0, 0.0];
        let (lo, hi) = ([636_000.0, 849_000.0, -10.0], [638_000.0, 851_000.0, 500.0]);
        assert_eq!(plan_offsets(s, o, lo, hi, &IDENTITY), o);
        let mut t = IDENTITY;
        t[3] = [1000.0, -1000.0, 5.0, 1.0];
        assert_eq!(plan_offsets(s, o, lo, hi, &t), o);
    }

    #[test]
    fn a_box_moved_out_of_range_gets_a_round_offset_at_its_centre() {
        let s = [0.001; 3];
        let o = [0.0; 3];
        let (lo, hi) = ([-100.0, -100.0, 0.0], [100.0, 100.0, 10.0]);
        let mut t = IDENTITY;
        t[3] = [5_000_000.123, 0.0, 0.0, 1.0];
        let n = plan_offsets(s, o, lo, hi, &t);
        assert_eq!(n[1..], o[1..]);
        assert_eq!(n[0], 5_000_000.0);
        assert!(fits(lo[0] + t[3][0], hi[0] + t[3][0], s[0], n[0]));
        // A box that is not a box keeps the offsets.
        assert_eq!(plan_offsets(s, o, [1.0; 3], [0.0; 3], &t), o);
        assert_eq!(plan_offsets(s, o, [f64::NAN; 3], [0.0; 3], &t), o);
        // Nor does a box beyond the range the file can store (integers written as bounds).
        assert_eq!(plan_offsets(s, o, [-3e9; 3], [3e9; 3], &t), o);
    }

    #[test]
    fn a_rotation_far_from_the_origin_is_planned_for() {
        // UTM-sized coordinates turned by 90 degrees about z: x becomes -y.
        let s = [0.001; 3];
        let o = [600_000.0, 4_000_000.0, 0.0];
        let (lo, hi) = ([599_000.0, 3_999_000.0, 0.0], [601_000.0, 4_001_000.0, 100.0]);
        let mut r = IDENTITY;
        r[0] = [0.0, 1.0, 0.0, 0.0];
        r[1] = [-1.0, 0.0, 0.0, 0.0];
        let n = plan_offsets(s, o, lo, hi, &r);
        assert_eq!(n, [-4_000_000.0, 600_000.0, 0.0]);
    }
}
