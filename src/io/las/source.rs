//! Streaming the point records of a LAS or LAZ file, and writing them back as LAS or LAZ
//! with only x, y, z changed.

use crate::io::chunk::CoordBuf;
use crate::io::las::header::{self, at, put, Header, Record, COMPRESSED_BIT};
use crate::io::las::laz_chunks::{compress, decompress_chunks, read_chunk_table, LazInput, LazOutput};
use crate::io::las::quantise::{Exact, Patched, Quantise};
use crate::io::las::{box_holds, plan_offsets, LasInfo, LAZ_CHUNK_POINTS};
use crate::io::reader::FormatReader;
use crate::io::{
    Arithmetic, Chunk, ChunkKind, FileInfo, Format, FormatError, Input, Location, Output, Precision,
};
use laz::laszip::ChunkTable;
use laz::{LazVlr, LazVlrBuilder};
use rayon::prelude::*;
use std::ops::Range;

/// Smallest and largest x, y, z.
type Bounds = ([f64; 3], [f64; 3]);

/// Records per block of the parallel decoding and quantising.
const PAR_BLOCK: usize = 1 << 14;

/// Bytes of EVLR data copied at a time.
const COPY_BLOCK: usize = 1 << 20;

/// What is being written.
struct OutputState {
    laz: Option<LazOutput>,
    /// Where the point data (the LAZ chunk table offset first) starts.
    data_offset: u64,
    /// The header as written, patched again at the end.
    header: Vec<u8>,
    /// Smallest and largest quantised coordinate per axis.
    lo: [i32; 3],
    hi: [i32; 3],
    written: u64,
    /// The written file's description.
    info: FileInfo,
}

/// A LAS or LAZ input, streamed in chunks of point records.
pub(crate) struct LasSource {
    info: FileInfo,
    head: Header,
    laz: Option<LazInput>,
    /// Point records read and not yet handed out completely: `rec[range]` is the chunk.
    rec: Vec<u8>,
    range: Range<usize>,
    /// Records in `rec` not yet handed out, from `range.end`.
    left: usize,
    first: u64,
    done: u64,
    pos: CoordBuf,
    /// The offsets the output is quantised with.
    out_offset: [f64; 3],
    /// The planned transform, for exact rounding.
    exact: Option<Exact>,
    out: Option<OutputState>,
    finished: bool,
}

/// Opens a LAS or LAZ input: header, VLRs, EVLRs and (LAZ) chunk table.
pub(crate) fn open(inp: &mut Input, arithmetic: Arithmetic) -> Result<LasSource, FormatError> {
    let head = header::read(inp)?;
    let laz = if head.compressed {
        Some(read_chunk_table(inp, &head)?)
    } else {
        None
    };
    let info = FileInfo {
        format: if head.compressed { Format::Laz } else { Format::Las },
        points: head.points,
        precision: Precision::F64,
        has_normals: false,
        data_offset: head.data_offset,
        ply: None,
        npy: None,
        las: Some(head.info()),
        warnings: head.warnings(),
    };
    Ok(LasSource {
        info,
        out_offset: head.offset,
        exact: None,
        head,
        laz,
        rec: Vec::new(),
        range: 0..0,
        left: 0,
        first: 0,
        done: 0,
        pos: CoordBuf::new(arithmetic.of(Precision::F64)),
        out: None,
        finished: false,
    })
}

impl LasSource {
    /// Reads the records of the next chunk of at most `n` points into `rec[range]`.
    fn read_records(&mut self, inp: &mut Input, n: usize) -> Result<(), FormatError> {
        let rl = usize::from(self.head.record_len);
        let left = (self.head.points - self.done) as usize;
        if self.laz.is_none() {
            let k = n.min(left);
            self.rec.clear();
            let start = inp.pos;
            let done = self.done;
            let total = self.head.points;
            inp.read_exact_append(&mut self.rec, (k * rl) as u64, &|| {
                format!("the records of points {done}..{} (of {total})", done + k as u64)
            })
            .map_err(|e| match e {
                FormatError::Truncated { path, found, .. } => FormatError::Truncated {
                    path,
                    at: Location::Offset(start),
                    expected: format!(
                        "{} bytes for points {done}..{} (of {total})",
                        k * rl,
                        done + k as u64
                    ),
                    found,
                },
                e => e,
            })?;
            self.range = 0..k * rl;
            return Ok(());
        }
        if self.left == 0 {
            self.decompress(inp, n)?;
        }
        let k = n.min(self.left);
        let start = self.range.end;
        self.range = start..start + k * rl;
        self.left -= k;
        Ok(())
    }

    /// Decompresses the next LAZ chunks, at least one and as many as hold `n` points, into
    /// `rec`.
    fn decompress(&mut self, inp: &mut Input, n: usize) -> Result<(), FormatError> {
        let rl = u64::from(self.head.record_len);
        let Some(laz) = self.laz.as_mut() else {
            return Ok(());
        };
        let from = laz.next;
        let mut points = 0u64;
        let mut bytes = 0u64;
        while laz.next < laz.chunks.len() && (laz.next == from || points < n as u64) {
            points += laz.chunks[laz.next].point_count;
            bytes += laz.chunks[laz.next].byte_count;
            laz.next += 1;
        }
        let chunks = &laz.chunks[from..laz.next];
        let at = inp.pos;
        let first = self.done;
        laz.buf.clear();
        inp.read_exact_append(&mut laz.buf, bytes, &|| {
            format!(
                "LAZ chunks {from}..{} (points {first}..{})",
                from + chunks.len(),
                first + points
            )
        })?;
        self.rec.clear();
        if let Err(why) = decompress_chunks(&laz.buf, &mut self.rec, &laz.vlr, chunks, rl as usize) {
            return Err(FormatError::InvalidValue {
                path: inp.path.clone(),
                at: Location::Offset(at),
                expected: format!(
                    "LAZ chunks {from}..{} that decompress to points {first}..{}",
                    from + chunks.len(),
                    first + points
                ),
                found: why,
            });
        }
        self.range = 0..0;
        self.left = points as usize;
        Ok(())
    }

    /// x, y, z of the records in `rec[range]`, into `pos`.
    fn decode(&mut self) {
        let rl = usize::from(self.head.record_len);
        let (s, o) = (self.head.scale, self.head.offset);
        let recs = &self.rec[self.range.clone()];
        let n = recs.len() / rl;
        let xyz = |r: &[u8]| {
            [0, 1, 2].map(|k| {
                let q = i32::from_le_bytes([r[4 * k], r[4 * k + 1], r[4 * k + 2], r[4 * k + 3]]);
                f64::from(q) * s[k] + o[k]
            })
        };
        let blocks = recs.par_chunks(PAR_BLOCK * rl);
        match &mut self.pos {
            CoordBuf::F64(v) => {
                v.clear();
                v.resize(n, [0.0; 3]);
                v.par_chunks_mut(PAR_BLOCK).zip(blocks).for_each(|(p, r)| {
                    p.iter_mut()
                        .zip(r.chunks_exact(rl))
                        .for_each(|(p, r)| *p = xyz(r));
                });
            }
            CoordBuf::F32(v) => {
                v.clear();
                v.resize(n, [0.0; 3]);
                v.par_chunks_mut(PAR_BLOCK).zip(blocks).for_each(|(p, r)| {
                    p.iter_mut()
                        .zip(r.chunks_exact(rl))
                        .for_each(|(p, r)| *p = xyz(r).map(|c| c as f32));
                });
            }
        }
    }

    /// The bounding box of all points, from a first pass over their records (read by
    /// position, LAZ chunks decompressed); `None` without points.
    fn points_box(&self, inp: &Input) -> Result<Option<Bounds>, FormatError> {
        let h = &self.head;
        let rl = usize::from(h.record_len);
        let mut lo = [i32::MAX; 3];
        let mut hi = [i32::MIN; 3];
        let mut scan = |recs: &[u8]| {
            for r in recs.chunks_exact(rl) {
                for k in 0..3 {
                    let q = i32::from_le_bytes([r[4 * k], r[4 * k + 1], r[4 * k + 2], r[4 * k + 3]]);
                    lo[k] = lo[k].min(q);
                    hi[k] = hi[k].max(q);
                }
            }
        };
        let mut buf = Vec::new();
        match &self.laz {
            None => {
                let per = (COPY_BLOCK / rl).max(1) as u64;
                let mut i = 0u64;
                while i < h.points {
                    let n = per.min(h.points - i);
                    buf.resize(n as usize * rl, 0);
                    let at = h.data_offset + i * rl as u64;
                    inp.read_exact_at(&mut buf, at, &|| format!("the records of points {i}..{}", i + n))?;
                    scan(&buf);
                    i += n;
                }
            }
            Some(laz) => {
                let mut at = h.data_offset + 8;
                let mut first = 0u64;
                let mut cbuf = Vec::new();
                for (c, e) in laz.chunks.iter().enumerate() {
                    cbuf.resize(e.byte_count as usize, 0);
                    inp.read_exact_at(&mut cbuf, at, &|| format!("LAZ chunk {c}"))?;
                    buf.clear();
                    let one = std::slice::from_ref(e);
                    if let Err(why) = decompress_chunks(&cbuf, &mut buf, &laz.vlr, one, rl) {
                        return Err(FormatError::InvalidValue {
                            path: inp.path.clone(),
                            at: Location::Offset(at),
                            expected: format!(
                                "LAZ chunk {c} that decompresses to points {first}..{}",
                                first + e.point_count
                            ),
                            found: why,
                        });
                    }
                    scan(&buf);
                    at += e.byte_count;
                    first += e.point_count;
                }
            }
        }
        if h.points == 0 {
            return Ok(None);
        }
        let (s, o) = (h.scale, h.offset);
        Ok(Some((
            [0, 1, 2].map(|k| f64::from(lo[k]) * s[k] + o[k]),
            [0, 1, 2].map(|k| f64::from(hi[k]) * s[k] + o[k]),
        )))
    }

    /// Writes everything after the points and completes the header.
    fn finish(&mut self, inp: &Input, out: &mut Output) -> Result<(), FormatError> {
        let Some(st) = self.out.as_mut() else {
            return Ok(());
        };
        if let Some(laz) = st.laz.as_mut() {
            compress(laz, out, true)?;
            let table_at = out.pos;
            let mut t = Vec::new();
            laz.table
                .write_to(&mut t, &laz.vlr)
                .map_err(|e| crate::io::error::io_error(out.path(), "writing the LAZ chunk table", e))?;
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
        if st.written > 0 {
            let (s, o) = (self.head.scale, self.out_offset);
            for k in 0..3 {
                let lo = f64::from(st.lo[k]) * s[k] + o[k];
                let hi = f64::from(st.hi[k]) * s[k] + o[k];
                put(h, at::BOUNDS + 16 * k, &hi.to_le_bytes());
                put(h, at::BOUNDS + 16 * k + 8, &lo.to_le_bytes());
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

impl FormatReader for LasSource {
    fn info(&self) -> &FileInfo {
        &self.info
    }

    fn plan_affine(&mut self, inp: &Input, m: &[[f64; 4]; 4]) -> Result<(), FormatError> {
        let h = &self.head;
        let (mut min, mut max) = (h.min, h.max);
        if !(0..3).all(|k| box_holds(h.scale[k], h.offset[k], min[k], max[k])) {
            if let Some((lo, hi)) = self.points_box(inp)? {
                (min, max) = (lo, hi);
            }
        }
        self.out_offset = plan_offsets(h.scale, h.offset, min, max, m);
        self.exact = Some(Exact::new(m, h.scale, h.offset, min, max));
        Ok(())
    }

    fn written(&self) -> Option<FileInfo> {
        self.out.as_ref().map(|o| o.info.clone())
    }

    fn begin(&mut self, out: &mut Output) -> Result<(), FormatError> {
        if !out.seekable() {
            return Err(FormatError::NeedsSeekable {
                path: out.path().to_path_buf(),
                what: "a LAS or LAZ output (its header is completed at the end)".to_string(),
            });
        }
        let compress = out.format() == Format::Laz;
        let h = &self.head;
        let mut bytes = h.bytes.clone();
        let fmt = if compress {
            h.format | COMPRESSED_BIT
        } else {
            h.format
        };
        bytes[at::FORMAT] = fmt;
        for k in 0..3 {
            put(&mut bytes, at::OFFSET + 8 * k, &self.out_offset[k].to_le_bytes());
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
                .map_err(|e| crate::io::error::io_error(out.path(), "writing the LASzip VLR", e))?;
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
            lo: [i32::MAX; 3],
            hi: [i32::MIN; 3],
            written: 0,
            info,
        });
        Ok(())
    }

    fn next_chunk(
        &mut self,
        inp: &mut Input,
        out: Option<&mut Output>,
        n: usize,
    ) -> Result<bool, FormatError> {
        if self.done == self.head.points {
            if let (Some(out), false) = (out, self.finished) {
                self.finished = true;
                self.finish(inp, out)?;
            }
            return Ok(false);
        }
        self.read_records(inp, n)?;
        self.decode();
        self.first = self.done;
        self.done += self.pos.len() as u64;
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
        let Some(st) = self.out.as_mut() else {
            return Err(crate::io::error::io_error(
                out.path(),
                "writing LAS points",
                std::io::Error::other("the output's header was not written"),
            ));
        };
        let rl = usize::from(self.head.record_len);
        let (s, o) = (self.head.scale, self.out_offset);
        let same_offset = [0, 1, 2].map(|k| o[k].to_bits() == self.head.offset[k].to_bits());
        let q = Quantise {
            rl,
            s,
            o,
            same_offset,
            f32s: matches!(self.pos, CoordBuf::F32(_)),
            exact: self.exact,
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
        for part in parts {
            for k in 0..3 {
                st.lo[k] = st.lo[k].min(part.lo[k]);
                st.hi[k] = st.hi[k].max(part.hi[k]);
            }
            bad = bad.or(part.bad);
        }
        if let Some((i, k, v)) = bad {
            let axis = ["x", "y", "z"][k];
            let idx = self.first + i as u64;
            let hint =
                "; the header's bounding box, from which the offset is planned, may not hold the points";
            return Err(FormatError::InvalidValue {
                path: out.path().to_path_buf(),
                at: Location::Point(idx),
                expected: format!(
                    "coordinate {axis} of point {idx} within the i32 range of the output's \
                     scale {} and offset {}{hint}",
                    s[k], o[k]
                ),
                found: format!("{v}"),
            });
        }
        st.written += (recs.len() / rl) as u64;
        match st.laz.as_mut() {
            None => out.write_all(recs),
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
}
