//! Axis conventions and handedness: which way each of a tool's x, y and z axes points, and the
//! signed permutation that converts coordinates between two tools.
//!
//! An [`Axes`] names, for each of a convention's +x, +y and +z axes, the axis of one
//! reference frame it points along, with a sign: `"x,-z,y"` is a convention whose x is the
//! reference x, whose y is the reference -z and whose z is the reference y. The reference is
//! right-handed with +y up and +z the direction an asset faces (glTF's frame; its +x is then
//! the asset's left). Presets name the common tools ([`Axes::preset`], the README's table):
//!
//! | preset | handedness | up | forward (an asset faces) | right | axes | tools |
//! | --- | --- | --- | --- | --- | --- | --- |
//! | `RIGHT_Y_UP` | right | +y | +z | -x | `x,y,z` | glTF, OpenGL, Maya |
//! | `RIGHT_Z_UP` | right | +z | -y | -x | `x,-z,y` | Blender, 3ds Max, ROS ENU |
//! | `LEFT_Y_UP` | left | +y | +z | +x | `-x,y,z` | Unity, DirectX |
//! | `LEFT_Z_UP` | left | +z | +x | +y | `z,-x,y` | Unreal |
//! | `NED` | right | -z | +x (north) | +y (east) | `-z,x,-y` | aerospace, PX4 |
//!
//! "Forward" follows each tool's documented facing direction (glTF: "+Z forward, -X right";
//! Unity: +Z forward, +X right; Unreal: +X forward, +Y right; Blender's front view shows an
//! asset's front from -y). Between two right-handed or two left-handed presets the change is
//! a rotation; between the two hands it is a reflection, and triangles must be re-wound
//! ([`AxisChange::flips_handedness`]). ENU (x east, y north, z up) has the numbers of
//! Blender's frame, NED (x north, y east, z down) follows from it. Importers of some tools add
//! their own rotation about the up axis (Unreal's FBX importer leaves characters facing +y):
//! where a pipeline disagrees, compose an extra rotation.
//!
//! [`Axes::to`] gives the [`AxisChange`] P from one convention to another: c' = P c for
//! points, vectors and normals alike (P is orthogonal, so the normal matrix (P^-1)^T is P
//! itself), q' = (det P · P v, w) for a quaternion with vector part v, P M P^-1 = P M P^T for
//! a matrix, and the same key by key for keyframe tracks and poses. Every conversion is exact:
//! a signed permutation only moves and negates components.

use crate::error::{Error, Result};
use crate::tracks::{RotationTracks, TransformTracks, Vec3Tracks};
use glam::{DMat4, DVec3, Mat3, Mat4, Quat, Vec3};
use std::fmt;
use std::str::FromStr;

/// Right- or left-handedness of a coordinate frame (or whether a matrix keeps it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Handedness {
    /// x × y = z with the right-hand rule; a matrix with det > 0 keeps handedness.
    Right,
    /// The mirror image; a matrix with det < 0 flips handedness.
    Left,
}

/// The handedness of the frame that the upper 3x3 of `m` maps a right-handed frame to: the
/// sign of its determinant (computed in f64). `None` when it is singular or not finite.
/// A transform with `Some(Handedness::Left)` mirrors: meshes need their triangles re-wound.
pub fn handedness(m: &Mat4) -> Option<Handedness> {
    let det = glam::DMat3::from_mat4(m.as_dmat4()).determinant();
    if !det.is_finite() || det == 0.0 {
        return None;
    }
    Some(if det > 0.0 {
        Handedness::Right
    } else {
        Handedness::Left
    })
}

/// A signed permutation of (x, y, z): component `k` of the result is `sign[k]` times
/// component `perm[k]` of the input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct AxisChange {
    perm: [u8; 3],
    negate: [bool; 3],
}

/// An axis convention: for each of its axes, the reference axis it points along (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Axes {
    /// The change from this convention's coordinates to the reference's; its columns are this
    /// convention's axes in reference coordinates.
    frame: AxisChange,
}

/// Preset names accepted by [`Axes::preset`] and [`Axes::from_str`], with their axes.
const PRESETS: &[(&[&str], Axes)] = &[
    (
        &["gltf", "opengl", "maya", "y-up", "rh-y-up", "right-y-up"],
        Axes::RIGHT_Y_UP,
    ),
    (
        &[
            "blender",
            "3dsmax",
            "max",
            "ros",
            "enu",
            "z-up",
            "rh-z-up",
            "right-z-up",
        ],
        Axes::RIGHT_Z_UP,
    ),
    (&["unity", "directx", "lh-y-up", "left-y-up"], Axes::LEFT_Y_UP),
    (&["unreal", "ue", "lh-z-up", "left-z-up"], Axes::LEFT_Z_UP),
    (&["ned"], Axes::NED),
];

/// The convention whose axis k points along reference axis `cols[k]`, negated where
/// `negate[k]`.
const fn axes(cols: [u8; 3], negate: [bool; 3]) -> Axes {
    Axes {
        frame: AxisChange::from_columns(cols, negate),
    }
}

impl Axes {
    /// Right-handed, +y up, assets facing +z: glTF, OpenGL, Maya (the reference, `x,y,z`).
    pub const RIGHT_Y_UP: Axes = axes([0, 1, 2], [false, false, false]);
    /// Right-handed, +z up, assets facing -y: Blender, 3ds Max, ROS ENU (`x,-z,y`).
    pub const RIGHT_Z_UP: Axes = axes([0, 2, 1], [false, true, false]);
    /// Left-handed, +y up, assets facing +z, +x right: Unity, DirectX (`-x,y,z`).
    pub const LEFT_Y_UP: Axes = axes([0, 1, 2], [true, false, false]);
    /// Left-handed, +z up, assets facing +x, +y right: Unreal (`z,-x,y`).
    pub const LEFT_Z_UP: Axes = axes([2, 0, 1], [false, true, false]);
    /// Right-handed north-east-down: x north, y east, z down (`-z,x,-y`).
    pub const NED: Axes = axes([2, 0, 1], [true, false, true]);

    /// The convention whose x, y and z axes point along the reference axes `axes[k]`
    /// (0 = x, 1 = y, 2 = z), negated where `negative[k]`. Each reference axis must appear
    /// once; otherwise `Error::InvalidInput` naming `axes` and the repeated position.
    pub fn new(axes: [usize; 3], negative: [bool; 3]) -> Result<Axes> {
        for (k, &a) in axes.iter().enumerate() {
            if a > 2 {
                return Err(Error::invalid(
                    "axes",
                    Some(k),
                    format!("axis {a} is not 0, 1 or 2"),
                ));
            }
            if axes[..k].contains(&a) {
                return Err(Error::invalid(
                    "axes",
                    Some(k),
                    format!("reference axis {} appears twice", ["x", "y", "z"][a]),
                ));
            }
        }
        Ok(Axes {
            frame: AxisChange::from_columns(axes.map(|a| a as u8), negative),
        })
    }

    /// The preset named `name` (case-insensitive): `gltf`, `opengl`, `maya`, `blender`,
    /// `3dsmax`, `ros`, `enu`, `unity`, `directx`, `unreal`, `ned`, or the generic
    /// `rh-y-up`, `rh-z-up`, `lh-y-up`, `lh-z-up`.
    pub fn preset(name: &str) -> Option<Axes> {
        let lower = name.trim().to_ascii_lowercase();
        PRESETS
            .iter()
            .find(|(names, _)| names.contains(&lower.as_str()))
            .map(|(_, a)| *a)
    }

    /// Every preset: its names (the first is the main one) and its axes.
    pub fn presets() -> impl Iterator<Item = (&'static [&'static str], Axes)> {
        PRESETS.iter().copied()
    }

    /// The reference axis (0, 1, 2) and sign (+1 or -1) that this convention's axis `k`
    /// points along.
    pub fn axis(&self, k: usize) -> (usize, f32) {
        let f = &self.frame;
        // Column k of the frame has its entry in the row j whose source component is k.
        let j = (0..3).find(|&j| f.perm[j] as usize == k).unwrap_or(k);
        (j, if f.negate[j] { -1.0 } else { 1.0 })
    }

    /// The matrix whose columns are this convention's x, y and z axes in reference
    /// coordinates: reference = `matrix() * these coordinates`.
    pub fn matrix(&self) -> Mat3 {
        self.frame.to_mat3()
    }

    /// Right or left: the sign of [`Axes::matrix`]'s determinant (the reference is right-handed).
    pub fn handedness(&self) -> Handedness {
        if self.frame.flips_handedness() {
            Handedness::Left
        } else {
            Handedness::Right
        }
    }

    /// The change of coordinates from this convention to `other`: `c_other = P c_self`.
    pub fn to(&self, other: &Axes) -> AxisChange {
        self.frame.then(&other.frame.inverse())
    }
}

impl fmt::Display for Axes {
    /// The signed list, e.g. `x,-z,y`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<String> = (0..3)
            .map(|k| {
                let (a, s) = self.axis(k);
                format!("{}{}", if s < 0.0 { "-" } else { "" }, ["x", "y", "z"][a])
            })
            .collect();
        f.write_str(&parts.join(","))
    }
}

impl FromStr for Axes {
    type Err = Error;

    /// A preset name (see [`Axes::preset`]) or a signed list of the three reference axes:
    /// `x,-z,y`, `+x, -z, +y`, `X,-Z,Y`. Errors name `axes` and the position at fault.
    fn from_str(s: &str) -> Result<Axes> {
        if let Some(a) = Axes::preset(s) {
            return Ok(a);
        }
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if parts.len() != 3 {
            let names: Vec<&str> = PRESETS.iter().map(|(n, _)| n[0]).collect();
            return Err(Error::invalid(
                "axes",
                None,
                format!(
                    "`{s}` is neither a preset ({}) nor three comma-separated signed axes like x,-z,y",
                    names.join(", ")
                ),
            ));
        }
        let mut axes = [0usize; 3];
        let mut negative = [false; 3];
        for (k, p) in parts.iter().enumerate() {
            let (neg, name) = match p.strip_prefix('-') {
                Some(rest) => (true, rest),
                None => (false, p.strip_prefix('+').unwrap_or(p)),
            };
            axes[k] = match name.trim().to_ascii_lowercase().as_str() {
                "x" => 0,
                "y" => 1,
                "z" => 2,
                _ => {
                    return Err(Error::invalid(
                        "axes",
                        Some(k),
                        format!("`{p}` in `{s}` is not x, y or z with an optional sign"),
                    ))
                }
            };
            negative[k] = neg;
        }
        Axes::new(axes, negative)
    }
}

impl AxisChange {
    /// No change.
    pub const IDENTITY: AxisChange = AxisChange {
        perm: [0, 1, 2],
        negate: [false; 3],
    };

    /// The change whose column `k` is `±e_{cols[k]}`: it maps e_k to `sign[k] e_{cols[k]}`.
    const fn from_columns(cols: [u8; 3], negate: [bool; 3]) -> AxisChange {
        // Row cols[k] has its entry in column k: result[cols[k]] = sign[k] * input[k].
        let mut perm = [0u8; 3];
        let mut neg = [false; 3];
        let mut k = 0;
        while k < 3 {
            perm[cols[k] as usize] = k as u8;
            neg[cols[k] as usize] = negate[k];
            k += 1;
        }
        AxisChange { perm, negate: neg }
    }

    /// The signed permutation that the linear part (upper 3x3) of `m` is, if it is one
    /// exactly: every entry 0, 1 or -1, one non-zero per row and column. A translation, an
    /// axis change or a composition of those gives `Some`.
    pub fn from_dmat4(m: &DMat4) -> Option<AxisChange> {
        let mut perm = [0u8; 3];
        let mut negate = [false; 3];
        let cols = [m.x_axis, m.y_axis, m.z_axis];
        for (r, (p, n)) in perm.iter_mut().zip(&mut negate).enumerate() {
            let mut found = None;
            for (c, col) in cols.iter().enumerate() {
                match col[r] {
                    0.0 => {}
                    v if v.abs() == 1.0 && found.is_none() => found = Some((c, v < 0.0)),
                    _ => return None,
                }
            }
            let (c, neg) = found?;
            (*p, *n) = (c as u8, neg);
        }
        let mut seen = [false; 3];
        for p in perm {
            if std::mem::replace(&mut seen[p as usize], true) {
                return None;
            }
        }
        Some(AxisChange { perm, negate })
    }

    /// Result component `k` is `signs()[k]` times input component `permutation()[k]`.
    pub fn permutation(&self) -> [usize; 3] {
        self.perm.map(usize::from)
    }

    /// The signs (+1 or -1) of the result components; see [`AxisChange::permutation`].
    pub fn signs(&self) -> [f32; 3] {
        self.negate.map(|n| if n { -1.0 } else { 1.0 })
    }

    /// P as a matrix: `P * c` converts coordinates.
    pub fn to_mat3(&self) -> Mat3 {
        let mut cols = [Vec3::ZERO; 3];
        let s = self.signs();
        for k in 0..3 {
            cols[self.perm[k] as usize][k] = s[k];
        }
        Mat3::from_cols(cols[0], cols[1], cols[2])
    }

    /// P as an affine matrix with no translation, for [`crate::Gpu::transform_points`] and
    /// composition with other transforms.
    pub fn to_mat4(&self) -> Mat4 {
        Mat4::from_mat3(self.to_mat3())
    }

    /// P as an f64 affine matrix, for the f64 path ([`crate::local_origin`]).
    pub fn to_dmat4(&self) -> DMat4 {
        self.to_mat4().as_dmat4()
    }

    /// det P: +1 for a rotation, -1 for a reflection.
    pub fn determinant(&self) -> f32 {
        // The parity of the permutation times the product of the signs.
        let p = self.perm;
        let even = matches!(p, [0, 1, 2] | [1, 2, 0] | [2, 0, 1]);
        let negatives = self.negate.iter().filter(|n| **n).count();
        if even == (negatives % 2 == 0) {
            1.0
        } else {
            -1.0
        }
    }

    /// Whether P mirrors (det P = -1): converted triangles must be re-wound to face outward.
    pub fn flips_handedness(&self) -> bool {
        self.determinant() < 0.0
    }

    /// P^-1 = P^T.
    pub fn inverse(&self) -> AxisChange {
        let mut perm = [0u8; 3];
        let mut negate = [false; 3];
        for k in 0..3 {
            perm[self.perm[k] as usize] = k as u8;
            negate[self.perm[k] as usize] = self.negate[k];
        }
        AxisChange { perm, negate }
    }

    /// `self` first, then `next`: the change `next * self`.
    pub fn then(&self, next: &AxisChange) -> AxisChange {
        let mut perm = [0u8; 3];
        let mut negate = [false; 3];
        for k in 0..3 {
            let j = next.perm[k] as usize;
            perm[k] = self.perm[j];
            negate[k] = next.negate[k] != self.negate[j];
        }
        AxisChange { perm, negate }
    }

    /// P c for a point, a vector or a normal (all convert alike).
    pub fn convert_vec3(&self, c: Vec3) -> Vec3 {
        let k = |i: usize| negated(self.negate[i], c[self.perm[i] as usize]);
        Vec3::new(k(0), k(1), k(2))
    }

    /// P c in f64.
    pub fn convert_dvec3(&self, c: DVec3) -> DVec3 {
        let k = |i: usize| {
            let x = c[self.perm[i] as usize];
            if self.negate[i] {
                -x
            } else {
                x
            }
        };
        DVec3::new(k(0), k(1), k(2))
    }

    /// The same rotation in the other convention: (det P · P v, w) for q = (v, w). Its matrix
    /// is P R P^T.
    pub fn convert_quat(&self, q: Quat) -> Quat {
        let v = self.convert_vec3(Vec3::new(q.x, q.y, q.z));
        let v = if self.flips_handedness() { -v } else { v };
        Quat::from_xyzw(v.x, v.y, v.z, q.w)
    }

    /// P M P^-1 for any 4x4 matrix in the column-vector convention: the same transform,
    /// taking and giving coordinates of the other convention.
    pub fn convert_mat4(&self, m: &Mat4) -> Mat4 {
        // Entry (r, c) is s_r s_c m[perm_r][perm_c] (perm and signs extended by 3 and +1): a
        // move and a sign, exact for every value, where a product with P would turn -0 into
        // +0 and infinities into NaN.
        let p = [
            self.perm[0] as usize,
            self.perm[1] as usize,
            self.perm[2] as usize,
            3,
        ];
        let n = [self.negate[0], self.negate[1], self.negate[2], false];
        let cols = m.to_cols_array_2d();
        let mut out = [[0.0f32; 4]; 4];
        for (c, col) in out.iter_mut().enumerate() {
            for (r, x) in col.iter_mut().enumerate() {
                *x = negated(n[r] != n[c], cols[p[c]][p[r]]);
            }
        }
        Mat4::from_cols_array_2d(&out)
    }

    /// A scale vector in the other convention: P diag(s) P^T = diag(s permuted), no signs.
    pub fn convert_scale(&self, s: Vec3) -> Vec3 {
        Vec3::new(
            s[self.perm[0] as usize],
            s[self.perm[1] as usize],
            s[self.perm[2] as usize],
        )
    }

    /// A pose (translation, rotation, scale) in the other convention: its T R S matrix is
    /// [`AxisChange::convert_mat4`] of the original's.
    pub fn convert_trs(&self, translation: Vec3, rotation: Quat, scale: Vec3) -> (Vec3, Quat, Vec3) {
        (
            self.convert_vec3(translation),
            self.convert_quat(rotation),
            self.convert_scale(scale),
        )
    }

    /// Rotation tracks with every key converted (times unchanged). Key signs stay in the same
    /// hemisphere as their neighbours: the conversion keeps dot products.
    pub fn convert_rotation_tracks(&self, tracks: &RotationTracks) -> RotationTracks {
        tracks.map_keys(|q| self.convert_quat(*q))
    }

    /// Translation (or any vector) tracks with every key converted as a vector.
    pub fn convert_translation_tracks(&self, tracks: &Vec3Tracks) -> Vec3Tracks {
        tracks.map_keys(|v| self.convert_vec3(*v))
    }

    /// Scale tracks with every key converted as a scale ([`AxisChange::convert_scale`]).
    pub fn convert_scale_tracks(&self, tracks: &Vec3Tracks) -> Vec3Tracks {
        tracks.map_keys(|s| self.convert_scale(*s))
    }

    /// Transform tracks with every channel converted: the sampled poses are
    /// [`AxisChange::convert_mat4`] of the original poses.
    pub fn convert_transform_tracks(&self, tracks: &TransformTracks) -> TransformTracks {
        TransformTracks::new(
            self.convert_rotation_tracks(tracks.rotations()),
            self.convert_translation_tracks(tracks.translations()),
            self.convert_scale_tracks(tracks.scales()),
        )
        .unwrap_or_else(|_| unreachable!("the channels keep their track counts"))
    }
}

/// `-x` where `negate` (a sign-bit flip, exact for NaN too), else `x`.
fn negated(negate: bool, x: f32) -> f32 {
    if negate {
        -x
    } else {
        x
    }
}

impl fmt::Display for AxisChange {
    /// The result's components in terms of the input's, e.g. `(x, -z, y)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<String> = (0..3)
            .map(|k| {
                let sign = if self.negate[k] { "-" } else { "" };
                format!("{sign}{}", ["x", "y", "z"][self.perm[k] as usize])
            })
            .collect();
        write!(f, "({})", parts.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_have_their_documented_lists_and_hands() {
        let want = [
            (Axes::RIGHT_Y_UP, "x,y,z", Handedness::Right),
            (Axes::RIGHT_Z_UP, "x,-z,y", Handedness::Right),
            (Axes::LEFT_Y_UP, "-x,y,z", Handedness::Left),
            (Axes::LEFT_Z_UP, "z,-x,y", Handedness::Left),
            (Axes::NED, "-z,x,-y", Handedness::Right),
        ];
        for (a, list, hand) in want {
            assert_eq!(a.to_string(), list);
            assert_eq!(list.parse::<Axes>().ok(), Some(a));
            assert_eq!(a.handedness(), hand, "{list}");
            let det = f64::from(a.matrix().determinant());
            assert_eq!(det, if hand == Handedness::Right { 1.0 } else { -1.0 });
        }
        for (names, a) in Axes::presets() {
            for n in names {
                assert_eq!(Axes::preset(&n.to_uppercase()), Some(a));
            }
        }
    }

    #[test]
    fn gltf_to_blender_is_the_importers_mapping() {
        let c = Axes::RIGHT_Y_UP.to(&Axes::RIGHT_Z_UP);
        // Blender's glTF importer: (x, y, z) -> (x, -z, y).
        assert_eq!(
            c.convert_vec3(Vec3::new(1.0, 2.0, 3.0)),
            Vec3::new(1.0, -3.0, 2.0)
        );
        assert_eq!(c.to_string(), "(x, -z, y)");
        assert!(!c.flips_handedness());
        // glTF to Unity negates x; Unity to Unreal.
        let u = Axes::RIGHT_Y_UP.to(&Axes::LEFT_Y_UP);
        assert_eq!(
            u.convert_vec3(Vec3::new(1.0, 2.0, 3.0)),
            Vec3::new(-1.0, 2.0, 3.0)
        );
        assert!(u.flips_handedness());
        let ue = Axes::LEFT_Y_UP.to(&Axes::LEFT_Z_UP);
        // Unity forward (+z) is Unreal's +x, Unity right (+x) Unreal's +y, up stays up.
        assert_eq!(ue.convert_vec3(Vec3::Z), Vec3::X);
        assert_eq!(ue.convert_vec3(Vec3::X), Vec3::Y);
        assert_eq!(ue.convert_vec3(Vec3::Y), Vec3::Z);
    }

    #[test]
    fn composition_inverse_and_matrix_agree() {
        let all: Vec<Axes> = Axes::presets().map(|(_, a)| a).collect();
        for a in &all {
            for b in &all {
                let c = a.to(b);
                assert_eq!(c.then(&c.inverse()), AxisChange::IDENTITY);
                assert_eq!(c.inverse(), b.to(a));
                assert_eq!(c.to_mat3(), b.matrix().transpose() * a.matrix());
                assert_eq!(c.determinant(), c.to_mat3().determinant());
                for d in &all {
                    assert_eq!(a.to(b).then(&b.to(d)), a.to(d));
                }
                let v = Vec3::new(1.5, -2.25, 3.0);
                assert_eq!(c.convert_vec3(v), c.to_mat3() * v);
                assert_eq!(AxisChange::from_dmat4(&c.to_dmat4()), Some(c));
            }
        }
    }

    #[test]
    fn only_signed_permutations_are_axis_changes() {
        let t = DMat4::from_translation(DVec3::new(1e7, 2.0, 3.0));
        assert_eq!(AxisChange::from_dmat4(&t), Some(AxisChange::IDENTITY));
        assert_eq!(
            AxisChange::from_dmat4(&DMat4::from_scale(DVec3::new(1.0, 2.0, 1.0))),
            None
        );
        assert_eq!(AxisChange::from_dmat4(&DMat4::from_rotation_z(0.1)), None);
        let mut twice = DMat4::ZERO;
        twice.x_axis.x = 1.0;
        twice.y_axis.x = 1.0;
        twice.z_axis.z = 1.0;
        assert_eq!(AxisChange::from_dmat4(&twice), None);
    }

    #[test]
    fn bad_lists_name_the_position() {
        let parts = |s: &str| match s.parse::<Axes>() {
            Err(Error::InvalidInput { argument, index, .. }) => (argument, index),
            other => panic!("{s}: {other:?}"),
        };
        assert_eq!(parts("x,x,y"), ("axes".into(), Some(1)));
        assert_eq!(parts("x,w,y"), ("axes".into(), Some(1)));
        assert_eq!(parts("x,y"), ("axes".into(), None));
        assert_eq!(parts("blender2"), ("axes".into(), None));
        assert_eq!(" +X, -Z , Y".parse::<Axes>().ok(), Some(Axes::RIGHT_Z_UP));
    }

    #[test]
    fn matrix_handedness_is_the_sign_of_the_determinant() {
        assert_eq!(handedness(&Mat4::IDENTITY), Some(Handedness::Right));
        assert_eq!(
            handedness(&Mat4::from_scale(Vec3::new(1.0, -2.0, 1.0))),
            Some(Handedness::Left)
        );
        assert_eq!(handedness(&Mat4::from_scale(Vec3::new(1.0, 0.0, 1.0))), None);
        assert_eq!(handedness(&Mat4::from_scale(Vec3::splat(f32::NAN))), None);
    }
}
