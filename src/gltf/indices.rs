//! Every index of a glTF document checked against the array it names, before the `gltf`
//! crate's own validation and wrappers see the document (some of them index without a check).
//! An index out of range is [`LoadError::BadIndex`] with its JSON path.

use crate::gltf::error::LoadError;
use gltf::json::{self, Index, Root};
use std::path::Path;

struct Check<'a> {
    path: &'a Path,
}

impl Check<'_> {
    /// `index` must be below `len`, the length of `array`; `at` is the JSON path.
    fn index<T>(
        &self,
        index: &Index<T>,
        len: usize,
        array: impl FnOnce() -> String,
        at: impl FnOnce() -> String,
    ) -> Result<(), LoadError> {
        if index.value() < len {
            return Ok(());
        }
        Err(LoadError::BadIndex {
            path: self.path.to_path_buf(),
            at: at(),
            index: index.value(),
            array: array(),
            len,
        })
    }

    fn opt<T>(
        &self,
        index: &Option<Index<T>>,
        len: usize,
        array: &str,
        at: impl FnOnce() -> String,
    ) -> Result<(), LoadError> {
        match index {
            Some(i) => self.index(i, len, || array.to_string(), at),
            None => Ok(()),
        }
    }
}

fn semantic(s: &json::validation::Checked<json::mesh::Semantic>) -> String {
    s.to_string()
}

/// Checks every index of `root`; the first out of range is the error.
pub(crate) fn check(root: &Root, path: &Path) -> Result<(), LoadError> {
    let c = Check { path };
    let nodes = root.nodes.len();
    let accessors = root.accessors.len();
    let views = root.buffer_views.len();
    c.opt(&root.scene, root.scenes.len(), "scenes", || "scene".into())?;
    for (s, scene) in root.scenes.iter().enumerate() {
        for (k, n) in scene.nodes.iter().enumerate() {
            c.index(n, nodes, || "nodes".into(), || format!("scenes[{s}].nodes[{k}]"))?;
        }
    }
    for (i, node) in root.nodes.iter().enumerate() {
        for (k, n) in node.children.iter().flatten().enumerate() {
            c.index(
                n,
                nodes,
                || "nodes".into(),
                || format!("nodes[{i}].children[{k}]"),
            )?;
        }
        c.opt(&node.mesh, root.meshes.len(), "meshes", || {
            format!("nodes[{i}].mesh")
        })?;
        c.opt(&node.skin, root.skins.len(), "skins", || {
            format!("nodes[{i}].skin")
        })?;
        c.opt(&node.camera, root.cameras.len(), "cameras", || {
            format!("nodes[{i}].camera")
        })?;
    }
    for (s, skin) in root.skins.iter().enumerate() {
        for (k, j) in skin.joints.iter().enumerate() {
            c.index(j, nodes, || "nodes".into(), || format!("skins[{s}].joints[{k}]"))?;
        }
        c.opt(&skin.skeleton, nodes, "nodes", || format!("skins[{s}].skeleton"))?;
        c.opt(&skin.inverse_bind_matrices, accessors, "accessors", || {
            format!("skins[{s}].inverseBindMatrices")
        })?;
    }
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let at = |field: &str| format!("meshes[{m}].primitives[{p}].{field}");
            for (name, a) in &prim.attributes {
                c.index(
                    a,
                    accessors,
                    || "accessors".into(),
                    || at(&format!("attributes.{}", semantic(name))),
                )?;
            }
            c.opt(&prim.indices, accessors, "accessors", || at("indices"))?;
            c.opt(&prim.material, root.materials.len(), "materials", || {
                at("material")
            })?;
            for (t, target) in prim.targets.iter().flatten().enumerate() {
                for (name, a) in [
                    ("POSITION", &target.positions),
                    ("NORMAL", &target.normals),
                    ("TANGENT", &target.tangents),
                ] {
                    c.opt(a, accessors, "accessors", || at(&format!("targets[{t}].{name}")))?;
                }
            }
        }
    }
    for (i, a) in root.accessors.iter().enumerate() {
        c.opt(&a.buffer_view, views, "bufferViews", || {
            format!("accessors[{i}].bufferView")
        })?;
        if let Some(s) = &a.sparse {
            c.index(
                &s.indices.buffer_view,
                views,
                || "bufferViews".into(),
                || format!("accessors[{i}].sparse.indices.bufferView"),
            )?;
            c.index(
                &s.values.buffer_view,
                views,
                || "bufferViews".into(),
                || format!("accessors[{i}].sparse.values.bufferView"),
            )?;
        }
    }
    for (i, v) in root.buffer_views.iter().enumerate() {
        c.index(
            &v.buffer,
            root.buffers.len(),
            || "buffers".into(),
            || format!("bufferViews[{i}].buffer"),
        )?;
    }
    for (a, anim) in root.animations.iter().enumerate() {
        let samplers = anim.samplers.len();
        for (k, ch) in anim.channels.iter().enumerate() {
            c.index(
                &ch.sampler,
                samplers,
                || format!("animations[{a}].samplers"),
                || format!("animations[{a}].channels[{k}].sampler"),
            )?;
            c.index(
                &ch.target.node,
                nodes,
                || "nodes".into(),
                || format!("animations[{a}].channels[{k}].target.node"),
            )?;
        }
        for (k, s) in anim.samplers.iter().enumerate() {
            c.index(
                &s.input,
                accessors,
                || "accessors".into(),
                || format!("animations[{a}].samplers[{k}].input"),
            )?;
            c.index(
                &s.output,
                accessors,
                || "accessors".into(),
                || format!("animations[{a}].samplers[{k}].output"),
            )?;
        }
    }
    for (i, image) in root.images.iter().enumerate() {
        c.opt(&image.buffer_view, views, "bufferViews", || {
            format!("images[{i}].bufferView")
        })?;
    }
    for (i, t) in root.textures.iter().enumerate() {
        c.opt(&t.sampler, root.samplers.len(), "samplers", || {
            format!("textures[{i}].sampler")
        })?;
        c.index(
            &t.source,
            root.images.len(),
            || "images".into(),
            || format!("textures[{i}].source"),
        )?;
    }
    let textures = root.textures.len();
    for (i, m) in root.materials.iter().enumerate() {
        let pbr = &m.pbr_metallic_roughness;
        let refs = [
            (
                "pbrMetallicRoughness.baseColorTexture",
                pbr.base_color_texture.as_ref().map(|t| &t.index),
            ),
            (
                "pbrMetallicRoughness.metallicRoughnessTexture",
                pbr.metallic_roughness_texture.as_ref().map(|t| &t.index),
            ),
            ("normalTexture", m.normal_texture.as_ref().map(|t| &t.index)),
            ("occlusionTexture", m.occlusion_texture.as_ref().map(|t| &t.index)),
            ("emissiveTexture", m.emissive_texture.as_ref().map(|t| &t.index)),
        ];
        for (field, t) in refs {
            if let Some(t) = t {
                c.index(
                    t,
                    textures,
                    || "textures".into(),
                    || format!("materials[{i}].{field}.index"),
                )?;
            }
        }
    }
    Ok(())
}
