//! Writing a LAS stream back as LAS or LAZ: the header (patched where the output differs),
//! the VLRs, the point records with only X, Y, Z re-quantised (in parallel), the LAZ chunk
//! table and the EVLRs, and the header completed with the true bounding box.

use crate::io::chunk::CoordBuf;
use crate::io::las::header::{self, at, put, Record, COMPRESSED_BIT};
use crate::io::las::laz_chunks::{compress, LazOutput};
use crate::io::las::quantise::{IntBox, Patched, Quantise};
use crate::io::las::source::{LasSource, PAR_BLOCK};
use crate::io::las::{LasInfo, LAZ_CHUNK_POINTS};
use crate::io::{FileInfo, Format, FormatError, Input, Location, Output};
use laz::laszip::ChunkTable;
use laz::{LazVlr, LazVlrBuilder};
use rayon::prelude::*;

/// Bytes of EVLR data copied at a time.
const COPY_BLOCK: usize = 1 << 20;

/// What is being written.
pub(super) struct OutputState {
    laz: Option<LazOutput>,
    /// Where the point data (the LAZ chunk table offset first) starts.
    data_offset: u64,
    /// The header as written, patched again at the end.
    header: Vec<u8>,
    /// The quantised coordinates written.
    written_box: IntBox,
    written: u64,
    /// LAS records patched and not yet written (they go out while the next are read).
    pub(super) pending: Vec<u8>,
    /// The written file's description.
    pub(super) info: FileInfo,
}

fn io_error(out: &Output, what: &str, e: impl std::fmt::Display) -> FormatError {
    crate::io::error::io_error(out.path(), what, std::io::Error::other(e.to_string()))
}

impl LasSource {
    /// Writes the header, the VLRs (a LASzip VLR for LAZ output) and what lies between them
    /// and the points.
    pub(super) fn begin_output(&mut self, out: &mut Output) -> Result<(), FormatError> {
        if !out.seekable() {
            return Err(FormatError::NeedsSeekable {
                path: out.path().to_path_buf(),
                what: "a LAS or LAZ output (its header is completed at the end)".to_string(),
            });
        }
        let compress = out.format() == Format::Laz;
        let h = &self.head;
        let mut bytes = h.bytes.clone();
        bytes[at::FORMAT] = if compress {
            h.format | COMPRESSED_BIT
        } else {
            h.format
        };
        for k in 0..3 {
            put(&mut bytes, at::OFFSET + 8 * k, &self.out_offset[k].to_le_bytes());
        }
        if h.version.1 >= 4 {
            // Both counts say how many points there are (a legacy count alone was read).
            put(&mut bytes, at::POINT_COUNT_64, &h.points.to_le_bytes());
        }
        let laz_vlr = if compress {
            let vlr = LazVlrBuilder::default()
                .with_point_format(h.format, h.extra_bytes)
                .map_err(|e| FormatError::Unsupported {
                    path: out.path().to_path_buf(),
                    at: Location::Offset(at::FORMAT as u64),
                    what: "point format for LAZ output".to_string(),
                    found: format!("{} ({e})", h.format),
                })?
                .with_fixed_chunk_size(LAZ_CHUNK_POINTS)
                .build();
            Some(vlr)
        } else {
            None
        };
        let mut vlrs: Vec<u8> = Vec::new();
        let mut kept: Vec<Record> = Vec::new();
        for (r, b) in h.vlrs.iter().filter(|(r, _)| !r.is_laszip() && !r.is_copc()) {
            vlrs.extend_from_slice(b);
            kept.push(r.clone());
        }
        if let Some(vlr) = &laz_vlr {
            let mut data = Vec::new();
            vlr.write_to(&mut data)
                .map_err(|e| io_error(out, "writing the LASzip VLR", e))?;
            let b = header::vlr_bytes(LazVlr::USER_ID, LazVlr::RECORD_ID, "http://laszip.org", &data);
            let mut rec = Record {
                offset: 0,
                data_len: data.len() as u64,
                user_id: [0; 16],
                record_id: LazVlr::RECORD_ID,
                description: [0; 32],
            };
            rec.user_id.copy_from_slice(&b[2..18]);
            rec.description.copy_from_slice(&b[22..54]);
            kept.push(rec);
            vlrs.extend_from_slice(&b);
        }
        let data_offset = (bytes.len() + vlrs.len() + h.pre_data.len()) as u64;
        let Ok(data_offset32) = u32::try_from(data_offset) else {
            return Err(FormatError::InvalidValue {
                path: out.path().to_path_buf(),
                at: Location::Offset(at::POINT_DATA as u64),
                expected: "an offset to the point data within 32 bits".to_string(),
                found: format!("{data_offset}"),
            });
        };
        put(&mut bytes, at::POINT_DATA, &data_offset32.to_le_bytes());
        put(&mut bytes, at::VLR_COUNT, &(kept.len() as u32).to_le_bytes());
        out.write_all(&bytes)?;
        out.write_all(&vlrs)?;
        out.write_all(&h.pre_data)?;
        if compress {
            // The chunk table's offset, written at the end.
            out.write_all(&(-1i64).to_le_bytes())?;
        }
        let mut las: LasInfo = h.info();
        las.compressed = compress;
        las.offset = self.out_offset;
        las.vlrs = kept.iter().map(Record::info).collect();
        las.copc = false;
        let info = FileInfo {
            format: out.format(),
            data_offset,
            las: Some(las),
            ..self.info.clone()
        };
        self.out = Some(OutputState {
            laz: laz_vlr.map(|vlr| LazOutput {
                vlr,
                pending: Vec::new(),
                table: ChunkTable::default(),
                compressed: Vec::new(),
            }),
            data_offset,
            header: bytes,
            written_box: IntBox::EMPTY,
            written: 0,
            pending: Vec::new(),
            info,
        });
        Ok(())
    }

    /// Re-quantises the chunk's x, y, z into its records (in parallel) and queues them for
    /// writing (LAS: written while the next chunk is read; LAZ: compressed once every core
    /// has a whole chunk).
    pub(super) fn write_records(&mut self, out: &mut Output) -> Result<(), FormatError> {
        let exact = self.exact();
        let Some(st) = self.out.as_mut() else {
            return Err(io_error(
                out,
                "writing LAS points",
                "the output's header was not written",
            ));
        };
        if self.overflowed {
            // This pass is written again; what is left of it only measures the points.
            return Ok(());
        }
        let rl = usize::from(self.head.record_len);
        let (s, o) = (self.head.scale, self.out_offset);
        let q = Quantise {
            rl,
            s,
            o,
            same_offset: [0, 1, 2].map(|k| o[k].to_bits() == self.head.offset[k].to_bits()),
            f32s: matches!(self.pos, CoordBuf::F32(_)),
            exact,
        };
        let recs = &mut self.rec[self.range.clone()];
        let blocks = recs.par_chunks_mut(PAR_BLOCK * rl);
        let parts: Vec<Patched> = match &self.pos {
            CoordBuf::F64(v) => blocks
                .zip(v.par_chunks(PAR_BLOCK))
                .enumerate()
                .map(|(b, (r, p))| q.patch(r, p, |p| *p, b * PAR_BLOCK))
                .collect(),
            CoordBuf::F32(v) => blocks
                .zip(v.par_chunks(PAR_BLOCK))
                .enumerate()
                .map(|(b, (r, p))| q.patch(r, p, |p| p.map(f64::from), b * PAR_BLOCK))
                .collect(),
        };
        let mut bad = None;
        let mut patched = IntBox::EMPTY;
        for part in parts {
            patched = patched.union(part.ints);
            bad = bad.or(part.bad);
        }
        if let Some((i, k, v)) = bad {
            if self.plan.is_some_and(|p| p.from_header) {
                // The header's box, which planned the offsets, does not hold the points:
                // the output is planned again from theirs once they are all measured.
                self.overflowed = true;
                return Ok(());
            }
            let axis = ["x", "y", "z"][k];
            let idx = self.first + i as u64;
            return Err(FormatError::InvalidValue {
                path: out.path().to_path_buf(),
                at: Location::Point(idx),
                expected: format!(
                    "coordinate {axis} of point {idx} within the i32 range of the output's \
                     scale {} and offset {}",
                    s[k], o[k]
                ),
                found: format!("{v}"),
            });
        }
        st.written_box = st.written_box.union(patched);
        st.written += (recs.len() / rl) as u64;
        match st.laz.as_mut() {
            None => {
                if self.range.start == 0 && self.range.end == self.rec.len() {
                    std::mem::swap(&mut self.rec, &mut st.pending);
                } else {
                    st.pending.extend_from_slice(&self.rec[self.range.clone()]);
                }
                Ok(())
            }
            Some(laz) => {
                laz.pending.extend_from_slice(recs);
                // Enough whole chunks for every core before compressing.
                let batch = laz.vlr.chunk_size() as usize * rl * rayon::current_num_threads().max(2);
                if laz.pending.len() >= batch {
                    compress(laz, out, false)?;
                }
                Ok(())
            }
        }
    }

    /// Writes everything after the points and completes the header.
    pub(super) fn finish(&mut self, inp: &Input, out: &mut Output) -> Result<(), FormatError> {
        let Some(st) = self.out.as_mut() else {
            return Ok(());
        };
        out.write_all(&st.pending)?;
        st.pending = Vec::new();
        if let Some(laz) = st.laz.as_mut() {
            compress(laz, out, true)?;
            let table_at = out.pos;
            let mut t = Vec::new();
            laz.table
                .write_to(&mut t, &laz.vlr)
                .map_err(|e| io_error(out, "writing the LAZ chunk table", e))?;
            out.write_all(&t)?;
            out.write_at(st.data_offset, &(table_at as i64).to_le_bytes())?;
        }
        // EVLRs, byte for byte; the COPC hierarchy is left out.
        let mut moved: Vec<(u64, u64)> = Vec::new();
        let mut block = Vec::new();
        for r in self.head.evlrs.iter().filter(|r| !r.is_copc()) {
            moved.push((r.offset, out.pos));
            copy_at(inp, out, r, &mut block)?;
        }
        let h = &mut st.header;
        if let Some((lo, hi)) = st.written_box.to_f64(self.head.scale, self.out_offset) {
            for k in 0..3 {
                put(h, at::BOUNDS + 16 * k, &hi[k].to_le_bytes());
                put(h, at::BOUNDS + 16 * k + 8, &lo[k].to_le_bytes());
            }
        }
        let (_, minor) = self.head.version;
        if minor >= 3 && self.head.waveform != 0 {
            let new = match moved.iter().find(|(old, _)| *old == self.head.waveform) {
                Some(&(_, new)) => new,
                None => self.head.waveform,
            };
            put(h, at::WAVEFORM, &new.to_le_bytes());
        }
        if minor >= 4 && !self.head.evlrs.is_empty() {
            let first = moved.first().map_or(0, |&(_, new)| new);
            put(h, at::FIRST_EVLR, &first.to_le_bytes());
            put(h, at::EVLR_COUNT, &(moved.len() as u32).to_le_bytes());
        }
        out.write_at(0, h)?;
        if let Some(las) = st.info.las.as_mut() {
            las.min = [0, 1, 2].map(|k| header::f64_at(h, at::BOUNDS + 16 * k + 8));
            las.max = [0, 1, 2].map(|k| header::f64_at(h, at::BOUNDS + 16 * k));
            las.evlrs = self
                .head
                .evlrs
                .iter()
                .filter(|r| !r.is_copc())
                .map(Record::info)
                .collect();
        }
        Ok(())
    }
}

/// Copies EVLR `r` from the input to the output, a block at a time.
fn copy_at(inp: &Input, out: &mut Output, r: &Record, block: &mut Vec<u8>) -> Result<(), FormatError> {
    let total = r.total(true);
    let mut done = 0u64;
    while done < total {
        let n = (total - done).min(COPY_BLOCK as u64) as usize;
        block.resize(n, 0);
        inp.read_exact_at(block, r.offset + done, &|| {
            format!("EVLR `{}` {} ({total} bytes)", r.info().user_id, r.record_id)
        })?;
        out.write_all(block)?;
        done += n as u64;
    }
    Ok(())
}
