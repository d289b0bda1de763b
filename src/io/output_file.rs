//! A file that replaces its path only when everything was written: the bytes go to a
//! temporary file beside the target, synced and renamed over it on [`OutputFile::commit`],
//! removed on drop otherwise. The rules for what may be replaced live here, so that every
//! writer of the crate and of the command line follows the same ones.

use crate::io::error::io_error;
use crate::io::input::file_id;
use crate::io::FormatError;
use std::ffi::OsString;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The suffix of temporary output files: `.OUT.PID-N.pointio-tmp`.
const TMP_SUFFIX: &str = ".pointio-tmp";
/// Most symbolic links followed from OUT to the file written.
const MAX_LINKS: usize = 40;

/// How an existing output is treated.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WriteOptions {
    /// Replace a read-only OUT (without it, one is refused as `cp` and the shell do).
    pub force: bool,
}

/// A file being written through a temporary file that replaces it only on
/// [`OutputFile::commit`]; dropped uncommitted, it leaves the path as it was and no
/// temporary behind.
pub struct OutputFile {
    writer: Option<BufWriter<File>>,
    tmp: PathBuf,
    /// The file replaced on commit: the path given, its symbolic links followed and its
    /// folder made absolute.
    target: PathBuf,
    /// Device and inode of the file replaced, when it exists.
    id: Option<(u64, u64)>,
    committed: bool,
    /// Writing back what was written so far, on its own thread (see [`Writeback`]).
    writeback: Writeback,
}

impl OutputFile {
    /// Prepares to write `path`: follows symbolic links to the file they name (that file is
    /// replaced, the links stay), refuses a path that is not a regular file (a directory,
    /// FIFO, socket or device) and a read-only one unless [`WriteOptions::force`], and
    /// creates the temporary file `.NAME.PID-N.pointio-tmp` beside the file written. The
    /// replaced file keeps its mode and, where permitted, its owner.
    pub fn create(path: &Path, options: WriteOptions) -> Result<OutputFile, FormatError> {
        let (target, existing) = checked(path, options)?;
        let (file, tmp) = create_temp(&target)?;
        // Dropped on the error path below: the temporary file goes with it.
        let out = OutputFile {
            writer: Some(BufWriter::with_capacity(1 << 20, file)),
            tmp,
            id: existing.as_ref().and_then(file_id),
            target,
            committed: false,
            writeback: Writeback::default(),
        };
        if let (Some(m), Some(w)) = (&existing, &out.writer) {
            keep_mode_and_owner(w.get_ref(), m)
                .map_err(|e| io_error(&out.tmp, "copying the output's mode", e))?;
        }
        Ok(out)
    }

    /// Checks, without creating anything, that [`OutputFile::create`] may write `path` by
    /// the rules above; returns the file it would replace ([`resolve_output`]). Lets a run
    /// that writes many files refuse before it starts.
    pub fn check(path: &Path, options: WriteOptions) -> Result<PathBuf, FormatError> {
        Ok(checked(path, options)?.0)
    }

    /// The file replaced on commit (symbolic links followed, folder absolute).
    pub fn path(&self) -> &Path {
        &self.target
    }

    /// The temporary file being written.
    pub fn temp_path(&self) -> &Path {
        &self.tmp
    }

    /// Whether the file this replaces is `other` (the same device and inode); false when
    /// either does not exist.
    pub fn replaces(&self, other: &Path) -> bool {
        let other = fs::metadata(other).ok().as_ref().and_then(file_id);
        self.id.is_some() && self.id == other
    }

    /// Device and inode of the replaced file, when it exists.
    pub(crate) fn id(&self) -> Option<(u64, u64)> {
        self.id
    }

    fn error(&self, what: &str, e: io::Error) -> FormatError {
        io_error(
            &self.target,
            format!("{what} the temporary file {}", self.tmp.display()),
            e,
        )
    }

    fn open(&mut self) -> io::Result<&mut BufWriter<File>> {
        self.writer
            .as_mut()
            .ok_or_else(|| io::Error::other("the output is already closed"))
    }

    /// Writes `b` at byte offset `offset` (after flushing what is buffered), leaving the
    /// position of sequential writes where it was.
    pub fn write_at(&mut self, offset: u64, b: &[u8]) -> io::Result<()> {
        let w = self.open()?;
        w.flush()?;
        write_all_at(w.get_ref(), b, offset)
    }

    /// Drops everything written so far, to write the file again from its first byte.
    pub fn rewind(&mut self) -> io::Result<()> {
        self.writeback.wait();
        let w = self
            .writer
            .take()
            .ok_or_else(|| io::Error::other("the output is already closed"))?;
        // Buffered bytes are dropped, not written.
        let (mut file, _) = w.into_parts();
        let r = file
            .set_len(0)
            .and_then(|_| file.seek(SeekFrom::Start(0)).map(|_| ()));
        self.writer = Some(BufWriter::with_capacity(1 << 20, file));
        r
    }

    /// Flushes, syncs and closes the temporary file, which stays until [`OutputFile::commit`]
    /// renames it (or drop removes it), so that many outputs can be finished before any
    /// replaces its path without holding a descriptor each.
    pub fn close(&mut self) -> Result<(), FormatError> {
        self.writeback.wait();
        let Some(w) = self.writer.take() else {
            return Ok(());
        };
        let file = w
            .into_inner()
            .map_err(|e| self.error("writing", e.into_error()))?;
        file.sync_all().map_err(|e| self.error("syncing", e))
    }

    /// Closes the file if open, renames it over the target and syncs the folder, so that a
    /// finished output survives a power cut.
    pub fn commit(&mut self) -> Result<(), FormatError> {
        if self.committed {
            return Err(self.error("committing", io::Error::other("the output is already committed")));
        }
        self.close()?;
        fs::rename(&self.tmp, &self.target).map_err(|e| self.error("renaming", e))?;
        self.committed = true;
        sync_dir(&self.target).map_err(|e| io_error(&self.target, "syncing the output's folder", e))
    }
}

impl Write for OutputFile {
    fn write(&mut self, b: &[u8]) -> io::Result<usize> {
        let w = self
            .writer
            .as_mut()
            .ok_or_else(|| io::Error::other("the output is already closed"))?;
        let n = w.write(b)?;
        self.writeback.wrote(w, n)?;
        Ok(n)
    }

    fn write_all(&mut self, b: &[u8]) -> io::Result<()> {
        let w = self
            .writer
            .as_mut()
            .ok_or_else(|| io::Error::other("the output is already closed"))?;
        w.write_all(b)?;
        self.writeback.wrote(w, b.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        self.open()?.flush()
    }
}

impl Seek for OutputFile {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        self.open()?.seek(to)
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        self.writeback.wait();
        if let Some(w) = self.writer.take() {
            // Discard buffered data instead of flushing it into a doomed file.
            let _ = w.into_parts();
        }
        if !self.committed {
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// The target of `path` and its metadata when it exists, after checking that it may be
/// replaced.
fn checked(path: &Path, options: WriteOptions) -> Result<(PathBuf, Option<fs::Metadata>), FormatError> {
    let target = resolve_output(path).map_err(|e| io_error(path, "resolving the output path", e))?;
    let existing = match fs::metadata(&target) {
        Ok(m) => Some(m),
        Err(e) if e.kind() == io::ErrorKind::NotFound => None,
        Err(e) => return Err(io_error(path, "checking the output path", e)),
    };
    if let Some(m) = &existing {
        check_replaceable(path, &target, m, options)?;
    }
    Ok((target, existing))
}

/// Bytes written between two starts of writing back.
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

/// The file a write to `path` replaces: symbolic links followed (the last one's target
/// need not exist), the folder made absolute and its own links resolved, so that two
/// spellings of one output compare equal.
pub fn resolve_output(path: &Path) -> io::Result<PathBuf> {
    let target = resolve_links(path)?;
    let Some(name) = target.file_name() else {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "the output path has no file name",
        ));
    };
    Ok(fs::canonicalize(folder_of(&target))?.join(name))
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
    let linked = fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
    let via = if linked {
        format!(" (through its link to {})", target.display())
    } else {
        String::new()
    };
    if m.is_dir() {
        return Err(refuse(format!("it is a directory{via}; name a file in it")));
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
        match OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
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
