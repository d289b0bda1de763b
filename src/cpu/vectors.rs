//! References for the vector operations of [`crate::vectors`], with the same semantics
//! (zero and non-finite vectors rejected where a direction is needed, subnormal components
//! taken as zero there and in lengths, lengths scaled), and their error bounds.

use crate::cpu::coords::flush_subnormal;
use crate::error::{check_len, Error, Result};
use crate::ops::vectors::NO_DIRECTION;
use glam::{DVec3, Vec3};

/// `v` with subnormal components as zero (the shaders' rule for directions and lengths).
fn flushed(v: Vec3) -> Vec3 {
    Vec3::new(flush_subnormal(v.x), flush_subnormal(v.y), flush_subnormal(v.z))
}

/// Whether `v` (flushed) has no direction: zero, or a NaN or infinite component.
fn no_direction(v: Vec3) -> bool {
    !v.is_finite() || v == Vec3::ZERO
}

/// `v / |v|`, scaled by its largest |component| first.
fn unit(v: Vec3) -> Vec3 {
    let s = v / v.abs().max_element();
    s / s.length()
}

/// a_i · b_i.
pub fn dot_each(a: &[Vec3], b: &[Vec3]) -> Result<Vec<f32>> {
    check_len("b", b.len(), "a", a.len())?;
    Ok(a.iter().zip(b).map(|(a, b)| a.dot(*b)).collect())
}

/// a_i × b_i.
pub fn cross_each(a: &[Vec3], b: &[Vec3]) -> Result<Vec<Vec3>> {
    check_len("b", b.len(), "a", a.len())?;
    Ok(a.iter().zip(b).map(|(a, b)| a.cross(*b)).collect())
}

/// v_i / |v_i|; zero or non-finite v_i is an error naming `v`.
pub fn normalize_each(v: &[Vec3]) -> Result<Vec<Vec3>> {
    v.iter()
        .enumerate()
        .map(|(i, v)| {
            let v = flushed(*v);
            if no_direction(v) {
                return Err(Error::invalid("v", Some(i), NO_DIRECTION));
            }
            Ok(unit(v))
        })
        .collect()
}

/// v_i / |v_i|, or zero where v_i has no direction.
pub fn normalize_or_zero_each(v: &[Vec3]) -> Result<Vec<Vec3>> {
    Ok(v.iter()
        .map(|v| flushed(*v))
        .map(|v| if no_direction(v) { Vec3::ZERO } else { unit(v) })
        .collect())
}

/// |v_i| without overflow or underflow in the squares.
pub fn length_each(v: &[Vec3]) -> Result<Vec<f32>> {
    Ok(v.iter()
        .map(|v| {
            let v = flushed(*v);
            let m = v.abs().max_element();
            if v.is_nan() {
                f32::NAN
            } else if m == 0.0 || m.is_infinite() {
                m
            } else {
                m * (v / m).length()
            }
        })
        .collect())
}

/// v_i · u_i / |u_i|; zero or non-finite u_i is an error naming `u`.
pub fn projection_length_each(v: &[Vec3], u: &[Vec3]) -> Result<Vec<f32>> {
    check_len("u", u.len(), "v", v.len())?;
    v.iter()
        .zip(u)
        .enumerate()
        .map(|(i, (v, u))| {
            let (v, u) = (flushed(*v), flushed(*u));
            if no_direction(u) {
                return Err(Error::invalid("u", Some(i), NO_DIRECTION));
            }
            let s = u / u.abs().max_element();
            Ok(v.dot(s) / s.length())
        })
        .collect()
}

/// f64 references of the same f32 inputs.
pub mod exact {
    use super::*;

    /// a · b.
    pub fn dot(a: Vec3, b: Vec3) -> f64 {
        a.as_dvec3().dot(b.as_dvec3())
    }

    /// a × b.
    pub fn cross(a: Vec3, b: Vec3) -> DVec3 {
        a.as_dvec3().cross(b.as_dvec3())
    }

    /// v / |v|.
    pub fn normalize(v: Vec3) -> DVec3 {
        v.as_dvec3().normalize()
    }

    /// |v|.
    pub fn length(v: Vec3) -> f64 {
        v.as_dvec3().length()
    }

    /// v · u / |u|.
    pub fn projection_length(v: Vec3, u: Vec3) -> f64 {
        let u = u.as_dvec3();
        v.as_dvec3().dot(u) / u.length()
    }
}

/// Error bounds against [`exact`].
pub mod bound {
    use super::*;

    /// a · b: 3 terms, `3 eps sum |a_k b_k|`.
    pub fn dot(a: Vec3, b: Vec3) -> f64 {
        3.0 * f64::from(f32::EPSILON) * (a.as_dvec3() * b.as_dvec3()).abs().element_sum() + 1e-38
    }

    /// a × b per component: `2 eps (|a_i b_j| + |a_j b_i|)`.
    pub fn cross(a: Vec3, b: Vec3) -> DVec3 {
        let (a, b) = (a.as_dvec3().abs(), b.as_dvec3().abs());
        let terms = DVec3::new(
            a.y * b.z + a.z * b.y,
            a.z * b.x + a.x * b.z,
            a.x * b.y + a.y * b.x,
        );
        terms * (2.0 * f64::from(f32::EPSILON)) + DVec3::splat(1e-38)
    }

    /// Unit vectors per component: 4 ulp.
    pub const UNIT: f64 = 4.0 * f32::EPSILON as f64;

    /// Lengths, relative: 3 ulp.
    pub const LENGTH: f64 = 3.0 * f32::EPSILON as f64;

    /// v · u / |u|: the dot's bound over |u| plus 3 ulp of |v|.
    pub fn projection_length(v: Vec3, u: Vec3) -> f64 {
        let lu = u.as_dvec3().length();
        4.0 * f64::from(f32::EPSILON) * (v.as_dvec3() * u.as_dvec3()).abs().element_sum() / lu
            + 3.0 * f64::from(f32::EPSILON) * v.as_dvec3().length()
            + 1e-38
    }
}
