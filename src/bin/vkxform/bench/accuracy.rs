//! How far the device's results are from the f64 references, over sampled items.

use glam::{Mat4, Quat, Vec3};
use vkxform::cpu;

/// Items the error checks of the element-wise operations sample (about; every item below it).
pub(crate) const ERR_SAMPLES: usize = 1_000_000;

/// The largest `err(i)` (0 when none is larger) over every `(len / cap).max(1)`-th index of
/// `0..len`: about `cap` items at most.
pub(crate) fn max_sampled(len: usize, cap: usize, err: impl Fn(usize) -> f64) -> f64 {
    let step = (len / cap).max(1);
    (0..len).step_by(step).map(err).fold(0.0, f64::max)
}

/// Largest |got - exact| / sum|terms| over up to ~1M sampled items (a multiple of f32::EPSILON).
pub(crate) fn affine_rel_err(m: &Mat4, p: &[Vec3], got: &[Vec3]) -> f64 {
    max_sampled(p.len(), ERR_SAMPLES, |i| {
        let exact = cpu::exact::transform_point(m, p[i]);
        let scale = (cpu::bound::point(m, p[i]) / (4.0 * f32::EPSILON)).as_dvec3();
        let d = (got[i].as_dvec3() - exact).abs() / scale;
        d.max_element()
    })
}

/// Largest |got - exact| / |v| (+ |t|) over up to ~1M sampled items: one rotation for all
/// (`q` of length 1) or one per item, plus translations `t` where given.
pub(crate) fn rotate_rel_err(q: &[Quat], t: Option<&[Vec3]>, p: &[Vec3], got: &[Vec3]) -> f64 {
    max_sampled(p.len(), ERR_SAMPLES, |i| {
        let qi = if q.len() == 1 { q[0] } else { q[i] };
        let mut exact = cpu::quat::exact::rotate(qi, p[i]);
        let mut scale = f64::from(p[i].length()).max(f64::MIN_POSITIVE);
        if let Some(t) = t {
            exact += t[i].as_dvec3();
            scale += f64::from(t[i].length());
        }
        (got[i].as_dvec3() - exact).abs().max_element() / scale
    })
}

/// Largest component of |got - want| between `got` and `want` or `-want` (the same rotation).
pub(crate) fn quat_dist(got: Quat, want: glam::DQuat) -> f64 {
    let g = glam::Vec4::from(got).as_dvec4();
    let w = glam::DVec4::new(want.x, want.y, want.z, want.w);
    (g - w).abs().max_element().min((g + w).abs().max_element())
}

/// Largest [`quat_dist`] over up to ~1M sampled items.
pub(crate) fn quat_err(got: &[Quat], want: impl Fn(usize) -> glam::DQuat) -> f64 {
    max_sampled(got.len(), ERR_SAMPLES, |i| quat_dist(got[i], want(i)))
}
