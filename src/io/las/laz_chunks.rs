//! The LAZ side of a LAS stream: the chunk table of an input, checked against the file
//! before anything is decompressed, parallel decompression of whole chunks (a piece at a time
//! where a chunk claims more points than its bytes plausibly hold), and parallel compression
//! of the output's chunks.

use crate::io::las::header::{at, Header};
use crate::io::{FormatError, Input, Location, Output};
use laz::laszip::{ChunkTable, ChunkTableEntry};
use laz::LazVlr;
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
    if head.points == 0 {
        return Ok(lazin);
    }
    let mut table_at = i64::from_le_bytes(b);
    if table_at <= start as i64 {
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

/// Decompresses the LAZ `chunks` held in `data` into `out` on all cores, after checking what
/// the decompressor would trust: the layer sizes of layered chunks (point formats 6-10)
/// must fit the chunk, or it would set aside whatever they claim. A panic of the decompressor
/// on corrupt data is an error too.
pub(super) fn decompress_chunks(
    data: &[u8],
    out: &mut Vec<u8>,
    vlr: &LazVlr,
    chunks: &[ChunkTableEntry],
    rl: usize,
) -> Result<(), String> {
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
    if layers > 0 {
        let mut at = 0usize;
        for (i, c) in chunks.iter().enumerate() {
            let len = c.byte_count as usize;
            let chunk = &data[at.min(data.len())..(at + len).min(data.len())];
            at += len;
            // The first point as it is, the point count, the layer sizes, the layers.
            let sizes_at = rl + 4;
            let head = sizes_at + 4 * layers;
            if chunk.len() < head {
                return Err(format!(
                    "chunk {i} of {len} bytes, too short for its {layers} layer sizes"
                ));
            }
            let total: u64 = chunk[sizes_at..head]
                .chunks_exact(4)
                .map(|b| u64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])))
                .sum();
            if total > (chunk.len() - head) as u64 {
                return Err(format!(
                    "chunk {i} whose layers claim {total} bytes, more than its {}",
                    chunk.len() - head
                ));
            }
        }
    }
    let res = catch_unwind(AssertUnwindSafe(|| -> laz::Result<()> {
        // A chunk that claims far more records than its bytes usually hold is decompressed
        // a piece at a time, its output growing only with what decodes: a corrupt count
        // then costs no more memory than the data justifies.
        let plausible =
            |c: &ChunkTableEntry| c.point_count * rl as u64 <= EXPANSION * c.byte_count + (1 << 16);
        if chunks.iter().all(plausible) {
            let total: u64 = chunks.iter().map(|c| c.point_count).sum();
            out.resize(total as usize * rl, 0);
            return laz::par_decompress(data, out, vlr, chunks);
        }
        let mut at = 0usize;
        for c in chunks {
            let len = c.byte_count as usize;
            let mut mini = Vec::with_capacity(len + 32);
            mini.extend_from_slice(&(8 + len as i64).to_le_bytes());
            mini.extend_from_slice(&data[at..at + len]);
            let mut table = ChunkTable::default();
            table.push(*c);
            table.write_to(&mut mini, vlr)?;
            at += len;
            let mut d = laz::LasZipDecompressor::new(Cursor::new(mini), vlr.clone())?;
            let mut left = c.point_count as usize;
            while left > 0 {
                let k = left.min(PIECE_POINTS);
                let start = out.len();
                out.resize(start + k * rl, 0);
                d.decompress_many(&mut out[start..])?;
                left -= k;
            }
        }
        Ok(())
    }));
    match res {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => Err(e.to_string()),
        Err(_) => Err("undecodable data".to_string()),
    }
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
