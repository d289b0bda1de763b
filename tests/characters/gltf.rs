//! Writes a test [`Character`] as glTF: JSON with serde_json (independent of the loader's
//! `gltf` crate) and a binary buffer, as `.glb`, `.gltf` with an external `.bin`, or `.gltf`
//! with a `data:` URI.
#![allow(dead_code)]

use super::Character;
use base64::Engine as _;
use glam::{Mat4, Quat, Vec3, Vec4};
use serde_json::{json, Value};
use vkxform::{ChannelData, Interpolation};

/// How to write it.
#[derive(Clone, Copy, Debug, Default)]
pub struct Write {
    /// JOINTS_0 as unsigned bytes (else shorts).
    pub u8_joints: bool,
    /// WEIGHTS_0 as normalised unsigned bytes (else floats).
    pub u8_weights: bool,
    /// POSITION as a sparse accessor over zeros.
    pub sparse_positions: bool,
    /// A morph target on the mesh.
    pub morph_target: bool,
    /// JOINTS_1 / WEIGHTS_1 on the mesh.
    pub second_influences: bool,
    /// A rigid mesh of three vertices on node `rigid_on`.
    pub rigid_on: Option<usize>,
    /// Required extension.
    pub required_extension: Option<&'static str>,
}

/// The JSON and the buffer.
pub struct Files {
    pub json: Value,
    pub bin: Vec<u8>,
}

/// The rigid mesh's vertices (in its node's space).
pub const RIGID: [Vec3; 3] = [
    Vec3::new(0.1, 0.0, 0.0),
    Vec3::new(0.0, 0.2, 0.0),
    Vec3::new(0.0, 0.0, 0.3),
];

struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let at = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.views
            .push(json!({"buffer": 0, "byteOffset": at, "byteLength": bytes.len()}));
        self.views.len() - 1
    }

    fn accessor(&mut self, bytes: &[u8], component: u32, kind: &str, count: usize, extra: Value) -> usize {
        let view = self.view(bytes);
        let mut a = json!({"bufferView": view, "componentType": component, "type": kind, "count": count});
        if let (Value::Object(a), Value::Object(e)) = (&mut a, extra) {
            a.extend(e);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn floats(&mut self, v: &[f32], kind: &str, count: usize) -> usize {
        self.accessor(bytemuck::cast_slice(v), 5126, kind, count, json!({}))
    }

    fn vec3s(&mut self, v: &[Vec3], with_bounds: bool) -> usize {
        let flat: Vec<f32> = v.iter().flat_map(|p| p.to_array()).collect();
        let extra = if with_bounds {
            let min = v.iter().fold(Vec3::INFINITY, |m, p| m.min(*p));
            let max = v.iter().fold(Vec3::NEG_INFINITY, |m, p| m.max(*p));
            json!({"min": min.to_array(), "max": max.to_array()})
        } else {
            json!({})
        };
        self.accessor(bytemuck::cast_slice(&flat), 5126, "VEC3", v.len(), extra)
    }
}

fn interp(i: Interpolation) -> &'static str {
    match i {
        Interpolation::Step => "STEP",
        Interpolation::CubicSpline => "CUBICSPLINE",
        _ => "LINEAR",
    }
}

/// Interleaves CUBICSPLINE output: in-tangent, value, out-tangent per key.
fn triples<K: Copy>(v: &[K], t: &Option<(Vec<K>, Vec<K>)>) -> Vec<K> {
    match t {
        None => v.to_vec(),
        Some((a, b)) => (0..v.len()).flat_map(|k| [a[k], v[k], b[k]]).collect(),
    }
}

pub fn write(ch: &Character, w: Write) -> Files {
    let mut b = Builder {
        bin: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let n = ch.parents.len();
    let mut nodes: Vec<Value> = (0..n)
        .map(|j| {
            let r = ch.rest[j];
            json!({
                "name": format!("node{j}"),
                "translation": r.translation.to_array(),
                "rotation": r.rotation.to_array(),
                "scale": r.scale.to_array(),
            })
        })
        .collect();
    for (j, node) in nodes.iter_mut().enumerate() {
        let children: Vec<usize> = (0..n).filter(|c| ch.parents[*c] == Some(j)).collect();
        if !children.is_empty() {
            node["children"] = json!(children);
        }
    }
    let mut roots: Vec<usize> = (0..n).filter(|j| ch.parents[*j].is_none()).collect();
    // The skin and the mesh.
    let ibm: Vec<f32> = ch.inverse_bind.iter().flat_map(Mat4::to_cols_array).collect();
    let ibm = b.floats(&ibm, "MAT4", ch.inverse_bind.len());
    let v = ch.positions.len();
    let half = v / 2;
    let mut primitives = Vec::new();
    for (lo, hi) in [(0, half), (half, v)] {
        let pos = &ch.positions[lo..hi];
        let position = if w.sparse_positions {
            // Zeros as the base, every vertex as a sparse value.
            let idx: Vec<u32> = (0..pos.len() as u32).collect();
            let iv = b.view(bytemuck::cast_slice(&idx));
            let flat: Vec<f32> = pos.iter().flat_map(|p| p.to_array()).collect();
            let vv = b.view(bytemuck::cast_slice(&flat));
            b.accessors.push(json!({
                "componentType": 5126, "type": "VEC3", "count": pos.len(),
                "min": [-100.0, -100.0, -100.0], "max": [100.0, 100.0, 100.0],
                "sparse": {"count": pos.len(), "indices": {"bufferView": iv, "componentType": 5125}, "values": {"bufferView": vv}}
            }));
            b.accessors.len() - 1
        } else {
            b.vec3s(pos, true)
        };
        let normal = b.vec3s(&ch.normals[lo..hi], false);
        let joints = if w.u8_joints {
            let j: Vec<u8> = ch.joints[lo..hi]
                .iter()
                .flat_map(|i| i.map(|x| x as u8))
                .collect();
            b.accessor(&j, 5121, "VEC4", hi - lo, json!({}))
        } else {
            let j: Vec<u16> = ch.joints[lo..hi].iter().flatten().copied().collect();
            b.accessor(bytemuck::cast_slice(&j), 5123, "VEC4", hi - lo, json!({}))
        };
        let normalised: Vec<Vec4> = ch.weights[lo..hi]
            .iter()
            .map(|w| {
                let s = w.x + w.y + w.z + w.w;
                if s > 0.0 {
                    *w / s
                } else {
                    *w
                }
            })
            .collect();
        let weights = if w.u8_weights {
            let q: Vec<u8> = normalised
                .iter()
                .flat_map(|w| w.to_array().map(|x| (x * 255.0).round() as u8))
                .collect();
            b.accessor(&q, 5121, "VEC4", hi - lo, json!({"normalized": true}))
        } else {
            let f: Vec<f32> = normalised.iter().flat_map(|w| w.to_array()).collect();
            b.floats(&f, "VEC4", hi - lo)
        };
        let mut attributes =
            json!({"POSITION": position, "NORMAL": normal, "JOINTS_0": joints, "WEIGHTS_0": weights});
        if w.second_influences {
            attributes["JOINTS_1"] = json!(joints);
            attributes["WEIGHTS_1"] = json!(weights);
        }
        let mut p = json!({"attributes": attributes});
        if w.morph_target {
            let d = b.vec3s(&vec![Vec3::X; hi - lo], true);
            p["targets"] = json!([{"POSITION": d}]);
        }
        primitives.push(p);
    }
    let mut meshes = vec![json!({"name": "body", "primitives": primitives})];
    // The skinned mesh's node, with a transform that must be ignored.
    nodes.push(json!({"name": "body", "mesh": 0, "skin": 0, "translation": [5.0, -3.0, 2.0], "scale": [2.0, 2.0, 2.0]}));
    roots.push(n);
    if let Some(on) = w.rigid_on {
        let p = b.vec3s(&RIGID, true);
        meshes.push(json!({"name": "rigid", "primitives": [{"attributes": {"POSITION": p}}]}));
        nodes.push(json!({"name": "rigid", "mesh": 1, "translation": [0.0, 0.5, 0.0]}));
        let rigid = nodes.len() - 1;
        let mut c: Vec<Value> = nodes[on]["children"].as_array().cloned().unwrap_or_default();
        c.push(json!(rigid));
        nodes[on]["children"] = json!(c);
    }
    // The clip.
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for (node, data) in &ch.channels {
        let (path, times, out, kind, interpolation) = match data {
            ChannelData::Rotation(c) => {
                let flat: Vec<f32> = triples(&c.values, &c.tangents)
                    .iter()
                    .flat_map(|q: &Quat| q.to_array())
                    .collect();
                ("rotation", &c.times, flat, "VEC4", c.interpolation)
            }
            ChannelData::Translation(c) | ChannelData::Scale(c) => {
                let flat: Vec<f32> = triples(&c.values, &c.tangents)
                    .iter()
                    .flat_map(|v: &Vec3| v.to_array())
                    .collect();
                let path = if matches!(data, ChannelData::Scale(_)) {
                    "scale"
                } else {
                    "translation"
                };
                (path, &c.times, flat, "VEC3", c.interpolation)
            }
        };
        let input = b.accessor(
            bytemuck::cast_slice(times),
            5126,
            "SCALAR",
            times.len(),
            json!({"min": [times[0]], "max": [times[times.len() - 1]]}),
        );
        let width = if kind == "VEC4" { 4 } else { 3 };
        let output = b.floats(&out, kind, out.len() / width);
        samplers.push(json!({"input": input, "output": output, "interpolation": interp(interpolation)}));
        channels.push(json!({"sampler": samplers.len() - 1, "target": {"node": node, "path": path}}));
    }
    // A second clip: the first root moved along x.
    let t2 = b.accessor(
        bytemuck::cast_slice(&[0.0f32, 1.0]),
        5126,
        "SCALAR",
        2,
        json!({"min": [0.0], "max": [1.0]}),
    );
    let o2 = b.vec3s(&[Vec3::ZERO, Vec3::X], false);
    let animations = json!([
        {"name": "test", "samplers": samplers, "channels": channels},
        {"name": "slide", "samplers": [{"input": t2, "output": o2}], "channels": [{"sampler": 0, "target": {"node": roots[0], "path": "translation"}}]}
    ]);
    let mut json = json!({
        "asset": {"version": "2.0", "generator": "vkxform tests"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "meshes": meshes,
        "skins": [{"joints": ch.skin_joints, "inverseBindMatrices": ibm}],
        "animations": animations,
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{"byteLength": b.bin.len()}],
    });
    if let Some(ext) = w.required_extension {
        json["extensionsUsed"] = json!([ext]);
        json["extensionsRequired"] = json!([ext]);
    }
    Files { json, bin: b.bin }
}

impl Files {
    /// A binary glTF.
    pub fn glb(&self) -> Vec<u8> {
        glb_bytes(&self.json, &self.bin)
    }

    /// A `.gltf` whose buffer is the file `uri` (to be written next to it).
    pub fn gltf_with_uri(&self, uri: &str) -> Vec<u8> {
        let mut j = self.json.clone();
        j["buffers"][0]["uri"] = json!(uri);
        serde_json::to_vec_pretty(&j).unwrap()
    }

    /// A `.gltf` with its buffer in a `data:` URI.
    pub fn gltf_embedded(&self) -> Vec<u8> {
        let data = base64::engine::general_purpose::STANDARD.encode(&self.bin);
        self.gltf_with_uri(&format!("data:application/octet-stream;base64,{data}"))
    }
}

/// A binary glTF of `json` and `bin`, each chunk padded to 4 bytes.
pub fn glb_bytes(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap();
    j.resize(j.len().next_multiple_of(4), b' ');
    let mut bin = bin.to_vec();
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}
