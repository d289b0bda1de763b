//! `vkxform apply`: transform every point of a PLY, NPY or xyz32 file on the GPU.
//!
//! The transform options are composed, in command-line order, into one affine glam `Mat4`
//! (column-vector convention, p' = M p: applying A then B is `B * A`). IN is opened once and
//! streamed through [`io::transcode`] in chunks; each chunk's positions (and PLY normals) are
//! transformed on the device, a PLY camera pose on the CPU, and the output is written to a
//! temporary file that replaces OUT only on success.

use crate::signals::Stop;
use crate::CliResult;
use clap::{ArgMatches, Args};
use glam::{Mat4, Quat, Vec3, Vec4};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::error::Error;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;
use vkxform::io::{self, Arithmetic, Chunk, ChunkKind, Coords, Format, PlyEncoding, Precision};
use vkxform::io::{ReadOptions, Reader, TranscodeError, WriteOptions, Writer};
use vkxform::Gpu;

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

Formats, chosen by extension: .ply (ASCII, binary little- or big-endian), .npy ((N, 3)
float arrays, C or Fortran order) and .xyz32 (raw little-endian f32 x, y, z). When IN and
OUT have the same format everything else in the file is kept (PLY: header, extra
properties such as colours, faces; NPY: header and memory order); otherwise only the
positions are converted. A PLY `camera` element (a scanner's pose: view_px..view_pz,
x_axis*, y_axis*, z_axis*) moves with the points: the viewpoint as a point, the axes by the
rotation part; one whose pose fields are not all there is left unchanged, with a warning.

IN or OUT may be `-`: standard input or output, in the format --format names (default:
the other side's). Streams work for PLY and C-order NPY; xyz32 input and Fortran-order NPY
need a file. IN may be a FIFO; it is read once.
The arithmetic is f32: double-precision files (PLY double, NPY f8) are read into f32,
transformed and written back as double, so they keep about 7 significant digits, and
values beyond the f32 range (magnitude above about 3.4e38) are rejected.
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
    /// Input file: .ply, .npy or .xyz32, or `-` for standard input.
    #[arg(value_name = "IN")]
    input: PathBuf,
    /// Output file: .ply, .npy or .xyz32 (may differ from IN's format), or `-` for
    /// standard output.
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
}

impl Kind {
    const ALL: [Kind; 6] = [
        Kind::Matrix,
        Kind::Translate,
        Kind::Scale,
        Kind::RotateAxis,
        Kind::Angle,
        Kind::Quat,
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

/// Parses a comma-separated list of finite f32 numbers whose length is one of `counts`.
fn numbers(flag: &str, value: &str, counts: &[usize], what: &str) -> Result<Vec<f32>, String> {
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
            let f = v as f32;
            if !f.is_finite() {
                return Err(format!(
                    "{flag} `{value}`: number {n} `{p}` is outside the f32 range"
                ));
            }
            Ok(f)
        })
        .collect()
}

/// Parses a `--matrix` value into glam's column-vector matrix, checking that it is affine.
fn parse_matrix(value: &str, row_major: bool) -> Result<Mat4, String> {
    let v = numbers("--matrix", value, &[16], "16 comma-separated numbers")?;
    let mut a = [0f32; 16];
    a.copy_from_slice(&v);
    let m = if row_major {
        Mat4::from_cols_array(&a).transpose()
    } else {
        Mat4::from_cols_array(&a)
    };
    let bottom = m.row(3);
    if !bottom.abs_diff_eq(Vec4::W, vkxform::AFFINE_TOLERANCE) {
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
    Ok(Mat4::from_cols(
        m.x_axis.truncate().extend(0.0),
        m.y_axis.truncate().extend(0.0),
        m.z_axis.truncate().extend(0.0),
        m.w_axis.truncate().extend(1.0),
    ))
}

/// A unit vector from x,y,z (`flag` names the option in errors).
fn unit_axis(flag: &str, value: &str) -> Result<Vec3, String> {
    let v = numbers(flag, value, &[3], "3 comma-separated numbers x,y,z")?;
    let d = [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])];
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if len == 0.0 {
        return Err(format!("{flag} `{value}`: the axis is zero"));
    }
    Ok(Vec3::new(
        (d[0] / len) as f32,
        (d[1] / len) as f32,
        (d[2] / len) as f32,
    ))
}

/// Composes the transform options, in command-line order, into one affine matrix.
fn compose(ops: &[(Kind, String)], row_major: bool) -> Result<Mat4, String> {
    if ops.is_empty() {
        return Err(
            "no transform given: expected at least one of --matrix, --translate, --scale, \
                    --rotate-axis with --angle, --quat"
                .to_string(),
        );
    }
    let mut m = Mat4::IDENTITY;
    let mut i = 0;
    while i < ops.len() {
        let (kind, value) = (ops[i].0, ops[i].1.as_str());
        let step = match kind {
            Kind::Matrix => parse_matrix(value, row_major)?,
            Kind::Translate => {
                let v = numbers(kind.flag(), value, &[3], "3 comma-separated numbers x,y,z")?;
                Mat4::from_translation(Vec3::new(v[0], v[1], v[2]))
            }
            Kind::Scale => {
                let v = numbers(
                    kind.flag(),
                    value,
                    &[1, 3],
                    "3 comma-separated numbers x,y,z or one number",
                )?;
                let s = if v.len() == 1 {
                    Vec3::splat(v[0])
                } else {
                    Vec3::new(v[0], v[1], v[2])
                };
                Mat4::from_scale(s)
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
                Mat4::from_axis_angle(axis, f64::from(deg).to_radians() as f32)
            }
            Kind::Angle => {
                return Err(format!(
                    "--angle `{value}` does not follow a --rotate-axis: expected \
                     `--rotate-axis X,Y,Z --angle DEG`"
                ))
            }
            Kind::Quat => {
                let v = numbers(kind.flag(), value, &[4], "4 comma-separated numbers x,y,z,w")?;
                let d: Vec<f64> = v.iter().map(|&x| f64::from(x)).collect();
                let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
                if len == 0.0 {
                    return Err(format!(
                        "--quat `{value}`: the quaternion is zero, expected a rotation \
                         (any non-zero length; it is normalised)"
                    ));
                }
                let q = Quat::from_xyzw(
                    (d[0] / len) as f32,
                    (d[1] / len) as f32,
                    (d[2] / len) as f32,
                    (d[3] / len) as f32,
                );
                Mat4::from_quat(q)
            }
        };
        m = step * m;
        i += 1;
    }
    if !m.is_finite() {
        return Err("the composed transform overflows f32 (an entry is infinite or NaN)".to_string());
    }
    Ok(m)
}

/// How the output line names a format.
fn format_name(info: &io::FileInfo) -> &'static str {
    match (info.format, info.ply.as_ref().map(|p| p.encoding)) {
        (Format::Ply, Some(PlyEncoding::Ascii)) => "PLY ascii",
        (Format::Ply, Some(PlyEncoding::BinaryBigEndian)) => "PLY binary big-endian",
        (Format::Ply, _) => "PLY binary little-endian",
        (Format::Npy, _) => "NPY",
        (Format::Xyz32, _) => "xyz32",
        _ => "point file",
    }
}

/// Scales every non-zero vector to unit length.
fn renormalise(normals: &mut [[f32; 3]]) {
    for n in normals {
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len > 0.0 {
            for c in n.iter_mut() {
                *c /= len;
            }
        }
    }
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
            .map_err(|_| format!("--format `{f}`: expected ply, npy or xyz32"))?),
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

/// Moves camera poses: the viewpoint as a point, the axes by the rotation part of `m`.
fn move_cameras(m: &Mat4, positions: &mut [[f32; 3]], axes: &mut [[f32; 3]]) {
    let (_, rotation, _) = m.to_scale_rotation_translation();
    for p in positions {
        *p = m.transform_point3(Vec3::from_array(*p)).to_array();
    }
    for a in axes {
        *a = (rotation * Vec3::from_array(*a)).to_array();
    }
}

/// Runs `vkxform apply`; `matches` are the subcommand's, for the order of the options.
pub fn run(args: &ApplyArgs, matches: &ArgMatches) -> CliResult {
    let m = compose(&ordered_ops(matches), args.row_major)?;
    let in_format = format_of(&args.input, args.format.as_deref(), &args.output)?;
    let out_format = format_of(&args.output, args.format.as_deref(), &args.input)?;
    let stop = Stop::install()?;
    let read = ReadOptions {
        chunk_points: usize::try_from(args.chunk).unwrap_or(usize::MAX),
        arithmetic: Arithmetic::F32,
        cancel: Some(stop.flag.clone()),
    };
    // IN is opened once (a FIFO could not be opened twice); header errors come before Vulkan.
    let reader = if is_dash(&args.input) {
        Reader::stdin(in_format, read)?
    } else {
        Reader::open(&args.input, read)?
    };
    let header = reader.info().clone();
    for w in &header.warnings {
        eprintln!("vkxform: warning: {w}");
    }
    if header.has_normals && header.format == out_format {
        vkxform::affine::normal_matrix(&m).map_err(|e| {
            format!(
                "{}: the file has normals, but the transform cannot map them: {e}",
                args.input.display()
            )
        })?;
    }
    let mut writer = open_writer(args, out_format)?;
    io::check_distinct(&reader, &writer)?;

    let gpu = Gpu::with_options(crate::gpu_options(args.device.as_deref())?)?;

    let bar = progress_bar(header.points, args.quiet);
    let start = Instant::now();
    let transform = |chunk: Chunk<'_>| -> Result<(), Box<dyn Error + Send + Sync>> {
        // F32 arithmetic: every chunk is f32.
        let Coords::F32(pos) = chunk.positions else {
            return Err("internal error: an f64 chunk in f32 arithmetic".into());
        };
        if chunk.kind == ChunkKind::Camera {
            if let Some(Coords::F32(axes)) = chunk.axes {
                move_cameras(&m, pos, axes);
            }
            return Ok(());
        }
        gpu.transform_points_in_place(&m, bytemuck::cast_slice_mut::<[f32; 3], Vec3>(pos))?;
        if let Some(Coords::F32(n)) = chunk.normals {
            gpu.transform_normals_in_place(&m, bytemuck::cast_slice_mut::<[f32; 3], Vec3>(n))?;
            renormalise(n);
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
        let a = compose(&ops(&[(Kind::Translate, "1,0,0"), (Kind::Scale, "2")]), false).unwrap();
        let b = compose(&ops(&[(Kind::Scale, "2"), (Kind::Translate, "1,0,0")]), false).unwrap();
        assert_eq!(a.transform_point3(Vec3::ZERO), Vec3::new(2.0, 0.0, 0.0));
        assert_eq!(b.transform_point3(Vec3::ZERO), Vec3::new(1.0, 0.0, 0.0));
    }

    #[test]
    fn row_major_is_the_transpose() {
        let cols = "1,0,0,0, 0,1,0,0, 0,0,1,0, 5,6,7,1";
        let rows = "1,0,0,5, 0,1,0,6, 0,0,1,7, 0,0,0,1";
        let a = parse_matrix(cols, false).unwrap();
        let b = parse_matrix(rows, true).unwrap();
        assert_eq!(a, b);
        assert_eq!(a, Mat4::from_translation(Vec3::new(5.0, 6.0, 7.0)));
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
        let e = compose(&ops(&[(Kind::Angle, "90")]), false).unwrap_err();
        assert!(e.contains("--angle"), "{e}");
        let e = compose(&ops(&[(Kind::RotateAxis, "0,0,1")]), false).unwrap_err();
        assert!(e.contains("--angle"), "{e}");
        let e = compose(&ops(&[(Kind::RotateAxis, "0,0,0"), (Kind::Angle, "9")]), false).unwrap_err();
        assert!(e.contains("zero"), "{e}");
        let e = compose(&ops(&[(Kind::Quat, "0,0,0,0")]), false).unwrap_err();
        assert!(e.contains("zero"), "{e}");
        assert!(compose(&[], false).unwrap_err().contains("no transform"));
    }

    #[test]
    fn renormalise_keeps_zero() {
        let mut n = [[0.0, 3.0, 4.0], [0.0, 0.0, 0.0]];
        renormalise(&mut n);
        assert_eq!(n, [[0.0, 0.6, 0.8], [0.0, 0.0, 0.0]]);
    }
}
