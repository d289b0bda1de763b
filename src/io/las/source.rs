//! Streaming the point records of a LAS or LAZ file: read by position (LAZ chunks
//! decompressed on every core), decoded in parallel, the points' own bounding box measured on
//! the way. The writing side is in `sink.rs`.

use crate::io::chunk::CoordBuf;
use crate::io::las::header::{self, Header};
use crate::io::las::laz_chunks::{decompress_chunks, read_chunk_table, LazInput};
use crate::io::las::quantise::{Exact, IntBox};
use crate::io::las::sink::OutputState;
use crate::io::las::{box_holds, plan_offsets};
use crate::io::reader::FormatReader;
use crate::io::{
    Arithmetic, Chunk, ChunkKind, FileInfo, Format, FormatError, Input, Location, Output, Precision,
};
use rayon::prelude::*;
use std::ops::Range;

/// Smallest and largest x, y, z.
type Bounds = ([f64; 3], [f64; 3]);

/// Records per block of the parallel decoding and quantising.
pub(super) const PAR_BLOCK: usize = 1 << 14;

/// Bytes read at a time by the first pass over the records.
const SCAN_BLOCK: usize = 1 << 22;

/// The transform the output is planned for.
#[derive(Clone, Copy)]
pub(super) struct Plan {
    /// Column-major, as `DMat4::to_cols_array_2d`.
    pub(super) m: [[f64; 4]; 4],
    /// Whether the offsets were planned from the header's bounding box (checked against the
    /// points as they stream by), rather than from the points' own.
    pub(super) from_header: bool,
}

/// A LAS or LAZ input, streamed in chunks of point records.
pub(crate) struct LasSource {
    pub(super) info: FileInfo,
    pub(super) head: Header,
    pub(super) laz: Option<LazInput>,
    /// Point records read and not yet handed out completely: `rec[range]` is the chunk.
    pub(super) rec: Vec<u8>,
    pub(super) range: Range<usize>,
    /// Records in `rec` not yet handed out, from `range.end`.
    left: usize,
    /// Byte offset of the next records (LAS) or LAZ chunk to read.
    next_at: u64,
    pub(super) first: u64,
    done: u64,
    pub(super) pos: CoordBuf,
    /// The stored integers' box of the chunk handed out, and of every point so far.
    pub(super) chunk_box: IntBox,
    seen: IntBox,
    /// The offsets the output is quantised with.
    pub(super) out_offset: [f64; 3],
    pub(super) plan: Option<Plan>,
    /// A point did not fit the offsets planned from a header box that turned out not to
    /// hold the points: nothing more is written in this pass, and the next one is planned
    /// from the points' box.
    pub(super) overflowed: bool,
    /// The output must be written again, planned from the points' box.
    again: bool,
    pub(super) out: Option<OutputState>,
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
        plan: None,
        next_at: first_records(&head),
        head,
        laz,
        rec: Vec::new(),
        range: 0..0,
        left: 0,
        first: 0,
        done: 0,
        pos: CoordBuf::new(arithmetic.of(Precision::F64)),
        chunk_box: IntBox::EMPTY,
        seen: IntBox::EMPTY,
        overflowed: false,
        again: false,
        out: None,
        finished: false,
    })
}

/// Where the first records (LAS) or LAZ chunk start.
fn first_records(h: &Header) -> u64 {
    h.data_offset + if h.compressed { 8 } else { 0 }
}

/// The stored X, Y, Z of a record.
#[inline]
pub(super) fn ints_of(r: &[u8]) -> [i32; 3] {
    [0, 1, 2].map(|k| i32::from_le_bytes([r[4 * k], r[4 * k + 1], r[4 * k + 2], r[4 * k + 3]]))
}

impl LasSource {
    /// Reads the records of the next chunk of at most `n` points into `rec[range]`, while
    /// `write` (the records of the chunk before, if any) goes to `out` on another thread.
    fn read_records(&mut self, inp: &Input, n: usize, out: Option<&mut Output>) -> Result<(), FormatError> {
        let pending = self.out.as_mut().map(|st| std::mem::take(&mut st.pending));
        let (read, wrote) = std::thread::scope(|s| {
            let writer = match (out, pending.as_deref()) {
                (Some(out), Some(p)) if !p.is_empty() => Some(s.spawn(move || out.write_all(p))),
                _ => None,
            };
            let read = self.read_next(inp, n);
            let wrote = writer.map_or(Ok(()), |w| {
                w.join().unwrap_or_else(|_| {
                    Err(crate::io::error::io_error(
                        &inp.path,
                        "writing LAS points",
                        std::io::Error::other("the writing thread panicked"),
                    ))
                })
            });
            (read, wrote)
        });
        if let (Some(st), Some(mut p)) = (self.out.as_mut(), pending) {
            p.clear();
            st.pending = p;
        }
        wrote?;
        read
    }

    /// [`LasSource::read_records`] without the writing.
    fn read_next(&mut self, inp: &Input, n: usize) -> Result<(), FormatError> {
        let rl = usize::from(self.head.record_len);
        let left = (self.head.points - self.done) as usize;
        if self.laz.is_none() {
            let k = n.min(left);
            self.rec.resize(k * rl, 0);
            let (done, total) = (self.done, self.head.points);
            inp.read_exact_at(&mut self.rec, self.next_at, &|| {
                format!("the records of points {done}..{} (of {total})", done + k as u64)
            })?;
            self.next_at += (k * rl) as u64;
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
    fn decompress(&mut self, inp: &Input, n: usize) -> Result<(), FormatError> {
        let rl = usize::from(self.head.record_len);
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
        let at = self.next_at;
        let first = self.done;
        laz.buf.resize(bytes as usize, 0);
        inp.read_exact_at(&mut laz.buf, at, &|| {
            format!(
                "LAZ chunks {from}..{} (points {first}..{})",
                from + chunks.len(),
                first + points
            )
        })?;
        self.next_at += bytes;
        self.rec.clear();
        if let Err(why) = decompress_chunks(&laz.buf, &mut self.rec, &laz.vlr, chunks, rl) {
            return Err(FormatError::InvalidValue {
                path: inp.path.clone(),
                at: Location::Offset(at + why.at),
                expected: format!(
                    "LAZ chunks {from}..{} that decompress to points {first}..{}",
                    from + chunks.len(),
                    first + points
                ),
                found: why.what,
            });
        }
        self.range = 0..0;
        self.left = points as usize;
        Ok(())
    }

    /// x, y, z of the records in `rec[range]`, into `pos`, and their box.
    fn decode(&mut self) {
        let rl = usize::from(self.head.record_len);
        let (s, o) = (self.head.scale, self.head.offset);
        let recs = &self.rec[self.range.clone()];
        let n = recs.len() / rl;
        let blocks = recs.par_chunks(PAR_BLOCK * rl);
        fn fill<P: Send + Clone>(
            v: &mut Vec<P>,
            n: usize,
            blocks: rayon::slice::Chunks<'_, u8>,
            rl: usize,
            zero: P,
            to: impl Fn([i32; 3]) -> P + Sync,
        ) -> IntBox {
            v.clear();
            v.resize(n, zero);
            v.par_chunks_mut(PAR_BLOCK)
                .zip(blocks)
                .map(|(p, r)| {
                    let mut b = IntBox::EMPTY;
                    for (p, r) in p.iter_mut().zip(r.chunks_exact(rl)) {
                        let q = ints_of(r);
                        b.add(q);
                        *p = to(q);
                    }
                    b
                })
                .reduce(|| IntBox::EMPTY, IntBox::union)
        }
        let xyz = move |q: [i32; 3]| [0, 1, 2].map(|k| f64::from(q[k]) * s[k] + o[k]);
        self.chunk_box = match &mut self.pos {
            CoordBuf::F64(v) => fill(v, n, blocks, rl, [0.0; 3], xyz),
            CoordBuf::F32(v) => fill(v, n, blocks, rl, [0.0; 3], move |q| xyz(q).map(|c| c as f32)),
        };
        self.seen = self.seen.union(self.chunk_box);
    }

    /// The bounding box of all points, from a first pass over their records (read by
    /// position, LAZ chunks decompressed); `None` without points.
    fn points_box(&self, inp: &Input) -> Result<Option<Bounds>, FormatError> {
        let h = &self.head;
        let rl = usize::from(h.record_len);
        let scan = |recs: &[u8]| {
            recs.par_chunks(PAR_BLOCK * rl)
                .map(|b| {
                    let mut bx = IntBox::EMPTY;
                    b.chunks_exact(rl).for_each(|r| bx.add(ints_of(r)));
                    bx
                })
                .reduce(|| IntBox::EMPTY, IntBox::union)
        };
        let mut all = IntBox::EMPTY;
        let mut buf = Vec::new();
        match &self.laz {
            None => {
                let per = (SCAN_BLOCK / rl).max(1) as u64;
                let mut i = 0u64;
                while i < h.points {
                    let n = per.min(h.points - i);
                    buf.resize(n as usize * rl, 0);
                    let at = h.data_offset + i * rl as u64;
                    inp.read_exact_at(&mut buf, at, &|| format!("the records of points {i}..{}", i + n))?;
                    all = all.union(scan(&buf));
                    i += n;
                }
            }
            Some(laz) => {
                let mut at = h.data_offset + 8;
                let mut first = 0u64;
                let mut cbuf = Vec::new();
                let per = rayon::current_num_threads().max(1);
                for (b, group) in laz.chunks.chunks(per).enumerate() {
                    let bytes: u64 = group.iter().map(|e| e.byte_count).sum();
                    let points: u64 = group.iter().map(|e| e.point_count).sum();
                    cbuf.resize(bytes as usize, 0);
                    inp.read_exact_at(&mut cbuf, at, &|| format!("LAZ chunks from {}", b * per))?;
                    buf.clear();
                    if let Err(why) = decompress_chunks(&cbuf, &mut buf, &laz.vlr, group, rl) {
                        return Err(FormatError::InvalidValue {
                            path: inp.path.clone(),
                            at: Location::Offset(at + why.at),
                            expected: format!(
                                "LAZ chunks {}..{} that decompress to points {first}..{}",
                                b * per,
                                b * per + group.len(),
                                first + points
                            ),
                            found: why.what,
                        });
                    }
                    all = all.union(scan(&buf));
                    at += bytes;
                    first += points;
                }
            }
        }
        Ok(all.to_f64(h.scale, h.offset))
    }

    /// At the end of a pass: whether the output must be written again, planned from the
    /// points' own box (the header's did not hold them, and the offsets it gave differ from
    /// theirs, or a point did not fit).
    fn check_plan(&mut self) -> bool {
        let Some(plan) = self.plan.filter(|p| p.from_header) else {
            return false;
        };
        let h = &self.head;
        let Some((lo, hi)) = self.seen.to_f64(h.scale, h.offset) else {
            return false;
        };
        let half = h.scale.map(|s| 0.5 * s.abs());
        let holds = (0..3).all(|k| h.min[k] - half[k] <= lo[k] && hi[k] <= h.max[k] + half[k]);
        if holds && !self.overflowed {
            return false;
        }
        let offsets = plan_offsets(h.scale, h.offset, lo, hi, &plan.m);
        let same = (0..3).all(|k| offsets[k].to_bits() == self.out_offset[k].to_bits());
        if same && !self.overflowed {
            return false;
        }
        self.out_offset = offsets;
        self.plan = Some(Plan {
            from_header: false,
            ..plan
        });
        true
    }
}

impl FormatReader for LasSource {
    fn info(&self) -> &FileInfo {
        &self.info
    }

    fn plan_affine(&mut self, inp: &Input, m: &[[f64; 4]; 4]) -> Result<(), FormatError> {
        let h = &self.head;
        let (mut min, mut max) = (h.min, h.max);
        let from_header = (0..3).all(|k| box_holds(h.scale[k], h.offset[k], min[k], max[k]));
        if !from_header {
            if let Some((lo, hi)) = self.points_box(inp)? {
                (min, max) = (lo, hi);
            }
        }
        self.out_offset = plan_offsets(h.scale, h.offset, min, max, m);
        self.plan = Some(Plan { m: *m, from_header });
        Ok(())
    }

    fn written(&self) -> Option<FileInfo> {
        self.out.as_ref().map(|o| o.info.clone())
    }

    fn begin(&mut self, out: &mut Output) -> Result<(), FormatError> {
        self.begin_output(out)
    }

    fn next_chunk(
        &mut self,
        inp: &mut Input,
        out: Option<&mut Output>,
        n: usize,
    ) -> Result<bool, FormatError> {
        if self.done == self.head.points {
            if self.finished {
                return Ok(false);
            }
            self.finished = true;
            if self.check_plan() {
                self.again = true;
                return Ok(false);
            }
            if let Some(out) = out {
                self.finish(inp, out)?;
            }
            return Ok(false);
        }
        self.read_records(inp, n, out)?;
        self.decode();
        self.first = self.done;
        self.done += self.pos.len() as u64;
        Ok(true)
    }

    fn restart(&mut self) -> bool {
        if !std::mem::take(&mut self.again) {
            return false;
        }
        self.rec.clear();
        self.range = 0..0;
        self.left = 0;
        self.next_at = first_records(&self.head);
        if let Some(laz) = self.laz.as_mut() {
            laz.next = 0;
        }
        self.first = 0;
        self.done = 0;
        self.seen = IntBox::EMPTY;
        self.overflowed = false;
        self.out = None;
        self.finished = false;
        true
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
        self.write_records(out)
    }
}

impl LasSource {
    /// The planned transform for exact rounding, with the error bound of this chunk's points.
    pub(super) fn exact(&self) -> Option<Exact> {
        let plan = self.plan?;
        let h = &self.head;
        let (lo, hi) = self.chunk_box.to_f64(h.scale, h.offset)?;
        Some(Exact::new(&plan.m, h.scale, h.offset, lo, hi))
    }
}
