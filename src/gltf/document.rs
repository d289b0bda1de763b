//! From bytes to a checked glTF document: the GLB container split (or the JSON as it is), the
//! JSON parsed, required extensions named, every index checked, then the `gltf` crate's
//! validation, the byte layout of buffer views and accessors, the accessor formats of each
//! use, and the node hierarchy. What
//! comes out can be walked with the `gltf` crate's wrappers without a panic.

use crate::anim::Trs;
use crate::gltf::error::LoadError;
use crate::gltf::{formats, glb, graph, indices, layout};
use std::path::Path;

/// A checked document.
pub(crate) struct Checked {
    /// The document.
    pub doc: gltf::Document,
    /// The GLB binary chunk, if any.
    pub blob: Option<Vec<u8>>,
    /// Each node's parent.
    pub parent: Vec<Option<usize>>,
    /// Each node's local transform.
    pub rest: Vec<Trs>,
}

/// Parses and checks `bytes` (a `.glb`, or `.gltf` JSON).
pub(crate) fn parse(bytes: &[u8], path: &Path) -> Result<Checked, LoadError> {
    let malformed = |message: String| LoadError::Malformed {
        path: path.to_path_buf(),
        message,
    };
    let (json, blob) = if bytes.starts_with(glb::MAGIC) {
        let g = glb::split(bytes).map_err(|r| malformed(format!("GLB container: {r}")))?;
        (g.json, g.bin.map(<[u8]>::to_vec))
    } else {
        (bytes, None)
    };
    let root: gltf::json::Root = serde_json::from_slice(json).map_err(|e| malformed(format!("JSON: {e}")))?;
    if let Some(ext) = root.extensions_required.first() {
        return Err(LoadError::Unsupported {
            path: path.to_path_buf(),
            feature: format!("extension {ext} (listed in extensionsRequired)"),
        });
    }
    indices::check(&root, path)?;
    let doc = gltf::Document::from_json(root).map_err(|e| malformed(e.to_string()))?;
    layout::check(doc.as_json(), path)?;
    formats::check(doc.as_json(), path)?;
    let parent = graph::check(doc.as_json(), path)?;
    let rest = graph::rest(doc.as_json(), path)?;
    Ok(Checked {
        doc,
        blob,
        parent,
        rest,
    })
}
