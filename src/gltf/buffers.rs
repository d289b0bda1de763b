//! The bytes of a glTF file's buffers: the GLB binary chunk, `data:` URIs (base64), and
//! external files relative to the `.gltf` file. Nothing else is fetched (no network schemes).

use crate::gltf::error::LoadError;
use base64::Engine as _;
use std::path::{Path, PathBuf};

/// Reads every buffer of `doc`, checking that each holds at least its `byteLength`.
pub(crate) fn load(
    doc: &gltf::Document,
    mut blob: Option<Vec<u8>>,
    base: Option<&Path>,
    path: &Path,
) -> Result<Vec<Vec<u8>>, LoadError> {
    let invalid = |what: String, reason: String| LoadError::Invalid {
        path: path.to_path_buf(),
        what,
        reason,
    };
    let mut out = Vec::with_capacity(doc.buffers().len());
    for b in doc.buffers() {
        let what = || match b.name() {
            Some(n) => format!("buffer {} ({n:?})", b.index()),
            None => format!("buffer {}", b.index()),
        };
        let data = match b.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                invalid(
                    what(),
                    "refers to the binary chunk, which the file does not have (or another buffer took it)"
                        .into(),
                )
            })?,
            gltf::buffer::Source::Uri(uri) => read_uri(uri, base, path).map_err(|e| match e {
                UriError::Io(file, source) => LoadError::Io {
                    path: path.to_path_buf(),
                    what: format!("reading {} from {}", what(), file.display()),
                    source,
                },
                UriError::Bad(reason) => invalid(what(), reason),
                UriError::Scheme(scheme) => LoadError::Unsupported {
                    path: path.to_path_buf(),
                    feature: format!(
                        "{}: the URI scheme `{scheme}:` (only data: URIs and relative files are read)",
                        what()
                    ),
                },
            })?,
        };
        if data.len() < b.length() {
            return Err(invalid(
                what(),
                format!("declares {} bytes but holds {}", b.length(), data.len()),
            ));
        }
        out.push(data);
    }
    Ok(out)
}

enum UriError {
    Io(PathBuf, std::io::Error),
    Bad(String),
    Scheme(String),
}

fn read_uri(uri: &str, base: Option<&Path>, path: &Path) -> Result<Vec<u8>, UriError> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (meta, payload) = rest
            .split_once(',')
            .ok_or_else(|| UriError::Bad("data URI without a comma".into()))?;
        if !meta.ends_with(";base64") {
            return Err(UriError::Bad(format!("data URI `data:{meta},...` is not base64")));
        }
        return base64::engine::general_purpose::STANDARD
            .decode(payload.trim())
            .map_err(|e| UriError::Bad(format!("data URI is not valid base64: {e}")));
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
    let relative =
        percent_decode(uri).ok_or_else(|| UriError::Bad(format!("URI `{uri}` has a bad percent escape")))?;
    let dir = base
        .map(Path::to_path_buf)
        .unwrap_or_else(|| path.parent().map(Path::to_path_buf).unwrap_or_default());
    let file = dir.join(relative);
    std::fs::read(&file).map_err(|e| UriError::Io(file, e))
}

/// `%XX` escapes decoded (URIs of external buffers are URI-encoded relative paths).
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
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
        assert_eq!(percent_decode("a%2"), None);
        assert!(
            matches!(read_uri("https://x/y.bin", None, Path::new("m.gltf")), Err(UriError::Scheme(s)) if s == "https")
        );
        assert!(matches!(
            read_uri("data:application/octet-stream,AAAA", None, Path::new("m.gltf")),
            Err(UriError::Bad(_))
        ));
        let ok = read_uri(
            "data:application/octet-stream;base64,AAECAw==",
            None,
            Path::new("m.gltf"),
        );
        assert!(matches!(ok, Ok(v) if v == [0, 1, 2, 3]));
    }
}
