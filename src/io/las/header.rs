//! The LAS header, its VLRs and EVLRs: read and checked against the file's size, kept as
//! bytes for the output, and the byte offsets of the fields the output patches.

use crate::io::error::show_bytes;
use crate::io::las::{box_holds, LasInfo, VlrInfo};
use crate::io::{FormatError, Input, Location};
use laz::LazVlr;

/// Byte offsets of the header fields the reader checks and the writer patches (LAS 1.4
/// R15, table 3; the same in every version up to the field's introduction).
pub(crate) mod at {
    pub(crate) const VERSION: u64 = 24;
    pub(crate) const HEADER_SIZE: u64 = 94;
    pub(crate) const POINT_DATA: usize = 96;
    pub(crate) const VLR_COUNT: usize = 100;
    pub(crate) const FORMAT: usize = 104;
    pub(crate) const RECORD_LENGTH: u64 = 105;
    pub(crate) const SCALE: usize = 131;
    pub(crate) const OFFSET: usize = 155;
    /// Max x, min x, max y, min y, max z, min z.
    pub(crate) const BOUNDS: usize = 179;
    /// LAS 1.3 and later.
    pub(crate) const WAVEFORM: usize = 227;
    /// LAS 1.4.
    pub(crate) const FIRST_EVLR: usize = 235;
    /// LAS 1.4.
    pub(crate) const EVLR_COUNT: usize = 243;
    /// The legacy (32-bit) number of point records.
    pub(crate) const POINT_COUNT: usize = 107;
    /// LAS 1.4: the 64-bit number of point records.
    pub(crate) const POINT_COUNT_64: usize = 247;
}

/// The smallest header of each minor version 1.0-1.4.
const HEADER_SIZES: [u16; 5] = [227, 227, 227, 235, 375];
/// Bytes of a VLR's header.
pub(crate) const VLR_HEADER: u64 = 54;
/// Bytes of an EVLR's header.
pub(crate) const EVLR_HEADER: u64 = 60;
/// LASzip's compression bit of the point format byte (bit 6 is set by some writers too).
pub(crate) const COMPRESSED_BIT: u8 = 0x80;

/// A VLR or EVLR: where it is and what it is.
#[derive(Debug, Clone)]
pub(crate) struct Record {
    /// Byte offset of its header in the input.
    pub(crate) offset: u64,
    /// Bytes after its header.
    pub(crate) data_len: u64,
    pub(crate) user_id: [u8; 16],
    pub(crate) record_id: u16,
    pub(crate) description: [u8; 32],
}

impl Record {
    /// Header and data.
    pub(crate) fn total(&self, extended: bool) -> u64 {
        (if extended { EVLR_HEADER } else { VLR_HEADER }) + self.data_len
    }

    pub(crate) fn is(&self, user: &str, id: u16) -> bool {
        trim(&self.user_id) == user && self.record_id == id
    }

    /// The CRS this record holds, if any.
    fn crs(&self) -> Option<&'static str> {
        match (trim(&self.user_id).as_str(), self.record_id) {
            ("LASF_Projection", 34735) => Some("GeoTIFF keys"),
            ("LASF_Projection", 2112) => Some("WKT"),
            _ => None,
        }
    }

    /// The LASzip VLR.
    pub(crate) fn is_laszip(&self) -> bool {
        self.is(LazVlr::USER_ID, LazVlr::RECORD_ID)
    }

    /// The COPC info VLR or hierarchy EVLR, which a transformed file no longer has.
    pub(crate) fn is_copc(&self) -> bool {
        self.is("copc", 1) || self.is("copc", 1000)
    }

    pub(crate) fn info(&self) -> VlrInfo {
        VlrInfo {
            user_id: trim(&self.user_id),
            record_id: self.record_id,
            description: trim(&self.description),
            data_len: self.data_len,
        }
    }
}

/// A NUL-padded string field, up to its first NUL.
fn trim(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).into_owned()
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}

pub(crate) fn f64_at(b: &[u8], at: usize) -> f64 {
    f64::from_bits(u64_at(b, at))
}

/// A header as read: its bytes for the output and what they say.
#[derive(Debug, Clone)]
pub(crate) struct Header {
    /// The header's bytes (`header_size` of them), written back with a few fields patched.
    pub(crate) bytes: Vec<u8>,
    pub(crate) version: (u8, u8),
    /// Point format 0-10.
    pub(crate) format: u8,
    pub(crate) compressed: bool,
    pub(crate) record_len: u16,
    pub(crate) extra_bytes: u16,
    pub(crate) points: u64,
    pub(crate) scale: [f64; 3],
    pub(crate) offset: [f64; 3],
    pub(crate) min: [f64; 3],
    pub(crate) max: [f64; 3],
    /// Where the point data starts.
    pub(crate) data_offset: u64,
    /// The VLRs, each with its bytes (header and data).
    pub(crate) vlrs: Vec<(Record, Vec<u8>)>,
    /// Bytes between the last VLR and the point data, kept as they are.
    pub(crate) pre_data: Vec<u8>,
    /// The LASzip VLR of a compressed file.
    pub(crate) laszip: Option<LazVlr>,
    /// LAS 1.3+: where the waveform data packet record starts (0: none).
    pub(crate) waveform: u64,
    /// The EVLRs (LAS 1.4's, or LAS 1.3's waveform record), in file order.
    pub(crate) evlrs: Vec<Record>,
    /// Where the first EVLR starts, where there is one.
    pub(crate) tail: Option<u64>,
    pub(crate) crs: Vec<&'static str>,
    pub(crate) copc: bool,
}

impl Header {
    /// What [`crate::io::FileInfo::las`] says about this header.
    pub(crate) fn info(&self) -> LasInfo {
        LasInfo {
            version: self.version,
            point_format: self.format,
            record_length: self.record_len,
            extra_bytes: self.extra_bytes,
            compressed: self.compressed,
            scale: self.scale,
            offset: self.offset,
            min: self.min,
            max: self.max,
            vlrs: self.vlrs.iter().map(|(r, _)| r.info()).collect(),
            evlrs: self.evlrs.iter().map(Record::info).collect(),
            crs: self.crs.clone(),
            copc: self.copc,
        }
    }

    /// The warnings of [`crate::io::FileInfo::warnings`]: a CRS that the transform may no
    /// longer match; COPC structure that is dropped.
    pub(crate) fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if !self.crs.is_empty() {
            w.push(format!(
                "the file's CRS ({}) is kept as it is: after a transform it may no longer \
                 describe the points",
                self.crs.join(" and ")
            ));
        }
        if !(0..3).all(|k| box_holds(self.scale[k], self.offset[k], self.min[k], self.max[k])) {
            w.push(
                "the header's bounding box cannot hold points of its scale and offset: the \
                 output's is recomputed from the points"
                    .to_string(),
            );
        }
        if self.copc {
            w.push(
                "the file is COPC: it is written as plain LAS/LAZ, without its COPC info VLR \
                 and hierarchy EVLR (a transform breaks the octree's order)"
                    .to_string(),
            );
        }
        w
    }
}

fn bad_header(inp: &Input, at: u64, expected: impl Into<String>, found: impl Into<String>) -> FormatError {
    FormatError::BadHeader {
        path: inp.path.clone(),
        at: Location::Offset(at),
        expected: expected.into(),
        found: found.into(),
    }
}

/// Reads the header and VLRs of `inp`, leaving it at the point data, and the EVLRs by
/// position; checks every size and offset against the file's size.
pub(crate) fn read(inp: &mut Input) -> Result<Header, FormatError> {
    let Some(len) = inp.len else {
        return Err(FormatError::NeedsSeekable {
            path: inp.path.clone(),
            what: "a LAS or LAZ input (its EVLRs and LAZ chunk table are read by position)".to_string(),
        });
    };
    let mut bytes = vec![0u8; 4];
    let got = inp.read_full(&mut bytes)?;
    if got < 4 || &bytes != b"LASF" {
        return Err(FormatError::BadMagic {
            path: inp.path.clone(),
            offset: 0,
            expected: "\"LASF\"".to_string(),
            found: show_bytes(&bytes[..got]),
        });
    }
    inp.read_exact_append(&mut bytes, 227 - 4, &|| {
        "the 227 bytes of a LAS header".to_string()
    })?;
    let version = (bytes[24], bytes[25]);
    if version.0 != 1 || version.1 > 4 {
        return Err(FormatError::Unsupported {
            path: inp.path.clone(),
            at: Location::Offset(at::VERSION),
            what: "LAS version".to_string(),
            found: format!("{}.{} (expected 1.0 to 1.4)", version.0, version.1),
        });
    }
    let header_size = u16_at(&bytes, at::HEADER_SIZE as usize);
    let least = HEADER_SIZES[usize::from(version.1)];
    if header_size < least {
        return Err(bad_header(
            inp,
            at::HEADER_SIZE,
            format!(
                "a header size of at least {least} bytes for LAS {}.{}",
                version.0, version.1
            ),
            format!("{header_size}"),
        ));
    }
    inp.read_exact_append(&mut bytes, u64::from(header_size - 227), &|| {
        format!("the rest of the {header_size}-byte LAS header")
    })?;
    let raw = las::raw::Header::read_from(&bytes[..])
        .map_err(|e| bad_header(inp, 0, "a LAS header", e.to_string()))?;
    let data_offset = u64::from(raw.offset_to_point_data);
    if data_offset < u64::from(header_size) {
        return Err(bad_header(
            inp,
            at::POINT_DATA as u64,
            format!("an offset to the point data of at least the header size, {header_size}"),
            format!("{data_offset}"),
        ));
    }
    let fmt_byte = raw.point_data_record_format;
    let compressed_bit = fmt_byte & COMPRESSED_BIT != 0;
    let format = fmt_byte & 0x3f;
    if fmt_byte & 0x40 != 0 && !compressed_bit {
        return Err(FormatError::Unsupported {
            path: inp.path.clone(),
            at: Location::Offset(at::FORMAT as u64),
            what: "LAS point data record format".to_string(),
            found: format!("{fmt_byte} (bit 6 is a compression bit, and bit 7 is not set)"),
        });
    }
    let base = las::point::Format::new(format).map_err(|_| FormatError::Unsupported {
        path: inp.path.clone(),
        at: Location::Offset(at::FORMAT as u64),
        what: "LAS point data record format".to_string(),
        found: format!("{fmt_byte} (expected 0 to 10, plus 128 when compressed)"),
    })?;
    let base_len = base.len();
    let record_len = raw.point_data_record_length;
    if record_len < base_len {
        return Err(bad_header(
            inp,
            at::RECORD_LENGTH,
            format!("a point record length of at least {base_len} bytes for point format {format}"),
            format!("{record_len}"),
        ));
    }
    let scale = [raw.x_scale_factor, raw.y_scale_factor, raw.z_scale_factor];
    let offset = [raw.x_offset, raw.y_offset, raw.z_offset];
    for k in 0..3 {
        let axis = ["x", "y", "z"][k];
        if !scale[k].is_finite() || scale[k] == 0.0 {
            return Err(FormatError::InvalidValue {
                path: inp.path.clone(),
                at: Location::Offset((at::SCALE + 8 * k) as u64),
                expected: format!("a finite, non-zero {axis} scale factor"),
                found: format!("{:e}", scale[k]),
            });
        }
        if !offset[k].is_finite() {
            return Err(FormatError::InvalidValue {
                path: inp.path.clone(),
                at: Location::Offset((at::OFFSET + 8 * k) as u64),
                expected: format!("a finite {axis} offset"),
                found: format!("{:e}", offset[k]),
            });
        }
    }
    let legacy = u64::from(raw.number_of_point_records);
    let points = point_count(inp, &bytes, version, legacy)?;
    let min = [raw.min_x, raw.min_y, raw.min_z];
    let max = [raw.max_x, raw.max_y, raw.max_z];

    // VLRs, each at least a 54-byte header, all before the point data.
    let count = raw.number_of_variable_length_records;
    let room = data_offset - u64::from(header_size);
    if u64::from(count) * VLR_HEADER > room {
        return Err(bad_header(
            inp,
            at::VLR_COUNT as u64,
            format!(
                "at most {} VLRs in the {room} bytes between the header and the point data \
                 (each has a {VLR_HEADER}-byte header)",
                room / VLR_HEADER
            ),
            format!("{count}"),
        ));
    }
    let mut vlrs = Vec::new();
    let mut laszip = None;
    for i in 0..count {
        let start = inp.pos;
        let mut b = Vec::with_capacity(VLR_HEADER as usize);
        inp.read_exact_append(&mut b, VLR_HEADER, &|| format!("the header of VLR {i}"))?;
        let data_len = u64::from(u16_at(&b, 20));
        if start + VLR_HEADER + data_len > data_offset {
            return Err(bad_header(
                inp,
                start + 20,
                format!(
                    "VLR {i} to end by the point data at byte offset {data_offset}, expected a \
                     record length of at most {}",
                    data_offset - start - VLR_HEADER
                ),
                format!("{data_len}"),
            ));
        }
        inp.read_exact_append(&mut b, data_len, &|| format!("the {data_len} bytes of VLR {i}"))?;
        let mut rec = Record {
            offset: start,
            data_len,
            user_id: [0; 16],
            record_id: u16_at(&b, 18),
            description: [0; 32],
        };
        rec.user_id.copy_from_slice(&b[2..18]);
        rec.description.copy_from_slice(&b[22..54]);
        if rec.is_laszip() {
            let vlr = LazVlr::from_buffer(&b[VLR_HEADER as usize..])
                .map_err(|e| bad_header(inp, start + VLR_HEADER, "a LASzip VLR", e.to_string()))?;
            laszip = Some(vlr);
        }
        vlrs.push((rec, b));
    }
    let mut pre_data = Vec::new();
    let gap = data_offset - inp.pos;
    inp.read_exact_append(&mut pre_data, gap, &|| {
        format!("the {gap} bytes between the VLRs and the point data")
    })?;

    let compressed = match (&laszip, compressed_bit) {
        (Some(vlr), true) => {
            if vlr.items_size() != u64::from(record_len) {
                return Err(bad_header(
                    inp,
                    at::RECORD_LENGTH,
                    format!(
                        "the record length of the LASzip VLR's items, {} bytes",
                        vlr.items_size()
                    ),
                    format!("{record_len}"),
                ));
            }
            true
        }
        (None, false) => false,
        (None, true) => {
            return Err(bad_header(
                inp,
                at::FORMAT as u64,
                "a LASzip VLR for a compressed point format (bit 7 set)",
                format!("point format {fmt_byte} and no LASzip VLR"),
            ))
        }
        (Some(_), false) => {
            return Err(bad_header(
                inp,
                at::FORMAT as u64,
                "the compression bit (128) in the point format of a file with a LASzip VLR",
                format!("point format {fmt_byte}"),
            ))
        }
    };

    // The points of an uncompressed file must all be there.
    let rl = u64::from(record_len);
    let end = points.checked_mul(rl).and_then(|b| b.checked_add(data_offset));
    if !compressed && end.is_none_or(|e| e > len) {
        let avail = len.saturating_sub(data_offset);
        let idx = avail / rl;
        return Err(FormatError::Truncated {
            path: inp.path.clone(),
            at: Location::Offset(data_offset + idx * rl),
            expected: format!("{rl} bytes for point {idx} (of {points})"),
            found: format!("{} bytes before end of file", avail % rl),
        });
    }
    // Where the data that EVLRs may not overlap ends.
    let data_end = if compressed {
        data_offset + 8
    } else {
        end.unwrap_or(len)
    };

    let waveform = raw.start_of_waveform_data_packet_record.unwrap_or(0);
    let mut evlrs = Vec::new();
    // Read here rather than through the `las` crate, which drops a count whose start is 0.
    let (first_evlr, evlr_count) = if version.1 >= 4 {
        (u64_at(&bytes, at::FIRST_EVLR), u32_at(&bytes, at::EVLR_COUNT))
    } else {
        (0, 0)
    };
    if evlr_count > 0 {
        if first_evlr < data_end {
            return Err(bad_header(
                inp,
                at::FIRST_EVLR as u64,
                format!(
                    "the start of the first EVLR (the header counts {evlr_count} EVLRs) after the \
                     point data, at byte offset {data_end} or later"
                ),
                format!("{first_evlr}"),
            ));
        }
        read_evlrs(inp, first_evlr, Some(evlr_count), len, &mut evlrs)?;
    } else if version.1 == 3 && waveform != 0 {
        if waveform < data_end {
            return Err(bad_header(
                inp,
                at::WAVEFORM as u64,
                format!("the waveform data packet record after the point data, at byte offset {data_end} or later"),
                format!("{waveform}"),
            ));
        }
        read_evlrs(inp, waveform, None, len, &mut evlrs)?;
    }
    let tail = evlrs.first().map(|r| r.offset);
    if !compressed {
        // Nothing may lie between the points and the EVLRs, or after the points.
        let stop = tail.unwrap_or(len);
        if stop > data_end {
            return Err(FormatError::TrailingData {
                path: inp.path.clone(),
                at: Location::Offset(data_end),
                found: format!(
                    "{} bytes after the last point record{}",
                    stop - data_end,
                    if tail.is_some() {
                        ", before the first EVLR"
                    } else {
                        ""
                    }
                ),
            });
        }
    }
    let mut crs: Vec<&'static str> = Vec::new();
    for c in vlrs.iter().map(|(r, _)| r).chain(&evlrs).filter_map(Record::crs) {
        if !crs.contains(&c) {
            crs.push(c);
        }
    }
    let copc = vlrs.iter().any(|(r, _)| r.is("copc", 1));
    Ok(Header {
        bytes,
        version,
        format,
        compressed,
        record_len,
        extra_bytes: record_len - base_len,
        points,
        scale,
        offset,
        min,
        max,
        data_offset,
        vlrs,
        pre_data,
        laszip,
        waveform,
        evlrs,
        tail,
        crs,
        copc,
    })
}

/// The number of point records: the legacy count (byte offset 107) and, from LAS 1.4 on, the
/// 64-bit count (byte offset 247), which must agree where both are set. A legacy count beside
/// a 64-bit count of 0 (a writer that filled in only the old field) is taken, and the output
/// writes it in both.
fn point_count(inp: &Input, bytes: &[u8], version: (u8, u8), legacy: u64) -> Result<u64, FormatError> {
    if version.1 < 4 {
        return Ok(legacy);
    }
    let wide = u64_at(bytes, at::POINT_COUNT_64);
    if legacy != 0 && wide != 0 && legacy != wide {
        return Err(bad_header(
            inp,
            at::POINT_COUNT_64 as u64,
            format!(
                "a 64-bit number of point records equal to the legacy number of point records \
                 at byte offset {}, {legacy}",
                at::POINT_COUNT
            ),
            format!("{wide}"),
        ));
    }
    Ok(wide.max(legacy))
}

/// Reads the EVLR headers from `start`: `count` of them, or (LAS 1.3) up to the end of the
/// file; the last must end at the end of the file.
fn read_evlrs(
    inp: &Input,
    start: u64,
    count: Option<u32>,
    len: u64,
    out: &mut Vec<Record>,
) -> Result<(), FormatError> {
    if let Some(n) = count {
        let room = len.saturating_sub(start);
        if u64::from(n) * EVLR_HEADER > room {
            return Err(bad_header(
                inp,
                at::EVLR_COUNT as u64,
                format!(
                    "at most {} EVLRs in the {room} bytes from byte offset {start} to the end \
                     (each has a {EVLR_HEADER}-byte header)",
                    room / EVLR_HEADER
                ),
                format!("{n}"),
            ));
        }
    }
    let mut pos = start;
    let mut i = 0u32;
    while count.map_or(pos < len, |n| i < n) {
        let mut b = [0u8; EVLR_HEADER as usize];
        inp.read_exact_at(&mut b, pos, &|| format!("the header of EVLR {i}"))?;
        let data_len = u64_at(&b, 20);
        let end = pos.checked_add(EVLR_HEADER).and_then(|p| p.checked_add(data_len));
        if end.is_none_or(|e| e > len) {
            return Err(FormatError::Truncated {
                path: inp.path.clone(),
                at: Location::Offset(pos),
                expected: format!("{} bytes for EVLR {i}", EVLR_HEADER.saturating_add(data_len)),
                found: format!("{} bytes before end of file", len - pos),
            });
        }
        let mut rec = Record {
            offset: pos,
            data_len,
            user_id: [0; 16],
            record_id: u16_at(&b, 18),
            description: [0; 32],
        };
        rec.user_id.copy_from_slice(&b[2..18]);
        rec.description.copy_from_slice(&b[28..60]);
        out.push(rec);
        pos = end.unwrap_or(len);
        i += 1;
    }
    if pos < len {
        return Err(FormatError::TrailingData {
            path: inp.path.clone(),
            at: Location::Offset(pos),
            found: format!("{} bytes after the last EVLR", len - pos),
        });
    }
    Ok(())
}

/// The 54-byte header and data of a VLR.
pub(crate) fn vlr_bytes(user_id: &str, record_id: u16, description: &str, data: &[u8]) -> Vec<u8> {
    let mut b = vec![0u8; VLR_HEADER as usize];
    b[2..2 + user_id.len().min(16)].copy_from_slice(&user_id.as_bytes()[..user_id.len().min(16)]);
    b[18..20].copy_from_slice(&record_id.to_le_bytes());
    b[20..22].copy_from_slice(&(data.len() as u16).to_le_bytes());
    let d = description.len().min(32);
    b[22..22 + d].copy_from_slice(&description.as_bytes()[..d]);
    b.extend_from_slice(data);
    b
}

/// Writes `v` little-endian at `at` of `b`.
pub(crate) fn put(b: &mut [u8], at: usize, v: &[u8]) {
    b[at..at + v.len()].copy_from_slice(v);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_fields_end_at_the_first_nul() {
        assert_eq!(trim(b"LASF_Projection\0"), "LASF_Projection");
        assert_eq!(trim(b"abc\0def"), "abc");
        let v = vlr_bytes("copc", 1, "d", &[1, 2, 3]);
        assert_eq!(v.len(), 57);
        assert_eq!(u16_at(&v, 20), 3);
        assert_eq!(trim(&v[2..18]), "copc");
    }
}
