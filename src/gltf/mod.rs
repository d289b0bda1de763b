//! glTF 2.0 characters (`.glb`, and `.gltf` with external `.bin` files or `data:` URIs): the
//! skeleton, skins, meshes and animation clips a skinning needs, ready for
//! [`crate::Gpu::upload_skin`] and [`crate::Gpu::upload_clip`]; and [`Overview`], what any
//! file holds. Images and materials are not read (nor decoded).
//!
//! ```no_run
//! use vkxform::gltf::Model;
//! let model = Model::open("character.glb".as_ref())?;
//! let gpu = vkxform::Gpu::new()?;
//! let skin = gpu.upload_skin(model.skeleton(), model.skin(), model.mesh())?;
//! let (_, clip) = model.clip("Walk").expect("a clip of that name or index");
//! let clip = gpu.upload_clip(clip)?;
//! let frame = gpu.evaluate_clip(&clip, &skin, &[0.5], Default::default())?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! What is loaded, following the specification:
//! - The scene (the default one, else the first) and every mesh instance in it. A skinned
//!   vertex is `sum_j w_j * jointWorld_j * inverseBind_j * v`; the skinned mesh node's own
//!   transform is ignored. A mesh without a skin follows its node rigidly (weight 1 on it, an
//!   identity inverse bind matrix), so a file without skins loads too, for rigid node
//!   animation. All instances are merged into one [`SkinnedMesh`] with one [`Skin`], in node
//!   order, then primitive order. A scene without any mesh is an error; [`Overview`] describes
//!   any file, meshes or not.
//! - The [`Skeleton`] holds the nodes those need: every joint (or rigid mesh node) and all its
//!   ancestors, so plain nodes between joints and animated nodes above the skin count.
//!   Joint `j` is glTF node [`Model::node`]`(j)`; joints need not be in hierarchy order.
//! - Each animation is a [`Clip`]: translation, rotation and scale channels with LINEAR, STEP
//!   or CUBICSPLINE samplers and their own key times; normalised integer rotations are
//!   converted. Channels of nodes nothing drawn depends on are left out of the clip (their keys
//!   are still read and checked).
//! - `JOINTS_0` as bytes or shorts, `WEIGHTS_0` as floats or normalised bytes or shorts. A
//!   joint index past the skin's joints is an error, also in a slot of weight 0 (the
//!   specification asks for valid indices there).
//!
//! What is checked before anything is used, so that a bad file is an error naming the JSON
//! path or glTF object, never a panic or a silently wrong result:
//! - The GLB container: version 2, the header's length equal to the file's, a JSON chunk
//!   first, an optional BIN chunk second, chunk lengths inside the file and multiples of 4;
//!   chunks of other types are ignored.
//! - Every index (nodes, children, meshes, skins, joints, skeletons, inverse bind matrices,
//!   accessors, buffer views, buffers, animation samplers and targets, scenes, cameras,
//!   materials, textures, images): out of range is [`LoadError::BadIndex`] with its JSON path,
//!   e.g. `animations[0].channels[2].target.node`.
//! - Byte layout: buffer views inside their buffers, accessors inside their views, offsets and
//!   strides multiples of the component size, a `byteStride` no smaller than the element and
//!   only on views of vertex attributes (not on inverse bind matrices, animation keys, indices
//!   or sparse data).
//! - Formats: each use's element and component types (e.g. `POSITION` VEC3 float, key times
//!   scalar float), the attributes of a primitive with one count, an animation output with one
//!   value per key (three for CUBICSPLINE), key times increasing.
//! - The node hierarchy is a forest: no node its own child, no cycle, at most one parent;
//!   scenes list root nodes once; a skin's joints are distinct and below its `skeleton`; each
//!   animation target is used once; node transforms are finite, a matrix is a translation,
//!   rotation and scale, and an animated node has no matrix.
//! - Composed transforms: bounds on every joint's model matrix over the rest pose and every
//!   clip's keys, and on the skinned vertices through the inverse bind matrices, must stay
//!   within f32's range; a chain of scales that would overflow is an error naming the node.
//! - Memory: nothing is allocated before the bytes it describes are known to be there; an
//!   accessor without a buffer view (zeros, then sparse values) may expand to at most 1 MiB
//!   plus 64 bytes per byte of the file and its buffers.
//!
//! Buffers are the GLB binary chunk (`buffers[0]` without a URI), base64 `data:` URIs, or
//! files named by relative URIs (percent-encoding decoded first) that resolve inside the
//! model's folder: the path is canonicalised (symbolic links and `..` resolved) and must stay
//! inside the canonical folder, and must be a regular file (not a FIFO, device or directory,
//! which are refused without being opened) of at least `byteLength` bytes, of which exactly
//! `byteLength` are read. Absolute paths, queries and fragments, and any other scheme are
//! refused, naming `buffers[i].uri` and why. Image URIs are never read.
//!
//! What is not supported is named ([`LoadError::Unsupported`]), never skipped silently: morph
//! targets, more than four influences (`JOINTS_1`), extensions that change geometry or
//! animation (mesh quantization, Draco, meshopt, animation pointers, GPU instancing) and any
//! extension in `extensionsRequired`, URI schemes other than `data:`. With
//! [`LoadOptions::ignore_unsupported`] the first three are skipped instead and listed in
//! [`Model::ignored`].

mod accessor;
mod bounds;
mod buffers;
mod document;
mod error;
mod faces;
mod formats;
mod glb;
mod graph;
mod indices;
mod layout;
mod model;
mod overview;

pub use error::LoadError;
pub use overview::{AnimationOverview, MeshOverview, Overview, SkinOverview};

use crate::anim::{Clip, Skeleton, Skin, SkinnedMesh, Trs};
use std::path::{Path, PathBuf};

/// The folder of `path`, where its external buffers must be.
pub(crate) fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// How a model is loaded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// Skip unsupported features that can be skipped (morph targets, more than four
    /// influences, geometry extensions) and list them in [`Model::ignored`], instead of
    /// failing.
    pub ignore_unsupported: bool,
}

/// Counts of what a model holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Summary {
    /// Nodes of the file.
    pub nodes: usize,
    /// Mesh instances merged (skinned and rigid).
    pub meshes: usize,
    /// Primitives merged.
    pub primitives: usize,
    /// Skins used.
    pub skins: usize,
    /// Joints of the merged skin (a rigid mesh adds one).
    pub joints: usize,
    /// Vertices of skinned primitives.
    pub skinned_vertices: usize,
    /// Vertices of rigid (unskinned) primitives.
    pub rigid_vertices: usize,
}

/// A loaded glTF character.
#[derive(Clone, Debug)]
pub struct Model {
    path: PathBuf,
    nodes: Vec<usize>,
    names: Vec<Option<String>>,
    skeleton: Skeleton,
    rest: Vec<Trs>,
    skin: Skin,
    mesh: SkinnedMesh,
    triangles: Vec<[u32; 3]>,
    clips: Vec<Clip>,
    ignored: Vec<String>,
    summary: Summary,
}

impl Model {
    /// Loads `path` (`.glb` or `.gltf`; external buffers relative to it).
    pub fn open(path: &Path) -> Result<Model, LoadError> {
        Model::open_with(path, LoadOptions::default())
    }

    /// [`Model::open`] with options.
    pub fn open_with(path: &Path, opts: LoadOptions) -> Result<Model, LoadError> {
        let bytes = std::fs::read(path).map_err(|source| LoadError::Io {
            path: path.to_path_buf(),
            what: "reading the file".into(),
            source,
        })?;
        model::build(&bytes, Some(folder_of(path)), path, opts)
    }

    /// Loads a model from memory; external buffers are files inside the folder `base` (none
    /// when `None`: only the GLB binary chunk and `data:` buffers then).
    pub fn from_slice(bytes: &[u8], base: Option<&Path>, opts: LoadOptions) -> Result<Model, LoadError> {
        model::build(bytes, base, Path::new("<memory>"), opts)
    }

    /// The file it was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The joint hierarchy of the nodes the skins need.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The rest pose (each node's TRS, matrices decomposed).
    pub fn rest(&self) -> &[Trs] {
        &self.rest
    }

    /// The glTF node of skeleton joint `j`.
    pub fn node(&self, j: usize) -> Option<usize> {
        self.nodes.get(j).copied()
    }

    /// The name of skeleton joint `j`'s node.
    pub fn joint_name(&self, j: usize) -> Option<&str> {
        self.names.get(j).and_then(|n| n.as_deref())
    }

    /// The merged skin.
    pub fn skin(&self) -> &Skin {
        &self.skin
    }

    /// The merged mesh in its bind pose.
    pub fn mesh(&self) -> &SkinnedMesh {
        &self.mesh
    }

    /// The merged mesh's triangles (indices into [`Model::mesh`]'s vertices, counter-clockwise
    /// as glTF winds them): every triangle primitive's, strips and fans unrolled; points and
    /// lines have none.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Every animation, in file order.
    pub fn clips(&self) -> &[Clip] {
        &self.clips
    }

    /// The clip named `which`, or the one at index `which` (a name wins when a clip is named
    /// like a number).
    pub fn clip(&self, which: &str) -> Option<(usize, &Clip)> {
        if let Some(found) = self
            .clips
            .iter()
            .enumerate()
            .find(|(_, c)| c.name() == Some(which))
        {
            return Some(found);
        }
        let i: usize = which.parse().ok()?;
        self.clips.get(i).map(|c| (i, c))
    }

    /// Unsupported features skipped with [`LoadOptions::ignore_unsupported`].
    pub fn ignored(&self) -> &[String] {
        &self.ignored
    }

    /// Counts of what was loaded.
    pub fn summary(&self) -> Summary {
        self.summary
    }
}
