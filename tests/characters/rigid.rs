//! A small glTF without skins: a root node above two meshed nodes (a triangle, and below it a
//! quad with normals), optionally an animation that turns the root (LINEAR) and moves the
//! quad's node (STEP), written with serde_json like the skinned characters.
#![allow(dead_code)]

use super::gltf::Files;
use glam::{Quat, Vec3};
use serde_json::{json, Value};

/// What to put in it.
#[derive(Clone, Copy, Debug)]
pub struct Rigid {
    /// The two meshes (else nodes only).
    pub meshes: bool,
    /// The animation.
    pub animation: bool,
}

/// The triangle's vertices (node 1).
pub const TRIANGLE: [Vec3; 3] = [
    Vec3::new(0.0, 0.0, 0.0),
    Vec3::new(1.0, 0.0, 0.0),
    Vec3::new(0.0, 1.0, 0.0),
];
/// The quad's vertices (node 2).
pub const QUAD: [Vec3; 4] = [
    Vec3::new(-0.5, 0.0, -0.5),
    Vec3::new(0.5, 0.0, -0.5),
    Vec3::new(0.5, 0.0, 0.5),
    Vec3::new(-0.5, 0.0, 0.5),
];
/// Rest translations of nodes 0, 1 and 2 (no rotation, unit scale).
pub const REST: [Vec3; 3] = [
    Vec3::new(0.0, 1.0, 0.0),
    Vec3::new(2.0, 0.0, 0.0),
    Vec3::new(0.0, 0.0, 3.0),
];
/// The root's rotation keys (about y) at times 0, 1, 2.
pub const TURNS: [f32; 3] = [0.0, 1.0, 2.0];
/// The quad node's translation keys (STEP) at times 0.5 and 1.5.
pub const STEPS: [Vec3; 2] = [Vec3::new(0.0, 0.0, 3.0), Vec3::new(0.0, 2.0, 3.0)];

struct Bin {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    fn floats(&mut self, v: &[f32], kind: &str, count: usize, bounds: bool) -> usize {
        let at = self.bytes.len();
        self.bytes.extend_from_slice(bytemuck::cast_slice(v));
        self.views
            .push(json!({"buffer": 0, "byteOffset": at, "byteLength": 4 * v.len()}));
        let mut a =
            json!({"bufferView": self.views.len() - 1, "componentType": 5126, "type": kind, "count": count});
        if bounds {
            let w = v.len() / count;
            let min: Vec<f32> = (0..w)
                .map(|c| v.iter().skip(c).step_by(w).fold(f32::INFINITY, |m, x| m.min(*x)))
                .collect();
            let max: Vec<f32> = (0..w)
                .map(|c| {
                    v.iter()
                        .skip(c)
                        .step_by(w)
                        .fold(f32::NEG_INFINITY, |m, x| m.max(*x))
                })
                .collect();
            a["min"] = json!(min);
            a["max"] = json!(max);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn vec3s(&mut self, v: &[Vec3], bounds: bool) -> usize {
        let flat: Vec<f32> = v.iter().flat_map(|p| p.to_array()).collect();
        self.floats(&flat, "VEC3", v.len(), bounds)
    }
}

/// The rotation key `k` of the root.
pub fn turn(k: usize) -> Quat {
    Quat::from_rotation_y(0.5 * k as f32)
}

/// Writes the model.
pub fn rigid(r: Rigid) -> Files {
    let mut b = Bin {
        bytes: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let mut nodes = vec![
        json!({"name": "root", "translation": REST[0].to_array(), "children": [1]}),
        json!({"name": "arm", "translation": REST[1].to_array(), "children": [2]}),
        json!({"name": "hand", "translation": REST[2].to_array()}),
    ];
    let mut meshes = Vec::new();
    if r.meshes {
        let tri = b.vec3s(&TRIANGLE, true);
        let quad = b.vec3s(&QUAD, true);
        let normals = b.vec3s(&[Vec3::Y; 4], false);
        meshes.push(json!({"name": "triangle", "primitives": [{"attributes": {"POSITION": tri}}]}));
        meshes.push(
            json!({"name": "quad", "primitives": [{"attributes": {"POSITION": quad, "NORMAL": normals}}]}),
        );
        nodes[1]["mesh"] = json!(0);
        nodes[2]["mesh"] = json!(1);
    }
    let mut animations = Vec::new();
    if r.animation {
        let t = b.floats(&TURNS, "SCALAR", 3, true);
        let q: Vec<f32> = (0..3).flat_map(|k| turn(k).to_array()).collect();
        let q = b.floats(&q, "VEC4", 3, false);
        let ts = b.floats(&[0.5, 1.5], "SCALAR", 2, true);
        let steps = b.vec3s(&STEPS, false);
        animations.push(json!({
            "name": "spin",
            "samplers": [
                {"input": t, "output": q},
                {"input": ts, "output": steps, "interpolation": "STEP"}
            ],
            "channels": [
                {"sampler": 0, "target": {"node": 0, "path": "rotation"}},
                {"sampler": 1, "target": {"node": 2, "path": "translation"}}
            ]
        }));
    }
    let mut json = json!({
        "asset": {"version": "2.0", "generator": "vkxform tests"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": nodes,
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{"byteLength": b.bytes.len()}],
    });
    if !meshes.is_empty() {
        json["meshes"] = json!(meshes);
    }
    if !animations.is_empty() {
        json["animations"] = json!(animations);
    }
    if b.bytes.is_empty() {
        for k in ["accessors", "bufferViews", "buffers"] {
            json.as_object_mut().unwrap().remove(k);
        }
    }
    Files { json, bin: b.bytes }
}
