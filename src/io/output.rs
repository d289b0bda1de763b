//! The output side of a transcode: an [`OutputFile`] (a temporary file next to OUT that
//! replaces it only when everything was written), standard output, or memory.

use crate::io::error::io_error;
use crate::io::output_file::{OutputFile, WriteOptions};
use crate::io::{Format, FormatError};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Where a [`Writer`] writes.
enum Target {
    /// A temporary file renamed over OUT on commit.
    File(OutputFile),
    Stdout(BufWriter<io::Stdout>),
    Memory(Vec<u8>),
}

/// The destination of a transcode: a file (replaced only on success), standard output or
/// memory, in one [`Format`].
pub struct Writer {
    target: Target,
    /// The file finally written (OUT with its symbolic links followed), or a display name.
    path: PathBuf,
    format: Format,
    /// Bytes written so far in sequence.
    pub(crate) pos: u64,
    /// Device and inode of an existing OUT, to refuse writing over the input.
    pub(crate) id: Option<(u64, u64)>,
}

impl Writer {
    /// Prepares to write `path` (format by extension): follows symbolic links to the file
    /// they name (that file is replaced, the links stay), refuses an OUT that is not a
    /// regular file (a directory, FIFO or device) and a read-only one unless
    /// [`WriteOptions::force`], and creates the temporary file `.OUT.PID-N.pointio-tmp`
    /// beside the file written. The replaced file keeps its mode and, where permitted, its
    /// owner.
    pub fn create(path: &Path, options: WriteOptions) -> Result<Writer, FormatError> {
        let format = Format::from_path(path)?;
        let file = OutputFile::create(path, options)?;
        Ok(Writer {
            id: file.id(),
            path: file.path().to_path_buf(),
            target: Target::File(file),
            format,
            pos: 0,
        })
    }

    /// Writes to standard output in `format` (named `-` in messages).
    pub fn stdout(format: Format) -> Writer {
        Writer::new(
            Target::Stdout(BufWriter::new(io::stdout())),
            Path::new("-"),
            format,
        )
    }

    /// Writes into memory in `format`; [`Writer::into_bytes`] returns the bytes.
    pub fn memory(format: Format) -> Writer {
        Writer::new(Target::Memory(Vec::new()), Path::new("<memory>"), format)
    }

    fn new(target: Target, path: &Path, format: Format) -> Writer {
        Writer {
            target,
            path: path.to_path_buf(),
            format,
            pos: 0,
            id: None,
        }
    }

    /// The output format.
    pub fn format(&self) -> Format {
        self.format
    }

    /// The file written (symbolic links followed), `-` for standard output.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether earlier bytes can be written again ([`Writer::write_at`]): not for a stream.
    pub(crate) fn seekable(&self) -> bool {
        !matches!(self.target, Target::Stdout(_))
    }

    /// The bytes of a [`Writer::memory`] (empty for the others).
    pub fn into_bytes(mut self) -> Vec<u8> {
        match &mut self.target {
            Target::Memory(v) => std::mem::take(v),
            _ => Vec::new(),
        }
    }

    fn write_error(&self, e: io::Error) -> FormatError {
        let action = match &self.target {
            Target::File(f) => format!("writing the temporary file {}", f.temp_path().display()),
            _ => "writing the output".to_string(),
        };
        io_error(&self.path, action, e)
    }

    /// Writes all of `b` after what was written so far.
    pub(crate) fn write_all(&mut self, b: &[u8]) -> Result<(), FormatError> {
        let res = match &mut self.target {
            Target::File(f) => f.write_all(b),
            Target::Stdout(w) => w.write_all(b),
            Target::Memory(v) => {
                v.extend_from_slice(b);
                Ok(())
            }
        };
        self.pos += b.len() as u64;
        res.map_err(|e| self.write_error(e))
    }

    /// Writes `b` at byte offset `offset` (for column-ordered data); not for a stream.
    pub(crate) fn write_at(&mut self, offset: u64, b: &[u8]) -> Result<(), FormatError> {
        let res = match &mut self.target {
            Target::File(f) => f.write_at(offset, b),
            Target::Stdout(_) => Err(io::Error::new(
                io::ErrorKind::Unsupported,
                "column-ordered output cannot go to a stream",
            )),
            Target::Memory(v) => {
                let start = usize::try_from(offset).map_err(io::Error::other);
                start.map(|s| {
                    if v.len() < s + b.len() {
                        v.resize(s + b.len(), 0);
                    }
                    v[s..s + b.len()].copy_from_slice(b);
                })
            }
        };
        res.map_err(|e| self.write_error(e))
    }

    /// Drops everything written so far, to write the output again from its first byte; not
    /// for a stream.
    pub(crate) fn rewind(&mut self) -> Result<(), FormatError> {
        let res = match &mut self.target {
            Target::File(f) => f.rewind(),
            Target::Stdout(_) => Err(io::Error::new(
                io::ErrorKind::Unsupported,
                "a stream cannot be written again",
            )),
            Target::Memory(v) => {
                v.clear();
                Ok(())
            }
        };
        self.pos = 0;
        res.map_err(|e| self.write_error(e))
    }

    /// Finishes the output: a file is flushed, synced, renamed over OUT and its folder
    /// synced ([`OutputFile::commit`]), so that a finished run survives a power cut.
    pub(crate) fn commit(&mut self) -> Result<(), FormatError> {
        match &mut self.target {
            Target::File(f) => f.commit(),
            Target::Stdout(w) => w
                .flush()
                .map_err(|e| io_error(Path::new("-"), "writing the output", e)),
            Target::Memory(_) => Ok(()),
        }
    }
}
