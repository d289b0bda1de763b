//! `vkxform animate --out clip.glb`: every frame's skinned vertices as a static mesh (no
//! skin, no morph targets), one node per frame, shown one at a time by a STEP animation of
//! the nodes' scale (1 during its frame, 0 otherwise), so that a viewer plays the frames at
//! the rate they were sampled and an importer that ignores animations shows frame 0. Every
//! frame shares one index buffer (the mesh's triangles, once per instance).
//!
//! The binary chunk is streamed; the JSON before it is written last, into a space reserved
//! for it up front (the only numbers not known up front, the frames' POSITION bounds, are
//! written at a fixed width).

use crate::CliResult;
use glam::Vec3;
use std::io::{Seek, Write};
use vkxform::io::OutputFile;

/// Width of a bound in the JSON, so that its length does not depend on the values.
const BOUND_WIDTH: usize = 16;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// What the file holds.
#[derive(Clone, Debug)]
pub struct GlbPlan {
    /// Frames, `1 / fps` s apart.
    pub frames: u64,
    /// Frames per second.
    pub fps: f64,
    /// Vertices of one frame (all instances).
    pub vertices: u64,
    /// Triangles of one frame (all instances).
    pub triangles: u64,
    /// Whether NORMAL is written.
    pub normals: bool,
    /// The clip's name, for the animation.
    pub clip: String,
}

impl GlbPlan {
    /// Animation key times and outputs of frame `k`'s node: visible from its time to the next.
    fn keys(&self, k: u64) -> (Vec<f32>, Vec<f32>) {
        let t = |f: u64| (f as f64 / self.fps) as f32;
        let last = self.frames - 1;
        match k {
            0 => (vec![0.0, t(1)], vec![1.0, 0.0]),
            _ if k == last => (vec![0.0, t(k)], vec![0.0, 1.0]),
            _ => (vec![0.0, t(k), t(k + 1)], vec![0.0, 1.0, 0.0]),
        }
    }

    fn animated(&self) -> bool {
        self.frames > 1
    }

    /// Byte sizes of the index data, the key times, the key scales and one frame.
    fn sizes(&self) -> (u64, u64, u64, u64) {
        let keys: u64 = if self.animated() {
            // Two keys for the first and the last frame, three for the others.
            3 * self.frames - 2
        } else {
            0
        };
        let frame = self.vertices * 12 * if self.normals { 2 } else { 1 };
        (self.triangles * 12, keys * 4, keys * 12, frame)
    }

    /// Checks the limits of the format (a GLB is at most 4 GiB; indices are u32; key times
    /// strictly increase in f32) and returns the file's size.
    pub fn check(&self) -> Result<u64, String> {
        if u32::try_from(self.vertices).is_err() {
            return Err(format!(
                "a .glb frame of {} vertices has more than glTF's 2^32 indices can reach",
                self.vertices
            ));
        }
        if self.animated() {
            let mut prev = 0f32;
            for k in 1..self.frames {
                let t = (k as f64 / self.fps) as f32;
                if t <= prev {
                    return Err(format!(
                        "frames {} and {k} fall on the same f32 time in a .glb animation: \
                         lower --fps or shorten the clip",
                        k - 1
                    ));
                }
                prev = t;
            }
        }
        let size = self
            .total_bytes()
            .ok_or("the .glb would be larger than 2^64 bytes")?;
        if size > u64::from(u32::MAX) {
            return Err(format!(
                "the .glb would be {} ({size} bytes), but a GLB holds at most 4 GiB: write \
                 .ply frames or a .npy",
                crate::output::human(size)
            ));
        }
        Ok(size)
    }

    /// The size of the BIN chunk's data (`None` past 2^64).
    fn bin_bytes(&self) -> Option<u64> {
        let (i, t, s, f) = self.sizes();
        f.checked_mul(self.frames)?.checked_add(i + t + s)
    }

    /// The whole file's size.
    pub fn total_bytes(&self) -> Option<u64> {
        let bin = self.bin_bytes()?.next_multiple_of(4);
        (self.bin_at(bin)).checked_add(bin)
    }

    /// Where the BIN chunk's data starts: after the header, the JSON chunk (its space
    /// reserved with placeholder bounds) and the BIN chunk's header.
    fn bin_at(&self, bin_padded: u64) -> u64 {
        12 + 8 + (self.json(None, bin_padded).len() as u64).next_multiple_of(4) + 8
    }

    /// The JSON chunk: `bounds` are each frame's POSITION min and max (placeholders when
    /// `None`; the text has the same length either way).
    fn json(&self, bounds: Option<&[[f32; 6]]>, bin_len: u64) -> String {
        let (ib, tb, _sb, fb) = self.sizes();
        let tris = self.triangles > 0;
        let mut views = Vec::new();
        let mut accessors = Vec::new();
        let mut at = 0u64;
        if tris {
            views.push(format!(
                r#"{{"buffer":0,"byteOffset":0,"byteLength":{ib},"target":{ELEMENT_ARRAY_BUFFER}}}"#
            ));
            accessors.push(format!(
                r#"{{"bufferView":0,"componentType":5125,"count":{},"type":"SCALAR"}}"#,
                3 * self.triangles
            ));
            at += ib;
        }
        // Key times and scales: one view each, an accessor per node at its offset.
        let mut key_accessors = Vec::new();
        if self.animated() {
            let (tv, sv) = (views.len(), views.len() + 1);
            views.push(format!(r#"{{"buffer":0,"byteOffset":{at},"byteLength":{tb}}}"#));
            views.push(format!(
                r#"{{"buffer":0,"byteOffset":{},"byteLength":{}}}"#,
                at + tb,
                tb * 3
            ));
            let (mut toff, mut soff) = (0u64, 0u64);
            for k in 0..self.frames {
                let (times, _) = self.keys(k);
                let n = times.len() as u64;
                let (lo, hi) = (times[0], times[times.len() - 1]);
                key_accessors.push((accessors.len(), accessors.len() + 1));
                accessors.push(format!(
                    r#"{{"bufferView":{tv},"byteOffset":{toff},"componentType":5126,"count":{n},"type":"SCALAR","min":[{lo:e}],"max":[{hi:e}]}}"#
                ));
                accessors.push(format!(
                    r#"{{"bufferView":{sv},"byteOffset":{soff},"componentType":5126,"count":{n},"type":"VEC3"}}"#
                ));
                toff += 4 * n;
                soff += 12 * n;
            }
            at += tb * 4;
        }
        let bound = |v: f32| format!("{:>BOUND_WIDTH$}", format!("{v:e}"));
        let mut meshes = Vec::new();
        let mut nodes = Vec::new();
        for k in 0..self.frames {
            let b = bounds.map_or([0.0; 6], |b| b[k as usize]);
            let pos_bytes = self.vertices * 12;
            let (pv, pa) = (views.len(), accessors.len());
            views.push(format!(
                r#"{{"buffer":0,"byteOffset":{},"byteLength":{pos_bytes},"target":{ARRAY_BUFFER}}}"#,
                at + k * fb
            ));
            accessors.push(format!(
                r#"{{"bufferView":{pv},"componentType":5126,"count":{},"type":"VEC3","min":[{},{},{}],"max":[{},{},{}]}}"#,
                self.vertices,
                bound(b[0]),
                bound(b[1]),
                bound(b[2]),
                bound(b[3]),
                bound(b[4]),
                bound(b[5])
            ));
            let mut attributes = format!(r#""POSITION":{pa}"#);
            if self.normals {
                let (nv, na) = (views.len(), accessors.len());
                views.push(format!(
                    r#"{{"buffer":0,"byteOffset":{},"byteLength":{pos_bytes},"target":{ARRAY_BUFFER}}}"#,
                    at + k * fb + pos_bytes
                ));
                accessors.push(format!(
                    r#"{{"bufferView":{nv},"componentType":5126,"count":{},"type":"VEC3"}}"#,
                    self.vertices
                ));
                attributes.push_str(&format!(r#","NORMAL":{na}"#));
            }
            let primitive = if tris {
                format!(r#"{{"attributes":{{{attributes}}},"indices":0,"mode":4}}"#)
            } else {
                format!(r#"{{"attributes":{{{attributes}}},"mode":0}}"#)
            };
            meshes.push(format!(r#"{{"name":"frame {k}","primitives":[{primitive}]}}"#));
            let hidden = if k == 0 { "" } else { r#","scale":[0,0,0]"# };
            nodes.push(format!(r#"{{"name":"frame {k}","mesh":{k}{hidden}}}"#));
        }
        let mut s = format!(
            r#"{{"asset":{{"version":"2.0","generator":"vkxform animate"}},"scene":0,"scenes":[{{"nodes":[{}]}}],"nodes":[{}],"meshes":[{}],"buffers":[{{"byteLength":{bin_len}}}],"bufferViews":[{}],"accessors":[{}]"#,
            (0..self.frames)
                .map(|k| k.to_string())
                .collect::<Vec<_>>()
                .join(","),
            nodes.join(","),
            meshes.join(","),
            views.join(","),
            accessors.join(",")
        );
        if self.animated() {
            let samplers: Vec<String> = key_accessors
                .iter()
                .map(|(i, o)| format!(r#"{{"input":{i},"output":{o},"interpolation":"STEP"}}"#))
                .collect();
            let channels: Vec<String> = (0..self.frames)
                .map(|k| format!(r#"{{"sampler":{k},"target":{{"node":{k},"path":"scale"}}}}"#))
                .collect();
            let name: String = self
                .clip
                .chars()
                .filter(|c| !c.is_control())
                .map(|c| match c {
                    '"' | '\\' => '_',
                    c => c,
                })
                .collect();
            s.push_str(&format!(
                r#","animations":[{{"name":"{name}","samplers":[{}],"channels":[{}]}}]"#,
                samplers.join(","),
                channels.join(",")
            ));
        }
        s.push('}');
        s
    }
}

/// A `.glb` being written.
pub struct GlbOut<'a> {
    plan: GlbPlan,
    file: OutputFile,
    triangles: &'a [[u32; 3]],
    instances: u64,
    mesh_vertices: u64,
    bounds: Vec<[f32; 6]>,
    /// Vertices of the current frame written so far.
    written: u64,
    /// Where the frames start in the file.
    frames_at: u64,
    buf: Vec<u8>,
}

impl<'a> GlbOut<'a> {
    /// Starts the file: the space for the JSON, then the indices and the animation keys.
    pub fn new(
        plan: GlbPlan,
        file: OutputFile,
        triangles: &'a [[u32; 3]],
        instances: u64,
        mesh_vertices: u64,
    ) -> CliResult<GlbOut<'a>> {
        let bin = plan.bin_bytes().ok_or("internal error: .glb size")?;
        let bin_at = plan.bin_at(bin.next_multiple_of(4));
        let (ib, tb, sb, _) = plan.sizes();
        let mut out = GlbOut {
            // Zeros where the header and the JSON go, written last.
            buf: vec![0u8; bin_at as usize],
            bounds: Vec::new(),
            written: 0,
            frames_at: bin_at + ib + tb + sb,
            plan,
            file,
            triangles,
            instances,
            mesh_vertices,
        };
        for k in 0..out.instances {
            let base = (k * out.mesh_vertices) as u32;
            for t in out.triangles {
                for i in t {
                    out.buf.extend_from_slice(&(base + i).to_le_bytes());
                }
            }
            out.spill()?;
        }
        if out.plan.animated() {
            let keys: Vec<(Vec<f32>, Vec<f32>)> = (0..out.plan.frames).map(|k| out.plan.keys(k)).collect();
            for (times, _) in &keys {
                out.buf.extend(times.iter().flat_map(|t| t.to_le_bytes()));
            }
            for (_, scales) in &keys {
                for s in scales {
                    out.buf.extend([*s; 3].iter().flat_map(|v| v.to_le_bytes()));
                }
            }
        }
        out.spill()?;
        Ok(out)
    }

    /// Writes the buffer out once it is large (or `all` the same).
    fn write_buf(&mut self, all: bool) -> CliResult {
        if all || self.buf.len() >= 1 << 20 {
            self.file.write_all(&self.buf).map_err(|e| {
                format!(
                    "{}: writing the temporary file {}: {e}",
                    self.file.path().display(),
                    self.file.temp_path().display()
                )
            })?;
            self.buf.clear();
        }
        Ok(())
    }

    fn spill(&mut self) -> CliResult {
        self.write_buf(false)
    }

    /// Appends vertices (and their normals) of consecutive frames, whole instances at a time.
    pub fn write(&mut self, positions: &[Vec3], normals: Option<&[Vec3]>) -> CliResult {
        let per_frame = self.plan.vertices;
        let mut at = 0usize;
        while at < positions.len() {
            if self.written == 0 {
                self.bounds.push([
                    f32::INFINITY,
                    f32::INFINITY,
                    f32::INFINITY,
                    f32::NEG_INFINITY,
                    f32::NEG_INFINITY,
                    f32::NEG_INFINITY,
                ]);
            }
            let take = (per_frame - self.written).min((positions.len() - at) as u64) as usize;
            let b = self.bounds.last_mut().ok_or("internal error: no frame")?;
            for (i, p) in positions[at..at + take].iter().enumerate() {
                if !p.is_finite() {
                    return Err(format!(
                        "frame {} vertex {} is not finite ({p}): a .glb cannot hold it",
                        self.bounds.len() - 1,
                        self.written as usize + i
                    )
                    .into());
                }
                let (lo, hi) = (
                    Vec3::from_slice(&b[..3]).min(*p),
                    Vec3::from_slice(&b[3..]).max(*p),
                );
                *b = [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z];
                self.buf.extend(p.to_array().iter().flat_map(|v| v.to_le_bytes()));
            }
            if let Some(n) = normals.filter(|_| self.plan.normals) {
                // After the frame's positions, at their place in the file.
                let frame = self.bounds.len() as u64 - 1;
                let (_, _, _, fb) = self.plan.sizes();
                let offset = self.frames_at + frame * fb + per_frame * 12 + self.written * 12;
                let bytes: Vec<u8> = n[at..at + take]
                    .iter()
                    .flat_map(|v| v.to_array())
                    .flat_map(f32::to_le_bytes)
                    .collect();
                self.write_buf(true)?;
                self.file
                    .write_at(offset, &bytes)
                    .map_err(|e| format!("{}: {e}", self.file.path().display()))?;
            }
            self.written += take as u64;
            at += take;
            if self.written == per_frame {
                self.end_frame()?;
            } else {
                self.spill()?;
            }
        }
        Ok(())
    }

    /// A frame's positions are written: the sequential writes skip its normals, which
    /// [`GlbOut::write`] put in place.
    fn end_frame(&mut self) -> CliResult {
        self.write_buf(true)?;
        if self.plan.normals {
            let skip = (self.plan.vertices * 12) as i64;
            self.file
                .seek(std::io::SeekFrom::Current(skip))
                .map_err(|e| format!("{}: {e}", self.file.path().display()))?;
        }
        self.written = 0;
        Ok(())
    }

    /// Pads the binary chunk, writes the header and the JSON in front, and closes the file.
    pub fn close(mut self) -> CliResult<OutputFile> {
        while self.plan.vertices == 0 && (self.bounds.len() as u64) < self.plan.frames {
            self.bounds.push([0.0; 6]);
        }
        if self.bounds.len() as u64 != self.plan.frames || self.written != 0 {
            return Err("internal error: the .glb is incomplete".into());
        }
        let bin_len = self.plan.bin_bytes().ok_or("internal error: .glb size")?;
        let bin_padded = bin_len.next_multiple_of(4);
        self.buf
            .extend(std::iter::repeat_n(0u8, (bin_padded - bin_len) as usize));
        self.write_buf(true)?;
        let reserved = self.plan.json(None, bin_padded).len().next_multiple_of(4);
        let mut json = self.plan.json(Some(&self.bounds), bin_padded).into_bytes();
        if json.len() > reserved {
            return Err("internal error: the .glb JSON outgrew its space".into());
        }
        json.resize(reserved, b' ');
        let total = 12 + 8 + reserved as u64 + 8 + bin_padded;
        let mut head = Vec::with_capacity(28 + reserved);
        head.extend_from_slice(b"glTF");
        head.extend_from_slice(&2u32.to_le_bytes());
        head.extend_from_slice(&(total as u32).to_le_bytes());
        head.extend_from_slice(&(reserved as u32).to_le_bytes());
        head.extend_from_slice(b"JSON");
        head.extend_from_slice(&json);
        head.extend_from_slice(&(bin_padded as u32).to_le_bytes());
        head.extend_from_slice(b"BIN\0");
        self.file
            .write_at(0, &head)
            .map_err(|e| format!("{}: {e}", self.file.path().display()))?;
        self.file.close()?;
        Ok(self.file)
    }
}
