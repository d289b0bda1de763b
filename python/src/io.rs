//! `vkxform.io`'s native part: file headers, the identity transcode (LAZ to LAS and back,
//! through the library's codec) and `transform_file`, which does what `vkxform apply` does.

use crate::errors::{file_error, guard, invalid, IntoPy};
use crate::gpu::PyGpu;
use crate::params::dmat4_arg;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};
use vkxform::cpu::coords::exact;
use vkxform::glam::{DMat4, DVec3, Vec3};
use vkxform::io::{
    self, Arithmetic, Chunk, ChunkKind, Coords, FileInfo, Format, FormatError, PlyEncoding, Precision,
    PropertyKind, ReadOptions, Reader, TranscodeError, WriteOptions, Writer,
};
use vkxform::{Gpu, Handedness, LocalOrigin, LocalOriginTransform};

/// Registers the module's functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(inspect, m)?)?;
    m.add_function(wrap_pyfunction!(transcode_file, m)?)?;
    m.add_function(wrap_pyfunction!(transform_file, m)?)?;
    Ok(())
}

/// A file error as its Python exception.
fn format_error(py: Python<'_>, e: FormatError) -> PyErr {
    let message = e.to_string();
    let path = e.path().to_path_buf();
    match e {
        FormatError::Io { source, .. } => file_error(py, "io", message, &path, Some(source.kind())),
        FormatError::Unsupported { .. } => file_error(py, "unsupported", message, &path, None),
        _ => file_error(py, "format", message, &path, None),
    }
}

fn transcode_error<E: std::fmt::Display>(
    py: Python<'_>,
    e: TranscodeError<E>,
    transform: impl FnOnce(E) -> PyErr,
) -> PyErr {
    match e {
        TranscodeError::Format(e) => format_error(py, e),
        TranscodeError::Transform(e) => transform(e),
        TranscodeError::Cancelled => pyo3::exceptions::PyKeyboardInterrupt::new_err("cancelled"),
    }
}

fn format_name(f: Format) -> &'static str {
    match f {
        Format::Ply => "ply",
        Format::Npy => "npy",
        Format::Xyz32 => "xyz32",
        Format::Las => "las",
        Format::Laz => "laz",
        _ => "unknown",
    }
}

fn scalar_name(k: PropertyKind) -> (String, Option<String>) {
    match k {
        PropertyKind::Scalar(t) => (t.name().to_string(), None),
        PropertyKind::List { count, item } => (item.name().to_string(), Some(count.name().to_string())),
    }
}

/// A header as a dict (the fields of `vkxform::io::FileInfo`).
fn info_dict<'py>(py: Python<'py>, i: &FileInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("format", format_name(i.format))?;
    d.set_item("points", i.points)?;
    d.set_item(
        "precision",
        match i.precision {
            Precision::F32 => "float32",
            Precision::F64 => "float64",
        },
    )?;
    d.set_item("has_normals", i.has_normals)?;
    d.set_item("data_offset", i.data_offset)?;
    d.set_item("warnings", i.warnings.clone())?;
    if let Some(p) = &i.ply {
        let ply = PyDict::new(py);
        ply.set_item(
            "encoding",
            match p.encoding {
                PlyEncoding::Ascii => "ascii",
                PlyEncoding::BinaryLittleEndian => "binary_little_endian",
                PlyEncoding::BinaryBigEndian => "binary_big_endian",
            },
        )?;
        let elements = PyList::empty(py);
        for e in &p.elements {
            let props = PyList::empty(py);
            for pr in &e.properties {
                let (item, count) = scalar_name(pr.kind);
                props.append((pr.name.clone(), item, count))?;
            }
            elements.append((e.name.clone(), e.count, props))?;
        }
        ply.set_item("elements", elements)?;
        ply.set_item("comments", p.comments.clone())?;
        ply.set_item("obj_info", p.obj_info.clone())?;
        d.set_item("ply", ply)?;
    }
    if let Some(n) = &i.npy {
        let npy = PyDict::new(py);
        npy.set_item("version", n.version)?;
        npy.set_item("descr", n.descr.clone())?;
        npy.set_item("fortran_order", n.fortran_order)?;
        d.set_item("npy", npy)?;
    }
    if let Some(l) = &i.las {
        let las = PyDict::new(py);
        las.set_item("version", l.version)?;
        las.set_item("point_format", l.point_format)?;
        las.set_item("record_length", l.record_length)?;
        las.set_item("extra_bytes", l.extra_bytes)?;
        las.set_item("compressed", l.compressed)?;
        las.set_item("scale", l.scale.to_vec())?;
        las.set_item("offset", l.offset.to_vec())?;
        las.set_item("min", l.min.to_vec())?;
        las.set_item("max", l.max.to_vec())?;
        las.set_item("crs", l.crs.clone())?;
        las.set_item("copc", l.copc)?;
        d.set_item("las", las)?;
    }
    Ok(d)
}

/// The header of a point file (format by extension), without reading its points.
#[pyfunction]
pub fn inspect<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    guard(py, || {
        let i = crate::fork::detach(py, || io::inspect(&path)).map_err(|e| format_error(py, e))?;
        info_dict(py, &i)
    })
}

/// Copies `src` into `dst` (formats by extension) with the coordinates as they are: LAZ to
/// LAS and back keep every field and record, the library's codec doing the compression.
/// Returns the header written.
#[pyfunction]
#[pyo3(signature = (src, dst, force=false))]
pub fn transcode_file<'py>(
    py: Python<'py>,
    src: PathBuf,
    dst: PathBuf,
    force: bool,
) -> PyResult<Bound<'py, PyDict>> {
    guard(py, || {
        let written = crate::fork::detach(py, || {
            io::transcode_files(
                &src,
                &dst,
                ReadOptions::default(),
                WriteOptions { force },
                |_| Ok::<(), std::convert::Infallible>(()),
                |_, _| {},
            )
        })
        .map_err(|e| transcode_error(py, e, |never| match never {}))?;
        info_dict(py, &written)
    })
}

/// A coordinate conversion of `transform_file`.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Conversion {
    Spherical,
    Cylindrical,
}

fn conversion(py: Python<'_>, name: &str, v: Option<&str>) -> PyResult<Option<Conversion>> {
    match v {
        None => Ok(None),
        Some("spherical") => Ok(Some(Conversion::Spherical)),
        Some("cylindrical") => Ok(Some(Conversion::Cylindrical)),
        Some(other) => Err(invalid(
            py,
            name,
            None,
            format!("expected \"spherical\" or \"cylindrical\", got {other:?}"),
        )),
    }
}

/// What `transform_file` does to each chunk (as `vkxform apply`'s chunk transform).
struct Chunks<'g> {
    gpu: &'g Gpu,
    m: DMat4,
    identity: bool,
    from: Option<Conversion>,
    to: Option<Conversion>,
    f64_path: LocalOriginTransform<'g>,
    widen_f32: bool,
}

impl Chunks<'_> {
    fn convert_f32(&self, c: Conversion, to: bool, p: &mut [Vec3]) -> vkxform::Result<()> {
        match (c, to) {
            (Conversion::Spherical, false) => self.gpu.spherical_to_cartesian_in_place(p),
            (Conversion::Cylindrical, false) => self.gpu.cylindrical_to_cartesian_in_place(p),
            (Conversion::Spherical, true) => self.gpu.cartesian_to_spherical_in_place(p),
            (Conversion::Cylindrical, true) => self.gpu.cartesian_to_cylindrical_in_place(p),
        }
    }

    fn convert_f64(c: Conversion, to: bool, p: &mut [DVec3]) {
        let f = match (c, to) {
            (Conversion::Spherical, false) => exact::from_spherical,
            (Conversion::Cylindrical, false) => exact::from_cylindrical,
            (Conversion::Spherical, true) => exact::to_spherical,
            (Conversion::Cylindrical, true) => exact::to_cylindrical,
        };
        p.iter_mut().for_each(|q| *q = f(*q));
    }

    fn points_f64(&mut self, pos: &mut [DVec3]) -> vkxform::Result<()> {
        if let Some(c) = self.from {
            Self::convert_f64(c, false, pos);
        }
        if !self.identity {
            self.f64_path.apply_in_place(pos)?;
        }
        if let Some(c) = self.to {
            Self::convert_f64(c, true, pos);
        }
        Ok(())
    }

    fn points_f32(&mut self, pos: &mut [[f32; 3]]) -> vkxform::Result<()> {
        if self.widen_f32 {
            let mut wide: Vec<DVec3> = pos.iter().map(|p| Vec3::from_array(*p).as_dvec3()).collect();
            self.points_f64(&mut wide)?;
            for (p, w) in pos.iter_mut().zip(&wide) {
                *p = w.as_vec3().to_array();
            }
            return Ok(());
        }
        let p = bytemuck::cast_slice_mut::<[f32; 3], Vec3>(pos);
        if let Some(c) = self.from {
            self.convert_f32(c, false, p)?;
        }
        if !self.identity {
            self.gpu.transform_points_in_place(&self.m.as_mat4(), p)?;
        }
        if let Some(c) = self.to {
            self.convert_f32(c, true, p)?;
        }
        Ok(())
    }

    fn normals_f32(&self, n: &mut [[f32; 3]]) -> vkxform::Result<()> {
        let v = bytemuck::cast_slice_mut::<[f32; 3], Vec3>(n);
        self.gpu.transform_normals_in_place(&self.m.as_mat4(), v)?;
        for x in v {
            let len = x.length();
            if len > 0.0 {
                *x /= len;
            }
        }
        Ok(())
    }

    fn normals_f64(&self, n: &mut [DVec3]) -> vkxform::Result<()> {
        let mut v: Vec<[f32; 3]> = n.iter().map(|d| d.as_vec3().to_array()).collect();
        self.normals_f32(&mut v)?;
        for (d, s) in n.iter_mut().zip(&v) {
            *d = Vec3::from_array(*s).as_dvec3();
        }
        Ok(())
    }

    fn cameras(&self, p: &mut [DVec3], a: &mut [DVec3]) {
        let (_, rotation, _) = self.m.to_scale_rotation_translation();
        p.iter_mut().for_each(|x| *x = self.m.transform_point3(*x));
        a.iter_mut().for_each(|x| *x = rotation * *x);
    }

    fn chunk(&mut self, chunk: Chunk<'_>) -> vkxform::Result<()> {
        let widen =
            |v: &[[f32; 3]]| -> Vec<DVec3> { v.iter().map(|p| Vec3::from_array(*p).as_dvec3()).collect() };
        match (chunk.kind, chunk.positions) {
            (ChunkKind::Camera, Coords::F32(pos)) => {
                if let Some(Coords::F32(axes)) = chunk.axes {
                    let (mut p, mut a) = (widen(pos), widen(axes));
                    self.cameras(&mut p, &mut a);
                    for (d, s) in pos.iter_mut().zip(&p).chain(axes.iter_mut().zip(&a)) {
                        *d = s.as_vec3().to_array();
                    }
                }
            }
            (ChunkKind::Camera, Coords::F64(pos)) => {
                if let Some(Coords::F64(axes)) = chunk.axes {
                    self.cameras(bytemuck::cast_slice_mut(pos), bytemuck::cast_slice_mut(axes));
                }
            }
            (_, Coords::F32(pos)) => self.points_f32(pos)?,
            (_, Coords::F64(pos)) => self.points_f64(bytemuck::cast_slice_mut::<[f64; 3], DVec3>(pos))?,
        }
        match chunk.normals {
            Some(Coords::F32(n)) => self.normals_f32(n)?,
            Some(Coords::F64(n)) => self.normals_f64(bytemuck::cast_slice_mut(n))?,
            None => {}
        }
        Ok(())
    }
}

/// The local origin of the f64 path: "auto", "none" or three numbers.
fn origin_arg(py: Python<'_>, origin: Option<&Bound<'_, PyAny>>) -> PyResult<Option<LocalOrigin>> {
    let Some(o) = origin.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    if let Ok(s) = o.extract::<String>() {
        return match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(Some(LocalOrigin::Auto)),
            "none" => Ok(Some(LocalOrigin::Zero)),
            _ => Err(invalid(
                py,
                "origin",
                None,
                "expected \"auto\", \"none\" or three numbers",
            )),
        };
    }
    let v: [f64; 3] = o
        .extract()
        .map_err(|_| invalid(py, "origin", None, "expected \"auto\", \"none\" or three numbers"))?;
    if !v.iter().all(|x| x.is_finite()) {
        return Err(invalid(py, "origin", None, "the origin must be finite"));
    }
    Ok(Some(LocalOrigin::At(DVec3::from_array(v))))
}

/// Transforms every point of `src` into `dst` as `vkxform apply` does (see
/// `vkxform.io.transform_file`); returns the header written, with `faces_reversed` and
/// `offset_changed`.
#[pyfunction]
#[pyo3(signature = (gpu, src, dst, matrix=None, origin=None, from_coords=None, to_coords=None, force=false, chunk_points=1_000_000))]
#[allow(clippy::too_many_arguments)]
pub fn transform_file<'py>(
    py: Python<'py>,
    gpu: &PyGpu,
    src: PathBuf,
    dst: PathBuf,
    matrix: Option<&Bound<'py, PyAny>>,
    origin: Option<&Bound<'py, PyAny>>,
    from_coords: Option<&str>,
    to_coords: Option<&str>,
    force: bool,
    chunk_points: usize,
) -> PyResult<Bound<'py, PyDict>> {
    guard(py, || {
        gpu.check(py)?;
        let m = match matrix.filter(|m| !m.is_none()) {
            Some(m) => dmat4_arg(py, m, "matrix")?,
            None => DMat4::IDENTITY,
        };
        if !m.is_finite() || !m.as_mat4().is_finite() {
            return Err(invalid(
                py,
                "matrix",
                None,
                "has an entry that is not finite in f32",
            ));
        }
        vkxform::affine::check_affine(&m.as_mat4(), "matrix", None).py(py)?;
        let origin = origin_arg(py, origin)?;
        let (from, to) = (
            conversion(py, "from_coords", from_coords)?,
            conversion(py, "to_coords", to_coords)?,
        );
        if chunk_points == 0 {
            return Err(invalid(py, "chunk_points", None, "must be at least 1"));
        }
        let read = ReadOptions {
            chunk_points,
            arithmetic: Arithmetic::AsStored,
            cancel: None,
        };
        let g: &Gpu = &gpu.gpu;
        let result = crate::fork::detach(py, || run(g, &src, &dst, m, origin, from, to, force, read));
        match result {
            Ok((written, faces, offset_changed)) => {
                let d = info_dict(py, &written)?;
                d.set_item("faces_reversed", faces)?;
                d.set_item("offset_changed", offset_changed)?;
                Ok(d)
            }
            Err(Failure::Format(e)) => Err(format_error(py, e)),
            Err(Failure::Lib(e)) => Err(crate::errors::to_py(py, e)),
            Err(Failure::Refused(why)) => Err(invalid(py, "src", None, why)),
        }
    })
}

/// Why `transform_file` failed.
enum Failure {
    Format(FormatError),
    Lib(vkxform::Error),
    Refused(String),
}

impl From<FormatError> for Failure {
    fn from(e: FormatError) -> Self {
        Failure::Format(e)
    }
}

impl From<vkxform::Error> for Failure {
    fn from(e: vkxform::Error) -> Self {
        Failure::Lib(e)
    }
}

/// The work of `transform_file`, without the GIL: (header written, faces reversed, whether
/// a LAS offset changed).
#[allow(clippy::too_many_arguments)]
fn run(
    gpu: &Gpu,
    src: &Path,
    dst: &Path,
    m: DMat4,
    origin: Option<LocalOrigin>,
    from: Option<Conversion>,
    to: Option<Conversion>,
    force: bool,
    read: ReadOptions,
) -> Result<(FileInfo, u64, bool), Failure> {
    let out_format = Format::from_path(dst)?;
    let mut reader = Reader::open(src, read)?;
    let header = reader.info().clone();
    if (from.is_some() || to.is_some()) && header.format.is_las() && out_format.is_las() {
        return Err(Failure::Refused(
            "a coordinate conversion would not fit a LAS file's scale and offset: write another format"
                .into(),
        ));
    }
    let has_camera = header
        .ply
        .as_ref()
        .is_some_and(|p| p.elements.iter().any(|e| e.name == "camera"));
    if (from.is_some() || to.is_some()) && header.format == out_format && (header.has_normals || has_camera) {
        return Err(Failure::Refused(
            "a coordinate conversion of a file with normals or a camera pose: write another format".into(),
        ));
    }
    if header.format.is_las() {
        reader.plan_affine(&m)?;
    }
    if header.has_normals && header.format == out_format {
        vkxform::affine::normal_matrix(&m.as_mat4())?;
    }
    let flips = vkxform::axes::handedness(&m.as_mat4()) == Some(Handedness::Left);
    let faces: u64 = header
        .ply
        .as_ref()
        .map(|p| {
            p.elements
                .iter()
                .filter(|e| {
                    e.name == "face"
                        && e.properties
                            .iter()
                            .any(|p| p.name == "vertex_indices" || p.name == "vertex_index")
                })
                .map(|e| e.count)
                .sum()
        })
        .unwrap_or(0);
    let rewind = flips && header.format == out_format && faces > 0;
    reader.reverse_faces(rewind);
    let folder = io::output_folder(dst);
    let _ = io::remove_stale_temps(&folder);
    let mut writer = Writer::create(dst, WriteOptions { force })?;
    io::check_distinct(&reader, &writer)?;
    let mut chunks = Chunks {
        gpu,
        m,
        identity: m == DMat4::IDENTITY,
        from,
        to,
        f64_path: LocalOriginTransform::new(gpu, &m, origin.unwrap_or_default())?,
        widen_f32: matches!(origin, Some(LocalOrigin::Auto | LocalOrigin::At(_))),
    };
    let written =
        io::transcode(reader, &mut writer, |c| chunks.chunk(c), |_, _| {}).map_err(|e| match e {
            TranscodeError::Format(e) => Failure::Format(e),
            TranscodeError::Transform(e) => Failure::Lib(e),
            TranscodeError::Cancelled => Failure::Refused("cancelled".into()),
        })?;
    let offset_changed = match (&header.las, &written.las) {
        (Some(a), Some(b)) => (0..3).any(|k| a.offset[k].to_bits() != b.offset[k].to_bits()),
        _ => false,
    };
    Ok((written, if rewind { faces } else { 0 }, offset_changed))
}
