//! What a glTF file holds, whether or not it has anything to skin: its nodes, meshes, skins
//! and animations, checked as [`crate::gltf::Model::open`] checks them (indices, layout,
//! hierarchy, buffers) but without building a skeleton, a skin or clips.

use crate::gltf::accessor::{floats, Data};
use crate::gltf::error::LoadError;
use crate::gltf::{buffers, document, folder_of, model};
use gltf::accessor::Dimensions;
use gltf::animation::{Interpolation, Property};
use gltf::mesh::Semantic;
use std::path::{Path, PathBuf};

/// One mesh of the file.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct MeshOverview {
    /// Its index in the file.
    pub index: usize,
    /// Its name.
    pub name: Option<String>,
    /// Its primitives.
    pub primitives: usize,
    /// Vertices of all its primitives (their `POSITION` counts).
    pub vertices: usize,
    /// Whether every primitive has normals.
    pub normals: bool,
    /// Morph targets of its primitives (the most of any).
    pub morph_targets: usize,
    /// Nodes of the scene that place it.
    pub instances: usize,
    /// Of those, the ones with a skin.
    pub skinned_instances: usize,
}

/// One skin of the file.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct SkinOverview {
    /// Its index in the file.
    pub index: usize,
    /// Its name.
    pub name: Option<String>,
    /// Its joints.
    pub joints: usize,
    /// Nodes of the scene that use it.
    pub instances: usize,
}

/// One animation of the file.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct AnimationOverview {
    /// Its index in the file.
    pub index: usize,
    /// Its name.
    pub name: Option<String>,
    /// Its channels.
    pub channels: usize,
    /// Channels of each property: translation, rotation, scale, morph target weights.
    pub translation: usize,
    /// See `translation`.
    pub rotation: usize,
    /// See `translation`.
    pub scale: usize,
    /// See `translation`.
    pub weights: usize,
    /// Distinct nodes its channels target.
    pub nodes: usize,
    /// The first key time of any channel (0 without channels).
    pub start: f32,
    /// The last key time of any channel (0 without channels).
    pub end: f32,
    /// The interpolations its channels use: `LINEAR`, `STEP`, `CUBICSPLINE`.
    pub interpolations: Vec<&'static str>,
}

impl AnimationOverview {
    /// `end - start`.
    pub fn duration(&self) -> f32 {
        self.end - self.start
    }
}

/// What a glTF file holds: see the module documentation.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Overview {
    /// The file.
    pub path: PathBuf,
    /// Nodes of the file.
    pub nodes: usize,
    /// Scenes of the file.
    pub scenes: usize,
    /// The scene described (and loaded by [`crate::gltf::Model`]): the default one, else the
    /// first; `None` for a file without scenes, whose nodes all count.
    pub scene: Option<usize>,
    /// Nodes of that scene.
    pub scene_nodes: usize,
    /// Its root nodes.
    pub roots: usize,
    /// Levels of its deepest hierarchy (1 for roots alone, 0 without nodes).
    pub depth: usize,
    /// Every mesh, with its instances in the scene.
    pub meshes: Vec<MeshOverview>,
    /// Every skin, with its instances in the scene.
    pub skins: Vec<SkinOverview>,
    /// Every animation.
    pub animations: Vec<AnimationOverview>,
    /// Cameras, materials and images (not loaded; images never read).
    pub cameras: usize,
    /// See `cameras`.
    pub materials: usize,
    /// See `cameras`.
    pub images: usize,
}

impl Overview {
    /// Describes `path` (`.glb` or `.gltf`; external buffers in its folder).
    pub fn open(path: &Path) -> Result<Overview, LoadError> {
        let bytes = std::fs::read(path).map_err(|source| LoadError::Io {
            path: path.to_path_buf(),
            what: "reading the file".into(),
            source,
        })?;
        describe(&bytes, Some(folder_of(path)), path)
    }

    /// Describes a model in memory; external buffers are files inside `base` (none when
    /// `None`).
    pub fn from_slice(bytes: &[u8], base: Option<&Path>) -> Result<Overview, LoadError> {
        describe(bytes, base, Path::new("<memory>"))
    }

    /// Mesh instances of the scene, skinned or not.
    pub fn mesh_instances(&self) -> usize {
        self.meshes.iter().map(|m| m.instances).sum()
    }

    /// Skinned mesh instances of the scene.
    pub fn skinned_instances(&self) -> usize {
        self.meshes.iter().map(|m| m.skinned_instances).sum()
    }
}

fn interpolation_name(i: Interpolation) -> &'static str {
    match i {
        Interpolation::Linear => "LINEAR",
        Interpolation::Step => "STEP",
        Interpolation::CubicSpline => "CUBICSPLINE",
    }
}

fn describe(bytes: &[u8], base: Option<&Path>, path: &Path) -> Result<Overview, LoadError> {
    let checked = document::parse(bytes, path)?;
    let doc = &checked.doc;
    let buffers = buffers::load(doc, checked.blob, base, path)?;
    let input = buffers.iter().fold(bytes.len(), |n, b| n.saturating_add(b.len()));
    let data = Data::new(buffers, input);
    let in_scene = model::scene_nodes(doc);
    let parent = &checked.parent;
    // Each node's level (1 for a root), found by walking up to a node whose level is known
    // (the hierarchy has no cycle), then down again.
    let mut level = vec![0usize; parent.len()];
    for n in 0..parent.len() {
        let mut chain = vec![n];
        let mut top = n;
        while let Some(p) = parent[top].filter(|p| level[*p] == 0) {
            chain.push(p);
            top = p;
        }
        let above = parent[top].map_or(0, |p| level[p]);
        for (k, &c) in chain.iter().rev().enumerate() {
            level[c] = above + 1 + k;
        }
    }
    let scene_nodes = in_scene.iter().filter(|s| **s).count();
    let roots = (0..parent.len())
        .filter(|n| in_scene[*n] && parent[*n].is_none())
        .count();
    let depth = (0..parent.len())
        .filter(|n| in_scene[*n])
        .map(|n| level[n])
        .max()
        .unwrap_or(0);
    let mut meshes: Vec<MeshOverview> = doc
        .meshes()
        .map(|m| MeshOverview {
            index: m.index(),
            name: m.name().map(str::to_string),
            primitives: m.primitives().len(),
            vertices: m
                .primitives()
                .map(|p| p.get(&Semantic::Positions).map_or(0, |a| a.count()))
                .sum(),
            normals: m.primitives().all(|p| p.get(&Semantic::Normals).is_some()),
            morph_targets: m.primitives().map(|p| p.morph_targets().len()).max().unwrap_or(0),
            instances: 0,
            skinned_instances: 0,
        })
        .collect();
    let mut skins: Vec<SkinOverview> = doc
        .skins()
        .map(|s| SkinOverview {
            index: s.index(),
            name: s.name().map(str::to_string),
            joints: s.joints().len(),
            instances: 0,
        })
        .collect();
    for n in doc.nodes().filter(|n| in_scene[n.index()]) {
        if let Some(m) = n.mesh() {
            meshes[m.index()].instances += 1;
            if n.skin().is_some() {
                meshes[m.index()].skinned_instances += 1;
            }
        }
        if let Some(s) = n.skin() {
            skins[s.index()].instances += 1;
        }
    }
    let mut animations = Vec::new();
    for a in doc.animations() {
        let mut o = AnimationOverview {
            index: a.index(),
            name: a.name().map(str::to_string),
            channels: a.channels().count(),
            translation: 0,
            rotation: 0,
            scale: 0,
            weights: 0,
            nodes: 0,
            start: f32::INFINITY,
            end: f32::NEG_INFINITY,
            interpolations: Vec::new(),
        };
        let mut targets = Vec::new();
        for c in a.channels() {
            let t = c.target();
            match t.property() {
                Property::Translation => o.translation += 1,
                Property::Rotation => o.rotation += 1,
                Property::Scale => o.scale += 1,
                Property::MorphTargetWeights => o.weights += 1,
            }
            targets.push(t.node().index());
            let s = c.sampler();
            let name = interpolation_name(s.interpolation());
            if !o.interpolations.contains(&name) {
                o.interpolations.push(name);
            }
            let input = s.input();
            let times =
                floats(&input, &data, Dimensions::Scalar, &[]).map_err(|reason| LoadError::Invalid {
                    path: path.to_path_buf(),
                    what: format!(
                        "accessors[{}] (animations[{}].samplers[{}].input)",
                        input.index(),
                        a.index(),
                        s.index()
                    ),
                    reason,
                })?;
            if let (Some(first), Some(last)) = (times.first(), times.last()) {
                o.start = o.start.min(*first);
                o.end = o.end.max(*last);
            }
        }
        if o.start > o.end {
            (o.start, o.end) = (0.0, 0.0);
        }
        targets.sort_unstable();
        targets.dedup();
        o.nodes = targets.len();
        animations.push(o);
    }
    let json = doc.as_json();
    Ok(Overview {
        path: path.to_path_buf(),
        nodes: doc.nodes().len(),
        scenes: doc.scenes().len(),
        scene: doc
            .default_scene()
            .or_else(|| doc.scenes().next())
            .map(|s| s.index()),
        scene_nodes,
        roots,
        depth,
        meshes,
        skins,
        animations,
        cameras: json.cameras.len(),
        materials: json.materials.len(),
        images: json.images.len(),
    })
}
