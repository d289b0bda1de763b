//! What `vkxform animate` writes, chosen by OUT's extension (`.npy`, `.ply` frames, `.glb`),
//! with every size computed in checked arithmetic and checked before anything is written.

use crate::glb_out::{GlbOut, GlbPlan};
use crate::npy_out::{self, NpyOut};
use crate::output::{Named, Planned};
use crate::ply_out::{self, PlySequence};
use crate::CliResult;
use glam::Vec3;
use std::path::{Path, PathBuf};
use vkxform::io::OutputFile;

/// Most files of one `.ply` sequence.
pub const MAX_PLY_FRAMES: u64 = 1_000_000;
/// Most frames of one `.glb` (one node, mesh and animation channel each).
pub const MAX_GLB_FRAMES: u64 = 65_536;

/// The format of `--out`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// One float32 array (frames, [instances,] vertices, 3).
    Npy,
    /// One binary PLY per frame, with faces.
    Ply,
    /// One glTF binary, a static mesh per frame.
    Glb,
}

/// The accepted extensions, for messages.
pub const ACCEPTED: &str = ".npy (one float32 array), .ply (one PLY per frame, e.g. \
                            frames_%04d.ply) or .glb (a mesh per frame, played in turn)";

impl Kind {
    /// The format OUT's extension names.
    pub fn of(out: &Path) -> Result<Kind, String> {
        let ext = out
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("npy") => Ok(Kind::Npy),
            Some("ply") => Ok(Kind::Ply),
            Some("glb") => Ok(Kind::Glb),
            other => Err(format!(
                "--out {}: unknown file extension {}: expected {ACCEPTED}",
                out.display(),
                other.map_or("(none)".to_string(), |e| format!("`.{e}`"))
            )),
        }
    }
}

/// Everything about the outputs of one run, sized before any is written.
pub struct Plan<'a> {
    pub kind: Kind,
    pub out: &'a Path,
    /// `--normals FILE`.
    pub normals_file: Option<&'a Path>,
    /// Whether OUT (a .ply or .glb) holds normals.
    pub normals_in_out: bool,
    pub frames: u64,
    pub instances: u64,
    pub vertices: u64,
    pub fps: f64,
    /// Frame k's time, for the PLY comments.
    pub start: f32,
    pub clip: String,
    pub model: &'a Path,
    pub triangles: &'a [[u32; 3]],
    pub force: bool,
    /// The frames' files, for a `.ply` OUT.
    pub ply_paths: Vec<PathBuf>,
}

impl Plan<'_> {
    /// The shape of the `.npy` arrays.
    pub fn shape(&self) -> Vec<u64> {
        if self.instances == 1 {
            vec![self.frames, self.vertices, 3]
        } else {
            vec![self.frames, self.instances, self.vertices, 3]
        }
    }

    fn comment(&self, k: u64) -> String {
        let t = self.start + (k as f64 / self.fps) as f32;
        let model = self.model.display().to_string().replace(['\n', '\r'], " ");
        let clip = self.clip.replace(['\n', '\r'], " ");
        format!("vkxform animate {model} clip {clip:?} frame {k} time {t} s")
    }

    fn glb(&self) -> GlbPlan {
        GlbPlan {
            frames: self.frames,
            fps: self.fps,
            vertices: self.instances * self.vertices,
            triangles: self.instances * self.triangles.len() as u64,
            normals: self.normals_in_out,
            clip: self.clip.clone(),
        }
    }

    /// Checks the formats' limits, the sizes (against `max_bytes` and the free space), that
    /// no two files are one and that none is the model, and that every output may be
    /// replaced; fills in the PLY frames' paths.
    pub fn check(&mut self, max_bytes: Option<u64>) -> CliResult {
        let too_big = || "the output would be larger than 2^64 bytes".to_string();
        let per_frame_vertices = self.instances.checked_mul(self.vertices).ok_or_else(too_big)?;
        let mut planned: Vec<(String, PathBuf, u64)> = Vec::new();
        match self.kind {
            Kind::Npy => {
                let b = npy_out::file_bytes(&self.shape()).ok_or_else(too_big)?;
                planned.push(("--out".into(), self.out.to_path_buf(), b));
            }
            Kind::Ply => {
                if self.frames > MAX_PLY_FRAMES {
                    return Err(format!(
                        "--out {}: {} frames would be {} PLY files, more than {MAX_PLY_FRAMES}: \
                         lower --fps or shorten the clip (--start, --end)",
                        self.out.display(),
                        self.frames,
                        self.frames
                    )
                    .into());
                }
                if i32::try_from(per_frame_vertices).is_err() {
                    return Err(format!(
                        "--out {}: a frame of {per_frame_vertices} vertices has more than a PLY \
                         face's int indices reach",
                        self.out.display()
                    )
                    .into());
                }
                let comment = self.comment(self.frames.saturating_sub(1));
                let one = PlySequence::frame_bytes(
                    &comment,
                    self.instances,
                    self.vertices,
                    self.triangles.len() as u64,
                    self.normals_in_out,
                )
                .ok_or_else(too_big)?;
                let all = one.checked_mul(self.frames).ok_or_else(too_big)?;
                self.ply_paths = ply_out::frame_paths(self.out, self.frames)?;
                planned.push(("--out".into(), self.out.to_path_buf(), all));
            }
            Kind::Glb => {
                if self.frames > MAX_GLB_FRAMES {
                    return Err(format!(
                        "--out {}: {} frames would be as many meshes in one .glb, more than \
                         {MAX_GLB_FRAMES}: write .ply frames or a .npy, or lower --fps",
                        self.out.display(),
                        self.frames
                    )
                    .into());
                }
                let b = self.glb().check()?;
                planned.push(("--out".into(), self.out.to_path_buf(), b));
            }
        }
        if let Some(p) = self.normals_file {
            let b = npy_out::file_bytes(&self.shape()).ok_or_else(too_big)?;
            planned.push(("--normals".into(), p.to_path_buf(), b));
        }
        let sizes: Vec<Planned<'_>> = planned
            .iter()
            .map(|(f, p, b)| Planned {
                flag: f,
                path: p,
                bytes: *b,
            })
            .collect();
        crate::output::check_space(&sizes, max_bytes)?;
        // Every file written, against each other and the model.
        let mut outputs: Vec<Named<'_>> = Vec::new();
        match self.kind {
            Kind::Ply => outputs.extend(self.ply_paths.iter().map(|p| Named {
                flag: "--out",
                path: p,
            })),
            _ => outputs.push(Named {
                flag: "--out",
                path: self.out,
            }),
        }
        if let Some(p) = self.normals_file {
            outputs.push(Named {
                flag: "--normals",
                path: p,
            });
        }
        let inputs = [Named {
            flag: "MODEL",
            path: self.model,
        }];
        crate::output::check_distinct(&outputs, &inputs)?;
        let options = vkxform::io::WriteOptions { force: self.force };
        for o in &outputs {
            OutputFile::check(o.path, options)?;
        }
        Ok(())
    }

    /// Opens the writers.
    pub fn open(&self) -> CliResult<(Frames<'_>, Option<NpyOut>)> {
        let normals = match self.normals_file {
            Some(p) => Some(NpyOut::new(crate::output::create(p, self.force)?, &self.shape())?),
            None => None,
        };
        let frames = match self.kind {
            Kind::Npy => Frames::Npy(NpyOut::new(
                crate::output::create(self.out, self.force)?,
                &self.shape(),
            )?),
            Kind::Ply => {
                let comments = (0..self.frames).map(|k| self.comment(k)).collect();
                let seq = PlySequence::new(
                    self.ply_paths.clone(),
                    comments,
                    self.triangles,
                    self.instances,
                    self.vertices,
                    self.normals_in_out,
                    self.force,
                );
                // The frames share a folder: what killed runs left there is removed once.
                if let Some(first) = self.ply_paths.first() {
                    crate::output::remove_stale_temps(first);
                }
                Frames::Ply(seq)
            }
            Kind::Glb => {
                let file = crate::output::create(self.out, self.force)?;
                Frames::Glb(GlbOut::new(
                    self.glb(),
                    file,
                    self.triangles,
                    self.instances,
                    self.vertices,
                )?)
            }
        };
        Ok((frames, normals))
    }
}

/// The writer of OUT.
pub enum Frames<'a> {
    Npy(NpyOut),
    Ply(PlySequence<'a>),
    Glb(GlbOut<'a>),
}

impl Frames<'_> {
    /// Appends vertices (and normals, where OUT holds them) of consecutive frames, whole
    /// instances at a time.
    pub fn write(&mut self, positions: &[Vec3], normals: Option<&[Vec3]>) -> CliResult {
        match self {
            Frames::Npy(o) => o.write(bytemuck::cast_slice(positions)),
            Frames::Ply(o) => o.write(positions, normals),
            Frames::Glb(o) => o.write(positions, normals),
        }
    }

    /// Every file, closed, ready to commit.
    pub fn close(self) -> CliResult<Vec<OutputFile>> {
        match self {
            Frames::Npy(o) => Ok(vec![o.close()?]),
            Frames::Ply(o) => o.close(),
            Frames::Glb(o) => Ok(vec![o.close()?]),
        }
    }
}
