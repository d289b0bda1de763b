//! The bytes of a glTF file's buffers: the GLB binary chunk, `data:` URIs (base64), and files
//! inside the model's folder. Nothing else is read: no other URI scheme, no absolute path, no
//! path that resolves outside the folder (through `..` or a symbolic link), nothing but a
//! regular file, and never more than the buffer's `byteLength`. Image URIs are never read.

use crate::gltf::error::LoadError;
use base64::Engine as _;
use std::io::Read as _;
use std::path::{Path, PathBuf};

/// Reads every buffer of `doc`, each exactly its `byteLength` bytes. `base` is the folder of
/// external files (none for a model in memory without one).
pub(crate) fn load(
    doc: &gltf::Document,
    mut blob: Option<Vec<u8>>,
    base: Option<&Path>,
    path: &Path,
) -> Result<Vec<Vec<u8>>, LoadError> {
    let mut out = Vec::with_capacity(doc.buffers().len());
    for b in doc.buffers() {
        let i = b.index();
        let length = b.length();
        let invalid = |what: String, reason: String| LoadError::Invalid {
            path: path.to_path_buf(),
            what,
            reason,
        };
        let mut data = match b.source() {
            gltf::buffer::Source::Bin => {
                let chunk = if i == 0 { blob.take() } else { None };
                chunk.ok_or_else(|| {
                    invalid(
                        format!("buffers[{i}]"),
                        if i == 0 {
                            "has no uri, and the file has no GLB binary chunk".into()
                        } else {
                            "has no uri (only buffers[0] of a .glb may use the binary chunk)".into()
                        },
                    )
                })?
            }
            gltf::buffer::Source::Uri(uri) => {
                let what = format!("buffers[{i}].uri");
                read_uri(uri, length, base).map_err(|e| match e {
                    UriError::Io(file, source) => LoadError::Io {
                        path: path.to_path_buf(),
                        what: format!("reading buffer {i} ({what} {uri:?}) from {}", file.display()),
                        source,
                    },
                    UriError::Bad(reason) => invalid(what, format!("{uri:?}: {reason}")),
                    UriError::Scheme(scheme) => LoadError::Unsupported {
                        path: path.to_path_buf(),
                        feature: format!(
                            "{what}: the URI scheme `{scheme}:` (only data: URIs and files in the model's folder are read)"
                        ),
                    },
                })?
            }
        };
        if data.len() < length {
            return Err(invalid(
                format!("buffers[{i}]"),
                format!("byteLength is {length} but the data holds {} bytes", data.len()),
            ));
        }
        data.truncate(length);
        out.push(data);
    }
    Ok(out)
}

enum UriError {
    Io(PathBuf, std::io::Error),
    Bad(String),
    Scheme(String),
}

fn read_uri(uri: &str, length: usize, base: Option<&Path>) -> Result<Vec<u8>, UriError> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (meta, payload) = rest
            .split_once(',')
            .ok_or_else(|| UriError::Bad("a data URI without a comma".into()))?;
        if !meta.ends_with(";base64") {
            return Err(UriError::Bad(format!(
                "the data URI `data:{meta},...` is not base64"
            )));
        }
        return base64::engine::general_purpose::STANDARD
            .decode(payload.trim())
            .map_err(|e| UriError::Bad(format!("the data URI is not valid base64: {e}")));
    }
    // A scheme is letters, digits, `+`, `-` or `.` before a colon (and more than one
    // character, so that a Windows drive letter is not one).
    if let Some((scheme, _)) = uri.split_once(':') {
        if scheme.len() > 1
            && scheme
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
        {
            return Err(UriError::Scheme(scheme.to_string()));
        }
    }
    let file = resolve(uri, base)?;
    read_file(&file, length)
}

/// The file a relative URI names inside `base`, canonical (no symbolic link, no `..`).
fn resolve(uri: &str, base: Option<&Path>) -> Result<PathBuf, UriError> {
    let bad = |r: &str| Err(UriError::Bad(r.to_string()));
    if uri.is_empty() {
        return bad("is empty");
    }
    if uri.contains(['?', '#']) {
        return bad("has a query or a fragment (`?` or `#`), which a file name cannot have unescaped");
    }
    let relative = percent_decode(uri).ok_or_else(|| UriError::Bad("has a bad percent escape".into()))?;
    if relative.contains('\0') {
        return bad("holds a NUL byte");
    }
    let rel = Path::new(&relative);
    if relative.starts_with('/') || rel.is_absolute() || rel.has_root() {
        return bad("is an absolute path (only files inside the model's folder are read)");
    }
    let Some(base) = base else {
        return bad("names a file, and a model read from memory has no folder to read it from");
    };
    let folder = base
        .canonicalize()
        .map_err(|e| UriError::Io(base.to_path_buf(), e))?;
    let joined = folder.join(rel);
    let file = joined
        .canonicalize()
        .map_err(|e| UriError::Io(joined.clone(), e))?;
    if !file.starts_with(&folder) {
        return Err(UriError::Bad(format!(
            "resolves to {}, outside the model's folder {} (only files inside it are read)",
            file.display(),
            folder.display()
        )));
    }
    Ok(file)
}

fn kind(t: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt as _;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

/// The first `length` bytes of the regular file `file`: its size is checked before it is
/// opened (so that a FIFO or device is never opened), the opened file is checked to be the
/// one measured, and no more than `length` bytes are read.
fn read_file(file: &Path, length: usize) -> Result<Vec<u8>, UriError> {
    let io = |e| UriError::Io(file.to_path_buf(), e);
    // Not followed: a link put in place after `canonicalize` is refused, not read through.
    let meta = std::fs::symlink_metadata(file).map_err(io)?;
    if !meta.is_file() {
        return Err(UriError::Bad(format!(
            "{} is {}, not a regular file",
            file.display(),
            kind(meta.file_type())
        )));
    }
    if meta.len() < length as u64 {
        return Err(UriError::Bad(format!(
            "{} holds {} bytes, fewer than the buffer's byteLength {length}",
            file.display(),
            meta.len()
        )));
    }
    let f = std::fs::File::open(file).map_err(io)?;
    let opened = f.metadata().map_err(io)?;
    #[cfg(unix)]
    let same = {
        use std::os::unix::fs::MetadataExt as _;
        (opened.dev(), opened.ino()) == (meta.dev(), meta.ino())
    };
    #[cfg(not(unix))]
    let same = true;
    if !opened.is_file() || !same {
        return Err(UriError::Bad(format!(
            "{} changed between its check and its opening",
            file.display()
        )));
    }
    let mut data = Vec::new();
    data.try_reserve_exact(length).map_err(|e| {
        UriError::Bad(format!(
            "cannot allocate the buffer's byteLength {length} bytes: {e}"
        ))
    })?;
    f.take(length as u64).read_to_end(&mut data).map_err(io)?;
    if data.len() < length {
        return Err(UriError::Bad(format!(
            "{} ended after {} bytes, fewer than the buffer's byteLength {length}",
            file.display(),
            data.len()
        )));
    }
    Ok(data)
}

/// `%XX` escapes decoded (URIs of external buffers are URI-encoded relative paths).
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            if !hex.bytes().all(|c| c.is_ascii_hexdigit()) {
                return None;
            }
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_escapes_and_schemes() {
        assert_eq!(percent_decode("my%20model.bin").as_deref(), Some("my model.bin"));
        assert_eq!(percent_decode("%2e%2E/x").as_deref(), Some("../x"));
        assert_eq!(percent_decode("a%2"), None);
        assert_eq!(percent_decode("a%+1"), None);
        assert!(matches!(read_uri("https://x/y.bin", 4, None), Err(UriError::Scheme(s)) if s == "https"));
        assert!(matches!(
            read_uri("data:application/octet-stream,AAAA", 4, None),
            Err(UriError::Bad(_))
        ));
        let ok = read_uri("data:application/octet-stream;base64,AAECAw==", 4, None);
        assert!(matches!(ok, Ok(v) if v == [0, 1, 2, 3]));
        for uri in [
            "/etc/passwd",
            "%2Fetc%2Fpasswd",
            "a.bin?x",
            "a.bin#y",
            "",
            "a%00b",
            "x.bin",
        ] {
            assert!(matches!(resolve(uri, None), Err(UriError::Bad(_))), "{uri}");
        }
    }
}
