//! Error types: [`FormatError`] for anything wrong with a file or the file
//! system, [`TranscodeError`] for [`crate::io::transcode`], which can also fail in
//! the caller's transform or be cancelled.

use std::error::Error;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

/// Where in a file a problem was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// Byte offset from the start of the file (binary data, NPY headers).
    Offset(u64),
    /// One-based line number (PLY headers and ASCII PLY bodies).
    Line(u64),
    /// Index of a point, where no byte offset points at it (compressed LAZ records).
    Point(u64),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Offset(o) => write!(f, "byte offset {o}"),
            Location::Line(l) => write!(f, "line {l}"),
            Location::Point(i) => write!(f, "point {i}"),
        }
    }
}

/// Everything that can be wrong with a point file, or with reading or
/// writing one. Every message names the file and, where it applies, the byte
/// offset or line, and what was expected versus found.
#[derive(Debug)]
pub enum FormatError {
    /// An operating-system I/O error.
    Io {
        /// The file concerned.
        path: PathBuf,
        /// What was being done, e.g. "reading at byte offset 12".
        action: String,
        /// The underlying error.
        source: io::Error,
    },
    /// The path's extension is not `.ply`, `.npy`, `.xyz32`, `.las` or `.laz`.
    UnknownExtension {
        /// The file concerned.
        path: PathBuf,
        /// The extension found (or "no extension").
        found: String,
    },
    /// The file does not start with its format's magic bytes.
    BadMagic {
        /// The file concerned.
        path: PathBuf,
        /// Byte offset of the magic (always 0).
        offset: u64,
        /// The magic expected.
        expected: String,
        /// The bytes found.
        found: String,
    },
    /// The header is syntactically wrong or inconsistent.
    BadHeader {
        /// The file concerned.
        path: PathBuf,
        /// Where in the header.
        at: Location,
        /// What was expected.
        expected: String,
        /// What was found.
        found: String,
    },
    /// The file is well formed but uses something this crate does not
    /// support (a property type, dtype, version, ...).
    Unsupported {
        /// The file concerned.
        path: PathBuf,
        /// Where the unsupported thing is declared.
        at: Location,
        /// What is unsupported, e.g. "type of vertex property `x`".
        what: String,
        /// The value found, with what would be supported.
        found: String,
    },
    /// A required property (x, y or z of the vertex element) is missing.
    MissingProperty {
        /// The file concerned.
        path: PathBuf,
        /// Where the element is declared.
        at: Location,
        /// The element's name.
        element: String,
        /// The missing property's name.
        property: String,
    },
    /// An NPY array does not have shape (N, 3).
    BadShape {
        /// The file concerned.
        path: PathBuf,
        /// Where the shape is written in the header.
        at: Location,
        /// What was expected.
        expected: String,
        /// The shape found.
        found: String,
    },
    /// The file ends before the data its header announces.
    Truncated {
        /// The file concerned.
        path: PathBuf,
        /// Where the first missing or incomplete item starts.
        at: Location,
        /// What was expected there.
        expected: String,
        /// What was found.
        found: String,
    },
    /// A value cannot be parsed (non-numeric ASCII, out-of-range integer,
    /// negative list length).
    InvalidValue {
        /// The file concerned.
        path: PathBuf,
        /// Where the value is.
        at: Location,
        /// What was expected.
        expected: String,
        /// What was found.
        found: String,
    },
    /// An ASCII line has too few or too many values.
    TokenCount {
        /// The file concerned.
        path: PathBuf,
        /// The line.
        at: Location,
        /// The number of values expected.
        expected: String,
        /// The number of values found.
        found: String,
    },
    /// There is data after the end announced by the header.
    TrailingData {
        /// The file concerned.
        path: PathBuf,
        /// Where the unexpected data starts.
        at: Location,
        /// What was found there.
        found: String,
    },
    /// Input and output are the same file.
    SameFile {
        /// The input path.
        input: PathBuf,
        /// The output path.
        output: PathBuf,
    },
    /// The output path names something that must not be replaced (a directory, FIFO,
    /// device, or a read-only file without `force`).
    OutputRefused {
        /// The output path.
        path: PathBuf,
        /// Why, and what would be accepted.
        reason: String,
    },
    /// The input cannot be read the way its format needs (e.g. column-ordered data from a
    /// pipe, or xyz32 from a stream, whose point count comes from the file size).
    NeedsSeekable {
        /// The input.
        path: PathBuf,
        /// What needs a file.
        what: String,
    },
}

impl FormatError {
    /// The file the error is about (the input for [`FormatError::SameFile`]).
    pub fn path(&self) -> &Path {
        match self {
            FormatError::Io { path, .. }
            | FormatError::UnknownExtension { path, .. }
            | FormatError::BadMagic { path, .. }
            | FormatError::BadHeader { path, .. }
            | FormatError::Unsupported { path, .. }
            | FormatError::MissingProperty { path, .. }
            | FormatError::BadShape { path, .. }
            | FormatError::Truncated { path, .. }
            | FormatError::InvalidValue { path, .. }
            | FormatError::TokenCount { path, .. }
            | FormatError::TrailingData { path, .. }
            | FormatError::OutputRefused { path, .. }
            | FormatError::NeedsSeekable { path, .. } => path,
            FormatError::SameFile { input, .. } => input,
        }
    }

    /// The byte offset or line the error points at, if any.
    pub fn location(&self) -> Option<Location> {
        match self {
            FormatError::BadMagic { offset, .. } => Some(Location::Offset(*offset)),
            FormatError::BadHeader { at, .. }
            | FormatError::Unsupported { at, .. }
            | FormatError::MissingProperty { at, .. }
            | FormatError::BadShape { at, .. }
            | FormatError::Truncated { at, .. }
            | FormatError::InvalidValue { at, .. }
            | FormatError::TokenCount { at, .. }
            | FormatError::TrailingData { at, .. } => Some(*at),
            FormatError::Io { .. }
            | FormatError::UnknownExtension { .. }
            | FormatError::SameFile { .. }
            | FormatError::OutputRefused { .. }
            | FormatError::NeedsSeekable { .. } => None,
        }
    }
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FormatError::Io { path, action, source } => {
                write!(f, "{}: I/O error while {action}: {source}", path.display())
            }
            FormatError::UnknownExtension { path, found } => write!(
                f,
                "{}: unknown file extension: expected .ply, .npy, .xyz32, .las or .laz, found {found}",
                path.display()
            ),
            FormatError::BadMagic {
                path,
                offset,
                expected,
                found,
            } => write!(
                f,
                "{}: wrong magic at byte offset {offset}: expected {expected}, found {found}",
                path.display()
            ),
            FormatError::BadHeader {
                path,
                at,
                expected,
                found,
            } => write!(
                f,
                "{}: malformed header at {at}: expected {expected}, found {found}",
                path.display()
            ),
            FormatError::Unsupported {
                path,
                at,
                what,
                found,
            } => write!(f, "{}: unsupported {what} at {at}: found {found}", path.display()),
            FormatError::MissingProperty {
                path,
                at,
                element,
                property,
            } => write!(
                f,
                "{}: missing property at {at}: expected element `{element}` to have a \
                 float or double property `{property}`, found none",
                path.display()
            ),
            FormatError::BadShape {
                path,
                at,
                expected,
                found,
            } => write!(
                f,
                "{}: wrong array shape at {at}: expected {expected}, found {found}",
                path.display()
            ),
            FormatError::Truncated {
                path,
                at,
                expected,
                found,
            } => write!(
                f,
                "{}: truncated file at {at}: expected {expected}, found {found}",
                path.display()
            ),
            FormatError::InvalidValue {
                path,
                at,
                expected,
                found,
            } => write!(
                f,
                "{}: invalid value at {at}: expected {expected}, found {found}",
                path.display()
            ),
            FormatError::TokenCount {
                path,
                at,
                expected,
                found,
            } => write!(
                f,
                "{}: wrong number of values at {at}: expected {expected}, found {found}",
                path.display()
            ),
            FormatError::TrailingData { path, at, found } => write!(
                f,
                "{}: trailing data at {at}: expected end of file, found {found}",
                path.display()
            ),
            FormatError::SameFile { input, output } => write!(
                f,
                "{}: input and output are the same file: expected a different output path, \
                 found {}",
                input.display(),
                output.display()
            ),
            FormatError::OutputRefused { path, reason } => {
                write!(f, "{}: refusing to replace the output: {reason}", path.display())
            }
            FormatError::NeedsSeekable { path, what } => write!(
                f,
                "{}: {what} needs a seekable file: expected a regular file, found a stream",
                path.display()
            ),
        }
    }
}

impl Error for FormatError {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        match self {
            FormatError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Error of [`crate::io::transcode`]: a file problem, an error returned by the caller's
/// transform, or a cancellation.
#[derive(Debug)]
pub enum TranscodeError<E> {
    /// The input could not be read or the output could not be written.
    Format(FormatError),
    /// The transform returned this error; the output was not written.
    Transform(E),
    /// [`crate::io::ReadOptions::cancel`] was set; the output was not written.
    Cancelled,
}

impl<E> From<FormatError> for TranscodeError<E> {
    fn from(e: FormatError) -> Self {
        TranscodeError::Format(e)
    }
}

impl<E: fmt::Display> fmt::Display for TranscodeError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TranscodeError::Format(e) => e.fmt(f),
            TranscodeError::Transform(e) => write!(f, "transform failed: {e}"),
            TranscodeError::Cancelled => write!(f, "cancelled; the output was not written"),
        }
    }
}

impl<E: Error + 'static> Error for TranscodeError<E> {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        match self {
            TranscodeError::Format(e) => Some(e),
            TranscodeError::Transform(e) => Some(e),
            TranscodeError::Cancelled => None,
        }
    }
}

/// Builds a [`FormatError::Io`].
pub(crate) fn io_error(path: &Path, action: impl Into<String>, source: io::Error) -> FormatError {
    FormatError::Io {
        path: path.to_path_buf(),
        action: action.into(),
        source,
    }
}

/// Shows up to 32 bytes of file content for an error message.
pub(crate) fn show_bytes(b: &[u8]) -> String {
    if b.is_empty() {
        return "end of file".to_string();
    }
    let shown = &b[..b.len().min(32)];
    let more = if b.len() > 32 { "..." } else { "" };
    format!("\"{}\"{more}", shown.escape_ascii())
}
