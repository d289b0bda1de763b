//! What one element of a stream is, as numpy sees it (dtype, trailing shape, memory layout)
//! and as the library types it (`Vec3`, `Quat`, `Mat4`, `DVec3`...).
//!
//! Every stream converter (in [`crate::arrays`]) and every result wrapper works from a
//! [`Kind`]; [`Item`] ties a kind to its library type. Adding an element type is one variant
//! here and one `item!` line.

use vkxform::glam::{DMat4, DQuat, DVec3, Mat3, Mat4, Quat, Vec3, Vec3A, Vec4};

/// The numpy scalar type of a kind's elements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scalar {
    /// float32.
    F32,
    /// float64.
    F64,
    /// uint32.
    U32,
    /// uint16.
    U16,
    /// uint8.
    U8,
}

impl Scalar {
    /// The numpy dtype name.
    pub fn dtype(self) -> &'static str {
        match self {
            Scalar::F32 => "float32",
            Scalar::F64 => "float64",
            Scalar::U32 => "uint32",
            Scalar::U16 => "uint16",
            Scalar::U8 => "uint8",
        }
    }

    /// Bytes per scalar.
    pub const fn size(self) -> usize {
        match self {
            Scalar::F64 => 8,
            Scalar::F32 | Scalar::U32 => 4,
            Scalar::U16 => 2,
            Scalar::U8 => 1,
        }
    }

    /// Whether the scalar is a float.
    pub fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }
}

/// What one element of a stream is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A scalar: `(...)` float32.
    F32,
    /// An index (track numbers): `(...)` uint32.
    U32,
    /// A point or vector: `(..., 3)` float32.
    Vec3,
    /// A point padded to 16 bytes: `(..., 3)` float32 with a row stride of 16 bytes.
    Vec3A,
    /// Four floats (skin weights): `(..., 4)` float32.
    Vec4,
    /// A quaternion (x, y, z, w): `(..., 4)` float32.
    Quat,
    /// A 3x3 matrix: `(..., 3, 3)` float32, column-major per matrix.
    Mat3,
    /// A 4x4 matrix: `(..., 4, 4)` float32, column-major per matrix.
    Mat4,
    /// A point or vector in double precision: `(..., 3)` float64.
    DVec3,
    /// A quaternion in double precision: `(..., 4)` float64.
    DQuat,
    /// A 4x4 matrix in double precision: `(..., 4, 4)` float64, column-major per matrix.
    DMat4,
    /// Four joint indices as bytes: `(..., 4)` uint8.
    U8x4,
    /// Four joint indices as shorts: `(..., 4)` uint16.
    U16x4,
}

impl Kind {
    /// Every kind, for tables and tests.
    pub const ALL: [Kind; 13] = [
        Kind::F32,
        Kind::U32,
        Kind::Vec3,
        Kind::Vec3A,
        Kind::Vec4,
        Kind::Quat,
        Kind::Mat3,
        Kind::Mat4,
        Kind::DVec3,
        Kind::DQuat,
        Kind::DMat4,
        Kind::U8x4,
        Kind::U16x4,
    ];

    /// The scalar type.
    pub const fn scalar(self) -> Scalar {
        match self {
            Kind::DVec3 | Kind::DQuat | Kind::DMat4 => Scalar::F64,
            Kind::U32 => Scalar::U32,
            Kind::U16x4 => Scalar::U16,
            Kind::U8x4 => Scalar::U8,
            _ => Scalar::F32,
        }
    }

    /// The element's own dimensions, as numpy shows them.
    pub fn item_shape(self) -> &'static [usize] {
        match self {
            Kind::F32 | Kind::U32 => &[],
            Kind::Vec3 | Kind::Vec3A | Kind::DVec3 => &[3],
            Kind::Vec4 | Kind::Quat | Kind::DQuat | Kind::U8x4 | Kind::U16x4 => &[4],
            Kind::Mat3 => &[3, 3],
            Kind::Mat4 | Kind::DMat4 => &[4, 4],
        }
    }

    /// Scalars per element as numpy shows it.
    pub fn item_len(self) -> usize {
        self.item_shape().iter().product()
    }

    /// Scalars per element in memory (padding included).
    pub const fn item_slots(self) -> usize {
        match self {
            Kind::F32 | Kind::U32 => 1,
            Kind::Vec3 | Kind::DVec3 => 3,
            Kind::Vec3A | Kind::Vec4 | Kind::Quat | Kind::DQuat | Kind::U8x4 | Kind::U16x4 => 4,
            Kind::Mat3 => 9,
            Kind::Mat4 | Kind::DMat4 => 16,
        }
    }

    /// Bytes per element in memory.
    pub const fn item_bytes(self) -> usize {
        self.item_slots() * self.scalar().size()
    }

    /// The alignment the library type needs (glam's `Vec3A`, `Vec4`, `Quat` and `Mat4` are SIMD
    /// types).
    pub const fn align(self) -> usize {
        match self {
            Kind::Vec3A | Kind::Vec4 | Kind::Quat | Kind::Mat4 => 16,
            Kind::DVec3 | Kind::DQuat | Kind::DMat4 => 8,
            Kind::U8x4 => 1,
            Kind::U16x4 => 2,
            _ => 4,
        }
    }

    /// Strides of the element's own dimensions in memory, in scalars.
    pub fn item_strides(self) -> &'static [usize] {
        match self {
            Kind::F32 | Kind::U32 => &[],
            Kind::Mat4 | Kind::DMat4 => &[1, 4],
            Kind::Mat3 => &[1, 3],
            _ => &[1],
        }
    }

    /// Whether elements are matrices (column-major per matrix in memory).
    pub fn is_matrix(self) -> bool {
        matches!(self, Kind::Mat3 | Kind::Mat4 | Kind::DMat4)
    }

    /// Whether the elements are floats (points, vectors, quaternions, matrices, scalars).
    pub fn is_float(self) -> bool {
        self.scalar().is_float()
    }

    /// The same element in the other float precision, where the library has it.
    pub fn in_f64(self) -> Kind {
        match self {
            Kind::Vec3 => Kind::DVec3,
            Kind::Quat => Kind::DQuat,
            Kind::Mat4 => Kind::DMat4,
            k => k,
        }
    }

    /// The expected shape, for messages.
    pub fn shape_text(self) -> &'static str {
        match self {
            Kind::F32 | Kind::U32 => "(N,)",
            Kind::Vec3 | Kind::Vec3A | Kind::DVec3 => "(N, 3)",
            Kind::Vec4 | Kind::Quat | Kind::DQuat | Kind::U8x4 | Kind::U16x4 => "(N, 4)",
            Kind::Mat3 => "(N, 3, 3)",
            Kind::Mat4 | Kind::DMat4 => "(N, 4, 4)",
        }
    }

    /// The library's name of the element type (as `vkxform::OPERATIONS` spells it).
    pub fn name(self) -> &'static str {
        match self {
            Kind::F32 => "f32",
            Kind::U32 => "u32",
            Kind::Vec3 => "Vec3",
            Kind::Vec3A => "Vec3A",
            Kind::Vec4 => "Vec4",
            Kind::Quat => "Quat",
            Kind::Mat3 => "Mat3",
            Kind::Mat4 => "Mat4",
            Kind::DVec3 => "DVec3",
            Kind::DQuat => "DQuat",
            Kind::DMat4 => "DMat4",
            Kind::U8x4 => "[u8; 4]",
            Kind::U16x4 => "[u16; 4]",
        }
    }

    /// The short name `GpuArray.kind` reports and `Gpu.array(kind=...)` takes.
    pub fn short(self) -> &'static str {
        match self {
            Kind::F32 => "f32",
            Kind::U32 => "u32",
            Kind::Vec3 => "vec3",
            Kind::Vec3A => "vec3a",
            Kind::Vec4 => "vec4",
            Kind::Quat => "quat",
            Kind::Mat3 => "mat3",
            Kind::Mat4 => "mat4",
            Kind::DVec3 => "dvec3",
            Kind::DQuat => "dquat",
            Kind::DMat4 => "dmat4",
            Kind::U8x4 => "u8x4",
            Kind::U16x4 => "u16x4",
        }
    }

    /// The kind of a short name.
    pub fn from_short(s: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.short() == s)
    }
}

/// A library element type and its kind.
pub trait Item: bytemuck::Pod + Send + Sync {
    /// The kind.
    const KIND: Kind;
}

macro_rules! item {
    ($($t:ty => $k:ident),* $(,)?) => {
        $(impl Item for $t {
            const KIND: Kind = Kind::$k;
        })*
        // Sizes and alignments of the kinds match their library types (checked at compile time).
        $(const _: () = assert!(
            Kind::$k.item_bytes() == std::mem::size_of::<$t>() && Kind::$k.align() == std::mem::align_of::<$t>()
        );)*
    };
}

item! {
    f32 => F32,
    u32 => U32,
    Vec3 => Vec3,
    Vec3A => Vec3A,
    Vec4 => Vec4,
    Quat => Quat,
    Mat3 => Mat3,
    Mat4 => Mat4,
    DVec3 => DVec3,
    DQuat => DQuat,
    DMat4 => DMat4,
    [u8; 4] => U8x4,
    [u16; 4] => U16x4,
}

/// The product of `dims`, or `None` when it overflows `usize` (shapes come from the caller).
pub fn checked_count(dims: &[usize]) -> Option<usize> {
    dims.iter().try_fold(1usize, |n, d| n.checked_mul(*d))
}

/// `n` elements of `kind` in bytes, or `None` when that overflows (or exceeds `isize::MAX`,
/// the most any allocation may hold).
pub fn checked_bytes(n: usize, kind: Kind) -> Option<usize> {
    n.checked_mul(kind.item_bytes())
        .filter(|b| isize::try_from(*b).is_ok())
}

/// A shape as numpy prints it.
pub fn shape_text(s: &[usize]) -> String {
    match s {
        [one] => format!("({one},)"),
        s => format!(
            "({})",
            s.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")
        ),
    }
}
