//! `vkxform animate --out frames_%04d.ply`: one binary little-endian PLY per frame, with the
//! frame's skinned vertices (`float x, y, z`, and `nx, ny, nz` with normals) and the mesh's
//! triangles (`list uchar int vertex_indices`, as MeshLab, CloudCompare and Blender read
//! them); with instances, every copy's vertices and triangles in one file.

use crate::CliResult;
use glam::Vec3;
use std::io::Write;
use std::path::{Path, PathBuf};
use vkxform::io::{OutputFile, WriteOptions};

/// The file name of frame `k` of `pattern`: its `%d` or `%0Nd` replaced by `k` (`%%` is a
/// literal `%`); `None` when the name has no such field.
pub fn frame_path(pattern: &Path, k: u64) -> Option<PathBuf> {
    let name = pattern.file_name()?.to_str()?;
    let mut out = String::new();
    let mut chars = name.chars().peekable();
    let mut found = false;
    while let Some(c) = chars.next() {
        if c != '%' {
            out.push(c);
            continue;
        }
        if chars.peek() == Some(&'%') {
            chars.next();
            out.push('%');
            continue;
        }
        let mut width = String::new();
        while let Some(d) = chars.peek().filter(|d| d.is_ascii_digit()) {
            width.push(*d);
            chars.next();
        }
        if chars.next() != Some('d') || found {
            return None;
        }
        found = true;
        let w: usize = width.parse().unwrap_or(0);
        out.push_str(&format!("{k:0w$}"));
    }
    found.then(|| pattern.with_file_name(out))
}

/// Where each frame goes: a pattern's numbered files, or OUT itself for a single frame.
pub fn frame_paths(out: &Path, frames: u64) -> Result<Vec<PathBuf>, String> {
    let has_field = out
        .file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.replace("%%", "").contains('%'));
    if has_field {
        if frame_path(out, 0).is_none() {
            return Err(format!(
                "--out {}: expected one %d or %0Nd field in the file name (e.g. frames_%04d.ply)",
                out.display()
            ));
        }
        return Ok((0..frames).filter_map(|k| frame_path(out, k)).collect());
    }
    if frames == 1 {
        return Ok(vec![out.to_path_buf()]);
    }
    let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("frames");
    Err(format!(
        "--out {}: {frames} frames need one PLY each: name them with a pattern such as \
         --out {}",
        out.display(),
        out.with_file_name(format!("{stem}_%04d.ply")).display()
    ))
}

/// The header of one frame's PLY.
fn header(comment: &str, vertices: u64, faces: u64, normals: bool) -> Vec<u8> {
    let mut h = format!(
        "ply\nformat binary_little_endian 1.0\ncomment {comment}\nelement vertex {vertices}\n\
         property float x\nproperty float y\nproperty float z\n"
    );
    if normals {
        h.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    h.push_str(&format!(
        "element face {faces}\nproperty list uchar int vertex_indices\nend_header\n"
    ));
    h.into_bytes()
}

/// Writes one PLY per frame.
pub struct PlySequence<'a> {
    paths: Vec<PathBuf>,
    force: bool,
    comments: Vec<String>,
    triangles: &'a [[u32; 3]],
    instances: u64,
    vertices: u64,
    normals: bool,
    /// The frame being written and the vertices of it written so far.
    current: Option<(OutputFile, u64)>,
    done: Vec<OutputFile>,
    buf: Vec<u8>,
}

impl<'a> PlySequence<'a> {
    /// Frames to `paths` (one each; `comments[k]` in frame k's header) of `instances` copies of
    /// `vertices` vertices and `triangles`.
    pub fn new(
        paths: Vec<PathBuf>,
        comments: Vec<String>,
        triangles: &'a [[u32; 3]],
        instances: u64,
        vertices: u64,
        normals: bool,
        force: bool,
    ) -> PlySequence<'a> {
        PlySequence {
            paths,
            force,
            comments,
            triangles,
            instances,
            vertices,
            normals,
            current: None,
            done: Vec::new(),
            buf: Vec::with_capacity(1 << 20),
        }
    }

    /// The bytes of each frame's file (`None` past 2^64).
    pub fn frame_bytes(
        comment: &str,
        instances: u64,
        vertices: u64,
        triangles: u64,
        normals: bool,
    ) -> Option<u64> {
        let v = instances.checked_mul(vertices)?;
        let f = instances.checked_mul(triangles)?;
        let h = header(comment, v, f, normals).len() as u64;
        let record = if normals { 24 } else { 12 };
        v.checked_mul(record)?
            .checked_add(f.checked_mul(13)?)?
            .checked_add(h)
    }

    fn flush(&mut self) -> CliResult {
        if let Some((file, _)) = self.current.as_mut() {
            file.write_all(&self.buf).map_err(|e| {
                format!(
                    "{}: writing the temporary file {}: {e}",
                    file.path().display(),
                    file.temp_path().display()
                )
            })?;
        }
        self.buf.clear();
        Ok(())
    }

    /// Writes the triangles of every instance and closes the frame's file.
    fn end_frame(&mut self) -> CliResult {
        for k in 0..self.instances {
            let base = k * self.vertices;
            for t in self.triangles {
                self.buf.push(3);
                for i in t {
                    // Checked against i32 up front (the PLY's `int`).
                    self.buf
                        .extend_from_slice(&((base + u64::from(*i)) as i32).to_le_bytes());
                }
                if self.buf.len() >= 1 << 20 {
                    self.flush()?;
                }
            }
        }
        self.flush()?;
        if let Some((mut file, _)) = self.current.take() {
            file.close()?;
            self.done.push(file);
        }
        Ok(())
    }

    /// Opens the next frame's file and starts its header.
    fn start_frame(&mut self) -> CliResult {
        let k = self.done.len();
        let path = self
            .paths
            .get(k)
            .ok_or("internal error: more frames than files")?;
        let file = OutputFile::create(path, WriteOptions { force: self.force })?;
        self.current = Some((file, 0));
        let v = self.instances * self.vertices;
        let f = self.instances * self.triangles.len() as u64;
        self.buf.extend(header(&self.comments[k], v, f, self.normals));
        Ok(())
    }

    /// Appends vertices (and their normals) of consecutive frames, whole instances at a time.
    pub fn write(&mut self, positions: &[Vec3], normals: Option<&[Vec3]>) -> CliResult {
        let per_frame = self.instances * self.vertices;
        let mut at = 0usize;
        while at < positions.len() {
            if self.current.is_none() {
                self.start_frame()?;
            }
            let written = self.current.as_ref().map_or(0, |c| c.1);
            let take = (per_frame - written).min((positions.len() - at) as u64) as usize;
            for i in at..at + take {
                self.buf
                    .extend(positions[i].to_array().iter().flat_map(|v| v.to_le_bytes()));
                if let Some(n) = normals.filter(|_| self.normals) {
                    self.buf
                        .extend(n[i].to_array().iter().flat_map(|v| v.to_le_bytes()));
                }
            }
            if let Some(c) = self.current.as_mut() {
                c.1 += take as u64;
            }
            at += take;
            if self.buf.len() >= 1 << 20 {
                self.flush()?;
            }
            if written + take as u64 == per_frame {
                self.end_frame()?;
            }
        }
        Ok(())
    }

    /// Every frame's file, closed, ready to commit (frames without vertices are written here).
    pub fn close(mut self) -> CliResult<Vec<OutputFile>> {
        while self.instances * self.vertices == 0 && self.done.len() < self.paths.len() {
            self.start_frame()?;
            self.end_frame()?;
        }
        if self.current.is_some() || self.done.len() != self.paths.len() {
            return Err("internal error: the PLY sequence is incomplete".into());
        }
        Ok(std::mem::take(&mut self.done))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_number_the_frames() {
        let p = Path::new("out/walk_%04d.ply");
        assert_eq!(frame_path(p, 7), Some(PathBuf::from("out/walk_0007.ply")));
        assert_eq!(
            frame_path(Path::new("f%d.ply"), 12),
            Some(PathBuf::from("f12.ply"))
        );
        assert_eq!(
            frame_path(Path::new("100%%_%d.ply"), 1),
            Some(PathBuf::from("100%_1.ply"))
        );
        assert_eq!(frame_path(Path::new("a%d%d.ply"), 1), None);
        assert_eq!(frame_path(Path::new("a%s.ply"), 1), None);
        assert_eq!(frame_path(Path::new("plain.ply"), 1), None);
        assert_eq!(
            frame_paths(Path::new("one.ply"), 1).unwrap(),
            [PathBuf::from("one.ply")]
        );
        let e = frame_paths(Path::new("many.ply"), 3).unwrap_err();
        assert!(e.contains("many_%04d.ply"), "{e}");
        assert!(frame_paths(Path::new("bad%x.ply"), 3)
            .unwrap_err()
            .contains("%0Nd"));
    }
}
