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
    /// Valid glTF whose data does not make sense for skinning: named by the glTF object.
    #[error("{}: {what}: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The glTF object at fault, e.g. `accessor 3 (JOINTS_0 of mesh "Body")`.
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
