//! The output rules every command follows (`apply` and `animate`): each output through an
//! [`OutputFile`] (a temporary file beside it, renamed over it only on success; links
//! written through; directories, FIFOs and devices refused; read-only files only with
//! `--force`), temporary files of killed runs removed first, no two outputs (or an output
//! and an input) naming the same file, and no output larger than the space left for it.

use crate::CliResult;
use std::path::{Path, PathBuf};
use vkxform::io::{self, OutputFile, WriteOptions};

/// Removes what killed runs left beside `path`, saying so on stderr.
pub fn remove_stale_temps(path: &Path) {
    // A folder that cannot be listed fails later, when the temporary file is created.
    for stale in io::remove_stale_temps(&io::output_folder(path)).unwrap_or_default() {
        eprintln!(
            "vkxform: removed {}, left by a run that no longer exists",
            stale.display()
        );
    }
}

/// Opens `path` for writing by the rules above.
pub fn create(path: &Path, force: bool) -> CliResult<OutputFile> {
    remove_stale_temps(path);
    Ok(OutputFile::create(path, WriteOptions { force })?)
}

/// One file a command reads or writes, for [`check_distinct`]: the option that names it and
/// its path.
pub struct Named<'a> {
    /// The option or argument, e.g. `--out` or `MODEL`.
    pub flag: &'a str,
    /// The path as given.
    pub path: &'a Path,
}

/// The file `path` names, its links followed and its folder absolute (`path` itself when
/// that cannot be found out, e.g. a missing folder, which fails later with its own error).
fn resolved(path: &Path) -> PathBuf {
    io::resolve_output(path).unwrap_or_else(|_| path.to_path_buf())
}

/// Device and inode of an existing file.
fn file_id(path: &Path) -> Option<(u64, u64)> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        None
    }
}

/// Refuses two outputs that name the same file (after following links), and an output that
/// is one of the inputs (also through a link or a hard link), before anything is written:
/// one would silently replace the other.
pub fn check_distinct(outputs: &[Named<'_>], inputs: &[Named<'_>]) -> CliResult {
    use std::collections::HashMap;
    let mut by_path: HashMap<PathBuf, usize> = HashMap::new();
    let mut by_id: HashMap<(u64, u64), usize> = HashMap::new();
    for (i, o) in outputs.iter().enumerate() {
        let path = resolved(o.path);
        let earlier = by_path.insert(path.clone(), i);
        let earlier = earlier.or_else(|| file_id(o.path).and_then(|id| by_id.insert(id, i)));
        if let Some(j) = earlier {
            let a = &outputs[j];
            return Err(format!(
                "{} {} and {} {} name the same file ({}): each output needs a path of its own",
                a.flag,
                a.path.display(),
                o.flag,
                o.path.display(),
                path.display()
            )
            .into());
        }
    }
    for input in inputs {
        let hit = by_path
            .get(&resolved(input.path))
            .or_else(|| file_id(input.path).and_then(|id| by_id.get(&id)));
        if let Some(&i) = hit {
            let o = &outputs[i];
            return Err(format!(
                "{} {} is the same file as {} {}: an output must not replace an input",
                o.flag,
                o.path.display(),
                input.flag,
                input.path.display()
            )
            .into());
        }
    }
    Ok(())
}

/// Bytes free to an unprivileged writer on the file system of `folder`, where the platform
/// tells.
fn free_bytes(folder: &Path) -> Option<u64> {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let c = std::ffi::CString::new(folder.as_os_str().as_bytes()).ok()?;
        // SAFETY: `statvfs` is plain old data, so all zeroes is a valid value to overwrite.
        let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
        // SAFETY: `c` is a NUL-terminated path and `st` a valid, writable statvfs.
        if unsafe { libc::statvfs(c.as_ptr(), &mut st) } != 0 {
            return None;
        }
        #[allow(clippy::unnecessary_cast)]
        Some((st.f_bavail as u64).saturating_mul(st.f_frsize as u64))
    }
    #[cfg(not(unix))]
    {
        let _ = folder;
        None
    }
}

/// One output's size, for [`check_space`].
pub struct Planned<'a> {
    /// The option that names it.
    pub flag: &'a str,
    /// Where it goes.
    pub path: &'a Path,
    /// Its size in bytes.
    pub bytes: u64,
}

/// Refuses, before anything is written, outputs that exceed `max_bytes` together or the free
/// space of their file systems (outputs on one file system count together; a replaced file
/// is freed only after its replacement is written, so it counts as no space).
pub fn check_space(outputs: &[Planned<'_>], max_bytes: Option<u64>) -> CliResult {
    let total = outputs
        .iter()
        .try_fold(0u64, |acc, o| acc.checked_add(o.bytes))
        .ok_or("the outputs would be larger than 2^64 bytes")?;
    if let Some(max) = max_bytes {
        if total > max {
            return Err(format!(
                "the output{} would be {} ({total} bytes), more than --max-bytes {max}",
                if outputs.len() > 1 { "s" } else { "" },
                human(total)
            )
            .into());
        }
    }
    // Per file system: its device, a folder on it, the bytes needed, the bytes free, the flags.
    type Need<'a> = (u64, PathBuf, u64, Option<u64>, Vec<&'a str>);
    let mut by_fs: Vec<Need<'_>> = Vec::new();
    for o in outputs {
        let folder = resolved(o.path)
            .parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        let dev = fs_id(&folder);
        match by_fs.iter_mut().find(|f| f.0 == dev) {
            Some(f) => {
                f.2 = f.2.saturating_add(o.bytes);
                f.4.push(o.flag);
            }
            None => by_fs.push((dev, folder.clone(), o.bytes, free_bytes(&folder), vec![o.flag])),
        }
    }
    for (_, folder, need, free, flags) in by_fs {
        if let Some(free) = free.filter(|f| need > *f) {
            return Err(format!(
                "{} ({}): the output would be {} ({need} bytes), but its file system has only \
                 {} free: write fewer frames, instances or vertices, or elsewhere",
                folder.display(),
                flags.join(", "),
                human(need),
                human(free)
            )
            .into());
        }
    }
    Ok(())
}

/// The device of the file system holding `folder` (0 where unknown).
fn fs_id(folder: &Path) -> u64 {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata(folder).map_or(0, |m| m.dev())
    }
    #[cfg(not(unix))]
    {
        let _ = folder;
        0
    }
}

/// A size for people: `4.2 GB`.
pub fn human(bytes: u64) -> String {
    let b = bytes as f64;
    match bytes {
        0..1_000 => format!("{bytes} bytes"),
        1_000..1_000_000 => format!("{:.1} kB", b / 1e3),
        1_000_000..1_000_000_000 => format!("{:.1} MB", b / 1e6),
        1_000_000_000..1_000_000_000_000 => format!("{:.1} GB", b / 1e9),
        _ => format!("{:.1} TB", b / 1e12),
    }
}

/// Parses a byte count: digits with an optional suffix k, M, G, T (powers of 1000) or KiB,
/// MiB, GiB, TiB (powers of 1024), e.g. `500M`, `2GiB`.
pub fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let split = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
    let (digits, suffix) = t.split_at(split);
    let unit: u64 = match suffix.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1,
        "k" | "kb" => 1_000,
        "m" | "mb" => 1_000_000,
        "g" | "gb" => 1_000_000_000,
        "t" | "tb" => 1_000_000_000_000,
        "kib" => 1 << 10,
        "mib" => 1 << 20,
        "gib" => 1 << 30,
        "tib" => 1 << 40,
        _ => return Err(format!("`{s}`: expected a byte count such as 500M or 2GiB")),
    };
    digits
        .parse::<u64>()
        .ok()
        .and_then(|n| n.checked_mul(unit))
        .ok_or_else(|| format!("`{s}`: expected a byte count below 2^64 such as 500M or 2GiB"))
}
