//! Characters on the host: `Skeleton`, `Skin` and `SkinnedMesh` (and `Clip`, in
//! [`crate::clip`]). All are immutable, validated once, and pickle into themselves.

use crate::errors::{guard, invalid, IntoPy};
use crate::input::{host_arg, Counters};
use crate::kinds::Kind;
use crate::output::wrap_vec;
use crate::tracks::read_vec;
use numpy::{PyArray1, PyArrayMethods, PyUntypedArray};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use std::sync::Arc;
use vkxform::glam::{Mat4, Vec3, Vec4};
use vkxform::{JointStorage, Skeleton, Skin, SkinnedMesh};

/// A joint hierarchy: ``parents[j]`` is joint j's parent, -1 (or None) for a root. Several
/// roots, and joints in any order, are allowed; results keep the given order.
#[pyclass(frozen, module = "vkxform", name = "Skeleton")]
pub struct PySkeleton {
    /// The library's skeleton.
    pub inner: Arc<Skeleton>,
    names: Option<Vec<Option<String>>>,
}

impl PySkeleton {
    /// A skeleton from a parents sequence (-1 or None for roots).
    pub fn from_parents(py: Python<'_>, parents: &Bound<'_, PyAny>) -> PyResult<Skeleton> {
        let mut list: Vec<Option<usize>> = Vec::new();
        for (j, p) in parents
            .try_iter()
            .map_err(|_| {
                invalid(
                    py,
                    "parents",
                    None,
                    "expected a sequence of parent indices (-1 for roots)",
                )
            })?
            .enumerate()
        {
            let p = p?;
            if p.is_none() {
                list.push(None);
                continue;
            }
            let v: i64 = p.extract().map_err(|_| {
                invalid(
                    py,
                    "parents",
                    Some(j),
                    "expected an integer parent index (-1 for a root)",
                )
            })?;
            list.push(match v {
                -1 => None,
                v if v < 0 => return Err(invalid(py, "parents", Some(j), format!("parent {v} is negative"))),
                v => Some(v as usize),
            });
        }
        Skeleton::new(&list).py(py)
    }

    /// Wraps a validated skeleton.
    pub fn wrap(inner: Skeleton, names: Option<Vec<Option<String>>>) -> Self {
        PySkeleton {
            inner: Arc::new(inner),
            names,
        }
    }

    fn parents_vec(&self) -> Vec<i64> {
        self.inner
            .parents()
            .iter()
            .map(|p| p.map_or(-1, |p| p as i64))
            .collect()
    }
}

#[pymethods]
impl PySkeleton {
    /// parents: a sequence of parent indices (-1 or None for roots); names: one per joint
    /// (or None).
    #[new]
    #[pyo3(signature = (parents, names=None))]
    fn new(py: Python<'_>, parents: &Bound<'_, PyAny>, names: Option<Vec<Option<String>>>) -> PyResult<Self> {
        guard(py, || {
            let s = Self::from_parents(py, parents)?;
            if let Some(n) = &names {
                if n.len() != s.len() {
                    return Err(invalid(
                        py,
                        "names",
                        None,
                        format!("{} names for {} joints", n.len(), s.len()),
                    ));
                }
            }
            Ok(Self::wrap(s, names))
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Each joint's parent, -1 for roots (int64).
    #[getter]
    fn parents<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        PyArray1::from_vec(py, self.parents_vec()).into_any()
    }

    /// The joints' names (None where a joint has none), or None.
    #[getter]
    fn names(&self) -> Option<Vec<Option<String>>> {
        self.names.clone()
    }

    /// The order the joints are composed in: by depth, parents first (uint32).
    #[getter]
    fn order<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        PyArray1::from_slice(py, self.inner.order()).into_any()
    }

    /// Number of depth levels.
    #[getter]
    fn depth(&self) -> usize {
        self.inner.depth()
    }

    /// The joints of each depth level, roots first (a list of uint32 arrays).
    #[getter]
    fn levels<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyAny>> {
        (0..)
            .map_while(|l| self.inner.level(l))
            .map(|l| PyArray1::from_slice(py, l).into_any())
            .collect()
    }

    /// The index of the joint named `name`.
    fn index(&self, py: Python<'_>, name: &str) -> PyResult<usize> {
        self.names
            .as_ref()
            .and_then(|n| n.iter().position(|x| x.as_deref() == Some(name)))
            .ok_or_else(|| invalid(py, "name", None, format!("no joint is named {name:?}")))
    }

    fn __repr__(&self) -> String {
        format!(
            "Skeleton(joints={}, depth={})",
            self.inner.len(),
            self.inner.depth()
        )
    }

    /// Pickles as its parents and names.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let s = slf.get();
        let args = PyTuple::new(
            py,
            [
                PyArray1::from_vec(py, s.parents_vec()).into_any(),
                s.names.clone().into_pyobject(py)?.into_any(),
            ],
        )?;
        Ok((slf.get_type().into_any(), args))
    }
}

/// Which skeleton joints deform a mesh and the inverse of each one's bind pose: skin joint k
/// is skinned by ``model[joints[k]] @ inverse_bind[k]`` (glTF's skin).
#[pyclass(frozen, module = "vkxform", name = "Skin")]
pub struct PySkin {
    /// The library's skin.
    pub inner: Arc<Skin>,
    skeleton: Py<PySkeleton>,
}

impl PySkin {
    /// Wraps a validated skin of `skeleton`.
    pub fn wrap(inner: Skin, skeleton: Py<PySkeleton>) -> Self {
        PySkin {
            inner: Arc::new(inner),
            skeleton,
        }
    }
}

#[pymethods]
impl PySkin {
    /// joints: (K,) skeleton joint indices; inverse_bind: (K, 4, 4) matrices used as M @ p.
    #[new]
    fn new(
        py: Python<'_>,
        skeleton: Bound<'_, PySkeleton>,
        joints: &Bound<'_, PyAny>,
        inverse_bind: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        guard(py, || {
            let (jl, j) = read_vec::<u32>(py, joints, "joints")?;
            if jl.len() != 1 {
                return Err(invalid(
                    py,
                    "joints",
                    None,
                    "expected a 1-D array of joint indices",
                ));
            }
            let (ml, m) = read_vec::<Mat4>(py, inverse_bind, "inverse_bind")?;
            if ml.len() != 1 {
                return Err(invalid(py, "inverse_bind", None, "expected (K, 4, 4) matrices"));
            }
            let j: Vec<usize> = j.iter().map(|x| *x as usize).collect();
            let s = Skin::new(&skeleton.get().inner, &j, &m).py(py)?;
            Ok(Self::wrap(s, skeleton.unbind()))
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// The skeleton joint of each skin joint (uint32).
    #[getter]
    fn joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        PyArray1::from_slice(py, self.inner.joints()).into_any()
    }

    /// The inverse bind matrices, (K, 4, 4) used as M @ p (column-major per matrix).
    #[getter]
    fn inverse_bind<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        wrap_vec(py, self.inner.inverse_bind().to_vec(), &[self.inner.len()])
    }

    /// The skeleton.
    #[getter]
    fn skeleton(&self, py: Python<'_>) -> Py<PySkeleton> {
        self.skeleton.clone_ref(py)
    }

    fn __repr__(&self) -> String {
        format!("Skin(joints={})", self.inner.len())
    }

    /// Pickles as its skeleton, joints and inverse bind matrices.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let s = slf.get();
        let args = PyTuple::new(
            py,
            [
                s.skeleton.bind(py).clone().into_any(),
                s.joints(py),
                s.inverse_bind(py)?,
            ],
        )?;
        Ok((slf.get_type().into_any(), args))
    }
}

/// A mesh in its bind pose with up to four joint influences per vertex: positions (V, 3),
/// joint_indices (V, 4) uint8 or uint16 (kept as given), weights (V, 4) (divided by their sum;
/// all zero keeps the bind pose), normals (V, 3) or None. ``joints`` is the number of skin
/// joints the indices point into (a ``Skin``, or an int; default: the largest index + 1).
#[pyclass(frozen, module = "vkxform", name = "SkinnedMesh")]
pub struct PySkinnedMesh {
    /// The library's mesh.
    pub inner: Arc<SkinnedMesh>,
    joints: usize,
}

impl PySkinnedMesh {
    /// Wraps a validated mesh whose influences index `joints` skin joints.
    pub fn wrap(inner: SkinnedMesh, joints: usize) -> Self {
        PySkinnedMesh {
            inner: Arc::new(inner),
            joints,
        }
    }
}

#[pymethods]
impl PySkinnedMesh {
    #[new]
    #[pyo3(signature = (positions, joint_indices, weights, normals=None, joints=None))]
    fn new(
        py: Python<'_>,
        positions: &Bound<'_, PyAny>,
        joint_indices: &Bound<'_, PyAny>,
        weights: &Bound<'_, PyAny>,
        normals: Option<&Bound<'_, PyAny>>,
        joints: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        guard(py, || {
            let (_, p) = read_vec::<Vec3>(py, positions, "positions")?;
            let n = match normals.filter(|n| !n.is_none()) {
                Some(n) => Some(read_vec::<Vec3>(py, n, "normals")?.1),
                None => None,
            };
            let (_, w) = read_vec::<Vec4>(py, weights, "weights")?;
            let bytes = joint_indices
                .cast::<PyUntypedArray>()
                .is_ok_and(|a| a.cast::<numpy::PyArrayDyn<u8>>().is_ok());
            let c = Counters::default();
            let storage = if bytes {
                let h = host_arg(py, joint_indices, "joint_indices", Kind::U8x4, false, &c)?;
                // SAFETY: the kind's type; `h` is alive here.
                JointStorage::U8(unsafe { h.raw().get::<[u8; 4]>() }.to_vec())
            } else {
                let h = host_arg(py, joint_indices, "joint_indices", Kind::U16x4, false, &c)?;
                // SAFETY: as above.
                JointStorage::U16(unsafe { h.raw().get::<[u16; 4]>() }.to_vec())
            };
            let largest = match &storage {
                JointStorage::U8(v) => v.iter().flatten().map(|x| usize::from(*x)).max(),
                JointStorage::U16(v) => v.iter().flatten().map(|x| usize::from(*x)).max(),
            };
            let k = match joints.filter(|j| !j.is_none()) {
                Some(j) => match j.cast::<PySkin>() {
                    Ok(s) => s.get().inner.len(),
                    Err(_) => j.extract::<usize>().map_err(|_| {
                        invalid(py, "joints", None, "expected a Skin or a number of skin joints")
                    })?,
                },
                None => largest.map_or(0, |m| m + 1),
            };
            let mesh = SkinnedMesh::new(p, n, storage, w, k).py(py)?;
            Ok(Self::wrap(mesh, k))
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Bind-pose positions (V, 3) float32.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        wrap_vec(py, self.inner.positions().to_vec(), &[self.inner.len()])
    }

    /// Bind-pose normals (V, 3) float32, or None.
    #[getter]
    fn normals<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.inner
            .normals()
            .map(|n| wrap_vec(py, n.to_vec(), &[n.len()]))
            .transpose()
    }

    /// Joint indices (V, 4), uint8 or uint16 as given.
    #[getter]
    fn joint_indices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let n = self.inner.len();
        Ok(match self.inner.joint_indices() {
            vkxform::JointIndices::U8(v) => PyArray1::from_slice(py, bytemuck::cast_slice::<_, u8>(v))
                .reshape([n, 4])?
                .into_any(),
            vkxform::JointIndices::U16(v) => PyArray1::from_slice(py, bytemuck::cast_slice::<_, u16>(v))
                .reshape([n, 4])?
                .into_any(),
        })
    }

    /// Weights (V, 4) float32, as given.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        wrap_vec(py, self.inner.weights().to_vec(), &[self.inner.len()])
    }

    /// The number of skin joints the indices point into.
    #[getter]
    fn joints(&self) -> usize {
        self.joints
    }

    fn __repr__(&self) -> String {
        format!(
            "SkinnedMesh(vertices={}, normals={}, joints={})",
            self.inner.len(),
            self.inner.normals().is_some(),
            self.joints
        )
    }

    /// Pickles as its arrays.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let s = slf.get();
        let normals = match s.normals(py)? {
            Some(n) => n,
            None => py.None().into_bound(py),
        };
        let args = PyTuple::new(
            py,
            [
                s.positions(py)?,
                s.joint_indices(py)?,
                s.weights(py)?,
                normals,
                s.joints.into_pyobject(py)?.into_any(),
            ],
        )?;
        Ok((slf.get_type().into_any(), args))
    }
}
