//! Streaming transcoder for 3D point files: PLY (ASCII, binary little- and
//! big-endian), NPY (`(N, 3)` float arrays) and xyz32 (raw little-endian f32
//! triples).
//!
//! [`transcode`] reads a file in chunks of at most `chunk_points` points,
//! hands each chunk to a caller's transform and writes the result, so memory
//! stays bounded by the chunk size whatever the file size. [`inspect`] reads
//! only the header.
//!
//! This module tree was a std-only library crate of its own; the binary uses
//! [`transcode`] and [`inspect`], the rest of the public API is kept (and
//! tested below) as it was.
#![warn(missing_docs)]

mod error;
mod npy;
mod ply;
mod raw;
mod xyz32;

#[cfg(test)]
mod tests_common;
#[cfg(test)]
mod tests_malformed;
#[cfg(test)]
mod tests_roundtrip;

pub use error::{FormatError, Location, TranscodeError};
pub use npy::NpyInfo;
// The module's public API: the binary and its tests name only some of these.
#[allow(unused_imports)]
pub use ply::{ElementInfo, PlyEncoding, PlyInfo, PropertyInfo, PropertyKind, ScalarType};

use error::io_error;
use std::ffi::OsString;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufRead, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A point file format, chosen by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// Polygon File Format, `.ply`.
    Ply,
    /// NumPy array file, `.npy`.
    Npy,
    /// Raw little-endian f32 x, y, z triples without header, `.xyz32`.
    Xyz32,
}

impl Format {
    /// Picks the format from the extension of `p` (`.ply`, `.npy`, `.xyz32`,
    /// case-insensitive).
    pub fn from_path(p: &Path) -> Result<Format, FormatError> {
        let ext = p.extension();
        let lower = ext.and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match lower.as_deref() {
            Some("ply") => Ok(Format::Ply),
            Some("npy") => Ok(Format::Npy),
            Some("xyz32") => Ok(Format::Xyz32),
            _ => Err(FormatError::UnknownExtension {
                path: p.to_path_buf(),
                found: match ext {
                    Some(e) => format!("`.{}`", e.to_string_lossy()),
                    None => "no extension".to_string(),
                },
            }),
        }
    }
}

/// Floating-point precision of the stored coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Precision {
    /// 32-bit floats (PLY `float`, NPY `f4`).
    F32,
    /// 64-bit floats (PLY `double`, NPY `f8`).
    F64,
}

impl Precision {
    /// Size of one coordinate in bytes.
    pub fn size(self) -> usize {
        match self {
            Precision::F32 => 4,
            Precision::F64 => 8,
        }
    }
}

/// What a file's header says about it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileInfo {
    /// The file's format.
    pub format: Format,
    /// Number of points (PLY vertices, NPY rows, xyz32 triples).
    pub points: u64,
    /// Precision of the coordinates (for PLY: the type of `x`).
    pub precision: Precision,
    /// Whether the points carry normals (PLY `nx`, `ny`, `nz`).
    pub has_normals: bool,
    /// Size of the header in bytes: where the data starts.
    pub data_offset: u64,
    /// PLY header details (encoding, elements, comments), for PLY files.
    pub ply: Option<PlyInfo>,
    /// NPY header details (version, dtype), for NPY files.
    pub npy: Option<NpyInfo>,
}

/// Reads the header of `path` (format chosen by extension) without reading
/// the point data. For NPY and xyz32 the file size is also checked against
/// the header, so truncated or over-long files are reported here too.
pub fn inspect(path: &Path) -> Result<FileInfo, FormatError> {
    let format = Format::from_path(path)?;
    let mut inp = Input::open(path)?;
    match format {
        Format::Ply => Ok(ply::read_header(&mut inp)?.file_info()),
        Format::Npy => {
            let h = npy::read_header(&mut inp)?;
            h.check_size(&inp)?;
            Ok(h.file_info())
        }
        Format::Xyz32 => xyz32::file_info(&inp),
    }
}

/// Streams `input` to `output`, calling `f` on each chunk of at most
/// `chunk_points` points (a `chunk_points` of 0 is treated as 1).
///
/// `f` gets the positions and, where the input has them and the output keeps
/// them, the normals, as f32 x, y, z triples; f64 input is converted to f32
/// and back (NaN and infinities pass through; a finite f64 of magnitude above
/// `f32::MAX` is a [`FormatError::InvalidValue`] naming the file, its byte
/// offset or line, and the point). `progress(done_points, total_points)` is
/// called after each chunk (never for a file without points). Returns the
/// header information of the file written.
///
/// The output format is chosen by `output`'s extension:
/// * Same format as the input: everything else is kept. PLY keeps its header
///   byte for byte, its encoding, every non-coordinate vertex property and
///   every other element (such as faces) verbatim; only the bytes (binary)
///   or tokens (ASCII, re-formatted with Rust's shortest round-trip
///   formatting) of x, y, z, nx, ny, nz change, in their declared types.
///   NPY keeps its header (version, dtype, byte order) byte for byte.
/// * Different formats: only positions are converted, in the input's
///   precision where the output format allows it (xyz32 is always f32; PLY
///   output is a minimal binary little-endian PLY with float or double x, y,
///   z; NPY output is version 1.0 `<f4` or `<f8`). Normals, other vertex
///   properties and other PLY elements are dropped, and `f` gets `None`
///   for normals.
///
/// The whole input is validated (including PLY elements after the vertices
/// and trailing data). Output goes to a temporary file in `output`'s
/// directory that is renamed to `output` only on success; on any error the
/// temporary is removed and an existing `output` is left untouched. `input`
/// is never modified; `input` and `output` being the same file is an error.
pub fn transcode<E>(
    input: &Path,
    output: &Path,
    chunk_points: usize,
    mut f: impl FnMut(&mut [[f32; 3]], Option<&mut [[f32; 3]]>) -> Result<(), E>,
    mut progress: impl FnMut(u64, u64),
) -> Result<FileInfo, TranscodeError<E>> {
    let in_format = Format::from_path(input)?;
    let out_format = Format::from_path(output)?;
    check_distinct(input, output)?;
    let chunk = chunk_points.max(1);
    let target = (in_format != out_format).then_some(out_format);
    let mut inp = Input::open(input)?;
    let mut job = Job {
        inp: &mut inp,
        output,
        target,
        chunk,
        f: &mut f,
        progress: &mut progress,
    };
    match in_format {
        Format::Ply => {
            let mut src = ply::PlySource::new(ply::read_header(job.inp)?);
            job.run(&mut src)
        }
        Format::Npy => {
            let h = npy::read_header(job.inp)?;
            h.check_size(job.inp)?;
            job.run(&mut npy::source(h))
        }
        Format::Xyz32 => {
            let info = xyz32::file_info(job.inp)?;
            job.run(&mut xyz32::source(info))
        }
    }
}

/// Refuses to transcode a file onto itself (also through links).
fn check_distinct(input: &Path, output: &Path) -> Result<(), FormatError> {
    let mi = fs::metadata(input).map_err(|e| io_error(input, "opening the input file", e))?;
    let Ok(mo) = fs::metadata(output) else {
        return Ok(());
    };
    if mo.is_dir() {
        return Err(io_error(
            output,
            "checking the output path",
            io::Error::other("the output path is a directory"),
        ));
    }
    #[cfg(unix)]
    let same = {
        use std::os::unix::fs::MetadataExt;
        mi.dev() == mo.dev() && mi.ino() == mo.ino()
    };
    #[cfg(not(unix))]
    let same = {
        let _ = (&mi, &mo);
        matches!((fs::canonicalize(input), fs::canonicalize(output)), (Ok(a), Ok(b)) if a == b)
    };
    if same {
        return Err(FormatError::SameFile {
            input: input.to_path_buf(),
            output: output.to_path_buf(),
        });
    }
    Ok(())
}

/// A chunked reader of one input format.
pub(crate) trait PointSource {
    /// Header information of the input.
    fn info(&self) -> FileInfo;
    /// Reads everything before the points, copying it to `out` if given.
    fn begin(&mut self, inp: &mut Input, out: Option<&mut Output>) -> Result<(), FormatError>;
    /// Reads the next `n` points.
    fn read_chunk(&mut self, inp: &mut Input, n: usize) -> Result<(), FormatError>;
    /// The positions (and normals, if any) of the chunk just read.
    #[allow(clippy::type_complexity)]
    fn points(&mut self) -> (&mut [[f32; 3]], Option<&mut [[f32; 3]]>);
    /// Writes the chunk just read, in the input's own format.
    fn write_chunk(&mut self, out: &mut Output) -> Result<(), FormatError>;
    /// Reads everything after the points and checks for trailing data,
    /// copying it to `out` if given.
    fn finish(&mut self, inp: &mut Input, out: Option<&mut Output>) -> Result<(), FormatError>;
}

/// The arguments of one [`transcode`] call.
struct Job<'a, F, P> {
    inp: &'a mut Input,
    output: &'a Path,
    target: Option<Format>,
    chunk: usize,
    f: &'a mut F,
    progress: &'a mut P,
}

impl<F, P> Job<'_, F, P> {
    /// Transcodes into a temporary file and renames it on success.
    fn run<S: PointSource, E>(&mut self, src: &mut S) -> Result<FileInfo, TranscodeError<E>>
    where
        F: FnMut(&mut [[f32; 3]], Option<&mut [[f32; 3]]>) -> Result<(), E>,
        P: FnMut(u64, u64),
    {
        let mut out = Output::create(self.output)?;
        let info = self.stream(src, &mut out)?;
        out.commit()?;
        Ok(info)
    }

    fn stream<S: PointSource, E>(
        &mut self,
        src: &mut S,
        out: &mut Output,
    ) -> Result<FileInfo, TranscodeError<E>>
    where
        F: FnMut(&mut [[f32; 3]], Option<&mut [[f32; 3]]>) -> Result<(), E>,
        P: FnMut(u64, u64),
    {
        let in_info = src.info();
        let total = in_info.points;
        let precision = match self.target {
            Some(Format::Xyz32) => Precision::F32,
            _ => in_info.precision,
        };
        match self.target {
            None => src.begin(self.inp, Some(out))?,
            Some(fmt) => {
                out.write_all(&target_header(fmt, total, precision))?;
                src.begin(self.inp, None)?;
            }
        }
        let mut buf = Vec::new();
        let mut done = 0u64;
        while done < total {
            let n = (total - done).min(self.chunk as u64) as usize;
            src.read_chunk(self.inp, n)?;
            let (pos, normals) = src.points();
            if self.target.is_none() {
                (self.f)(pos, normals).map_err(TranscodeError::Transform)?;
                src.write_chunk(out)?;
            } else {
                (self.f)(pos, None).map_err(TranscodeError::Transform)?;
                buf.clear();
                encode_triples(pos, precision, false, &mut buf);
                out.write_all(&buf)?;
            }
            done += n as u64;
            (self.progress)(done, total);
        }
        src.finish(self.inp, if self.target.is_none() { Some(out) } else { None })?;
        Ok(match self.target {
            None => in_info,
            Some(fmt) => target_info(fmt, total, precision),
        })
    }
}

/// Header of a cross-format output file.
fn target_header(fmt: Format, points: u64, precision: Precision) -> Vec<u8> {
    match fmt {
        Format::Ply => ply::minimal_header(points, precision),
        Format::Npy => npy::header_bytes(npy::descr_for(precision), points),
        Format::Xyz32 => Vec::new(),
    }
}

/// Header information of a cross-format output file.
fn target_info(fmt: Format, points: u64, precision: Precision) -> FileInfo {
    match fmt {
        Format::Ply => ply::minimal_info(points, precision),
        Format::Npy => npy::written_info(points, precision),
        Format::Xyz32 => xyz32::info_for(points),
    }
}

/// Writes `v` as an f32 or f64 in the given byte order to the first
/// `precision.size()` bytes of `dst`.
pub(crate) fn encode_value(v: f32, precision: Precision, be: bool, dst: &mut [u8]) {
    match (precision, be) {
        (Precision::F32, false) => dst[..4].copy_from_slice(&v.to_le_bytes()),
        (Precision::F32, true) => dst[..4].copy_from_slice(&v.to_be_bytes()),
        (Precision::F64, false) => dst[..8].copy_from_slice(&f64::from(v).to_le_bytes()),
        (Precision::F64, true) => dst[..8].copy_from_slice(&f64::from(v).to_be_bytes()),
    }
}

/// Decodes an f32 or f64 from the first `precision.size()` bytes of `b`; an f64
/// outside the f32 range (see [`f64_to_f32`]) gives `Err` with its value.
pub(crate) fn decode_value(b: &[u8], precision: Precision, be: bool) -> Result<f32, f64> {
    match precision {
        Precision::F32 => Ok(get_f32(b, be)),
        Precision::F64 => {
            let v = get_f64(b, be);
            f64_to_f32(v).ok_or(v)
        }
    }
}

/// Appends `pos` as f32 or f64 triples in the given byte order.
pub(crate) fn encode_triples(pos: &[[f32; 3]], precision: Precision, be: bool, out: &mut Vec<u8>) {
    let (start, size) = (out.len(), precision.size());
    out.resize(start + pos.len() * 3 * size, 0);
    for (dst, &v) in out[start..].chunks_exact_mut(size).zip(pos.iter().flatten()) {
        encode_value(v, precision, be, dst);
    }
}

/// Decodes f32 or f64 triples (`buf` holds whole triples) into `out`.
///
/// An f64 value outside the f32 range (see [`f64_to_f32`]) stops decoding with
/// `Err((k, v))`: `k` is the value's index in `buf` (in values, not bytes) and `v` the
/// value; turn it into a [`FormatError`] with [`triple_range_error`].
pub(crate) fn decode_triples(
    buf: &[u8],
    precision: Precision,
    be: bool,
    out: &mut Vec<[f32; 3]>,
) -> Result<(), (usize, f64)> {
    let size = precision.size();
    for (i, rec) in buf.chunks_exact(3 * size).enumerate() {
        let mut p = [0f32; 3];
        for (k, c) in rec.chunks_exact(size).enumerate() {
            p[k] = decode_value(c, precision, be).map_err(|v| (3 * i + k, v))?;
        }
        out.push(p);
    }
    Ok(())
}

/// Converts an f64 coordinate to f32, the precision vkxform computes in. NaN and
/// infinities pass through as they are; a finite value of magnitude above `f32::MAX`
/// gives `None` (a plain cast would silently make it infinite).
pub(crate) fn f64_to_f32(v: f64) -> Option<f32> {
    (!v.is_finite() || v.abs() <= f64::from(f32::MAX)).then_some(v as f32)
}

/// The error for a coordinate outside the f32 range: `what` names the coordinate and
/// its point, `found` is the value as shown to the user.
pub(crate) fn range_error(path: &Path, at: Location, what: &str, found: &str) -> FormatError {
    FormatError::InvalidValue {
        path: path.to_path_buf(),
        at,
        expected: format!(
            "{what} within the f32 range (magnitude at most {:e}) that vkxform computes in",
            f32::MAX
        ),
        found: format!("{found}, which is outside the f32 range"),
    }
}

/// The error for the `Err((k, v))` of [`decode_triples`] on a chunk of f64 triples read
/// from `path` at byte offset `start`, whose first point has index `first`.
pub(crate) fn triple_range_error(path: &Path, start: u64, first: u64, (k, v): (usize, f64)) -> FormatError {
    let size = Precision::F64.size() as u64;
    let axis = ["x", "y", "z"][k % 3];
    let point = first + (k / 3) as u64;
    range_error(
        path,
        Location::Offset(start + k as u64 * size),
        &format!("coordinate {axis} (column {}) of point {point}", k % 3),
        &format!("{v:e}"),
    )
}

/// Reads an f32 from the first 4 bytes of `b`.
pub(crate) fn get_f32(b: &[u8], be: bool) -> f32 {
    let mut a = [0u8; 4];
    a.copy_from_slice(&b[..4]);
    if be {
        f32::from_be_bytes(a)
    } else {
        f32::from_le_bytes(a)
    }
}

/// Reads an f64 from the first 8 bytes of `b`.
pub(crate) fn get_f64(b: &[u8], be: bool) -> f64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[..8]);
    if be {
        f64::from_be_bytes(a)
    } else {
        f64::from_le_bytes(a)
    }
}

/// Result of [`Input::read_line`].
pub(crate) enum Line {
    /// End of file before any byte.
    Eof,
    /// A line (with its terminator, unless it ended at end of file).
    Read,
    /// The line is longer than the cap; the first bytes were appended.
    TooLong,
}

/// A buffered input file that tracks the byte offset.
pub(crate) struct Input {
    reader: BufReader<File>,
    /// Bytes consumed so far.
    pub(crate) pos: u64,
    /// File size when opened.
    pub(crate) len: u64,
    /// The file's path, for error messages.
    pub(crate) path: PathBuf,
}

impl Input {
    /// Opens `path` for buffered reading.
    pub(crate) fn open(path: &Path) -> Result<Input, FormatError> {
        let file = File::open(path).map_err(|e| io_error(path, "opening the input file", e))?;
        let len = file
            .metadata()
            .map_err(|e| io_error(path, "reading the input file's metadata", e))?
            .len();
        Ok(Input {
            reader: BufReader::with_capacity(64 * 1024, file),
            pos: 0,
            len,
            path: path.to_path_buf(),
        })
    }

    fn read_error(&self, e: io::Error) -> FormatError {
        io_error(&self.path, format!("reading at byte offset {}", self.pos), e)
    }

    fn fill(&mut self) -> Result<&[u8], FormatError> {
        loop {
            match self.reader.fill_buf() {
                Ok(_) => break,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(self.read_error(e)),
            }
        }
        Ok(self.reader.buffer())
    }

    fn consume(&mut self, n: usize) {
        self.reader.consume(n);
        self.pos += n as u64;
    }

    /// Reads until `buf` is full or end of file; returns the bytes read.
    pub(crate) fn read_full(&mut self, buf: &mut [u8]) -> Result<usize, FormatError> {
        let mut got = 0;
        while got < buf.len() {
            match self.reader.read(&mut buf[got..]) {
                Ok(0) => break,
                Ok(n) => {
                    got += n;
                    self.pos += n as u64;
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(self.read_error(e)),
            }
        }
        Ok(got)
    }

    /// The error for finding only `got` of the `want` bytes for `what` that start
    /// at byte offset `start`.
    fn truncated(&self, start: u64, want: u64, got: u64, what: &dyn Fn() -> String) -> FormatError {
        FormatError::Truncated {
            path: self.path.clone(),
            at: Location::Offset(start),
            expected: format!("{want} bytes for {}", what()),
            found: format!("{got} bytes before end of file"),
        }
    }

    /// Fills `buf` or fails with [`FormatError::Truncated`] naming `what`.
    pub(crate) fn read_exact(
        &mut self,
        buf: &mut [u8],
        what: &dyn Fn() -> String,
    ) -> Result<(), FormatError> {
        let start = self.pos;
        let got = self.read_full(buf)?;
        if got < buf.len() {
            return Err(self.truncated(start, buf.len() as u64, got as u64, what));
        }
        Ok(())
    }

    /// Copies `n` bytes to `out` (or skips them) or fails with
    /// [`FormatError::Truncated`] naming `what`, as [`Input::read_exact`] does.
    pub(crate) fn copy_exact(
        &mut self,
        n: u64,
        out: Option<&mut Output>,
        what: &dyn Fn() -> String,
    ) -> Result<(), FormatError> {
        let start = self.pos;
        let got = self.copy(n, out)?;
        if got < n {
            return Err(self.truncated(start, n, got, what));
        }
        Ok(())
    }

    /// Copies up to `n` bytes to `out` (or skips them); returns how many
    /// there were (fewer than `n` only at end of file).
    pub(crate) fn copy(&mut self, n: u64, mut out: Option<&mut Output>) -> Result<u64, FormatError> {
        let mut left = n;
        while left > 0 {
            let avail = self.fill()?;
            if avail.is_empty() {
                break;
            }
            let take = left.min(avail.len() as u64) as usize;
            if let Some(o) = out.as_deref_mut() {
                o.write_all(&avail[..take])?;
            }
            self.consume(take);
            left -= take as u64;
        }
        Ok(n - left)
    }

    /// Appends the next line (including its `\n`) to `buf`, reading at most
    /// `cap` bytes of it.
    pub(crate) fn read_line(&mut self, buf: &mut Vec<u8>, cap: usize) -> Result<Line, FormatError> {
        let mut taken = 0usize;
        loop {
            let avail = self.fill()?;
            if avail.is_empty() {
                return Ok(if taken == 0 { Line::Eof } else { Line::Read });
            }
            let (take, done) = match avail.iter().position(|&b| b == b'\n') {
                Some(i) => (i + 1, true),
                None => (avail.len(), false),
            };
            if taken + take > cap {
                let part = cap - taken;
                buf.extend_from_slice(&avail[..part]);
                self.consume(part);
                return Ok(Line::TooLong);
            }
            buf.extend_from_slice(&avail[..take]);
            self.consume(take);
            taken += take;
            if done {
                return Ok(Line::Read);
            }
        }
    }

    /// Whether all of the file has been read.
    pub(crate) fn at_eof(&mut self) -> Result<bool, FormatError> {
        Ok(self.fill()?.is_empty())
    }
}

/// A temporary output file next to the final path; removed on drop unless
/// committed.
pub(crate) struct Output {
    writer: Option<BufWriter<File>>,
    tmp: PathBuf,
    path: PathBuf,
    committed: bool,
}

impl Output {
    /// Creates a fresh temporary file in `path`'s directory.
    pub(crate) fn create(path: &Path) -> Result<Output, FormatError> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let Some(name) = path.file_name() else {
            return Err(io_error(
                path,
                "creating the output file",
                io::Error::new(io::ErrorKind::InvalidInput, "the output path has no file name"),
            ));
        };
        let mut last = None;
        for _ in 0..100 {
            let mut tmp_name = OsString::from(".");
            tmp_name.push(name);
            tmp_name.push(format!(
                ".{}-{}.pointio-tmp",
                std::process::id(),
                COUNTER.fetch_add(1, Ordering::Relaxed)
            ));
            let tmp = dir.join(tmp_name);
            match OpenOptions::new().write(true).create_new(true).open(&tmp) {
                Ok(file) => {
                    return Ok(Output {
                        writer: Some(BufWriter::with_capacity(64 * 1024, file)),
                        tmp,
                        path: path.to_path_buf(),
                        committed: false,
                    })
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
                Err(e) => {
                    return Err(io_error(
                        path,
                        format!("creating the temporary file {}", tmp.display()),
                        e,
                    ))
                }
            }
        }
        Err(io_error(
            path,
            "creating a temporary file",
            last.unwrap_or_else(|| io::Error::other("no free temporary name")),
        ))
    }

    fn write_error(&self, e: io::Error) -> FormatError {
        io_error(
            &self.path,
            format!("writing the temporary file {}", self.tmp.display()),
            e,
        )
    }

    /// Writes all of `b`.
    pub(crate) fn write_all(&mut self, b: &[u8]) -> Result<(), FormatError> {
        let res = match self.writer.as_mut() {
            Some(w) => w.write_all(b),
            None => Err(io::Error::other("the output is already closed")),
        };
        res.map_err(|e| self.write_error(e))
    }

    /// Flushes, syncs and renames the temporary file to the final path.
    pub(crate) fn commit(mut self) -> Result<(), FormatError> {
        let file = match self.writer.take() {
            Some(w) => w.into_inner().map_err(|e| e.into_error()),
            None => Err(io::Error::other("the output is already closed")),
        };
        let file = file.map_err(|e| self.write_error(e))?;
        file.sync_all().map_err(|e| self.write_error(e))?;
        drop(file);
        fs::rename(&self.tmp, &self.path).map_err(|e| {
            io_error(
                &self.path,
                format!("renaming the temporary file {}", self.tmp.display()),
                e,
            )
        })?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        if let Some(w) = self.writer.take() {
            // Discard buffered data instead of flushing it into a doomed file.
            let _ = w.into_parts();
        }
        if !self.committed {
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_from_extension_is_case_insensitive() {
        assert_eq!(Format::from_path(Path::new("a.PLY")).ok(), Some(Format::Ply));
        assert_eq!(Format::from_path(Path::new("a.Npy")).ok(), Some(Format::Npy));
        assert_eq!(
            Format::from_path(Path::new("d/a.xyz32")).ok(),
            Some(Format::Xyz32)
        );
        let e = Format::from_path(Path::new("a.txt")).err();
        assert!(matches!(e, Some(FormatError::UnknownExtension { .. })));
        let msg = Format::from_path(Path::new("noext")).err().map(|e| e.to_string());
        assert!(msg.is_some_and(|m| m.contains("noext") && m.contains("no extension")));
    }

    #[test]
    fn triples_round_trip_in_both_byte_orders() {
        let pts = [[1.5f32, -2.0, 3.25], [0.0, 1e-3, -7.0]];
        for prec in [Precision::F32, Precision::F64] {
            for be in [false, true] {
                let mut buf = Vec::new();
                encode_triples(&pts, prec, be, &mut buf);
                assert_eq!(buf.len(), 2 * 3 * prec.size());
                let mut back = Vec::new();
                assert_eq!(decode_triples(&buf, prec, be, &mut back), Ok(()));
                assert_eq!(back, pts);
            }
        }
    }
}
