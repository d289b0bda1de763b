//! `vkxform apply`: transform every point of a PLY, NPY, xyz32, LAS or LAZ file on the GPU.
//!
//! The transform options are composed, in command-line order and in f64, into one affine
//! glam `DMat4` (column-vector convention, p' = M p: applying A then B is `B * A`). IN is
//! opened once and streamed through [`io::transcode`] in chunks; each chunk goes through
//! [`ChunkTransform`] (f32 chunks on the device, double chunks through the f64 local-origin
//! path), and the output is written to a temporary file that replaces OUT only on success.

use crate::coords::{parse_axes, parse_origin, ChunkTransform, Conversion};
use crate::device_start::DeviceStart;
use crate::signals::Stop;
use crate::CliResult;
use clap::{ArgMatches, Args};
use glam::{DMat4, DQuat, DVec3, DVec4};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::error::Error;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;
use vkxform::io::{self, Arithmetic, Chunk, ChunkKind, Coords, Format, PlyEncoding, Precision};
use vkxform::io::{ReadOptions, Reader, TranscodeError, WriteOptions, Writer};
use vkxform::Handedness;

/// Shown after the options by `vkxform apply --help`.
const AFTER_HELP: &str = "\
Transforms are applied in the order given on the command line, and each option may be
repeated: `--translate 1,0,0 --scale 2` first moves every point by +1 in x and then
scales it by 2 (x -> 2(x + 1)), while `--scale 2 --translate 1,0,0` gives x -> 2x + 1.
They are composed into one affine matrix in glam's column-vector convention (p' = M p):
applying A then B is M = B * A.

--matrix takes 16 comma-separated numbers:
  * without --row-major they are glam's column-major array (`Mat4::from_cols_array`) of
    the column-vector matrix M: the columns x_axis, y_axis, z_axis, w_axis. The
    translation is numbers 13, 14, 15; numbers 4, 8, 12, 16 must be 0, 0, 0, 1.
    A row-vector matrix (p' = p M, translation in the bottom row, as DirectXMath
    writes it) typed row by row is exactly this array: it needs no flag.
  * with --row-major they are the column-vector matrix M typed row by row, as in
    mathematical notation (M.row(0), M.row(1), M.row(2), M.row(3)); it is transposed
    into glam's form. The translation is numbers 4, 8, 12; numbers 13 to 16 must be
    0, 0, 0, 1. --row-major applies to every --matrix, wherever it is given.
The matrix must be affine (its bottom row 0, 0, 0, 1 within 1e-6) and finite.

--axes FROM:TO converts between axis conventions, in its place among the transforms. Each
side is a preset or a signed list of the reference axes (right-handed, y up, assets facing
+z: glTF's frame) that the convention's x, y and z point along:
  gltf, opengl, maya         right-handed, y up     x,y,z
  blender, 3dsmax, ros, enu  right-handed, z up     x,-z,y
  unity, directx             left-handed, y up      -x,y,z
  unreal                     left-handed, z up      z,-x,y
  ned                        x north, y east, z down  -z,x,-y
e.g. `--axes blender:gltf` maps Blender's (x, y, z) to glTF's (x, z, -y).

Faces: when the composed matrix flips handedness (det < 0: a mirror, a negative scale, a
conversion between a left- and a right-handed convention), the vertex order of every PLY
face is reversed (vertex_indices, and per-corner lists such as texcoord, corner by corner),
so that faces keep pointing outward; the summary says so on stderr. Other elements (e.g.
tristrips) are kept as they are.

Coordinates: --from-spherical / --from-cylindrical read IN's three columns as (r, theta,
phi) / (rho, phi, z) and convert them to x, y, z before the transforms; --to-spherical /
--to-cylindrical write the result's columns that way, after the transforms. Angles are
radians, ISO 80000-2: theta from +z in [0, pi], phi from +x toward +y in (-pi, pi]; the
origin is (0, 0, 0) and the z axis has phi = 0. Elevation (latitude) is pi/2 - theta.
Files with normals or camera poses cannot change coordinates (the normals would no longer
mean anything): those are refused.

Formats, chosen by extension: .ply (ASCII, binary little- or big-endian), .npy ((N, 3)
float arrays, C or Fortran order), .xyz32 (raw little-endian f32 x, y, z), .las (LAS 1.0
to 1.4) and .laz (LASzip-compressed LAS; LAS in, LAZ out and back work). When IN and
OUT have the same format everything else in the file is kept (PLY: header, extra
properties such as colours, faces; NPY: header and memory order); otherwise only the
positions are converted. A PLY `camera` element (a scanner's pose: view_px..view_pz,
x_axis*, y_axis*, z_axis*) moves with the points: the viewpoint as a point, the axes by the
rotation part; one whose pose fields are not all there is left unchanged, with a warning.

LAS and LAZ: x, y, z are computed in f64 (the f64 path below) and re-quantised with the
file's scale, rounding to nearest; every other field of each point record (intensity,
returns, classification and flags, scan angle, GPS time, RGB, NIR, wave packets, extra
bytes) is copied bit for bit, and so are the header, point format, version, VLRs and
EVLRs, but for the bounding box (recomputed) and the offset: the header's box is mapped by
the transform, and when the moved box does not fit the i32 range with the old offset, a
new one (the box's centre rounded to a multiple of 1000 scale steps) is chosen and
reported on stderr. A CRS (GeoTIFF keys, WKT) is kept, with a warning that the transform
may no longer match it. COPC input is written as plain LAS or LAZ (its octree order no
longer holds): its COPC VLR and hierarchy EVLR are dropped, and the output says so. LAS
and LAZ need files (not `-`) and LAS/LAZ output needs LAS/LAZ input.

IN or OUT may be `-`: standard input or output, in the format --format names (default:
the other side's). Streams work for PLY and C-order NPY; xyz32 input and Fortran-order NPY
need a file. IN may be a FIFO; it is read once.
Precision: float files are transformed in f32 on the device. Double files (PLY double, NPY
f8) go through the f64 path: each block of points is taken relative to a local origin in
f64, only the offsets go through the device in f32, and the origin is added back in f64, so
the error follows the offsets, not the coordinates: UTM coordinates (x ~ 637,000 m) keep
their millimetres (below 0.05 mm for tiles of a few hundred metres), and a translation
however large is exact. --origin auto (the default: the centre of each block's bounding
box), --origin X,Y,Z (one origin for everything, e.g. the survey's centre) or --origin none
(the points go through f32 as they are; only the translation stays f64). Giving --origin
for a float file sends it through the f64 path too, rounding the result to f32 once.
Conversions of double files (--to-spherical...) run on the host in f64.
PLY normals (nx, ny, nz) are unit vectors: they are transformed by the inverse transpose
of the matrix's upper 3x3 and then renormalised to unit length (zero normals stay zero),
so with normals the transform must be invertible.

OUT is written to a temporary file (.OUT.PID-N.pointio-tmp) next to it and renamed only
on success: on any error an existing OUT is left untouched. IN is never modified. An
existing OUT keeps its mode and (where permitted) its owner; a read-only OUT is refused
unless --force; an OUT that is a symbolic link is written through: the file it points to
is replaced, the link stays. An OUT that is a directory, FIFO or device is refused.
SIGINT or SIGTERM stops the run: the temporary file is removed and the exit status is 130
or 143. Temporary files that killed runs left in OUT's folder are removed by the next run
(reported on stderr).

Exit status: 0 on success, 1 for bad input, file or transform errors, 2 for usage errors
and when no Vulkan device is usable, 130 or 143 after SIGINT or SIGTERM. The environment variables of `vkxform info`
(VKXFORM_DEVICE, VKXFORM_VALIDATION, VKXFORM_MEMORY_BUDGET, VKXFORM_TIMEOUT_MS) apply.";

/// Arguments of `vkxform apply`.
#[derive(Args)]
#[command(after_long_help = AFTER_HELP)]
pub struct ApplyArgs {
    /// Input file: .ply, .npy, .xyz32, .las or .laz, or `-` for standard input.
    #[arg(value_name = "IN")]
    input: PathBuf,
    /// Output file: .ply, .npy, .xyz32, .las or .laz (may differ from IN's format), or `-`
    /// for standard output.
    #[arg(value_name = "OUT")]
    output: PathBuf,
    /// Format of IN or OUT given as `-`: ply, npy or xyz32 (default: the other side's).
    #[arg(long, value_name = "FMT")]
    format: Option<String>,
    /// Replace OUT even if it is read-only.
    #[arg(long)]
    force: bool,
    /// Apply a 4x4 affine matrix: 16 comma-separated numbers, glam's column-major array
    /// (see --row-major and the notes below).
    #[arg(
        long,
        value_name = "M00,..,M33",
        allow_hyphen_values = true,
        help_heading = "Transforms"
    )]
    matrix: Vec<String>,
    /// Read every --matrix as the column-vector matrix typed row by row (it is transposed).
    #[arg(long, help_heading = "Transforms")]
    row_major: bool,
    /// Translate by x,y,z.
    #[arg(
        long,
        value_name = "X,Y,Z",
        allow_hyphen_values = true,
        help_heading = "Transforms"
    )]
    translate: Vec<String>,
    /// Scale by x,y,z, or by one number in all three axes.
    #[arg(
        long,
        value_name = "X,Y,Z|S",
        allow_hyphen_values = true,
        help_heading = "Transforms"
    )]
    scale: Vec<String>,
    /// Rotate about the axis x,y,z (normalised) by the --angle that must follow it.
    #[arg(
        long,
        value_name = "X,Y,Z",
        allow_hyphen_values = true,
        help_heading = "Transforms"
    )]
    rotate_axis: Vec<String>,
    /// Angle in degrees of the preceding --rotate-axis (counter-clockwise about the axis).
    #[arg(
        long,
        value_name = "DEG",
        allow_hyphen_values = true,
        help_heading = "Transforms"
    )]
    angle: Vec<String>,
    /// Rotate by the quaternion x,y,z,w (normalised; must not be zero).
    #[arg(
        long,
        value_name = "X,Y,Z,W",
        allow_hyphen_values = true,
        help_heading = "Transforms"
    )]
    quat: Vec<String>,
    /// Convert between axis conventions: presets (gltf, blender, unity, unreal, ros, ...) or
    /// signed lists such as x,-z,y (see below).
    #[arg(
        long,
        value_name = "FROM:TO",
        allow_hyphen_values = true,
        help_heading = "Transforms"
    )]
    axes: Vec<String>,
    /// Read IN's columns as spherical (r, theta, phi), converted to x, y, z first.
    #[arg(long, help_heading = "Coordinates", conflicts_with = "from_cylindrical")]
    from_spherical: bool,
    /// Read IN's columns as cylindrical (rho, phi, z), converted to x, y, z first.
    #[arg(long, help_heading = "Coordinates")]
    from_cylindrical: bool,
    /// Write OUT's columns as spherical (r, theta, phi), after the transforms.
    #[arg(long, help_heading = "Coordinates", conflicts_with = "to_cylindrical")]
    to_spherical: bool,
    /// Write OUT's columns as cylindrical (rho, phi, z), after the transforms.
    #[arg(long, help_heading = "Coordinates")]
    to_cylindrical: bool,
    /// Local origin of the f64 path for double files: auto (each block's centre, the
    /// default), X,Y,Z, or none.
    #[arg(
        long,
        value_name = "auto|X,Y,Z|none",
        allow_hyphen_values = true,
        help_heading = "Coordinates"
    )]
    origin: Option<String>,
    /// Device selector (index or name substring) instead of VKXFORM_DEVICE.
    #[arg(long, value_name = "SEL")]
    device: Option<String>,
    /// Points per chunk: how many are read, transformed and written at a time.
    #[arg(long, value_name = "N", default_value_t = 1_000_000,
          value_parser = clap::value_parser!(u64).range(1..))]
    chunk: u64,
    /// No progress bar (it is also hidden when stderr is not a terminal).
    #[arg(long, short)]
    quiet: bool,
}

/// One transform option, as given on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Matrix,
    Translate,
    Scale,
    RotateAxis,
    Angle,
    Quat,
    Axes,
}

impl Kind {
    const ALL: [Kind; 7] = [
        Kind::Matrix,
        Kind::Translate,
        Kind::Scale,
        Kind::RotateAxis,
        Kind::Angle,
        Kind::Quat,
        Kind::Axes,
    ];

    /// The clap argument id.
    fn id(self) -> &'static str {
        match self {
            Kind::Matrix => "matrix",
            Kind::Translate => "translate",
            Kind::Scale => "scale",
            Kind::RotateAxis => "rotate_axis",
            Kind::Angle => "angle",
            Kind::Quat => "quat",
            Kind::Axes => "axes",
        }
    }

    /// The option as the user types it.
    fn flag(self) -> &'static str {
        match self {
            Kind::Matrix => "--matrix",
            Kind::Translate => "--translate",
            Kind::Scale => "--scale",
            Kind::RotateAxis => "--rotate-axis",
            Kind::Angle => "--angle",
            Kind::Quat => "--quat",
            Kind::Axes => "--axes",
        }
    }
}

/// The transform options in command-line order, recovered from clap's argument indices.
fn ordered_ops(matches: &ArgMatches) -> Vec<(Kind, String)> {
    let mut ops: Vec<(usize, Kind, String)> = Vec::new();
    for kind in Kind::ALL {
        if let (Some(idx), Some(vals)) = (
            matches.indices_of(kind.id()),
            matches.get_many::<String>(kind.id()),
        ) {
            ops.extend(idx.zip(vals).map(|(i, v)| (i, kind, v.clone())));
        }
    }
    ops.sort_by_key(|op| op.0);
    ops.into_iter().map(|(_, k, v)| (k, v)).collect()
}

/// Parses a comma-separated list of finite numbers within the f32 range whose length is one
/// of `counts`, kept in f64 (the transform is composed in f64).
fn numbers(flag: &str, value: &str, counts: &[usize], what: &str) -> Result<Vec<f64>, String> {
    if value.starts_with("--") {
        // The values accept a leading `-` (negative numbers), so a forgotten value takes the
        // next option as its value.
        return Err(format!("{flag}: expected a value, found the option `{value}`"));
    }
    let parts: Vec<&str> = value.split(',').map(str::trim).collect();
    if !counts.contains(&parts.len()) {
        return Err(format!(
            "{flag} `{value}`: expected {what}, found {} number(s)",
            parts.len()
        ));
    }
    parts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let n = i + 1;
            let v: f64 = p
                .parse()
                .map_err(|_| format!("{flag} `{value}`: number {n} `{p}` is not a number"))?;
            if !v.is_finite() {
                return Err(format!("{flag} `{value}`: number {n} `{p}` is not finite"));
            }
            if !(v as f32).is_finite() {
                return Err(format!(
                    "{flag} `{value}`: number {n} `{p}` is outside the f32 range"
                ));
            }
            Ok(v)
        })
        .collect()
}

/// Parses a `--matrix` value into glam's column-vector matrix, checking that it is affine.
fn parse_matrix(value: &str, row_major: bool) -> Result<DMat4, String> {
    let v = numbers("--matrix", value, &[16], "16 comma-separated numbers")?;
    let mut a = [0f64; 16];
    a.copy_from_slice(&v);
    let m = if row_major {
        DMat4::from_cols_array(&a).transpose()
    } else {
        DMat4::from_cols_array(&a)
    };
    let bottom = m.row(3);
    if !bottom.abs_diff_eq(DVec4::W, f64::from(vkxform::AFFINE_TOLERANCE)) {
        let (which, form) = if row_major {
            ("numbers 13, 14, 15, 16", "with --row-major, the last row")
        } else {
            (
                "numbers 4, 8, 12, 16",
                "column-major, the last entry of each column",
            )
        };
        return Err(format!(
            "--matrix `{value}`: matrix is not affine: {which} ({form}) are {}, {}, {}, {}, \
             expected 0, 0, 0, 1 (projective matrices are not supported)",
            bottom.x, bottom.y, bottom.z, bottom.w
        ));
    }
    // Within tolerance: make the bottom row exact so that composing cannot drift.
    Ok(DMat4::from_cols(
        m.x_axis.truncate().extend(0.0),
        m.y_axis.truncate().extend(0.0),
        m.z_axis.truncate().extend(0.0),
        m.w_axis.truncate().extend(1.0),
    ))
}

/// A unit vector from x,y,z (`flag` names the option in errors).
fn unit_axis(flag: &str, value: &str) -> Result<DVec3, String> {
    let v = numbers(flag, value, &[3], "3 comma-separated numbers x,y,z")?;
    let d = DVec3::new(v[0], v[1], v[2]);
    if d == DVec3::ZERO {
        return Err(format!("{flag} `{value}`: the axis is zero"));
    }
    Ok(d.normalize())
}

/// Composes the transform options, in command-line order, into one affine matrix in f64.
/// No option is an error unless `conversions` (a change of coordinates alone is a job).
fn compose(ops: &[(Kind, String)], row_major: bool, conversions: bool) -> Result<DMat4, String> {
    if ops.is_empty() && !conversions {
        return Err(
            "no transform given: expected at least one of --matrix, --translate, --scale, \
                    --rotate-axis with --angle, --quat, --axes, or a coordinate conversion \
                    (--to-spherical...)"
                .to_string(),
        );
    }
    let mut m = DMat4::IDENTITY;
    let mut i = 0;
    while i < ops.len() {
        let (kind, value) = (ops[i].0, ops[i].1.as_str());
        let step = match kind {
            Kind::Matrix => parse_matrix(value, row_major)?,
            Kind::Translate => {
                let v = numbers(kind.flag(), value, &[3], "3 comma-separated numbers x,y,z")?;
                DMat4::from_translation(DVec3::new(v[0], v[1], v[2]))
            }
            Kind::Scale => {
                let v = numbers(
                    kind.flag(),
                    value,
                    &[1, 3],
                    "3 comma-separated numbers x,y,z or one number",
                )?;
                let s = if v.len() == 1 {
                    DVec3::splat(v[0])
                } else {
                    DVec3::new(v[0], v[1], v[2])
                };
                DMat4::from_scale(s)
            }
            Kind::RotateAxis => {
                let axis = unit_axis(kind.flag(), value)?;
                let Some((Kind::Angle, angle)) = ops.get(i + 1) else {
                    return Err(format!(
                        "--rotate-axis `{value}` is not followed by --angle DEG: expected \
                         `--rotate-axis X,Y,Z --angle DEG`"
                    ));
                };
                let deg = numbers("--angle", angle, &[1], "one number (degrees)")?[0];
                i += 1;
                DMat4::from_axis_angle(axis, deg.to_radians())
            }
            Kind::Angle => {
                return Err(format!(
                    "--angle `{value}` does not follow a --rotate-axis: expected \
                     `--rotate-axis X,Y,Z --angle DEG`"
                ))
            }
            Kind::Quat => {
                let v = numbers(kind.flag(), value, &[4], "4 comma-separated numbers x,y,z,w")?;
                let q = DQuat::from_xyzw(v[0], v[1], v[2], v[3]);
                if q.length_squared() == 0.0 {
                    return Err(format!(
                        "--quat `{value}`: the quaternion is zero, expected a rotation \
                         (any non-zero length; it is normalised)"
                    ));
                }
                DMat4::from_quat(q.normalize())
            }
            Kind::Axes => parse_axes(value)?.to_dmat4(),
        };
        m = step * m;
        i += 1;
    }
    if !m.is_finite() || !m.as_mat4().is_finite() {
        return Err("the composed transform overflows f32 (an entry is infinite or NaN)".to_string());
    }
    Ok(m)
}

/// How the output line names a format.
fn format_name(info: &io::FileInfo) -> String {
    if let Some(las) = &info.las {
        return las.to_string();
    }
    match (info.format, info.ply.as_ref().map(|p| p.encoding)) {
        (Format::Ply, Some(PlyEncoding::Ascii)) => "PLY ascii",
        (Format::Ply, Some(PlyEncoding::BinaryBigEndian)) => "PLY binary big-endian",
        (Format::Ply, _) => "PLY binary little-endian",
        (Format::Npy, _) => "NPY",
        (Format::Xyz32, _) => "xyz32",
        _ => "point file",
    }
    .to_string()
}

/// The progress bar on stderr, or a hidden one.
fn progress_bar(total: u64, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template("{wide_bar} {human_pos}/{human_len} points  {rate}  ETA {eta}")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = write!(w, "{:.2} M points/s", s.per_sec() / 1e6);
        });
    bar.set_style(style);
    bar
}

/// Whether `p` is `-`: standard input or output.
fn is_dash(p: &Path) -> bool {
    p.as_os_str() == "-"
}

/// The format of IN or OUT: by extension, or `--format` (else the other side's) for `-`.
fn format_of(p: &Path, flag: Option<&str>, other: &Path) -> CliResult<Format> {
    if !is_dash(p) {
        return Ok(Format::from_path(p)?);
    }
    match flag {
        Some(f) => Ok(Format::from_path(Path::new(&format!("-.{f}")))
            .map_err(|_| format!("--format `{f}`: expected ply, npy, xyz32, las or laz"))?),
        None if !is_dash(other) => Ok(Format::from_path(other)?),
        None => Err("IN and OUT are both `-`: name their format with --format ply|npy|xyz32".into()),
    }
}

/// Opens the output: standard output, or OUT after removing what killed runs left beside it.
fn open_writer(args: &ApplyArgs, format: Format) -> CliResult<Writer> {
    if is_dash(&args.output) {
        return Ok(Writer::stdout(format));
    }
    let folder = io::output_folder(&args.output);
    // A folder that cannot be listed fails below, when the temporary file is created.
    for stale in io::remove_stale_temps(&folder).unwrap_or_default() {
        eprintln!(
            "vkxform: removed {}, left by a run that no longer exists",
            stale.display()
        );
    }
    Ok(Writer::create(&args.output, WriteOptions { force: args.force })?)
}

/// The coordinate conversions asked for: (before the transforms, after them).
fn conversions(args: &ApplyArgs) -> (Option<Conversion>, Option<Conversion>) {
    let from = if args.from_spherical {
        Some(Conversion::FromSpherical)
    } else {
        args.from_cylindrical.then_some(Conversion::FromCylindrical)
    };
    let to = if args.to_spherical {
        Some(Conversion::ToSpherical)
    } else {
        args.to_cylindrical.then_some(Conversion::ToCylindrical)
    };
    (from, to)
}

/// Refuses a change of coordinates of a file whose normals or camera poses would be written.
fn check_conversions(args: &ApplyArgs, header: &io::FileInfo, out_format: Format) -> CliResult {
    let (from, to) = conversions(args);
    let Some(c) = from.or(to) else { return Ok(()) };
    if header.format.is_las() && out_format.is_las() {
        return Err(format!(
            "{}: {} changes the coordinates of the points, but LAS and LAZ keep the file's \
             scale and offset, which would no longer fit them; write another format",
            args.input.display(),
            c.flag()
        )
        .into());
    }
    let has_camera = header
        .ply
        .as_ref()
        .is_some_and(|p| p.elements.iter().any(|e| e.name == "camera"));
    if header.format == out_format && (header.has_normals || has_camera) {
        let what = if header.has_normals {
            "normals (nx, ny, nz)"
        } else {
            "a camera pose"
        };
        return Err(format!(
            "{}: {} changes the coordinates of the points, but the file has {what}, which \
             would no longer match them; write another format (only positions are kept) or \
             remove them",
            args.input.display(),
            c.flag()
        )
        .into());
    }
    Ok(())
}

/// PLY elements whose winding the transform reverses (`face`) and keeps (others with a
/// `vertex_indices` list, e.g. `tristrips`).
fn winding_elements(header: &io::FileInfo) -> (u64, Vec<String>) {
    let Some(ply) = header.ply.as_ref() else {
        return (0, Vec::new());
    };
    let mut faces = 0;
    let mut kept = Vec::new();
    for e in &ply.elements {
        let corners = e
            .properties
            .iter()
            .any(|p| p.name == "vertex_indices" || p.name == "vertex_index");
        if corners && e.name == "face" {
            faces += e.count;
        } else if corners {
            kept.push(e.name.clone());
        }
    }
    (faces, kept)
}

/// Says on stderr which offsets of a LAS or LAZ output changed, and why.
fn report_offset(old: &io::LasInfo, new: &io::LasInfo) {
    let changed: Vec<String> = (0..3)
        .filter(|&k| old.offset[k].to_bits() != new.offset[k].to_bits())
        .map(|k| format!("{} {} (was {})", ["x", "y", "z"][k], new.offset[k], old.offset[k]))
        .collect();
    if changed.is_empty() {
        return;
    }
    eprintln!(
        "vkxform: new LAS offset {}: the transformed points would not fit the i32 range of the \
         scale with the old one",
        changed.join(", ")
    );
}

/// Runs `vkxform apply`; `matches` are the subcommand's, for the order of the options.
pub fn run(args: &ApplyArgs, matches: &ArgMatches) -> CliResult {
    let (from, to) = conversions(args);
    let m = compose(
        &ordered_ops(matches),
        args.row_major,
        from.is_some() || to.is_some(),
    )?;
    let origin = args.origin.as_deref().map(parse_origin).transpose()?;
    let in_format = format_of(&args.input, args.format.as_deref(), &args.output)?;
    let out_format = format_of(&args.output, args.format.as_deref(), &args.input)?;
    let stop = Stop::install()?;
    // The device starts on its own thread while the header is read and the output planned.
    let device = crate::gpu_options(args.device.as_deref()).map(DeviceStart::spawn);
    let read = ReadOptions {
        chunk_points: usize::try_from(args.chunk).unwrap_or(usize::MAX),
        // Doubles stay doubles: they go through the f64 path.
        arithmetic: Arithmetic::AsStored,
        cancel: Some(stop.flag.clone()),
    };
    // IN is opened once (a FIFO could not be opened twice); header errors come before Vulkan.
    let mut reader = if is_dash(&args.input) {
        Reader::stdin(in_format, read)?
    } else {
        Reader::open(&args.input, read)?
    };
    let header = reader.info().clone();
    for w in &header.warnings {
        eprintln!("vkxform: warning: {w}");
    }
    check_conversions(args, &header, out_format)?;
    if header.format.is_las() {
        // The output's offset is chosen before the first point is written.
        reader.plan_affine(&m)?;
    }
    if header.has_normals && header.format == out_format {
        vkxform::affine::normal_matrix(&m.as_mat4()).map_err(|e| {
            format!(
                "{}: the file has normals, but the transform cannot map them: {e}",
                args.input.display()
            )
        })?;
    }
    // A mirroring transform turns faces inside out unless their winding is reversed.
    let flips = vkxform::axes::handedness(&m.as_mat4()) == Some(Handedness::Left);
    let (faces, kept) = winding_elements(&header);
    let rewind = flips && header.format == out_format && faces > 0;
    reader.reverse_faces(rewind);
    for name in kept.iter().filter(|_| flips && header.format == out_format) {
        eprintln!(
            "vkxform: warning: the transform flips handedness, but element `{name}` keeps its \
             vertex order (only `face` is re-wound)"
        );
    }
    let mut writer = open_writer(args, out_format)?;
    io::check_distinct(&reader, &writer)?;

    let gpu = device?.wait()?;
    let mut chunks = ChunkTransform::new(&gpu, m, from, to, origin)?;

    let bar = progress_bar(header.points, args.quiet);
    let start = Instant::now();
    let transform = |chunk: Chunk<'_>| -> Result<(), Box<dyn Error + Send + Sync>> {
        match (chunk.kind, chunk.positions) {
            (ChunkKind::Camera, Coords::F32(pos)) => {
                if let Some(Coords::F32(axes)) = chunk.axes {
                    chunks.cameras_f32(pos, axes);
                }
            }
            (ChunkKind::Camera, Coords::F64(pos)) => {
                if let Some(Coords::F64(axes)) = chunk.axes {
                    chunks.cameras_f64(bytemuck::cast_slice_mut(pos), bytemuck::cast_slice_mut(axes));
                }
            }
            (_, Coords::F32(pos)) => chunks.points_f32(pos)?,
            (_, Coords::F64(pos)) => chunks.points_f64(bytemuck::cast_slice_mut::<[f64; 3], DVec3>(pos))?,
        }
        match chunk.normals {
            Some(Coords::F32(n)) => chunks.normals_f32(n)?,
            Some(Coords::F64(n)) => chunks.normals_f64(bytemuck::cast_slice_mut(n))?,
            None => {}
        }
        // Empty when validation is off.
        let errors = gpu.validation_errors();
        if let Some(first) = errors.first() {
            return Err(format!(
                "the Vulkan validation layer reported {} error(s), the first: {}",
                errors.len(),
                first.text
            )
            .into());
        }
        Ok(())
    };
    let result = io::transcode(reader, &mut writer, transform, |done, total| {
        bar.set_length(total);
        bar.set_position(done);
    });
    bar.finish_and_clear();
    let written = result.map_err(|e| -> Box<dyn Error + Send + Sync> {
        match e {
            TranscodeError::Format(e) => Box::new(e),
            // The transform's own error, unwrapped so that main can still find a
            // `vkxform::Error` (and exit with 2 for `NoDevice`).
            TranscodeError::Transform(e) => e,
            TranscodeError::Cancelled => Box::new(stop.interrupted()),
        }
    })?;
    if let (Some(old), Some(new)) = (&header.las, &written.las) {
        report_offset(old, new);
    }
    if rewind {
        eprintln!(
            "vkxform: the transform flips handedness (det < 0): the vertex order of {faces} \
             face(s) was reversed so that they keep pointing outward"
        );
    }
    let precision = match written.precision {
        Precision::F32 => "f32",
        Precision::F64 => "f64",
    };
    let line = format!(
        "wrote {}: {} points ({}, {precision}) in {:.3} s",
        args.output.display(),
        written.points,
        format_name(&written),
        start.elapsed().as_secs_f64()
    );
    // Standard output carries the data when OUT is `-`.
    if is_dash(&args.output) {
        eprintln!("{line}");
    } else {
        println!("{line}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ops(list: &[(Kind, &str)]) -> Vec<(Kind, String)> {
        list.iter().map(|&(k, v)| (k, v.to_string())).collect()
    }

    #[test]
    fn order_is_kept() {
        let a = compose(
            &ops(&[(Kind::Translate, "1,0,0"), (Kind::Scale, "2")]),
            false,
            false,
        )
        .unwrap();
        let b = compose(
            &ops(&[(Kind::Scale, "2"), (Kind::Translate, "1,0,0")]),
            false,
            false,
        )
        .unwrap();
        assert_eq!(a.transform_point3(DVec3::ZERO), DVec3::new(2.0, 0.0, 0.0));
        assert_eq!(b.transform_point3(DVec3::ZERO), DVec3::new(1.0, 0.0, 0.0));
        // --axes composes in its place: a mirror, then the translation in the new axes.
        let c = compose(
            &ops(&[(Kind::Axes, "gltf:unity"), (Kind::Translate, "1,0,0")]),
            false,
            false,
        )
        .unwrap();
        assert_eq!(
            c.transform_point3(DVec3::new(3.0, 2.0, 1.0)),
            DVec3::new(-2.0, 2.0, 1.0)
        );
        // Composed in f64: a UTM-sized translation stays exact.
        let t = compose(&ops(&[(Kind::Translate, "-637000.123,0,0")]), false, false).unwrap();
        assert_eq!(t.w_axis.x, -637_000.123);
    }

    #[test]
    fn row_major_is_the_transpose() {
        let cols = "1,0,0,0, 0,1,0,0, 0,0,1,0, 5,6,7,1";
        let rows = "1,0,0,5, 0,1,0,6, 0,0,1,7, 0,0,0,1";
        let a = parse_matrix(cols, false).unwrap();
        let b = parse_matrix(rows, true).unwrap();
        assert_eq!(a, b);
        assert_eq!(a, DMat4::from_translation(DVec3::new(5.0, 6.0, 7.0)));
        assert!(parse_matrix(rows, false).unwrap_err().contains("not affine"));
        assert!(parse_matrix(cols, true).unwrap_err().contains("not affine"));
    }

    #[test]
    fn bad_values_are_named() {
        let e = numbers("--translate", "1,x,3", &[3], "3").unwrap_err();
        assert!(e.contains("--translate") && e.contains("`x`"), "{e}");
        let e = numbers("--scale", "1e39", &[1], "1").unwrap_err();
        assert!(e.contains("f32 range"), "{e}");
        let e = numbers("--scale", "nan", &[1], "1").unwrap_err();
        assert!(e.contains("not finite"), "{e}");
        let e = compose(&ops(&[(Kind::Angle, "90")]), false, false).unwrap_err();
        assert!(e.contains("--angle"), "{e}");
        let e = compose(&ops(&[(Kind::RotateAxis, "0,0,1")]), false, false).unwrap_err();
        assert!(e.contains("--angle"), "{e}");
        let e = compose(
            &ops(&[(Kind::RotateAxis, "0,0,0"), (Kind::Angle, "9")]),
            false,
            false,
        )
        .unwrap_err();
        assert!(e.contains("zero"), "{e}");
        let e = compose(&ops(&[(Kind::Quat, "0,0,0,0")]), false, false).unwrap_err();
        assert!(e.contains("zero"), "{e}");
        let e = compose(&ops(&[(Kind::Axes, "gltf")]), false, false).unwrap_err();
        assert!(e.contains("--axes") && e.contains("FROM:TO"), "{e}");
        assert!(compose(&[], false, false).unwrap_err().contains("no transform"));
        assert_eq!(compose(&[], false, true), Ok(DMat4::IDENTITY));
    }
}
