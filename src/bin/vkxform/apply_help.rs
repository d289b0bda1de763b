//! The long help of `vkxform apply` (`--help`): order, matrix conventions, formats, output
//! rules and exit codes.

/// Shown after the options by `vkxform apply --help`.
pub const AFTER_HELP: &str = "\
Transforms are applied in the order given on the command line, and each option may be
repeated: `--translate 1,0,0 --scale 2` first moves every point by +1 in x and then
scales it by 2 (x -> 2(x + 1)), while `--scale 2 --translate 1,0,0` gives x -> 2x + 1.
They are composed into one affine matrix M (p' = M p, column vectors): applying A then B
is M = B * A.

--matrix takes 16 numbers, separated by commas, spaces or both, optionally in [...]
brackets (also nested rows, as numpy prints them). By default they are the rows of M with
p' = M p, translation in the last column (numbers 4, 8, 12), as PDAL's
filters.transformation, numpy, Open3D, trimesh and vkxform's Python package write it:
  --matrix \"0 -1 0 0  1 0 0 0  0 0 1 0  0 0 0 1\"   rotates (1, 0, 0) to (0, 1, 0).
--row-vectors reads every --matrix and --matrix-file in the row-vector convention instead
(p' = p M, translation in the bottom row: numbers 13, 14, 15), as some lectures and
DirectXMath write it; the same numbers then rotate (1, 0, 0) to (0, -1, 0). A matrix whose
translation sits where the other convention keeps it is refused, naming the flag that reads
it. --matrix-file FILE reads the numbers from a text file (PDAL's or CloudCompare's .txt:
four rows of four numbers, separated by spaces or commas; `#` starts a comment) or from a
.npy of shape (4, 4) (float32 or float64, C or Fortran order); it takes its place among the
transforms like --matrix. The matrix must be affine (its bottom row 0, 0, 0, 1 within 1e-6)
and finite. --print-matrix prints the composed matrix in both conventions, ready to paste
back, and what it does to the origin and the unit axes, then exits without reading IN or
writing OUT (both may be left out).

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
