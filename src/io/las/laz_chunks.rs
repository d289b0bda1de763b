//! The LAZ side of a LAS stream: the chunk table of an input, checked against the file
//! before anything is decompressed, parallel decompression of whole chunks (a piece at a time
//! where a chunk claims more points than its bytes plausibly hold), and parallel compression
//! of the output's chunks.

use crate::io::las::header::{at, Header};
use crate::io::{FormatError, Input, Location, Output};
use laz::laszip::{ChunkTable, ChunkTableEntry};
use laz::LazVlr;
use rayon::prelude::*;
use std::io::Cursor;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Most bytes one LAZ chunk may decompress to.
const MAX_CHUNK_BYTES: u64 = 1 << 30;
/// Records per compressed byte beyond which a LAZ chunk is decompressed a piece at a time.
/// Real LiDAR compresses 5-20 times; constant records a thousand times and more.
const EXPANSION: u64 = 32;
/// Points per piece of a chunk decompressed a piece at a time.
const PIECE_POINTS: usize = 4096;

/// Where the compressed chunks of a LAZ input are, and how far they were read.
pub(super) struct LazInput {
    pub(super) vlr: LazVlr,
    /// Point and byte count of each chunk (the last fixed-size chunk's true count).
    pub(super) chunks: Vec<ChunkTableEntry>,
    /// The next chunk to read.
    pub(super) next: usize,
    /// Compressed bytes of the chunks being decompressed.
    pub(super) buf: Vec<u8>,
}

/// The LAZ side of an output: points waiting for a whole chunk, and the chunk table.
pub(super) struct LazOutput {
    pub(super) vlr: LazVlr,
    pub(super) pending: Vec<u8>,
    pub(super) table: ChunkTable,
    pub(super) compressed: Vec<u8>,
}

/// Reads the chunk table offset (leaving `inp` at the first chunk) and the chunk table,
/// checking it against the point count and the file's size.
pub(super) fn read_chunk_table(inp: &mut Input, head: &Header) -> Result<LazInput, FormatError> {
    let vlr = head.laszip.clone().ok_or_else(|| FormatError::BadHeader {
        path: inp.path.clone(),
        at: Location::Offset(at::FORMAT as u64),
        expected: "a LASzip VLR".to_string(),
        found: "none".to_string(),
    })?;
    let path = inp.path.clone();
    let bad = |at: u64, expected: String, found: String| FormatError::BadHeader {
        path: path.clone(),
        at: Location::Offset(at),
        expected,
        found,
    };
    let start = head.data_offset;
    let len = inp.len.unwrap_or(0);
    let mut b = [0u8; 8];
    inp.read_exact(&mut b, &|| "the offset of the LAZ chunk table".to_string())?;
    let first_chunk = start + 8;
    let mut lazin = LazInput {
        vlr,
        chunks: Vec::new(),
        next: 0,
        buf: Vec::new(),
    };
    let mut table_at = i64::from_le_bytes(b);
    if table_at <= start as i64 && head.points > 0 {
        // A writer that could not seek back leaves -1 here and the offset at the end.
        let mut e = [0u8; 8];
        if len >= first_chunk + 8 {
            inp.read_exact_at(&mut e, len - 8, &|| {
                "the offset of the LAZ chunk table".to_string()
            })?;
        }
        table_at = i64::from_le_bytes(e);
    }
    let end = head.tail.unwrap_or(len);
    if head.points == 0 {
        // No points: no chunk, or a table that lists none.
        if table_at > first_chunk as i64 && table_at as u64 + 8 <= end {
            let mut t = [0u8; 8];
            inp.read_exact_at(&mut t, table_at as u64, &|| {
                "the LAZ chunk table's header".to_string()
            })?;
            let count = u32::from_le_bytes([t[4], t[5], t[6], t[7]]);
            if count > 0 {
                let field = if head.version.1 >= 4 {
                    at::POINT_COUNT_64
                } else {
                    at::POINT_COUNT
                };
                return Err(bad(
                    field as u64,
                    format!(
                        "a number of point records for the {count} LAZ chunk(s) of the chunk table at \
                         byte offset {table_at} ({} bytes of compressed points)",
                        table_at as u64 - first_chunk
                    ),
                    "0".to_string(),
                ));
            }
        }
        return Ok(lazin);
    }
    if table_at <= first_chunk as i64 || table_at as u64 + 8 > end {
        return Err(bad(
            start,
            format!(
                "the offset of the LAZ chunk table, between {first_chunk} and {}",
                end.saturating_sub(8)
            ),
            format!("{table_at}"),
        ));
    }
    let table_at = table_at as u64;
    let mut t = [0u8; 8];
    inp.read_exact_at(&mut t, table_at, &|| "the LAZ chunk table's header".to_string())?;
    let count = u64::from(u32::from_le_bytes([t[4], t[5], t[6], t[7]]));
    let variable = lazin.vlr.uses_variable_size_chunks();
    let data_bytes = table_at - first_chunk;
    let expected_count = if variable {
        None
    } else {
        let size = u64::from(lazin.vlr.chunk_size().max(1));
        Some(head.points.div_ceil(size))
    };
    if count > head.points || count > data_bytes || expected_count.is_some_and(|c| c != count) || count == 0 {
        return Err(bad(
            table_at + 4,
            match expected_count {
                Some(c) => format!(
                    "{c} LAZ chunks for {} points of {} per chunk",
                    head.points,
                    lazin.vlr.chunk_size()
                ),
                None => format!("between 1 and {} LAZ chunks", head.points.min(data_bytes)),
            },
            format!("{count}"),
        ));
    }
    // Two arithmetic-coded 32-bit numbers per chunk: at most 10 bytes, and 4 to start.
    let table_len = (end - table_at).min(16 + 10 * count);
    let mut tb = vec![0u8; table_len as usize];
    inp.read_exact_at(&mut tb, table_at, &|| "the LAZ chunk table".to_string())?;
    let parsed = catch_unwind(AssertUnwindSafe(|| {
        ChunkTable::read(&mut Cursor::new(&tb[..]), variable)
    }));
    let table = match parsed {
        Ok(Ok(t)) => t,
        Ok(Err(e)) => return Err(bad(table_at, "a LAZ chunk table".to_string(), e.to_string())),
        Err(_) => {
            return Err(bad(
                table_at,
                "a LAZ chunk table".to_string(),
                "undecodable data".to_string(),
            ))
        }
    };
    let mut entries: Vec<ChunkTableEntry> = table.as_ref().to_vec();
    if entries.len() as u64 != count {
        return Err(bad(
            table_at,
            format!("{count} chunk table entries"),
            format!("{}", entries.len()),
        ));
    }
    if !variable {
        let size = u64::from(lazin.vlr.chunk_size());
        let mut left = head.points;
        for e in &mut entries {
            e.point_count = left.min(size);
            left -= e.point_count;
        }
    }
    let points: u64 = entries.iter().map(|e| e.point_count).fold(0, u64::saturating_add);
    let bytes: u64 = entries.iter().map(|e| e.byte_count).fold(0, u64::saturating_add);
    if points != head.points {
        return Err(bad(
            table_at,
            format!("LAZ chunks holding the header's {} points", head.points),
            format!("chunks of {points} points"),
        ));
    }
    if bytes > data_bytes {
        return Err(bad(
            table_at,
            format!("LAZ chunks within the {data_bytes} bytes before the chunk table"),
            format!("chunks of {bytes} bytes"),
        ));
    }
    let rl = u64::from(head.record_len);
    if let Some((i, e)) = entries
        .iter()
        .enumerate()
        .find(|(_, e)| e.point_count * rl > MAX_CHUNK_BYTES)
    {
        return Err(FormatError::Unsupported {
            path: inp.path.clone(),
            at: Location::Offset(table_at),
            what: format!("size of LAZ chunk {i}"),
            found: format!(
                "{} points (at most {} bytes of records supported)",
                e.point_count, MAX_CHUNK_BYTES
            ),
        });
    }
    lazin.chunks = entries;
    Ok(lazin)
}

/// Why LAZ chunks could not be decompressed, and where (a byte offset within the chunks'
/// data).
#[derive(Debug)]
pub(super) struct Undecodable {
    pub(super) at: u64,
    pub(super) what: String,
}

/// Decompresses the LAZ `chunks` held in `data` into `out` on all cores, after checking what
/// the decompressor would trust: the layer sizes of layered chunks (point formats 6-10)
/// must fit the chunk, or it would set aside whatever they claim. Each chunk must hold the
/// points the header and chunk table give it, no fewer and no more: a layered chunk says how
/// many it holds; a point-wise chunk (formats 0-5) must be decoded to its last byte by
/// exactly that many (the arithmetic decoder reads in step with the encoder, so points left
/// over leave bytes unread). A panic of the decompressor on corrupt data is an error too.
pub(super) fn decompress_chunks(
    data: &[u8],
    out: &mut Vec<u8>,
    vlr: &LazVlr,
    chunks: &[ChunkTableEntry],
    rl: usize,
) -> Result<(), Undecodable> {
    use laz::LazItemType as T;
    let mut layers = 0usize;
    for item in vlr.items() {
        layers += match item.item_type() {
            T::Point14 => 9,
            T::RGB14 | T::WavePacket14 => 1,
            T::RGBNIR14 => 2,
            T::Byte14(n) => usize::from(n),
            _ => 0,
        };
    }
    let mut starts = Vec::with_capacity(chunks.len());
    let mut at = 0usize;
    for c in chunks {
        starts.push(at);
        at += c.byte_count as usize;
    }
    if layers > 0 {
        for (i, c) in chunks.iter().enumerate() {
            let len = c.byte_count as usize;
            let from = starts[i];
            let chunk = &data[from.min(data.len())..(from + len).min(data.len())];
            // The first point as it is, the point count, the layer sizes, the layers.
            let sizes_at = rl + 4;
            let head = sizes_at + 4 * layers;
            let fail = |what: String| Undecodable {
                at: from as u64,
                what,
            };
            if chunk.len() < head {
                return Err(fail(format!(
                    "chunk {i} of {len} bytes, too short for its {layers} layer sizes"
                )));
            }
            let count = u32::from_le_bytes([chunk[rl], chunk[rl + 1], chunk[rl + 2], chunk[rl + 3]]);
            if u64::from(count) != c.point_count {
                return Err(fail(format!(
                    "chunk {i} holding {count} points, where the header's point count and the \
                     chunk table give it {}",
                    c.point_count
                )));
            }
            let total: u64 = chunk[sizes_at..head]
                .chunks_exact(4)
                .map(|b| u64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])))
                .sum();
            if total > (chunk.len() - head) as u64 {
                return Err(fail(format!(
                    "chunk {i} whose layers claim {total} bytes, more than its {}",
                    chunk.len() - head
                )));
            }
        }
    }
    let res = catch_unwind(AssertUnwindSafe(|| -> Result<(), Undecodable> {
        // A chunk that claims far more records than its bytes usually hold is decompressed
        // a piece at a time, its output growing only with what decodes: a corrupt count
        // then costs no more memory than the data justifies.
        let plausible =
            |c: &ChunkTableEntry| c.point_count * rl as u64 <= EXPANSION * c.byte_count + (1 << 16);
        let whole = chunks.iter().all(plausible);
        if whole {
            let total: u64 = chunks.iter().map(|c| c.point_count).sum();
            out.clear();
            out.resize(total as usize * rl, 0);
        }
        let mut outs: Vec<&mut [u8]> = Vec::with_capacity(chunks.len());
        if whole {
            let mut rest = &mut out[..];
            for c in chunks {
                let (a, b) = rest.split_at_mut(c.point_count as usize * rl);
                outs.push(a);
                rest = b;
            }
            outs.into_par_iter()
                .zip(chunks.par_iter().enumerate())
                .try_for_each(|(dst, (i, c))| {
                    let mut d = chunk_decompressor(data, starts[i], c, vlr, i)?;
                    d.decompress_many(dst).map_err(|e| undecodable(starts[i], i, e))?;
                    consumed_all(&mut d, starts[i], c, layers > 0, i)
                })
        } else {
            for (i, c) in chunks.iter().enumerate() {
                let mut d = chunk_decompressor(data, starts[i], c, vlr, i)?;
                let mut left = c.point_count as usize;
                while left > 0 {
                    let k = left.min(PIECE_POINTS);
                    let start = out.len();
                    out.resize(start + k * rl, 0);
                    d.decompress_many(&mut out[start..])
                        .map_err(|e| undecodable(starts[i], i, e))?;
                    left -= k;
                }
                consumed_all(&mut d, starts[i], c, layers > 0, i)?;
            }
            Ok(())
        }
    }));
    match res {
        Ok(r) => r,
        Err(_) => Err(Undecodable {
            at: 0,
            what: "undecodable data".to_string(),
        }),
    }
}

/// A decompressor of one chunk: its bytes behind a chunk table offset, and a one-entry table
/// after them, as a file of that one chunk would be.
type ChunkDecompressor = laz::LasZipDecompressor<'static, Cursor<Vec<u8>>>;

fn chunk_decompressor(
    data: &[u8],
    from: usize,
    c: &ChunkTableEntry,
    vlr: &LazVlr,
    i: usize,
) -> Result<ChunkDecompressor, Undecodable> {
    let len = c.byte_count as usize;
    let mut mini = Vec::with_capacity(len + 32);
    mini.extend_from_slice(&(8 + len as i64).to_le_bytes());
    mini.extend_from_slice(&data[from..from + len]);
    let mut table = ChunkTable::default();
    table.push(*c);
    table
        .write_to(&mut mini, vlr)
        .map_err(|e| undecodable(from, i, e))?;
    laz::LasZipDecompressor::new(Cursor::new(mini), vlr.clone()).map_err(|e| undecodable(from, i, e))
}

fn undecodable(from: usize, i: usize, e: impl std::fmt::Display) -> Undecodable {
    Undecodable {
        at: from as u64,
        what: format!("chunk {i}: {e}"),
    }
}

/// Checks that a point-wise chunk was decoded to its last byte (see [`decompress_chunks`]).
fn consumed_all(
    d: &mut ChunkDecompressor,
    from: usize,
    c: &ChunkTableEntry,
    layered: bool,
    i: usize,
) -> Result<(), Undecodable> {
    let used = d.get_mut().position().saturating_sub(8);
    if layered || used == c.byte_count {
        return Ok(());
    }
    Err(Undecodable {
        at: from as u64,
        what: format!(
            "chunk {i} of {} bytes, of which its {} points (as the header's point count gives \
             them) decode only {used}: the chunk holds more points than that",
            c.byte_count, c.point_count
        ),
    })
}

/// Compresses the whole chunks of `laz.pending` (and with `all` the last, partial one) on
/// all cores and writes them.
pub(super) fn compress(laz: &mut LazOutput, out: &mut Output, all: bool) -> Result<(), FormatError> {
    let per_chunk = laz.vlr.chunk_size() as usize * laz.vlr.items_size() as usize;
    let whole = if all {
        laz.pending.len()
    } else {
        laz.pending.len() / per_chunk * per_chunk
    };
    if whole == 0 {
        return Ok(());
    }
    laz.compressed.clear();
    let table = laz::laszip::parallel::par_compress(&mut laz.compressed, &laz.pending[..whole], &laz.vlr)
        .map_err(|e| {
            crate::io::error::io_error(
                out.path(),
                "compressing LAZ chunks",
                std::io::Error::other(e.to_string()),
            )
        })?;
    laz.table.extend(&table);
    out.write_all(&laz.compressed)?;
    laz.pending.drain(..whole);
    Ok(())
}
