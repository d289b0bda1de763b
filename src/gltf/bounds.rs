//! Upper bounds on the composed transforms a model can produce, so that a chain of scales or
//! translations that overflows f32 is an error naming the node instead of NaN output.
//!
//! For each joint, over its rest pose and every key of a clip, `scale` bounds the largest
//! scale factor (the spectral norm of R * S is the largest |s|) and `reach` the length of its
//! translation. Along the hierarchy, a model matrix's linear part is bounded by the product of
//! its ancestors' scales and its translation by the sum of their translations, each scaled by
//! the scales above it. A skinned vertex is then bounded through the inverse bind matrix and
//! the largest bind position. Every bound must stay below `f32::MAX`; the device composes in
//! f32, and every partial sum of a product is bounded by the product of the norms.

use crate::anim::{Channel, ChannelData, Trs};
use glam::{Mat4, Vec3};

/// How large one joint's local transform gets.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Reach {
    scale: f64,
    translation: f64,
}

/// The rest pose's reach.
pub(crate) fn rest(rest: &[Trs]) -> Vec<Reach> {
    rest.iter()
        .map(|r| Reach {
            scale: f64::from(r.scale.abs().max_element()),
            translation: f64::from(r.translation.length()),
        })
        .collect()
}

/// The largest key of `c` measured by `size`, tangents included (a cubic Hermite segment
/// stays within |p0| + |p1| + 4/27 dt (|m0| + |m1|)).
fn largest(c: &Channel<Vec3>, size: impl Fn(Vec3) -> f32) -> f64 {
    let keys = c.values.iter().map(|v| f64::from(size(*v))).fold(0.0, f64::max);
    let Some((a, b)) = &c.tangents else {
        return keys;
    };
    let dt = c
        .times
        .windows(2)
        .map(|w| f64::from(w[1]) - f64::from(w[0]))
        .fold(0.0, f64::max);
    let tangents = a.iter().chain(b).map(|v| f64::from(size(*v))).fold(0.0, f64::max);
    2.0 * keys + dt * tangents / 2.0
}

/// `reach` widened by the keys of `channels` (`(joint, data)`).
pub(crate) fn widen(reach: &[Reach], channels: &[(usize, ChannelData)]) -> Vec<Reach> {
    let mut out = reach.to_vec();
    for (j, data) in channels {
        let Some(r) = out.get_mut(*j) else { continue };
        match data {
            ChannelData::Scale(c) => r.scale = r.scale.max(largest(c, |v| v.abs().max_element())),
            ChannelData::Translation(c) => r.translation = r.translation.max(largest(c, Vec3::length)),
            ChannelData::Rotation(_) => {}
        }
    }
    out
}

/// Bounds on each joint's model matrix: (linear part, translation).
fn model_bounds(parents: &[Option<usize>], order: &[u32], reach: &[Reach]) -> Vec<(f64, f64)> {
    let mut out = vec![(1.0, 0.0); reach.len()];
    for &j in order {
        let j = j as usize;
        let r = reach[j];
        let (ls, lt) = match parents[j] {
            Some(p) => out[p],
            None => (1.0, 0.0),
        };
        out[j] = (ls * r.scale, lt + ls * r.translation);
    }
    out
}

/// What overflows: the joint and the bound reached.
pub(crate) struct Overflow {
    /// The skeleton joint.
    pub joint: usize,
    /// The bound on its composed transform's entries (or on a skinned vertex).
    pub bound: f64,
    /// Whether the bound is on a skinned vertex (through the joint's inverse bind matrix).
    pub skinned: bool,
}

/// Checks the model matrices of every joint, then the skinned vertices through every skin
/// joint (`skin_joints[k]` with `inverse_bind[k]`), against f32's range.
pub(crate) fn check(
    parents: &[Option<usize>],
    order: &[u32],
    reach: &[Reach],
    skin_joints: &[u32],
    inverse_bind: &[Mat4],
    extent: f64,
) -> Result<(), Overflow> {
    let limit = f64::from(f32::MAX);
    let bounds = model_bounds(parents, order, reach);
    for &j in order {
        let (s, t) = bounds[j as usize];
        let bound = s.max(t);
        if bound.is_nan() || bound >= limit {
            return Err(Overflow {
                joint: j as usize,
                bound,
                skinned: false,
            });
        }
    }
    for (&j, m) in skin_joints.iter().zip(inverse_bind) {
        let (s, t) = bounds[j as usize];
        // The Frobenius norm of the linear part bounds its spectral norm.
        let linear = [m.x_axis, m.y_axis, m.z_axis]
            .iter()
            .map(|c| c.truncate().as_dvec3().length_squared())
            .sum::<f64>()
            .sqrt();
        let shift = f64::from(m.w_axis.truncate().length());
        // |world * ibm * v| <= s (|ibm| |v| + |ibm t|) + t.
        let bound = s * (linear * extent + shift) + t;
        if bound.is_nan() || bound >= limit {
            return Err(Overflow {
                joint: j as usize,
                bound,
                skinned: true,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    #[test]
    fn chained_scales_overflow_at_the_first_node_past_f32() {
        let parents = [None, Some(0), Some(1), Some(2)];
        let order = [0, 1, 2, 3];
        let big = Trs::new(Vec3::ZERO, Quat::IDENTITY, Vec3::splat(1e13));
        let reach = rest(&[big; 4]);
        let e = check(&parents, &order, &reach, &[], &[], 1.0).err().unwrap();
        assert_eq!((e.joint, e.skinned), (2, false));
        let small = rest(&[Trs::new(Vec3::ONE, Quat::IDENTITY, Vec3::splat(2.0)); 4]);
        assert!(check(&parents, &order, &small, &[3], &[Mat4::IDENTITY], 1.0).is_ok());
        // A clip's scale keys count too.
        let c = Channel::new(
            vec![0.0, 1.0],
            vec![Vec3::ONE, Vec3::splat(1e30)],
            crate::Interpolation::Slerp,
        );
        let wide = widen(
            &small,
            &[(1, ChannelData::Scale(c.clone())), (2, ChannelData::Scale(c))],
        );
        assert_eq!(
            check(&parents, &order, &wide, &[], &[], 1.0).err().unwrap().joint,
            2
        );
        // Through the inverse bind matrix and the mesh's extent.
        let ibm = Mat4::from_scale(Vec3::splat(1e30));
        let e = check(&parents, &order, &small, &[3], &[ibm], 1e10).err().unwrap();
        assert_eq!((e.joint, e.skinned), (3, true));
    }
}
