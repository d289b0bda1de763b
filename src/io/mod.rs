//! Streaming readers and writers of 3D point files: PLY (ASCII, binary little- and
//! big-endian), NPY (`(N, 3)` float32/float64 arrays, C or Fortran order), xyz32 (raw
//! little-endian f32 triples), and LAS 1.0-1.4 and LAZ (LiDAR point records, see below).
//!
//! A [`Reader`] opens a file once (format by extension), reads its header ([`FileInfo`])
//! and hands out its items in [`Chunk`]s of at most [`ReadOptions::chunk_points`], so memory
//! stays bounded whatever the file's size. [`transcode`] pairs a reader with a [`Writer`]:
//! each chunk goes through the caller's closure and is written back with everything else in
//! the file kept byte for byte. [`inspect`] reads only the header.
//!
//! ```no_run
//! use vkxform::io::{self, Coords, ReadOptions, Reader, WriteOptions, Writer};
//! use std::path::Path;
//! let reader = Reader::open(Path::new("scan.ply"), ReadOptions::default())?;
//! println!("{} points", reader.info().points);
//! let mut writer = Writer::create(Path::new("moved.ply"), WriteOptions::default())?;
//! io::transcode(reader, &mut writer, |chunk| {
//!     match chunk.positions {
//!         Coords::F32(p) => p.iter_mut().for_each(|q| q[2] += 1.0),
//!         Coords::F64(p) => p.iter_mut().for_each(|q| q[2] += 1.0),
//!     }
//!     Ok::<(), std::convert::Infallible>(())
//! }, |_, _| {})?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! A file [`Writer`] writes through an [`OutputFile`]: a temporary file beside OUT, renamed
//! over it only on success, with the rules for what may be replaced (links written through;
//! directories, FIFOs and devices refused; read-only files only with
//! [`WriteOptions::force`]). `OutputFile` takes any bytes, for writers of other formats.
//!
//! Coordinates come in the precision they are stored in ([`Arithmetic::AsStored`]: PLY
//! `double` and NPY `f8` give [`Coords::F64`]) or always in f32 ([`Arithmetic::F32`]).
//! Every problem with a file is a [`FormatError`] naming the file, the byte offset or line,
//! and what was expected; what the header claims is checked against the file's size before
//! memory is set aside for it.
//!
//! Streams (pipes, standard input: [`Reader::stdin`], [`Writer::stdout`]) work for PLY and
//! C-order NPY; xyz32 input needs a file (its point count is its size) and so does Fortran
//! order NPY, read as three column streams.
//!
//! LAS and LAZ files give [`Coords::F64`] chunks (`X * scale + offset`); writing them back
//! (as LAS or LAZ, by OUT's extension) re-quantises x, y, z with the file's scale and copies
//! every other byte of each point record, the VLRs and the EVLRs as they are. Call
//! [`Reader::plan_affine`] with the transform first, so that a new offset is chosen when the
//! moved points would not fit the i32 range with the old one. The details are in [`las`].
//!
//! NPY is read by this module rather than the `npyz` crate: npyz streams elements, but its
//! header errors are plain `io::Error` texts without the byte offset, and it does not hand
//! back the header bytes that a byte-for-byte copy keeps.

mod chunk;
mod error;
mod input;
pub mod las;
mod npy;
mod output;
mod output_file;
mod ply;
mod raw;
mod reader;
mod xyz32;

#[cfg(test)]
mod tests;

pub use chunk::{Arithmetic, Chunk, ChunkKind, Coords};
pub use error::{FormatError, Location, TranscodeError};
pub use las::{LasInfo, VlrInfo};
pub use npy::NpyInfo;
pub use output::Writer;
pub use output_file::{output_folder, remove_stale_temps, resolve_output, OutputFile, WriteOptions};
pub use ply::{ElementInfo, PlyEncoding, PlyInfo, PropertyInfo, PropertyKind, ScalarType};
pub use reader::{check_distinct, transcode, ReadOptions, Reader, DEFAULT_CHUNK_POINTS};

pub(crate) use input::Input;
pub(crate) use output::Writer as Output;

use std::path::Path;

/// A point file format, chosen by file extension. More formats may come: match it with a
/// wildcard arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Format {
    /// Polygon File Format, `.ply`.
    Ply,
    /// NumPy array file, `.npy`.
    Npy,
    /// Raw little-endian f32 x, y, z triples without header, `.xyz32`.
    Xyz32,
    /// LAS point records, `.las` (1.0 to 1.4).
    Las,
    /// LASzip-compressed LAS, `.laz`.
    Laz,
}

impl Format {
    /// Picks the format from the extension of `p` (`.ply`, `.npy`, `.xyz32`, `.las`, `.laz`,
    /// case-insensitive).
    pub fn from_path(p: &Path) -> Result<Format, FormatError> {
        let ext = p.extension();
        let lower = ext.and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match lower.as_deref() {
            Some("ply") => Ok(Format::Ply),
            Some("npy") => Ok(Format::Npy),
            Some("xyz32") => Ok(Format::Xyz32),
            Some("las") => Ok(Format::Las),
            Some("laz") => Ok(Format::Laz),
            _ => Err(FormatError::UnknownExtension {
                path: p.to_path_buf(),
                found: match ext {
                    Some(e) => format!("`.{}`", e.to_string_lossy()),
                    None => "no extension".to_string(),
                },
            }),
        }
    }

    /// Whether the format is LAS or LAZ: either can be written from the other.
    pub fn is_las(self) -> bool {
        matches!(self, Format::Las | Format::Laz)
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
    /// Number of points (PLY vertices, NPY rows, xyz32 triples, LAS point records).
    pub points: u64,
    /// Precision of the coordinates (for PLY: the type of `x`; LAS: f64, what its scaled
    /// integers are handed over in).
    pub precision: Precision,
    /// Whether the points carry normals (PLY `nx`, `ny`, `nz`).
    pub has_normals: bool,
    /// Size of the header in bytes: where the data starts.
    pub data_offset: u64,
    /// PLY header details (encoding, elements, comments), for PLY files.
    pub ply: Option<PlyInfo>,
    /// NPY header details (version, dtype, memory order), for NPY files.
    pub npy: Option<NpyInfo>,
    /// LAS and LAZ header details (version, point format, scale, offset, bounds, VLRs).
    pub las: Option<LasInfo>,
    /// What a transform will leave as it is although it may no longer match the moved
    /// points (e.g. a PLY `camera` element whose pose fields are not recognised, a LAS CRS),
    /// or what it drops (a LAS file's COPC structure).
    pub warnings: Vec<String>,
}

/// Reads the header of `path` (format chosen by extension) without reading the point
/// data. For NPY and xyz32 the file size is also checked against the header, so truncated
/// or over-long files are reported here too.
pub fn inspect(path: &Path) -> Result<FileInfo, FormatError> {
    Ok(Reader::open(path, ReadOptions::default())?.info().clone())
}

/// Transcodes the file `input` into the file `output` (formats by extension): [`Reader::open`],
/// [`Writer::create`] and [`transcode`] in one call.
pub fn transcode_files<E>(
    input: &Path,
    output: &Path,
    read: ReadOptions,
    write: WriteOptions,
    f: impl FnMut(Chunk<'_>) -> Result<(), E>,
    progress: impl FnMut(u64, u64),
) -> Result<FileInfo, TranscodeError<E>> {
    Format::from_path(output)?;
    let reader = Reader::open(input, read)?;
    let mut writer = Writer::create(output, write)?;
    transcode(reader, &mut writer, f, progress)
}
