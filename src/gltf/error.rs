//! Why a glTF model could not be loaded.

use std::path::PathBuf;

/// An error of [`crate::gltf::Model::open`] and [`crate::gltf::Model::from_slice`]: every
/// variant names the file (or `<memory>`).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LoadError {
    /// The file, or a buffer it refers to, could not be read.
    #[error("{}: {what}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being read.
        what: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Not valid glTF: JSON, binary container or the structure's rules (the `gltf` crate's
    /// message).
    #[error("{}: not a valid glTF file: {message}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An index in the JSON that names no object: a node, mesh, skin, accessor, buffer view,
    /// buffer, sampler, scene, camera, material, texture or image that the file does not have.
    #[error("{}: {at}: index {index} is out of range ({array} has {len})", path.display())]
    BadIndex {
        /// The file.
        path: PathBuf,
        /// The JSON path of the index, e.g. `animations[0].channels[2].target.node`.
        at: String,
        /// The index found there.
        index: usize,
        /// The array it indexes, e.g. `nodes` or `animations[0].samplers`.
        array: String,
        /// How many entries that array has.
        len: usize,
    },
    /// Data that breaks a rule of the specification, or that cannot be skinned or animated as
    /// it is: named by its JSON path or glTF object.
    #[error("{}: {what}: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is at fault: a JSON path (`bufferViews[2].byteStride`, `buffers[0].uri`) or a
        /// glTF object (`accessor 3 (JOINTS_0 of mesh "Body" primitive 0)`).
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A feature the loader does not support, by name (morph targets, an extension, more than
    /// four influences per vertex, ...). Loading with `LoadOptions::ignore_unsupported` skips
    /// it instead and lists it in [`crate::gltf::Model::ignored`].
    #[error("{}: unsupported: {feature} (load with ignore_unsupported to skip it)", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// The feature and where it is used.
        feature: String,
    },
}
