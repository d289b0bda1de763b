//! Table entries with several outputs: the structure-of-arrays layouts (three columns in and
//! out) and clip evaluation with normals. They run on host arrays (device arrays are read
//! back) and return a tuple; `out=` is a tuple of arrays, each assigned.

use crate::dispatch::{common_lead, fill_numbers, read, Call, Entry, Given, Read, ShapeFn, Spec};
use crate::errors::{invalid, IntoPy};
use crate::gpu::PyGpu;
use crate::kinds::Item;
use crate::output::{assign, wrap_vec};
use crate::table::{P_CLIP_OPTS, P_GPU_CLIP, P_GPU_SKIN, P_MAT4, P_QUAT, SKIN, S_F32};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use vkxform::glam::Vec3;
use vkxform::Gpu;

/// An entry with `N` outputs of one element type.
pub struct MultiOp<O: Item, const N: usize> {
    /// The declaration.
    pub spec: Spec,
    /// The plain form.
    pub host: fn(&Gpu, &Call) -> vkxform::Result<[Vec<O>; N]>,
    /// The result's leading shape, where no stream sets it.
    pub shape: Option<ShapeFn>,
}

impl<O: Item, const N: usize> Entry for MultiOp<O, N> {
    fn spec(&self) -> &Spec {
        &self.spec
    }

    fn run<'py>(&self, gpu: &PyGpu, py: Python<'py>, given: &Given<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut call = Call::default();
        let mut reads = read(&self.spec, false, gpu, py, given, &mut call)?;
        for (i, r) in reads.iter().enumerate() {
            if let Some(Read::Host(h)) = r {
                call.slices[i] = Some(h.raw());
            }
        }
        let lead = match self.shape {
            Some(shape) => shape(py, &mut call)?,
            None => common_lead(&self.spec, py, &reads, &call)?,
        };
        fill_numbers(&self.spec, py, &lead, &mut reads, &mut call)?;
        for (i, r) in reads.iter().enumerate() {
            if let Some(Read::Host(h)) = r {
                call.slices[i] = Some(h.raw());
            }
        }
        let outs: Option<Vec<Bound<'py, PyAny>>> = match &given.out {
            Some(o) => {
                let v: Vec<Bound<'py, PyAny>> = o
                    .extract()
                    .map_err(|_| invalid(py, "out", None, format!("expected a tuple of {N} arrays")))?;
                if v.len() != N {
                    return Err(invalid(
                        py,
                        "out",
                        None,
                        format!("expected a tuple of {N} arrays, got {}", v.len()),
                    ));
                }
                Some(v)
            }
            None => None,
        };
        let g: &Gpu = &gpu.gpu;
        let call = &call;
        let results = crate::fork::detach(py, || (self.host)(g, call)).py(py)?;
        let mut arrays = Vec::with_capacity(N);
        for v in results {
            let a = wrap_vec(py, v, &lead)?;
            arrays.push(if given.widen {
                a.call_method1("astype", ("float64",))?
            } else {
                a
            });
        }
        match outs {
            Some(outs) => {
                for (o, a) in outs.iter().zip(&arrays) {
                    assign(o, a)?;
                }
                Ok(PyTuple::new(py, outs)?.into_any())
            }
            None => Ok(PyTuple::new(py, arrays)?.into_any()),
        }
    }
}

const SOA_ACC: &str = "float32 arithmetic: as the (N, 3) form of the operation";

/// Writes one structure-of-arrays entry.
macro_rules! soa {
    ($id:ident = $name:literal, $p:ident: $pt:expr, $summary:literal, $formula:literal, $f:ident, $acc:expr) => {
        #[doc = concat!("`", $name, "`: ", $summary)]
        pub static $id: MultiOp<f32, 3> = MultiOp {
            spec: Spec {
                name: $name,
                kind: crate::dispatch::OpKind::Uniform,
                family: "layouts",
                summary: $summary,
                formula: $formula,
                args: &[
                    (stringify!($p), $pt),
                    ("xs", S_F32),
                    ("ys", S_F32),
                    ("zs", S_F32),
                ],
                output: crate::kinds::Kind::F32,
                f64: None,
                accuracy: $acc,
                outputs: &[
                    ("xs", crate::kinds::Kind::F32),
                    ("ys", crate::kinds::Kind::F32),
                    ("zs", crate::kinds::Kind::F32),
                ],
            },
    host: |g, c| g.$f(soa!(@param c, $p), c.s(1), c.s(2), c.s(3)),
            shape: None,
        };
    };
    (@param $c:ident, m) => {
        $c.mat4(0)
    };
    (@param $c:ident, q) => {
        $c.quat(0)
    };
}

soa!(TRANSFORM_POINTS_SOA = "transform_points_soa", m: P_MAT4,
    "transform_points on three columns (structure of arrays): returns (xs, ys, zs).",
    "(x', y', z') = M (x, y, z, 1)", transform_points_soa, SOA_ACC);
soa!(TRANSFORM_VECTORS_SOA = "transform_vectors_soa", m: P_MAT4,
    "transform_vectors on three columns: returns (xs, ys, zs).", "(x', y', z') = M (x, y, z, 0)",
    transform_vectors_soa, SOA_ACC);
soa!(TRANSFORM_NORMALS_SOA = "transform_normals_soa", m: P_MAT4,
    "transform_normals on three columns: returns (xs, ys, zs).", "inv(M[:3, :3]).T (x, y, z)",
    transform_normals_soa, SOA_ACC);
soa!(ROTATE_VECTORS_SOA = "rotate_vectors_soa", q: P_QUAT,
    "rotate_vectors on three columns: returns (xs, ys, zs).", "q (x, y, z) q^-1",
    rotate_vectors_soa, SOA_ACC);

/// `evaluate_clip_with_normals`: skinned positions and normals in one pass.
pub static EVALUATE_CLIP_WITH_NORMALS: MultiOp<Vec3, 2> = MultiOp {
    spec: Spec {
        name: "evaluate_clip_with_normals",
        kind: crate::dispatch::OpKind::Generate,
        family: "clip",
        summary: "Skinned positions and normals (renormalised) at each time, in one pass: returns (positions, normals), each times.shape + (vertices, 3).",
        formula: "as evaluate_clip, normals by the blended inverse transpose",
        args: &[
            ("clip", P_GPU_CLIP),
            ("skin", P_GPU_SKIN),
            ("times", S_F32),
            ("opts", P_CLIP_OPTS),
        ],
        output: crate::kinds::Kind::Vec3,
        f64: None,
        accuracy: SKIN,
        outputs: &[
            ("positions", crate::kinds::Kind::Vec3),
            ("normals", crate::kinds::Kind::Vec3),
        ],
    },
    host: |g, c| {
        g.evaluate_clip_with_normals(c.gpu_clip(0), c.gpu_skin(1), c.s(2), c.clip_options(3))
            .map(|(p, n)| [p, n])
    },
    shape: Some(crate::shapes::clip_vertices),
};
