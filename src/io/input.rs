//! The input side: a buffered byte stream (file, pipe, standard input or memory) that tracks
//! its byte offset and knows its size where the source has one.

use crate::io::error::io_error;
use crate::io::{FormatError, Location, Output};
use std::fs::File;
use std::io::{self, BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

/// A byte source; positional reads are what a column-ordered file needs.
pub(crate) trait Source: Read + Send {
    /// Reads from `offset` without moving the stream position; `Unsupported` for pipes.
    fn read_at(&self, buf: &mut [u8], offset: u64) -> io::Result<usize>;
}

impl Source for File {
    #[cfg(unix)]
    fn read_at(&self, buf: &mut [u8], offset: u64) -> io::Result<usize> {
        std::os::unix::fs::FileExt::read_at(self, buf, offset)
    }
    #[cfg(windows)]
    fn read_at(&self, buf: &mut [u8], offset: u64) -> io::Result<usize> {
        std::os::windows::fs::FileExt::seek_read(self, buf, offset)
    }
}

impl Source for io::Cursor<Vec<u8>> {
    fn read_at(&self, buf: &mut [u8], offset: u64) -> io::Result<usize> {
        let data = self.get_ref();
        let start = usize::try_from(offset).unwrap_or(usize::MAX).min(data.len());
        let n = buf.len().min(data.len() - start);
        buf[..n].copy_from_slice(&data[start..start + n]);
        Ok(n)
    }
}

/// A stream without positional reads (a pipe, standard input, any `Read`).
pub(crate) struct Stream<R>(pub(crate) R);

impl<R: Read> Read for Stream<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.0.read(buf)
    }
}

impl<R: Read + Send> Source for Stream<R> {
    fn read_at(&self, _: &mut [u8], _: u64) -> io::Result<usize> {
        Err(io::Error::new(
            io::ErrorKind::Unsupported,
            "the input is a stream, not a seekable file",
        ))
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

/// A buffered input that tracks the byte offset.
pub(crate) struct Input {
    reader: BufReader<Box<dyn Source>>,
    /// Bytes consumed so far.
    pub(crate) pos: u64,
    /// Size of the input when opened, where it has one (not for pipes).
    pub(crate) len: Option<u64>,
    /// The input's name, for error messages.
    pub(crate) path: PathBuf,
    /// Device and inode of a file input, to refuse writing over it.
    pub(crate) id: Option<(u64, u64)>,
}

impl Input {
    /// Opens `path` once, for buffered reading (a FIFO is read as a stream).
    pub(crate) fn open(path: &Path) -> Result<Input, FormatError> {
        let file = File::open(path).map_err(|e| io_error(path, "opening the input file", e))?;
        let meta = file
            .metadata()
            .map_err(|e| io_error(path, "reading the input file's metadata", e))?;
        if meta.is_dir() {
            let e = io::Error::other("the input path is a directory");
            return Err(io_error(path, "opening the input file", e));
        }
        let len = meta.is_file().then_some(meta.len());
        let mut inp = Input::new(path, Box::new(file), len);
        inp.id = file_id(&meta);
        Ok(inp)
    }

    /// An input over `source` of `len` bytes (`None`: unknown), named `path` in messages.
    pub(crate) fn new(path: &Path, source: Box<dyn Source>, len: Option<u64>) -> Input {
        Input {
            reader: BufReader::with_capacity(64 * 1024, source),
            pos: 0,
            len,
            path: path.to_path_buf(),
            id: None,
        }
    }

    /// Bytes left to read where the size is known: a bound for what the header may claim.
    pub(crate) fn remaining(&self) -> Option<u64> {
        self.len.map(|l| l.saturating_sub(self.pos))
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

    /// Hands up to `n` bytes to `sink`, as they come through the buffer; returns how many
    /// there were (fewer than `n` only at end of file).
    fn pump(
        &mut self,
        n: u64,
        mut sink: impl FnMut(&[u8]) -> Result<(), FormatError>,
    ) -> Result<u64, FormatError> {
        let mut left = n;
        while left > 0 {
            let avail = self.fill()?;
            if avail.is_empty() {
                break;
            }
            let take = left.min(avail.len() as u64) as usize;
            sink(&avail[..take])?;
            self.consume(take);
            left -= take as u64;
        }
        Ok(n - left)
    }

    /// Appends up to `n` bytes to `buf`, growing it only as data arrives (so a header that
    /// claims more than the input has costs no memory); returns the bytes appended.
    pub(crate) fn read_append(&mut self, buf: &mut Vec<u8>, n: u64) -> Result<u64, FormatError> {
        self.pump(n, |b| {
            buf.extend_from_slice(b);
            Ok(())
        })
    }

    /// The error for finding only `got` of the `want` bytes for `what` that start
    /// at byte offset `start`.
    pub(crate) fn truncated(
        &self,
        start: u64,
        want: u64,
        got: u64,
        what: &dyn Fn() -> String,
    ) -> FormatError {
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

    /// Appends exactly `n` bytes to `buf` or fails with [`FormatError::Truncated`] naming
    /// `what`, as [`Input::read_exact`] does; memory grows only with the data found.
    pub(crate) fn read_exact_append(
        &mut self,
        buf: &mut Vec<u8>,
        n: u64,
        what: &dyn Fn() -> String,
    ) -> Result<(), FormatError> {
        let start = self.pos;
        if self.remaining().is_some_and(|r| r < n) {
            // Known short: say so without reading (or allocating) anything.
            let got = self.remaining().unwrap_or(0);
            return Err(self.truncated(start, n, got, what));
        }
        let got = self.read_append(buf, n)?;
        if got < n {
            return Err(self.truncated(start, n, got, what));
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
        self.pump(n, |b| match out.as_deref_mut() {
            Some(o) => o.write_all(b),
            None => Ok(()),
        })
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

    /// Whether all of the input has been read.
    pub(crate) fn at_eof(&mut self) -> Result<bool, FormatError> {
        Ok(self.fill()?.is_empty())
    }

    /// Reads `buf.len()` bytes at byte offset `offset` without moving the stream, or fails
    /// with [`FormatError::Truncated`] naming `what` (or an I/O error for a stream).
    pub(crate) fn read_exact_at(
        &self,
        buf: &mut [u8],
        offset: u64,
        what: &dyn Fn() -> String,
    ) -> Result<(), FormatError> {
        let mut got = 0;
        while got < buf.len() {
            match self
                .reader
                .get_ref()
                .read_at(&mut buf[got..], offset + got as u64)
            {
                Ok(0) => return Err(self.truncated(offset, buf.len() as u64, got as u64, what)),
                Ok(n) => got += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => {
                    return Err(io_error(
                        &self.path,
                        format!("reading at byte offset {}", offset + got as u64),
                        e,
                    ))
                }
            }
        }
        Ok(())
    }
}

/// Device and inode of a file, where the platform has them.
pub(crate) fn file_id(meta: &std::fs::Metadata) -> Option<(u64, u64)> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some((meta.dev(), meta.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        None
    }
}
