//! Writing x, y, z back into LAS point records: quantised with the output's scale and
//! offset, an unchanged coordinate keeping its stored integer, and results near a rounding
//! midpoint computed again in f64 from the integers read.

use crate::io::las::source::ints_of;

/// How x, y, z go back into records: scale and offset of the output.
pub(super) struct Quantise {
    pub(super) rl: usize,
    pub(super) s: [f64; 3],
    pub(super) o: [f64; 3],
    /// Per axis: the output has the input's offset, so an unchanged value keeps its integer.
    pub(super) same_offset: [bool; 3],
    /// Whether the chunk held f32 (an unchanged value is then the f32 of the one read).
    pub(super) f32s: bool,
    /// The planned transform, when there is one: see [`Exact`].
    pub(super) exact: Option<Exact>,
}

/// The transform planned with `plan_affine`, to round exactly. The f64 path carries the
/// offsets of points from a local origin in f32, so a result may be off by a fraction of a
/// millimetre; where that could move it across the midpoint between two integers of the
/// output's scale, the coordinate is computed again in f64 on the host from the integers read,
/// so that every coordinate is the integer nearest to the f64 transform of the input.
#[derive(Clone, Copy)]
pub(super) struct Exact {
    /// Column-major, as `DMat4::to_cols_array_2d`.
    pub(super) m: [[f64; 4]; 4],
    /// The input's scale and offset.
    pub(super) s: [f64; 3],
    pub(super) o: [f64; 3],
    /// Per output axis: how far from a midpoint a result must be for its rounding to stand.
    pub(super) margin: [f64; 3],
}

impl Exact {
    /// The f64 path's error bound per output axis for points in the box `min..max`, the box
    /// of the chunk's own points (the offsets from a block's origin are within its extent;
    /// points beyond a block's reach are exact already), doubled, plus the f64 rounding of the
    /// large part.
    pub(super) fn new(m: &[[f64; 4]; 4], s: [f64; 3], o: [f64; 3], min: [f64; 3], max: [f64; 3]) -> Exact {
        let eps32 = f64::from(f32::EPSILON);
        let margin = [0, 1, 2].map(|k| {
            let (mut spread, mut size) = (0.0, m[3][k].abs());
            for j in 0..3 {
                let l = m[j][k].abs();
                spread += l * (max[j] - min[j]).abs();
                size += l * min[j].abs().max(max[j].abs());
            }
            8.0 * eps32 * spread + 16.0 * f64::EPSILON * size
        });
        Exact { m: *m, s, o, margin }
    }

    /// Output axis `k` of the transform of the point with stored integers `ints`.
    fn value(&self, ints: [i32; 3], k: usize) -> f64 {
        let p = [0, 1, 2].map(|j| f64::from(ints[j]) * self.s[j] + self.o[j]);
        self.m[0][k] * p[0] + self.m[1][k] * p[1] + self.m[2][k] * p[2] + self.m[3][k]
    }
}

/// The smallest and largest stored integer per axis of some points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct IntBox {
    pub(super) lo: [i32; 3],
    pub(super) hi: [i32; 3],
}

impl IntBox {
    /// The box of no point.
    pub(super) const EMPTY: IntBox = IntBox {
        lo: [i32::MAX; 3],
        hi: [i32::MIN; 3],
    };

    #[inline]
    pub(super) fn add(&mut self, q: [i32; 3]) {
        for ((lo, hi), q) in self.lo.iter_mut().zip(&mut self.hi).zip(q) {
            *lo = (*lo).min(q);
            *hi = (*hi).max(q);
        }
    }

    pub(super) fn union(self, o: IntBox) -> IntBox {
        IntBox {
            lo: [0, 1, 2].map(|k| self.lo[k].min(o.lo[k])),
            hi: [0, 1, 2].map(|k| self.hi[k].max(o.hi[k])),
        }
    }

    /// The box in coordinates (`q * scale + offset`); `None` for the empty box.
    pub(super) fn to_f64(self, s: [f64; 3], o: [f64; 3]) -> Option<([f64; 3], [f64; 3])> {
        if (0..3).any(|k| self.lo[k] > self.hi[k]) {
            return None;
        }
        Some((
            [0, 1, 2].map(|k| f64::from(self.lo[k]) * s[k] + o[k]),
            [0, 1, 2].map(|k| f64::from(self.hi[k]) * s[k] + o[k]),
        ))
    }
}

/// `t.round()` (half away from zero), without the call into libm that `f64::round` is on
/// x86-64 without SSE 4.1: the integer part is exact below 2^52, and so is `t` less it.
#[inline]
fn round_half_away(t: f64) -> f64 {
    if t.is_nan() || t.abs() >= 4.0e15 {
        return t.round();
    }
    let i = t as i64 as f64;
    let f = t - i;
    if f >= 0.5 {
        i + 1.0
    } else if f <= -0.5 {
        i - 1.0
    } else {
        i
    }
}

/// How far `t` is from the nearest midpoint between two integers (`|t - floor(t) - 0.5|`,
/// exactly, for |t| below 2^52; infinite beyond).
#[inline]
fn from_midpoint(t: f64) -> f64 {
    if t.is_nan() || t.abs() >= 4.0e15 {
        return f64::INFINITY;
    }
    let f = t - t as i64 as f64;
    (f.abs() - 0.5).abs()
}

/// What quantising a block found: its integers' box, and the first value out of range
/// (point within the chunk, axis, value).
pub(super) struct Patched {
    pub(super) ints: IntBox,
    pub(super) bad: Option<(usize, usize, f64)>,
}

impl Quantise {
    /// Writes x, y, z of `pos` into the records `recs`, the first of which is point `first`
    /// of the chunk.
    pub(super) fn patch<P>(
        &self,
        recs: &mut [u8],
        pos: &[P],
        xyz: impl Fn(&P) -> [f64; 3],
        first: usize,
    ) -> Patched {
        let (s, o) = (self.s, self.o);
        let mut out = Patched {
            ints: IntBox::EMPTY,
            bad: None,
        };
        let exact = self.exact.as_ref().filter(|_| !self.f32s);
        for (i, (r, p)) in recs.chunks_exact_mut(self.rl).zip(pos).enumerate() {
            let p = xyz(p);
            let ints = ints_of(r);
            let mut q = [0i32; 3];
            for k in 0..3 {
                let stored = ints[k];
                if self.same_offset[k] {
                    // A coordinate the transform left as it was read keeps its stored integer
                    // (the division below could round it to a neighbour where the offset
                    // dwarfs the scale).
                    let read = f64::from(stored) * s[k] + o[k];
                    let read = if self.f32s { f64::from(read as f32) } else { read };
                    if read.to_bits() == p[k].to_bits() {
                        q[k] = stored;
                        continue;
                    }
                }
                let t = (p[k] - o[k]) / s[k];
                let mut v = round_half_away(t);
                if let Some(e) = exact {
                    if from_midpoint(t) * s[k].abs() <= e.margin[k] || !p[k].is_finite() {
                        v = round_half_away((e.value(ints, k) - o[k]) / s[k]);
                    }
                }
                if !(v >= f64::from(i32::MIN) && v <= f64::from(i32::MAX)) {
                    out.bad.get_or_insert((first + i, k, p[k]));
                    q[k] = stored;
                    continue;
                }
                q[k] = v as i32;
            }
            out.ints.add(q);
            for k in 0..3 {
                r[4 * k..4 * k + 4].copy_from_slice(&q[k].to_le_bytes());
            }
        }
        out
    }
}
