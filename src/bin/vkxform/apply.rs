//! `vkxform apply`: transform every point of a PLY, NPY, xyz32, LAS or LAZ file on the GPU.
//!
//! The transform options are composed, in command-line order and in f64, into one affine
//! glam `DMat4` ([`apply_ops`](crate::apply_ops); matrices read by
//! [`apply_matrix`](crate::apply_matrix)). IN is
//! opened once and streamed through [`io::transcode`] in chunks; each chunk goes through
//! [`ChunkTransform`] (f32 chunks on the device, double chunks through the f64 local-origin
//! path), and the output is written to a temporary file that replaces OUT only on success.

use crate::apply_help::AFTER_HELP;
use crate::apply_matrix::Convention;
use crate::apply_ops::{compose, ordered_ops};
use crate::coords::{parse_origin, ChunkTransform, Conversion};
use crate::device_start::DeviceStart;
use crate::signals::Stop;
use crate::CliResult;
use clap::{ArgMatches, Args};
use glam::DVec3;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::error::Error;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;
use vkxform::io::{self, Arithmetic, Chunk, ChunkKind, Coords, Format, PlyEncoding, Precision};
use vkxform::io::{ReadOptions, Reader, TranscodeError, WriteOptions, Writer};
use vkxform::Handedness;

/// Arguments of `vkxform apply`.
#[derive(Args)]
#[command(after_long_help = AFTER_HELP)]
pub struct ApplyArgs {
    /// Input file: .ply, .npy, .xyz32, .las or .laz, or `-` for standard input.
    #[arg(value_name = "IN", required_unless_present = "print_matrix")]
    input: Option<PathBuf>,
    /// Output file: .ply, .npy, .xyz32, .las or .laz (may differ from IN's format), or `-`
    /// for standard output.
    #[arg(value_name = "OUT", required_unless_present = "print_matrix")]
    output: Option<PathBuf>,
    /// Format of IN or OUT given as `-`: ply, npy or xyz32 (default: the other side's).
    #[arg(long, value_name = "FMT")]
    format: Option<String>,
    /// Replace OUT even if it is read-only.
    #[arg(long)]
    force: bool,
    /// Apply a 4x4 affine matrix: 16 numbers (commas and/or spaces, [...] allowed), by
    /// default the rows of M with p' = M p, as PDAL, numpy and Open3D write it.
    #[arg(
        long,
        value_name = "M",
        allow_hyphen_values = true,
        help_heading = "Transforms"
    )]
    matrix: Vec<String>,
    /// Apply the 4x4 affine matrix in FILE: text (one row a line, as PDAL and CloudCompare
    /// write it) or a (4, 4) float .npy; the same convention as --matrix.
    #[arg(long, value_name = "FILE", help_heading = "Transforms")]
    matrix_file: Vec<String>,
    /// Read every --matrix and --matrix-file in the row-vector convention: p' = p M,
    /// translation in the bottom row (the transpose of the default).
    #[arg(long, help_heading = "Transforms", conflicts_with = "row_major")]
    row_vectors: bool,
    /// The default convention, named explicitly (the rows of M with p' = M p).
    #[arg(long, hide = true)]
    row_major: bool,
    /// Print the composed matrix in both conventions and what it does to the origin and the
    /// unit axes, then exit: nothing is read or written.
    #[arg(long, help_heading = "Transforms")]
    print_matrix: bool,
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

/// Opens the output: standard output, or OUT through the output rules of every command
/// ([`crate::output`]).
fn open_writer(output: &Path, force: bool, format: Format) -> CliResult<Writer> {
    if is_dash(output) {
        return Ok(Writer::stdout(format));
    }
    crate::output::remove_stale_temps(output);
    Ok(Writer::create(output, WriteOptions { force })?)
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
fn check_conversions(args: &ApplyArgs, input: &Path, header: &io::FileInfo, out_format: Format) -> CliResult {
    let (from, to) = conversions(args);
    let Some(c) = from.or(to) else { return Ok(()) };
    if header.format.is_las() && out_format.is_las() {
        return Err(format!(
            "{}: {} changes the coordinates of the points, but LAS and LAZ keep the file's \
             scale and offset, which would no longer fit them; write another format",
            input.display(),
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
            input.display(),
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
    let convention = if args.row_vectors {
        Convention::RowVectors
    } else {
        Convention::ColumnVectors
    };
    let m = compose(&ordered_ops(matches), convention, from.is_some() || to.is_some())?;
    if args.print_matrix {
        let flags: Vec<&str> = [from, to].iter().flatten().map(|c| c.flag()).collect();
        print!("{}", crate::apply_matrix::describe(&m, &flags));
        return Ok(());
    }
    let (Some(input), Some(output)) = (args.input.as_deref(), args.output.as_deref()) else {
        return Err(crate::UsageError(
            "IN and OUT are needed (only --print-matrix runs without them)".into(),
        )
        .into());
    };
    let origin = args.origin.as_deref().map(parse_origin).transpose()?;
    let in_format = format_of(input, args.format.as_deref(), output)?;
    let out_format = format_of(output, args.format.as_deref(), input)?;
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
    let mut reader = if is_dash(input) {
        Reader::stdin(in_format, read)?
    } else {
        Reader::open(input, read)?
    };
    let header = reader.info().clone();
    for w in &header.warnings {
        eprintln!("vkxform: warning: {w}");
    }
    check_conversions(args, input, &header, out_format)?;
    if header.format.is_las() {
        // The output's offset is chosen before the first point is written.
        reader.plan_affine(&m)?;
    }
    if header.has_normals && header.format == out_format {
        vkxform::affine::normal_matrix(&m.as_mat4()).map_err(|e| {
            format!(
                "{}: the file has normals, but the transform cannot map them: {e}",
                input.display()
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
    let mut writer = open_writer(output, args.force, out_format)?;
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
        output.display(),
        written.points,
        format_name(&written),
        start.elapsed().as_secs_f64()
    );
    // Standard output carries the data when OUT is `-`.
    if is_dash(output) {
        eprintln!("{line}");
    } else {
        println!("{line}");
    }
    Ok(())
}
