//! The output side: a temporary file next to OUT that replaces it only when everything was
//! written (keeping OUT's mode and owner), standard output, or memory.

use crate::io::error::io_error;
use crate::io::input::file_id;
use crate::io::{Format, FormatError};
use std::ffi::OsString;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The suffix of temporary output files: `.OUT.PID-N.pointio-tmp`.
const TMP_SUFFIX: &str = ".pointio-tmp";
/// Most symbolic links followed from OUT to the file written.
const MAX_LINKS: usize = 40;

/// How [`Writer::create`] treats an existing OUT.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WriteOptions {
    /// Replace a read-only OUT (without it, one is refused as `cp` and the shell do).
    pub force: bool,
}

/// Where a [`Writer`] writes.
enum Target {
    /// A temporary file renamed over `path` on commit.
    File {
        writer: Option<BufWriter<File>>,
        tmp: PathBuf,
        committed: bool,
        /// Writing back what was written so far, on its own thread (see [`Writeback`]).
        writeback: Writeback,
    },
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
        let target = resolve_links(path).map_err(|e| io_error(path, "following the output's links", e))?;
        let existing = match fs::metadata(&target) {
            Ok(m) => Some(m),
            Err(e) if e.kind() == io::ErrorKind::NotFound => None,
            Err(e) => return Err(io_error(path, "checking the output path", e)),
        };
        if let Some(m) = &existing {
            check_replaceable(path, &target, m, options)?;
        }
        let (file, tmp) = create_temp(&target)?;
        if let Some(m) = &existing {
            keep_mode_and_owner(&file, m).map_err(|e| io_error(&tmp, "copying the output's mode", e))?;
        }
        Ok(Writer {
            target: Target::File {
                writer: Some(BufWriter::with_capacity(64 * 1024, file)),
                tmp,
                committed: false,
                writeback: Writeback::default(),
            },
            id: existing.as_ref().and_then(file_id),
            path: target,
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
            Target::File { tmp, .. } => format!("writing the temporary file {}", tmp.display()),
            _ => "writing the output".to_string(),
        };
        io_error(&self.path, action, e)
    }

    /// Writes all of `b` after what was written so far.
    pub(crate) fn write_all(&mut self, b: &[u8]) -> Result<(), FormatError> {
        let res = match &mut self.target {
            Target::File {
                writer: Some(w),
                writeback,
                ..
            } => w.write_all(b).and_then(|_| writeback.wrote(w, b.len())),
            Target::File { writer: None, .. } => Err(io::Error::other("the output is already closed")),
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
            Target::File { writer: Some(w), .. } => {
                w.flush().and_then(|_| write_all_at(w.get_ref(), b, offset))
            }
            Target::File { writer: None, .. } => Err(io::Error::other("the output is already closed")),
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
            Target::File {
                writer, writeback, ..
            } => match writer.take() {
                Some(w) => {
                    writeback.wait();
                    // Buffered bytes are dropped, not written.
                    let (mut file, _) = w.into_parts();
                    let r = file
                        .set_len(0)
                        .and_then(|_| file.seek(io::SeekFrom::Start(0)).map(|_| ()));
                    *writer = Some(BufWriter::with_capacity(64 * 1024, file));
                    r
                }
                None => Err(io::Error::other("the output is already closed")),
            },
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
    /// synced, so that a finished run survives a power cut.
    pub(crate) fn commit(&mut self) -> Result<(), FormatError> {
        let res = match &mut self.target {
            Target::File {
                writer,
                tmp,
                committed,
                writeback,
            } => {
                writeback.wait();
                let Some(w) = writer.take() else {
                    return Err(self.write_error(io::Error::other("the output is already closed")));
                };
                let file = match w.into_inner() {
                    Ok(f) => f,
                    Err(e) => return Err(self.write_error(e.into_error())),
                };
                if let Err(e) = file.sync_all() {
                    return Err(self.write_error(e));
                }
                drop(file);
                let tmp = tmp.clone();
                if let Err(e) = fs::rename(&tmp, &self.path) {
                    let action = format!("renaming the temporary file {}", tmp.display());
                    return Err(io_error(&self.path, action, e));
                }
                *committed = true;
                sync_dir(&self.path).map_err(|e| io_error(&self.path, "syncing the output's folder", e))
            }
            Target::Stdout(w) => w
                .flush()
                .map_err(|e| io_error(Path::new("-"), "writing the output", e)),
            Target::Memory(_) => Ok(()),
        };
        res
    }
}

impl Drop for Writer {
    fn drop(&mut self) {
        if let Target::File {
            writer,
            tmp,
            committed,
            writeback,
        } = &mut self.target
        {
            writeback.wait();
            if let Some(w) = writer.take() {
                // Discard buffered data instead of flushing it into a doomed file.
                let _ = w.into_parts();
            }
            if !*committed {
                let _ = fs::remove_file(tmp);
            }
        }
    }
}

/// Bytes written between two starts of writing back, and the least a file must reach first.
const WRITEBACK_BYTES: usize = 32 << 20;

/// Writing back a large output while it is being written, so that the sync of the commit
/// finds little left: every [`WRITEBACK_BYTES`], what was written is synced on a thread of
/// its own (one at a time) while writing goes on.
#[derive(Default)]
struct Writeback {
    since: usize,
    running: Option<std::thread::JoinHandle<()>>,
}

impl Writeback {
    /// Takes note of `n` bytes written through `w`.
    fn wrote(&mut self, w: &mut BufWriter<File>, n: usize) -> io::Result<()> {
        self.since += n;
        if self.since < WRITEBACK_BYTES || self.running.as_ref().is_some_and(|r| !r.is_finished()) {
            return Ok(());
        }
        self.wait();
        w.flush()?;
        // Only a head start: a failure here shows in the commit's own sync.
        if let Ok(f) = w.get_ref().try_clone() {
            self.running = Some(std::thread::spawn(move || {
                let _ = f.sync_data();
            }));
        }
        self.since = 0;
        Ok(())
    }

    fn wait(&mut self) {
        if let Some(r) = self.running.take() {
            let _ = r.join();
        }
    }
}

/// Follows symbolic links from `path` to the file they finally name (which need not exist).
fn resolve_links(path: &Path) -> io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let to = fs::read_link(&p)?;
                p = match p.parent() {
                    Some(dir) if to.is_relative() => dir.join(to),
                    _ => to,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(io::Error::other(format!("more than {MAX_LINKS} symbolic links")))
}

/// Refuses to replace what is not a regular file, and a read-only file without `force`.
fn check_replaceable(
    path: &Path,
    target: &Path,
    m: &fs::Metadata,
    options: WriteOptions,
) -> Result<(), FormatError> {
    let refuse = |reason: String| FormatError::OutputRefused {
        path: path.to_path_buf(),
        reason,
    };
    let via = if target == path {
        String::new()
    } else {
        format!(" (through its link to {})", target.display())
    };
    if m.is_dir() {
        return Err(refuse(format!("it is a directory{via}")));
    }
    if !m.is_file() {
        return Err(refuse(format!(
            "it is not a regular file but a {}{via}; write to a regular file or `-`",
            kind_of(m)
        )));
    }
    if m.permissions().readonly() && !options.force {
        return Err(refuse(format!(
            "it is read-only{via}; use --force (WriteOptions::force) to replace it"
        )));
    }
    Ok(())
}

/// What kind of special file `m` describes.
fn kind_of(m: &fs::Metadata) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = m.file_type();
        if t.is_fifo() {
            return "FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "device";
        }
        if t.is_socket() {
            return "socket";
        }
    }
    let _ = m;
    "special file"
}

/// Creates a fresh temporary file `.NAME.PID-N.pointio-tmp` beside `target`.
fn create_temp(target: &Path) -> Result<(File, PathBuf), FormatError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let dir = folder_of(target);
    let Some(name) = target.file_name() else {
        let e = io::Error::new(io::ErrorKind::InvalidInput, "the output path has no file name");
        return Err(io_error(target, "creating the output file", e));
    };
    let mut last = None;
    for _ in 0..100 {
        let mut tmp_name = OsString::from(".");
        tmp_name.push(name);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        tmp_name.push(format!(".{}-{n}{TMP_SUFFIX}", std::process::id()));
        let tmp = dir.join(tmp_name);
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(file) => return Ok((file, tmp)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => {
                let action = format!("creating the temporary file {}", tmp.display());
                return Err(io_error(target, action, e));
            }
        }
    }
    let e = last.unwrap_or_else(|| io::Error::other("no free temporary name"));
    Err(io_error(target, "creating a temporary file", e))
}

/// The folder of `path` (`.` for a bare name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Gives the temporary file the mode and (where permitted) the owner of the file it replaces.
fn keep_mode_and_owner(file: &File, m: &fs::Metadata) -> io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        // Changing the owner needs privileges; without them the file is ours, as with `cp`.
        let _ = std::os::unix::fs::fchown(file, Some(m.uid()), Some(m.gid()));
    }
    file.set_permissions(m.permissions())
}

#[cfg(unix)]
fn write_all_at(f: &File, b: &[u8], offset: u64) -> io::Result<()> {
    std::os::unix::fs::FileExt::write_all_at(f, b, offset)
}

#[cfg(windows)]
fn write_all_at(f: &File, mut b: &[u8], mut offset: u64) -> io::Result<()> {
    while !b.is_empty() {
        let n = std::os::windows::fs::FileExt::seek_write(f, b, offset)?;
        b = &b[n..];
        offset += n as u64;
    }
    Ok(())
}

/// Syncs the folder of `path`, so that a rename into it is durable.
fn sync_dir(path: &Path) -> io::Result<()> {
    #[cfg(unix)]
    {
        File::open(folder_of(path))?.sync_all()
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        Ok(())
    }
}

/// Removes the temporary files (`.OUT.PID-N.pointio-tmp`) that processes which no longer
/// run left in `dir` (a killed run cannot remove its own); returns the files removed. The
/// PID in the name tells whether the writer still runs; where the platform cannot tell
/// (no `/proc`), nothing is removed.
pub fn remove_stale_temps(dir: &Path) -> io::Result<Vec<PathBuf>> {
    let mut removed = Vec::new();
    if !Path::new("/proc/self").exists() {
        return Ok(removed);
    }
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(temp_pid) else {
            continue;
        };
        let alive = pid == std::process::id() || Path::new("/proc").join(pid.to_string()).exists();
        if !alive && entry.file_type().is_ok_and(|t| t.is_file()) && fs::remove_file(entry.path()).is_ok() {
            removed.push(entry.path());
        }
    }
    Ok(removed)
}

/// The PID in a temporary file name `.OUT.PID-N.pointio-tmp`.
fn temp_pid(name: &str) -> Option<u32> {
    let stem = name.strip_prefix('.')?.strip_suffix(TMP_SUFFIX)?;
    let (_, tag) = stem.rsplit_once('.')?;
    let (pid, n) = tag.split_once('-')?;
    n.parse::<u64>().ok()?;
    pid.parse().ok()
}

/// The folder whose stale temporary files a write to `path` would meet.
pub fn output_folder(path: &Path) -> PathBuf {
    folder_of(&resolve_links(path).unwrap_or_else(|_| path.to_path_buf()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temp_names_carry_the_pid() {
        assert_eq!(temp_pid(".a.ply.123-4.pointio-tmp"), Some(123));
        assert_eq!(temp_pid(".a.b.ply.9-0.pointio-tmp"), Some(9));
        assert_eq!(temp_pid("a.ply.123-4.pointio-tmp"), None);
        assert_eq!(temp_pid(".a.ply.x-4.pointio-tmp"), None);
        assert_eq!(temp_pid(".a.ply.1-4.tmp"), None);
    }
}
