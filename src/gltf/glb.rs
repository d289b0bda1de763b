//! The binary glTF container (glTF 2.0, section 4.4): a 12-byte header, a JSON chunk, an
//! optional BIN chunk, then chunks of other types (ignored, as the specification asks). Every
//! length is checked against the bytes there are before anything is sliced.

/// The magic number that starts every GLB file.
pub(crate) const MAGIC: &[u8; 4] = b"glTF";
const JSON: u32 = 0x4E4F_534A;
const BIN: u32 = 0x004E_4942;

/// The chunks of a GLB file.
pub(crate) struct Glb<'a> {
    /// The JSON chunk (its trailing padding included, which is JSON whitespace).
    pub json: &'a [u8],
    /// The BIN chunk, if there is one.
    pub bin: Option<&'a [u8]>,
}

/// Why a GLB container is malformed, with the byte offset it concerns.
pub(crate) type Reason = String;

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    let w = b.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
}

fn chunk_name(ty: u32) -> String {
    match ty {
        JSON => "JSON".into(),
        BIN => "BIN".into(),
        _ => format!("{:?}", String::from_utf8_lossy(&ty.to_le_bytes())),
    }
}

/// Splits `bytes` (which start with [`MAGIC`]) into its chunks.
pub(crate) fn split(bytes: &[u8]) -> Result<Glb<'_>, Reason> {
    if bytes.len() < 12 {
        return Err(format!(
            "the GLB header needs 12 bytes, the file has {}",
            bytes.len()
        ));
    }
    let version = u32_at(bytes, 4).unwrap_or(0);
    if version != 2 {
        return Err(format!(
            "GLB version {version} at byte 4 (only version 2 is read)"
        ));
    }
    let length = u32_at(bytes, 8).unwrap_or(0) as usize;
    if length != bytes.len() {
        return Err(format!(
            "the GLB header's length (byte 8) is {length}, the file has {} bytes",
            bytes.len()
        ));
    }
    let mut at = 12;
    let mut json = None;
    let mut bin = None;
    let mut index = 0;
    while at < length {
        let (Some(len), Some(ty)) = (u32_at(bytes, at), u32_at(bytes, at + 4)) else {
            return Err(format!(
                "chunk {index} at byte {at}: its 8-byte header runs past the end of the file"
            ));
        };
        let len = len as usize;
        let start = at + 8;
        let end = start.checked_add(len).filter(|e| *e <= length).ok_or_else(|| {
            format!(
                "chunk {index} ({}) at byte {at}: {len} bytes run past the end of the file ({} left)",
                chunk_name(ty),
                length - start
            )
        })?;
        if len % 4 != 0 {
            return Err(format!(
                "chunk {index} ({}) at byte {at}: its length {len} is not a multiple of 4",
                chunk_name(ty)
            ));
        }
        let data = &bytes[start..end];
        match (index, ty) {
            (0, JSON) => json = Some(data),
            (0, _) => {
                return Err(format!(
                    "chunk 0 at byte 12 is {}, the specification asks for JSON first",
                    chunk_name(ty)
                ))
            }
            (1, BIN) => bin = Some(data),
            (_, JSON | BIN) => {
                return Err(format!(
                "chunk {index} at byte {at} is a second {} chunk (only chunk 0 may be JSON and chunk 1 BIN)",
                chunk_name(ty)
            ))
            }
            // Chunks of unknown types are ignored (glTF 2.0, 4.4.3.1).
            _ => {}
        }
        at = end;
        index += 1;
    }
    let json = json.ok_or_else(|| "the GLB file has no JSON chunk".to_string())?;
    Ok(Glb { json, bin })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glb(chunks: &[(&[u8; 4], &[u8])]) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&[0; 4]);
        for (ty, data) in chunks {
            out.extend_from_slice(&(data.len() as u32).to_le_bytes());
            out.extend_from_slice(*ty);
            out.extend_from_slice(data);
        }
        let n = out.len() as u32;
        out[8..12].copy_from_slice(&n.to_le_bytes());
        out
    }

    #[test]
    fn chunks_and_their_rules() {
        let ok = glb(&[(b"JSON", b"{}  "), (b"BIN\0", &[1, 2, 3, 4]), (b"XTRA", &[0; 4])]);
        let g = split(&ok).unwrap();
        assert_eq!((g.json, g.bin), (&b"{}  "[..], Some(&[1u8, 2, 3, 4][..])));
        assert!(split(&glb(&[(b"JSON", b"{}  ")])).unwrap().bin.is_none());
        let e = |b: &[u8]| split(b).err().unwrap();
        assert!(e(&ok[..11]).contains("12 bytes"));
        assert!(e(&ok[..ok.len() - 1]).contains("length"));
        assert!(e(&glb(&[(b"BIN\0", &[0; 4])])).contains("JSON first"));
        assert!(e(&glb(&[(b"JSON", b"{} ")])).contains("multiple of 4"));
        assert!(e(&glb(&[(b"JSON", b"{}  "), (b"JSON", b"{}  ")])).contains("second JSON"));
        assert!(e(&glb(&[])).contains("no JSON chunk"));
        let mut huge = ok.clone();
        huge[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(e(&huge).contains("run past"));
        let mut v1 = ok.clone();
        v1[4] = 1;
        assert!(e(&v1).contains("version 1"));
    }
}
