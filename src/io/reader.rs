//! The streaming driver: [`Reader`] opens an input once and hands out its chunks;
//! [`transcode`] pairs it with a [`Writer`]. Each format is one [`FormatReader`].

use crate::io::chunk::{write_range_error, CoordBuf};
use crate::io::input::{Input, Stream};
use crate::io::{las, npy, ply, xyz32, Chunk, ChunkKind, FileInfo, Format, FormatError, Location};
use crate::io::{Arithmetic, Precision, TranscodeError, Writer};
use std::io::{Cursor, Read};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Points per chunk when [`ReadOptions::chunk_points`] is not set.
pub const DEFAULT_CHUNK_POINTS: usize = 1 << 16;

/// How a [`Reader`] hands out chunks.
#[derive(Debug, Clone)]
pub struct ReadOptions {
    /// Most items per chunk (0 is taken as 1): what bounds memory, whatever the file's size.
    pub chunk_points: usize,
    /// The precision chunks come in.
    pub arithmetic: Arithmetic,
    /// When set (e.g. by a signal handler), streaming stops before the next chunk with
    /// [`TranscodeError::Cancelled`].
    pub cancel: Option<Arc<AtomicBool>>,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            chunk_points: DEFAULT_CHUNK_POINTS,
            arithmetic: Arithmetic::AsStored,
            cancel: None,
        }
    }
}

/// A chunked reader of one format, positioned by the [`Input`] it is handed.
pub(crate) trait FormatReader: Send {
    /// Header information of the input.
    fn info(&self) -> &FileInfo;
    /// Writes the header to `out` (same-format output).
    fn begin(&mut self, out: &mut Writer) -> Result<(), FormatError>;
    /// Reads the next chunk of at most `n` items, copying what comes before it to `out` if
    /// given; `false` at the end, once everything after the last chunk was read (and
    /// copied) and the input was checked for trailing data.
    fn next_chunk(
        &mut self,
        inp: &mut Input,
        out: Option<&mut Writer>,
        n: usize,
    ) -> Result<bool, FormatError>;
    /// The chunk just read.
    fn chunk(&mut self) -> Chunk<'_>;
    /// The positions of the chunk just read.
    fn positions(&self) -> &CoordBuf;
    /// Writes the chunk just read in the input's own format.
    fn write_chunk(&mut self, out: &mut Writer) -> Result<(), FormatError>;
    /// Writes faces with their vertex order reversed (formats with faces).
    fn set_reverse_faces(&mut self, _on: bool) {}
    /// Takes note of the affine transform (glam's column-major `m[col][row]`) the chunks
    /// will go through (formats that plan their output from it; `inp` is read by position).
    fn plan_affine(&mut self, _inp: &Input, _m: &[[f64; 4]; 4]) -> Result<(), FormatError> {
        Ok(())
    }
    /// What was written, where it differs from the input's header.
    fn written(&self) -> Option<FileInfo> {
        None
    }
    /// After the last chunk: whether the output must be written again from the start (a
    /// LAS header's bounding box turned out not to hold the points, and the output is planned
    /// again from theirs); the reader is then back before its first chunk.
    fn restart(&mut self) -> bool {
        false
    }
}

/// An open point file: its header read, its items handed out in chunks of bounded size.
pub struct Reader {
    inp: Input,
    fmt: Box<dyn FormatReader>,
    options: ReadOptions,
    ended: bool,
}

impl Reader {
    /// Opens `path` (format by extension) and reads its header. The file is opened once, so
    /// a FIFO works like a pipe.
    pub fn open(path: &Path, options: ReadOptions) -> Result<Reader, FormatError> {
        let format = Format::from_path(path)?;
        Reader::with_input(Input::open(path)?, format, options)
    }

    /// Reads standard input in `format`, named `-` in messages. Every format but xyz32 and
    /// column-ordered (Fortran) NPY streams.
    pub fn stdin(format: Format, options: ReadOptions) -> Result<Reader, FormatError> {
        Reader::from_read(Path::new("-"), format, std::io::stdin(), options)
    }

    /// Reads `source`, a stream, in `format`; `name` names it in messages.
    pub fn from_read(
        name: &Path,
        format: Format,
        source: impl Read + Send + 'static,
        options: ReadOptions,
    ) -> Result<Reader, FormatError> {
        let inp = Input::new(name, Box::new(Stream(source)), None);
        Reader::with_input(inp, format, options)
    }

    /// Reads `bytes` in `format`; `name` names them in messages.
    pub fn from_bytes(
        name: &Path,
        format: Format,
        bytes: Vec<u8>,
        options: ReadOptions,
    ) -> Result<Reader, FormatError> {
        let len = bytes.len() as u64;
        let inp = Input::new(name, Box::new(Cursor::new(bytes)), Some(len));
        Reader::with_input(inp, format, options)
    }

    fn with_input(mut inp: Input, format: Format, options: ReadOptions) -> Result<Reader, FormatError> {
        let a = options.arithmetic;
        let fmt: Box<dyn FormatReader> = match format {
            Format::Ply => Box::new(ply::PlySource::new(ply::read_header(&mut inp)?, a)),
            Format::Npy => npy::source(&mut inp, a)?,
            Format::Xyz32 => Box::new(xyz32::source(&inp, a)?),
            Format::Las | Format::Laz => Box::new(las::open(&mut inp, a)?),
        };
        Ok(Reader {
            inp,
            fmt,
            options,
            ended: false,
        })
    }

    /// What the header says.
    pub fn info(&self) -> &FileInfo {
        self.fmt.info()
    }

    /// With `on`, a same-format [`transcode`] writes every PLY face with its vertex order
    /// reversed, so that faces keep pointing outward under a transform that flips handedness
    /// (det < 0). The `face` element's `vertex_indices` (or `vertex_index`) list is reversed,
    /// and so is every other list of the face whose length is a whole multiple of the corner
    /// count (per-corner data such as `texcoord`), corner by corner; the rest of each record
    /// stays byte for byte. Other elements (e.g. `tristrips`) keep their order. No effect on
    /// formats without faces.
    pub fn reverse_faces(&mut self, on: bool) {
        self.fmt.set_reverse_faces(on);
    }

    /// Tells a LAS or LAZ reader the transform `m` that the chunks will go through, before
    /// [`transcode`]: the header's bounding box is mapped by it, and when the moved box no
    /// longer fits the i32 range of the file's scale with the old offset, the output gets a
    /// new offset (its centre, rounded to a multiple of 1000 scale steps), axis by axis; the
    /// [`crate::io::LasInfo::offset`] of what [`transcode`] returns says which. Without it the
    /// offset stays, and a point that does not fit is an error. A header whose box cannot be
    /// the points' (not finite, or beyond what its scale and offset can store) is not used:
    /// the points' own box is found by a first pass over them (LAZ: decompressed) instead.
    /// No effect on other formats.
    pub fn plan_affine(&mut self, m: &glam::DMat4) -> Result<(), FormatError> {
        self.fmt.plan_affine(&self.inp, &m.to_cols_array_2d())
    }

    /// The next chunk, or `None` after the last one (the whole input then has been read and
    /// checked, trailing data included).
    pub fn next_chunk(&mut self) -> Result<Option<Chunk<'_>>, FormatError> {
        if !self.step(None)? {
            return Ok(None);
        }
        Ok(Some(self.fmt.chunk()))
    }

    /// Reads the next chunk, copying what lies before it to `out`; `false` at the end.
    fn step(&mut self, out: Option<&mut Writer>) -> Result<bool, FormatError> {
        if self.ended {
            return Ok(false);
        }
        let more = self
            .fmt
            .next_chunk(&mut self.inp, out, self.options.chunk_points.max(1))?;
        self.ended = !more;
        Ok(more)
    }

    fn cancelled(&self) -> bool {
        self.options
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
    }
}

/// Streams `reader` into `writer`, calling `f` on each chunk; returns the header
/// information of what was written.
///
/// With the same format on both sides everything else is kept: PLY keeps its header byte
/// for byte, its encoding, every other property and element verbatim (a recognised
/// `camera` element is handed to `f` as [`ChunkKind::Camera`]); only the bytes (binary) or
/// tokens (ASCII, re-formatted with Rust's shortest round-trip formatting) of the
/// coordinates change, in their declared types. NPY keeps its header (version, dtype, byte
/// order, memory order) byte for byte. Between formats only positions are converted, in the
/// input's precision where the output format allows it (xyz32 is always f32; PLY output is
/// a minimal binary little-endian PLY; NPY output is version 1.0 C order `<f4` or `<f8`).
///
/// `progress(done, total)` is called after each chunk of points. The whole input is
/// validated. A file output is renamed over OUT only on success; on any error (or
/// cancellation) it is removed and an existing OUT is left untouched. Input and output
/// being the same file is an error.
pub fn transcode<E>(
    mut reader: Reader,
    writer: &mut Writer,
    mut f: impl FnMut(Chunk<'_>) -> Result<(), E>,
    mut progress: impl FnMut(u64, u64),
) -> Result<FileInfo, TranscodeError<E>> {
    check_distinct(&reader, writer)?;
    let info = reader.info().clone();
    let total = info.points;
    // LAS and LAZ are one family: each is written from the other's records.
    let same = info.format == writer.format() || (info.format.is_las() && writer.format().is_las());
    let target = (!same).then_some(writer.format());
    if let Some(fmt) = target.filter(|f| f.is_las()) {
        return Err(FormatError::Unsupported {
            path: writer.path().to_path_buf(),
            at: Location::Offset(0),
            what: format!("output format {fmt:?} from a {:?} input", info.format),
            found: "LAS and LAZ are written only from LAS or LAZ input, whose point format,                     scale and offset they keep"
                .to_string(),
        }
        .into());
    }
    let precision = match target {
        Some(Format::Xyz32) => Precision::F32,
        _ => info.precision,
    };
    match target {
        None => reader.fmt.begin(writer)?,
        Some(fmt) => writer.write_all(&target_header(fmt, total, precision))?,
    }
    let mut buf = Vec::new();
    let mut done = 0u64;
    loop {
        if reader.cancelled() {
            return Err(TranscodeError::Cancelled);
        }
        let more = match target {
            None => reader.step(Some(writer))?,
            Some(_) => reader.step(None)?,
        };
        if !more {
            if target.is_none() && reader.fmt.restart() {
                // Written again from the start, with what the first pass measured.
                reader.ended = false;
                done = 0;
                writer.rewind()?;
                reader.fmt.begin(writer)?;
                continue;
            }
            break;
        }
        let chunk = reader.fmt.chunk();
        let (kind, n) = (chunk.kind, chunk.positions.len() as u64);
        match target {
            None => {
                f(chunk).map_err(TranscodeError::Transform)?;
                reader.fmt.write_chunk(writer)?;
            }
            Some(_) if kind == ChunkKind::Points => {
                f(Chunk {
                    normals: None,
                    ..chunk
                })
                .map_err(TranscodeError::Transform)?;
                buf.clear();
                let at = writer.pos;
                reader
                    .fmt
                    .positions()
                    .encode(precision, false, &mut buf)
                    .map_err(|(k, v)| {
                        let what = format!("coordinate {k} of point {}", done + k as u64 / 3);
                        let off = Location::Offset(at + k as u64 * precision.size() as u64);
                        write_range_error(writer.path(), off, &what, v)
                    })?;
                writer.write_all(&buf)?;
            }
            // Other elements are not part of a cross-format output.
            Some(_) => {}
        }
        if kind == ChunkKind::Points {
            done += n;
            progress(done, total);
        }
    }
    writer.commit()?;
    Ok(match target {
        None => reader.fmt.written().unwrap_or(info),
        Some(fmt) => target_info(fmt, total, precision),
    })
}

/// Refuses to write over the input (also through links); [`transcode`] checks it too.
pub fn check_distinct(reader: &Reader, writer: &Writer) -> Result<(), FormatError> {
    if reader.inp.id.is_some() && reader.inp.id == writer.id {
        return Err(FormatError::SameFile {
            input: reader.inp.path.clone(),
            output: writer.path().to_path_buf(),
        });
    }
    Ok(())
}

/// Header of a cross-format output file.
fn target_header(fmt: Format, points: u64, precision: Precision) -> Vec<u8> {
    match fmt {
        Format::Ply => ply::minimal_header(points, precision),
        Format::Npy => npy::header_bytes(npy::descr_for(precision), points, false),
        Format::Xyz32 | Format::Las | Format::Laz => Vec::new(),
    }
}

/// Header information of a cross-format output file.
fn target_info(fmt: Format, points: u64, precision: Precision) -> FileInfo {
    match fmt {
        Format::Ply => ply::minimal_info(points, precision),
        Format::Npy => npy::written_info(points, precision),
        // LAS output from other formats is refused above.
        Format::Xyz32 | Format::Las | Format::Laz => xyz32::info_for(points),
    }
}
