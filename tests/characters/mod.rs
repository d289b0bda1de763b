//! Random test characters: a node hierarchy with two roots, joints in shuffled order with
//! plain nodes between them, an animated node outside the skin, a mesh with 0 to 4 influences
//! per vertex, and a clip whose channels have their own key times and interpolations.
#![allow(dead_code)]

pub mod gltf;
pub mod rigid;

use glam::{Mat4, Quat, Vec3, Vec4};
use rand::seq::SliceRandom;
use rand::Rng;
use rand::SeedableRng;
use rand_pcg::Pcg64;
use vkxform::{Channel, ChannelData, Clip, Interpolation, JointStorage, Skeleton, Skin, SkinnedMesh, Trs};

/// Everything a character is made of, in the form a glTF file holds it.
#[derive(Clone, Debug)]
pub struct Character {
    pub parents: Vec<Option<usize>>,
    pub rest: Vec<Trs>,
    /// Skin joint k is node `skin_joints[k]` (not in hierarchy order).
    pub skin_joints: Vec<usize>,
    pub inverse_bind: Vec<Mat4>,
    pub channels: Vec<(usize, ChannelData)>,
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub joints: Vec<[u16; 4]>,
    pub weights: Vec<Vec4>,
}

/// What to put in a character.
#[derive(Clone, Copy, Debug)]
pub struct Shape {
    pub nodes: usize,
    pub vertices: usize,
    /// Allow scale channels and non-uniform rest scale (off for dual-quaternion tests).
    pub scale: bool,
    /// Interpolations the channels draw from.
    pub interpolations: &'static [Interpolation],
}

pub const ALL: &[Interpolation] = &[
    Interpolation::Step,
    Interpolation::Slerp,
    Interpolation::CubicSpline,
];

fn quat_near(r: &mut Pcg64, q: Quat, angle: f32) -> Quat {
    let axis = Vec3::new(
        r.gen_range(-1.0..1.0),
        r.gen_range(-1.0..1.0),
        r.gen_range(-1.0..1.0),
    )
    .normalize_or(Vec3::Y);
    (q * Quat::from_axis_angle(axis, r.gen_range(-angle..angle))).normalize()
}

fn vec3(r: &mut Pcg64, s: f32) -> Vec3 {
    Vec3::new(r.gen_range(-s..s), r.gen_range(-s..s), r.gen_range(-s..s))
}

/// Model matrices of the rest pose.
pub fn rest_model(parents: &[Option<usize>], rest: &[Trs]) -> Vec<Mat4> {
    let s = Skeleton::new(parents).unwrap();
    let mut m: Vec<Mat4> = rest.iter().map(Trs::to_mat4).collect();
    for &j in s.order() {
        let j = j as usize;
        if let Some(p) = parents[j] {
            m[j] = m[p] * m[j];
        }
    }
    m
}

pub fn character(seed: u64, shape: Shape) -> Character {
    let mut r = Pcg64::seed_from_u64(seed);
    let n = shape.nodes.max(4);
    // Nodes in shuffled order; position 0 and 1 are the two roots. Node at position 0 is the
    // armature (not a joint, animated); every fourth node is a plain node between joints.
    let mut perm: Vec<usize> = (0..n).collect();
    perm.shuffle(&mut r);
    let mut parents = vec![None; n];
    for k in 2..n {
        let lo = k.saturating_sub(5);
        parents[perm[k]] = Some(perm[r.gen_range(lo..k)]);
    }
    let rest: Vec<Trs> = (0..n)
        .map(|_| {
            let s = if shape.scale {
                Vec3::new(
                    r.gen_range(0.8..1.2),
                    r.gen_range(0.8..1.2),
                    r.gen_range(0.8..1.2),
                )
            } else {
                Vec3::splat(r.gen_range(0.9..1.1))
            };
            Trs::new(vec3(&mut r, 0.5), quat_near(&mut r, Quat::IDENTITY, 0.8), s)
        })
        .collect();
    let mut skin_joints: Vec<usize> = (1..n).filter(|k| k % 4 != 3).map(|k| perm[k]).collect();
    skin_joints.shuffle(&mut r);
    let model = rest_model(&parents, &rest);
    let inverse_bind: Vec<Mat4> = skin_joints.iter().map(|j| model[*j].inverse()).collect();
    let mut channels = Vec::new();
    #[allow(clippy::needless_range_loop)]
    for node in 0..n {
        for property in 0..3 {
            if property == 2 && !shape.scale {
                continue;
            }
            if r.gen_bool(0.35) && node != perm[0] {
                continue;
            }
            let keys = r.gen_range(1..12);
            let mut t = r.gen_range(-0.2f32..0.3);
            let times: Vec<f32> = (0..keys)
                .map(|_| {
                    t += r.gen_range(0.05..0.4);
                    t
                })
                .collect();
            let interpolation = *shape.interpolations.choose(&mut r).unwrap();
            let cubic = interpolation == Interpolation::CubicSpline;
            let rest_n = rest[node];
            let data = match property {
                0 => {
                    let v: Vec<Quat> = (0..keys)
                        .map(|_| quat_near(&mut r, rest_n.rotation, 1.2))
                        .collect();
                    let tan = |r: &mut Pcg64| {
                        (0..keys)
                            .map(|_| Quat::from_vec4(vec3(r, 0.6).extend(r.gen_range(-0.6..0.6))))
                            .collect::<Vec<_>>()
                    };
                    ChannelData::Rotation(if cubic {
                        let (a, b) = (tan(&mut r), tan(&mut r));
                        Channel::cubic(times, v, a, b)
                    } else {
                        Channel::new(times, v, interpolation)
                    })
                }
                1 => {
                    let v: Vec<Vec3> = (0..keys)
                        .map(|_| rest_n.translation + vec3(&mut r, 0.3))
                        .collect();
                    let tan = |r: &mut Pcg64| (0..keys).map(|_| vec3(r, 1.0)).collect::<Vec<_>>();
                    ChannelData::Translation(if cubic {
                        let (a, b) = (tan(&mut r), tan(&mut r));
                        Channel::cubic(times, v, a, b)
                    } else {
                        Channel::new(times, v, interpolation)
                    })
                }
                _ => {
                    let v: Vec<Vec3> = (0..keys).map(|_| rest_n.scale + vec3(&mut r, 0.2)).collect();
                    let tan = |r: &mut Pcg64| (0..keys).map(|_| vec3(r, 0.5)).collect::<Vec<_>>();
                    ChannelData::Scale(if cubic {
                        let (a, b) = (tan(&mut r), tan(&mut r));
                        Channel::cubic(times, v, a, b)
                    } else {
                        Channel::new(times, v, interpolation)
                    })
                }
            };
            channels.push((node, data));
        }
    }
    channels.shuffle(&mut r);
    let k = skin_joints.len();
    let mut positions = Vec::with_capacity(shape.vertices);
    let mut normals = Vec::with_capacity(shape.vertices);
    let mut joints = Vec::with_capacity(shape.vertices);
    let mut weights = Vec::with_capacity(shape.vertices);
    for v in 0..shape.vertices {
        let first = r.gen_range(0..k);
        let around = model[skin_joints[first]].w_axis.truncate();
        positions.push(around + vec3(&mut r, 0.3));
        normals.push(vec3(&mut r, 1.0).normalize_or(Vec3::Z));
        let count = v % 5;
        let mut idx = [0u16; 4];
        let mut w = [0.0f32; 4];
        for s in 0..count {
            idx[s] = if s == 0 { first } else { r.gen_range(0..k) } as u16;
            w[s] = r.gen_range(0.1..1.0);
        }
        joints.push(idx);
        weights.push(Vec4::from(w));
    }
    Character {
        parents,
        rest,
        skin_joints,
        inverse_bind,
        channels,
        positions,
        normals,
        joints,
        weights,
    }
}

impl Character {
    pub fn skeleton(&self) -> Skeleton {
        Skeleton::new(&self.parents).unwrap()
    }

    pub fn skin(&self) -> Skin {
        Skin::new(&self.skeleton(), &self.skin_joints, &self.inverse_bind).unwrap()
    }

    pub fn mesh(&self, u8_indices: bool) -> SkinnedMesh {
        let joints = if u8_indices {
            JointStorage::U8(self.joints.iter().map(|i| i.map(|j| j as u8)).collect())
        } else {
            JointStorage::U16(self.joints.clone())
        };
        SkinnedMesh::new(
            self.positions.clone(),
            Some(self.normals.clone()),
            joints,
            self.weights.clone(),
            self.skin_joints.len(),
        )
        .unwrap()
    }

    pub fn clip(&self) -> Clip {
        Clip::new(Some("test".into()), &self.rest, &self.channels).unwrap()
    }

    /// The clip's key range, a little widened: times before the first and after the last key.
    pub fn times(&self, seed: u64, n: usize) -> Vec<f32> {
        let clip = self.clip();
        let mut r = Pcg64::seed_from_u64(seed);
        (0..n)
            .map(|_| r.gen_range(clip.start() - 0.5..clip.end() + 0.5))
            .collect()
    }
}
