//! The one dispatcher every operation goes through, and the shape of a table entry.
//!
//! An operation's binding is data ([`Spec`]: its arguments in the library's signature order,
//! each a stream of some [`Kind`] or a parameter of some [`ParamType`], and its output) plus
//! three functions that call the library's forms (`op`, `op_into`, `op_buf`) with the
//! converted arguments ([`Op`]). [`Op::run`] does the rest for every operation alike: it
//! converts the parameters, reads the streams (borrowed or converted once, or device arrays),
//! checks that paired streams have the same leading shape, chooses the host or device form,
//! releases the GIL while the library works, and hands the result to numpy without a copy or
//! writes `out=`. Which precision a call runs in is decided before, in [`crate::table::call`].

pub use crate::call::Call;
use crate::errors::{invalid, IntoPy};
use crate::gpu::PyGpu;
use crate::input::{full, host_arg, is_scalar, np, HostArg};
use crate::kinds::{shape_text, Item, Kind};
use crate::output::{assign, out_array, wrap_vec, OutArray};
use crate::params::{convert, Param, ParamType};
use crate::resident::{Device, GpuArray};
use crate::trs::trs_arg;
use numpy::{PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;
use vkxform::{Gpu, GpuBuffer};

/// How an operation relates its inputs and output (as the library's registry classifies it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OpKind {
    /// One parameter for every element of one stream.
    Uniform,
    /// Its own parameter for every element (a stream of matrices or quaternions).
    PerItem,
    /// Several streams paired element by element.
    ElementWise,
    /// Output generated from constant data (sampling, skinning, clips): its length is not a
    /// stream's.
    Generate,
}

impl OpKind {
    /// The name `vkxform.OPERATIONS` reports.
    pub fn name(self) -> &'static str {
        match self {
            OpKind::Uniform => "uniform",
            OpKind::PerItem => "per_item",
            OpKind::ElementWise => "element_wise",
            OpKind::Generate => "generate",
        }
    }
}

/// One argument of an operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arg {
    /// A stream of elements of a kind.
    S(Kind),
    /// Joint indices, four per vertex, as uint8 or uint16 (kept as given).
    Joints,
    /// Local transforms as translation, rotation and scale arrays.
    Trs,
    /// A parameter.
    P(ParamType),
}

/// What a table entry declares.
#[derive(Debug)]
pub struct Spec {
    /// The library's name of the operation (and the `Gpu` method's).
    pub name: &'static str,
    /// Its kind.
    pub kind: OpKind,
    /// Its family (affine, quat, layouts, interpolate, sample, coords, vectors, axes, f64,
    /// hierarchy, skin, clip).
    pub family: &'static str,
    /// One line on what it does.
    pub summary: &'static str,
    /// The formula, in numpy terms where there are some.
    pub formula: &'static str,
    /// The arguments in the library's signature order.
    pub args: &'static [(&'static str, Arg)],
    /// The output's element type.
    pub output: Kind,
    /// The operation that takes float64 data where this one takes float32 (the f64 path).
    pub f64: Option<&'static str>,
    /// Accuracy against a float64 reference, for the docstring.
    pub accuracy: &'static str,
    /// The outputs of an operation with more than one, `(name, element type)` (empty for one
    /// output, `output`).
    pub outputs: &'static [(&'static str, Kind)],
}

/// The `_buf` form of an entry.
pub type BufForm<O> = fn(&Gpu, &Call, &mut GpuBuffer<'static, O>) -> vkxform::Result<()>;

/// The shape function of a generating entry.
pub type ShapeFn = fn(Python<'_>, &mut Call) -> PyResult<Vec<usize>>;

/// A table entry: the declaration and the calls of the library's forms.
pub struct Op<O: Item> {
    /// The declaration.
    pub spec: Spec,
    /// The plain form: a new `Vec`.
    pub host: fn(&Gpu, &Call) -> vkxform::Result<Vec<O>>,
    /// The `_into` form: into the caller's memory.
    pub into: fn(&Gpu, &Call, &mut [O]) -> vkxform::Result<()>,
    /// The `_buf` form, where there is one: device streams (map operations) or host data
    /// (generating ones) into a device buffer.
    pub buf: Option<BufForm<O>>,
    /// The result's leading shape for generating operations (which may also fill in defaults
    /// that depend on the data, such as the number of instances).
    pub shape: Option<ShapeFn>,
}

/// The Python arguments of one call, in the order of the entry's `args`.
pub struct Given<'py> {
    /// The arguments.
    pub args: Vec<Bound<'py, PyAny>>,
    /// `out=`.
    pub out: Option<Bound<'py, PyAny>>,
    /// `strict=`.
    pub strict: Option<bool>,
    /// The keyword-only arguments of options.
    pub extra: Option<Bound<'py, PyDict>>,
    /// Return float64 although the operation computes in float32.
    pub widen: bool,
}

/// A table entry, whatever its output type.
pub trait Entry: Sync {
    /// The declaration.
    fn spec(&self) -> &Spec;
    /// Runs the operation.
    fn run<'py>(&self, gpu: &PyGpu, py: Python<'py>, given: &Given<'py>) -> PyResult<Bound<'py, PyAny>>;
}

/// A stream argument after reading.
pub(crate) enum Read<'py> {
    Host(HostArg<'py>),
    Dev(Py<GpuArray>),
    /// A number standing for a whole stream, filled once the shape is known.
    Number(Bound<'py, PyAny>),
}

/// A device array argument, checked to be of `kind` and of this `Gpu`.
pub fn dev_arg(
    py: Python<'_>,
    gpu: &PyGpu,
    obj: &Bound<'_, PyAny>,
    name: &str,
    kind: Kind,
) -> PyResult<Option<Py<GpuArray>>> {
    let Ok(a) = obj.cast::<GpuArray>() else {
        return Ok(None);
    };
    let g = a.get();
    g.check(py)?;
    if !Arc::ptr_eq(&g.gpu, &gpu.gpu) {
        return Err(invalid(py, name, None, "this GpuArray belongs to another Gpu"));
    }
    if g.kind != kind {
        return Err(invalid(
            py,
            name,
            None,
            format!(
                "expected a GpuArray of {} elements {}, got one of {} (Gpu.array takes kind=)",
                kind.short(),
                kind.shape_text(),
                g.kind.short()
            ),
        ));
    }
    Ok(Some(a.clone().unbind()))
}

/// Converts the parameters and reads the streams of a call of `spec` (`device`: whether the
/// operation has a device form, so that device arrays stay on the device).
pub(crate) fn read<'py>(
    spec: &Spec,
    device: bool,
    gpu: &PyGpu,
    py: Python<'py>,
    given: &Given<'py>,
    call: &mut Call,
) -> PyResult<Vec<Option<Read<'py>>>> {
    let strict = given.strict.unwrap_or(gpu.strict);
    let n = spec.args.len();
    call.params = (0..n).map(|_| None).collect();
    call.slices = vec![None; n];
    call.bufs = vec![None; n];
    call.trs = (0..n).map(|_| None).collect();
    call.leads = vec![None; n];
    let each = format!("{}_each", spec.name);
    let mut reads: Vec<Option<Read<'py>>> = (0..n).map(|_| None).collect();
    let mut first_stream = true;
    for (i, ((name, arg), obj)) in spec.args.iter().zip(&given.args).enumerate() {
        match arg {
            Arg::P(ty) => {
                let extra = given.extra.as_ref();
                call.params[i] = Some(convert(py, *ty, obj, name, &each, extra)?);
                if let Some(Param::GpuMat4(a)) = &call.params[i] {
                    let a = a.get();
                    a.check(py)?;
                    if !Arc::ptr_eq(&a.gpu, &gpu.gpu) {
                        return Err(invalid(py, name, None, "this GpuArray belongs to another Gpu"));
                    }
                }
            }
            Arg::Trs => {
                let t = trs_arg(py, obj, name)?;
                call.leads[i] = Some(t.1.clone());
                call.trs[i] = Some(t);
            }
            Arg::Joints => {
                let kind = if obj.cast::<numpy::PyArrayDyn<u8>>().is_ok() {
                    Kind::U8x4
                } else {
                    Kind::U16x4
                };
                let h = host_arg(py, obj, name, kind, strict, &gpu.counters)?;
                call.leads[i] = Some(h.lead.clone());
                reads[i] = Some(Read::Host(h));
            }
            Arg::S(kind) => {
                let r = if kind.is_float() && *kind == Kind::F32 && !first_stream && is_scalar(py, obj) {
                    Read::Number(obj.clone())
                } else if let Some(d) = dev_arg(py, gpu, obj, name, *kind)? {
                    if !device || spec.kind == OpKind::Generate {
                        // Constant data of the host forms: read back.
                        let h = GpuArray::numpy(d.bind(py))?;
                        Read::Host(host_arg(py, &h, name, *kind, false, &gpu.counters)?)
                    } else {
                        Read::Dev(d)
                    }
                } else {
                    Read::Host(host_arg(py, obj, name, *kind, strict, &gpu.counters)?)
                };
                if let Read::Host(h) = &r {
                    call.leads[i] = Some(h.lead.clone());
                }
                reads[i] = Some(r);
                first_stream = false;
            }
        }
    }
    Ok(reads)
}

/// The paired streams' common leading shape (map operations).
pub(crate) fn common_lead(
    spec: &Spec,
    py: Python<'_>,
    reads: &[Option<Read<'_>>],
    call: &Call,
) -> PyResult<Vec<usize>> {
    let mut lead: Option<(Vec<usize>, &str)> = None;
    for (i, ((name, arg), r)) in spec.args.iter().zip(reads).enumerate() {
        let l = match (arg, r) {
            (_, Some(Read::Host(h))) => h.lead.clone(),
            (_, Some(Read::Dev(d))) => d.get().lead.clone(),
            (Arg::Trs, _) => call.lead(i).to_vec(),
            _ => continue,
        };
        match &lead {
            None => lead = Some((l, name)),
            Some((first, fname)) => {
                let (n0, n1): (usize, usize) = (first.iter().product(), l.iter().product());
                // Different counts are the library's to report (it names them as every
                // form does); the same count in another shape is caught here.
                if n0 == n1 && *first != l {
                    return Err(invalid(
                        py,
                        name,
                        None,
                        format!(
                            "has leading shape {} but `{fname}` has {}: one element each is paired",
                            shape_text(&l),
                            shape_text(first)
                        ),
                    ));
                }
            }
        }
    }
    Ok(lead.map(|(l, _)| l).unwrap_or_default())
}

/// Fills the streams that numbers stand for, once the result's shape is known.
pub(crate) fn fill_numbers<'py>(
    spec: &Spec,
    py: Python<'py>,
    lead: &[usize],
    reads: &mut [Option<Read<'py>>],
    call: &mut Call,
) -> PyResult<()> {
    for (i, r) in reads.iter_mut().enumerate() {
        if let Some(Read::Number(v)) = r {
            let (name, arg) = spec.args[i];
            let Arg::S(kind) = arg else {
                unreachable!("numbers stand for streams")
            };
            let filled = full(py, name, lead, v, kind)?;
            let h = host_arg(py, &filled, name, kind, false, &Default::default())?;
            call.leads[i] = Some(h.lead.clone());
            *r = Some(Read::Host(h));
        }
    }
    Ok(())
}

impl<O: Item + Device> Entry for Op<O> {
    fn spec(&self) -> &Spec {
        &self.spec
    }

    fn run<'py>(&self, gpu: &PyGpu, py: Python<'py>, given: &Given<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut call = Call::default();
        let mut reads = read(&self.spec, self.buf.is_some(), gpu, py, given, &mut call)?;
        let lead = match self.shape {
            Some(shape) => {
                for (i, r) in reads.iter().enumerate() {
                    if let Some(Read::Host(h)) = r {
                        call.slices[i] = Some(h.raw());
                    }
                }
                shape(py, &mut call)?
            }
            None => common_lead(&self.spec, py, &reads, &call)?,
        };
        fill_numbers(&self.spec, py, &lead, &mut reads, &mut call)?;
        let mut out = given.out.clone();
        if given.widen {
            // Computed in float32, returned (or written) as float64.
            if let Some(o) = &out {
                if o.cast::<GpuArray>().is_ok() {
                    return Err(invalid(
                        py,
                        "out",
                        None,
                        "a float64 result cannot go to a GpuArray",
                    ));
                }
            }
            out = None;
        }
        let out_dev = match &out {
            Some(o) => dev_arg(py, gpu, o, "out", O::KIND)?,
            None => None,
        };
        let any_dev = reads.iter().any(|r| matches!(r, Some(Read::Dev(_))));
        let g = &*gpu.gpu;
        let result = if !any_dev && out_dev.is_none() {
            for (i, r) in reads.iter().enumerate() {
                if let Some(Read::Host(h)) = r {
                    call.slices[i] = Some(h.raw());
                }
            }
            let ranges: Vec<(usize, usize)> = reads
                .iter()
                .filter_map(|r| match r {
                    Some(Read::Host(h)) => h.range(),
                    _ => None,
                })
                .collect();
            let target = match &out {
                None => None,
                Some(o) => Some(out_array(py, o, &lead, O::KIND, &ranges)?),
            };
            let call = &call;
            match target {
                Some(OutArray::Direct(o, raw)) => {
                    crate::fork::detach(py, || {
                        // SAFETY: `o` is alive and writeable, of the result's kind, and
                        // overlaps no input; nothing else in this call touches it.
                        let dst = unsafe { raw.get::<O>() };
                        (self.into)(g, call, dst)
                    })
                    .py(py)?;
                    o
                }
                Some(OutArray::Assign(o)) => {
                    let v = crate::fork::detach(py, || (self.host)(g, call)).py(py)?;
                    assign(&o, &wrap_vec(py, v, &lead)?)?;
                    o
                }
                None => {
                    let v = crate::fork::detach(py, || (self.host)(g, call)).py(py)?;
                    wrap_vec(py, v, &lead)?
                }
            }
        } else {
            self.run_device(gpu, py, call, &reads, lead, out_dev, out.as_ref())?
        };
        if given.widen {
            let wide = result.call_method1("astype", ("float64",))?;
            if let Some(o) = &given.out {
                assign(o, &wide)?;
                return Ok(o.clone());
            }
            return Ok(wide);
        }
        Ok(result)
    }
}

/// The numpy dtype that decides a call's precision: `float64` when any float stream argument
/// is an array (or a list) that numpy promotes with float32 to float64 (float64 itself, and
/// 32- or 64-bit integers), else `float32`. `Rotation` objects and plain numbers do not count.
pub fn promotes_to_f64(py: Python<'_>, spec: &Spec, args: &[Bound<'_, PyAny>]) -> PyResult<bool> {
    let np = np(py)?;
    let f32 = np.getattr("float32")?;
    let f64 = np.getattr("float64")?;
    for ((_, arg), obj) in spec.args.iter().zip(args) {
        let Arg::S(kind) = arg else { continue };
        if !kind.is_float()
            || obj.cast::<GpuArray>().is_ok()
            || crate::input::is_rotation(obj)
            || is_scalar(py, obj)
        {
            continue;
        }
        let dtype = match obj.cast::<PyUntypedArray>() {
            Ok(a) => a.dtype().into_any(),
            Err(_) => match np.call_method1("asarray", (obj,)) {
                Ok(a) => a.getattr("dtype")?,
                Err(_) => continue,
            },
        };
        let r = np.call_method1("result_type", (&f32, dtype));
        if let Ok(r) = r {
            if r.eq(&f64)?
                || r.getattr("kind")?.extract::<String>()? == "f"
                    && r.getattr("itemsize")?.extract::<usize>()? > 8
            {
                return Ok(true);
            }
        }
    }
    Ok(false)
}
