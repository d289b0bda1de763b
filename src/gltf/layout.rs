//! The byte layout rules of glTF 2.0 (sections 3.6.2 and 3.6.3 and the JSON schema), checked on
//! every buffer view and accessor of the document, used or not: views inside their buffers,
//! accessors inside their views, offsets and strides aligned to the component size, a stride
//! no smaller than the element, and no stride on views of anything but vertex attributes.

use crate::gltf::error::LoadError;
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::validation::Checked;
use gltf::json::{Index, Root};
use std::path::Path;

/// Bytes of one element of `t` with components of `c` (glTF 2.0, 3.6.2.4: each matrix column
/// starts on a 4-byte boundary).
pub(crate) fn element_size(t: Type, c: ComponentType) -> u64 {
    let s = c.size() as u64;
    let padded = |rows: u64, cols: u64| cols * (rows * s).next_multiple_of(4);
    match t {
        Type::Mat2 => padded(2, 2),
        Type::Mat3 => padded(3, 3),
        Type::Mat4 => padded(4, 4),
        other => other.multiplicity() as u64 * s,
    }
}

struct Layout<'a> {
    path: &'a Path,
}

impl Layout<'_> {
    fn fail(&self, what: String, reason: String) -> LoadError {
        LoadError::Invalid {
            path: self.path.to_path_buf(),
            what,
            reason,
        }
    }
}

/// Checks every buffer view and accessor of `root` (whose indices and enumerations are
/// already valid).
pub(crate) fn check(root: &Root, path: &Path) -> Result<(), LoadError> {
    let l = Layout { path };
    for (i, v) in root.buffer_views.iter().enumerate() {
        let buffer = root.buffers[v.buffer.value()].byte_length.0;
        let offset = v.byte_offset.map_or(0, |o| o.0);
        let end = offset.checked_add(v.byte_length.0);
        if end.is_none_or(|e| e > buffer) {
            return Err(l.fail(
                format!("bufferViews[{i}]"),
                format!(
                    "bytes {offset} to {offset} + {} run past the {buffer} bytes of buffers[{}]",
                    v.byte_length.0,
                    v.buffer.value()
                ),
            ));
        }
        if let Some(s) = v.byte_stride {
            if s.0 % 4 != 0 {
                return Err(l.fail(
                    format!("bufferViews[{i}].byteStride"),
                    format!("{} is not a multiple of 4", s.0),
                ));
            }
        }
    }
    for i in 0..root.accessors.len() {
        accessor(&l, root, i)?;
    }
    strides_only_on_attributes(&l, root)
}

/// The first use of accessor `i`, as a JSON path, to name it by.
fn first_use(root: &Root, i: usize) -> Option<String> {
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (name, a) in &prim.attributes {
                if a.value() == i {
                    return Some(format!(
                        "meshes[{m}].primitives[{p}].attributes.{}",
                        name.to_string()
                    ));
                }
            }
            if prim.indices.is_some_and(|a| a.value() == i) {
                return Some(format!("meshes[{m}].primitives[{p}].indices"));
            }
        }
    }
    for (s, skin) in root.skins.iter().enumerate() {
        if skin.inverse_bind_matrices.is_some_and(|a| a.value() == i) {
            return Some(format!("skins[{s}].inverseBindMatrices"));
        }
    }
    for (n, anim) in root.animations.iter().enumerate() {
        for (k, s) in anim.samplers.iter().enumerate() {
            for (field, a) in [("input", s.input), ("output", s.output)] {
                if a.value() == i {
                    return Some(format!("animations[{n}].samplers[{k}].{field}"));
                }
            }
        }
    }
    None
}

fn accessor(l: &Layout<'_>, root: &Root, i: usize) -> Result<(), LoadError> {
    accessor_layout(l, root, i).map_err(|e| match e {
        LoadError::Invalid { path, what, reason } => {
            let what = match first_use(root, i) {
                Some(u) => format!("{what} ({u})"),
                None => what,
            };
            LoadError::Invalid { path, what, reason }
        }
        other => other,
    })
}

fn accessor_layout(l: &Layout<'_>, root: &Root, i: usize) -> Result<(), LoadError> {
    let a = &root.accessors[i];
    let (Checked::Valid(t), Checked::Valid(c)) = (a.type_, a.component_type) else {
        return Err(l.fail(
            format!("accessors[{i}]"),
            "has an invalid type or componentType".into(),
        ));
    };
    let c = c.0;
    let comp = c.size() as u64;
    let elem = element_size(t, c);
    let count = a.count.0;
    if count == 0 {
        return Err(l.fail(
            format!("accessors[{i}].count"),
            "is 0 (the specification asks for at least 1)".into(),
        ));
    }
    if let Some(v) = a.buffer_view {
        let view = &root.buffer_views[v.value()];
        let offset = a.byte_offset.map_or(0, |o| o.0);
        let view_offset = view.byte_offset.map_or(0, |o| o.0);
        if offset % comp != 0 || view_offset.checked_add(offset).is_none_or(|o| o % comp != 0) {
            return Err(l.fail(
                format!("accessors[{i}].byteOffset"),
                format!(
                    "{offset} (+ {view_offset} of bufferViews[{}]) is not a multiple of the {comp}-byte component",
                    v.value()
                ),
            ));
        }
        let stride = match view.byte_stride {
            Some(s) => {
                let s = s.0 as u64;
                if s < elem {
                    return Err(l.fail(
                        format!("accessors[{i}]"),
                        format!(
                            "bufferViews[{}].byteStride is {s}, smaller than the accessor's {elem}-byte element",
                            v.value()
                        ),
                    ));
                }
                if s % comp != 0 {
                    return Err(l.fail(
                        format!("accessors[{i}]"),
                        format!(
                            "bufferViews[{}].byteStride {s} is not a multiple of the {comp}-byte component",
                            v.value()
                        ),
                    ));
                }
                s
            }
            None => elem,
        };
        let end = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(offset))
            .and_then(|x| x.checked_add(elem));
        if end.is_none_or(|e| e > view.byte_length.0) {
            return Err(l.fail(
                format!("accessors[{i}]"),
                format!(
                    "{count} elements of {elem} bytes, {stride} apart from byte {offset}, run past the {} bytes of bufferViews[{}]",
                    view.byte_length.0,
                    v.value()
                ),
            ));
        }
    }
    if let Some(s) = &a.sparse {
        let at = |f: &str| format!("accessors[{i}].sparse{f}");
        let k = s.count.0;
        if k == 0 || k > count {
            return Err(l.fail(
                at(".count"),
                format!("is {k}, the accessor has {count} elements (1 to count allowed)"),
            ));
        }
        let Checked::Valid(ic) = s.indices.component_type else {
            return Err(l.fail(at(".indices.componentType"), "is invalid".into()));
        };
        let parts = [
            (
                ".indices",
                s.indices.buffer_view,
                s.indices.byte_offset.0,
                ic.0.size() as u64,
            ),
            (".values", s.values.buffer_view, s.values.byte_offset.0, elem),
        ];
        for (field, v, offset, size) in parts {
            let view = &root.buffer_views[v.value()];
            let align = if field == ".indices" { size } else { comp };
            let view_offset = view.byte_offset.map_or(0, |o| o.0);
            if offset % align != 0 || view_offset.checked_add(offset).is_none_or(|o| o % align != 0) {
                return Err(l.fail(
                    at(&format!("{field}.byteOffset")),
                    format!(
                        "{offset} (+ {view_offset} of bufferViews[{}]) is not a multiple of {align}",
                        v.value()
                    ),
                ));
            }
            let end = k.checked_mul(size).and_then(|x| x.checked_add(offset));
            if end.is_none_or(|e| e > view.byte_length.0) {
                return Err(l.fail(
                    at(field),
                    format!(
                        "{k} entries of {size} bytes from byte {offset} run past the {} bytes of bufferViews[{}]",
                        view.byte_length.0,
                        v.value()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// glTF 2.0, 3.6.2.4: only views of vertex attributes may have a `byteStride`.
fn strides_only_on_attributes(l: &Layout<'_>, root: &Root) -> Result<(), LoadError> {
    let mut uses: Vec<(String, Option<usize>, usize)> = Vec::new();
    let mut through = |what: String, a: &Index<gltf::json::Accessor>| {
        if let Some(v) = root.accessors[a.value()].buffer_view {
            uses.push((what, Some(a.value()), v.value()));
        }
    };
    for (s, skin) in root.skins.iter().enumerate() {
        if let Some(a) = &skin.inverse_bind_matrices {
            through(format!("skins[{s}].inverseBindMatrices"), a);
        }
    }
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            if let Some(a) = &prim.indices {
                through(format!("meshes[{m}].primitives[{p}].indices"), a);
            }
        }
    }
    for (n, anim) in root.animations.iter().enumerate() {
        for (k, s) in anim.samplers.iter().enumerate() {
            through(format!("animations[{n}].samplers[{k}].input"), &s.input);
            through(format!("animations[{n}].samplers[{k}].output"), &s.output);
        }
    }
    for (i, a) in root.accessors.iter().enumerate() {
        if let Some(s) = &a.sparse {
            uses.push((
                format!("accessors[{i}].sparse.indices"),
                None,
                s.indices.buffer_view.value(),
            ));
            uses.push((
                format!("accessors[{i}].sparse.values"),
                None,
                s.values.buffer_view.value(),
            ));
        }
    }
    for (i, image) in root.images.iter().enumerate() {
        if let Some(v) = image.buffer_view {
            uses.push((format!("images[{i}].bufferView"), None, v.value()));
        }
    }
    for (what, accessor, v) in uses {
        if let Some(s) = root.buffer_views[v].byte_stride {
            let via = accessor.map_or(String::new(), |a| format!("accessors[{a}] reads "));
            return Err(l.fail(
                what,
                format!(
                    "{via}bufferViews[{v}], which has byteStride {}: the specification allows byteStride only on views of vertex attributes",
                    s.0
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_sizes_pad_matrix_columns() {
        assert_eq!(element_size(Type::Vec3, ComponentType::F32), 12);
        assert_eq!(element_size(Type::Vec4, ComponentType::U8), 4);
        assert_eq!(element_size(Type::Mat2, ComponentType::U8), 8);
        assert_eq!(element_size(Type::Mat3, ComponentType::I8), 12);
        assert_eq!(element_size(Type::Mat3, ComponentType::U16), 24);
        assert_eq!(element_size(Type::Mat4, ComponentType::F32), 64);
    }
}
