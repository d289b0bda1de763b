//! Building a [`Model`] from a glTF document: the nodes the skins need (joints and their
//! ancestors, plain nodes between joints included), one skin and one mesh merged from every
//! skinned (and rigid) mesh instance of the scene, and one [`Clip`] per animation.

use crate::anim::{Channel, ChannelData, Clip, JointStorage, Skeleton, Skin, SkinnedMesh, Trs};
use crate::gltf::accessor::{floats, uints, Data};
use crate::gltf::error::LoadError;
use crate::gltf::{bounds, document};
use crate::gltf::{LoadOptions, Model, Summary};
use crate::{Error, Interpolation};
use glam::{Mat4, Quat, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::animation::Property;
use gltf::mesh::Semantic;
use std::path::Path;

/// Extensions that change geometry or animation: a file that uses one cannot be skinned
/// correctly without it.
const GEOMETRY_EXTENSIONS: &[&str] = &[
    "KHR_mesh_quantization",
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_animation_pointer",
    "EXT_mesh_gpu_instancing",
    "KHR_texture_transform_geometry",
];

struct Ctx<'p> {
    path: &'p Path,
    opts: LoadOptions,
    ignored: Vec<String>,
}

impl Ctx<'_> {
    fn invalid(&self, what: impl Into<String>, reason: impl Into<String>) -> LoadError {
        LoadError::Invalid {
            path: self.path.to_path_buf(),
            what: what.into(),
            reason: reason.into(),
        }
    }

    /// An unsupported feature: an error, or with `ignore_unsupported` a note in the model.
    fn unsupported(&mut self, feature: String) -> Result<(), LoadError> {
        if self.opts.ignore_unsupported {
            self.ignored.push(feature);
            Ok(())
        } else {
            Err(LoadError::Unsupported {
                path: self.path.to_path_buf(),
                feature,
            })
        }
    }
}

fn mesh_name(m: &gltf::Mesh<'_>) -> String {
    match m.name() {
        Some(n) => format!("mesh {} ({n:?})", m.index()),
        None => format!("mesh {}", m.index()),
    }
}

fn animation_name(a: &gltf::Animation<'_>) -> String {
    match a.name() {
        Some(n) => format!("animation {} ({n:?})", a.index()),
        None => format!("animation {}", a.index()),
    }
}

/// A mesh instance: the node that places the mesh, and its skin.
struct Instance<'a> {
    node: gltf::Node<'a>,
    mesh: gltf::Mesh<'a>,
    skin: Option<gltf::Skin<'a>>,
}

/// Each node's membership of the scene that is loaded: the default one, else the first, else
/// (a file without scenes) every node.
pub(crate) fn scene_nodes(doc: &gltf::Document) -> Vec<bool> {
    let count = doc.nodes().len();
    let scene = doc.default_scene().or_else(|| doc.scenes().next());
    let mut in_scene = vec![scene.is_none(); count];
    if let Some(s) = &scene {
        let mut stack: Vec<gltf::Node<'_>> = s.nodes().collect();
        while let Some(n) = stack.pop() {
            if !in_scene[n.index()] {
                in_scene[n.index()] = true;
                stack.extend(n.children());
            }
        }
    }
    in_scene
}

pub(crate) fn build(
    bytes: &[u8],
    base: Option<&Path>,
    path: &Path,
    opts: LoadOptions,
) -> Result<Model, LoadError> {
    let mut cx = Ctx {
        path,
        opts,
        ignored: Vec::new(),
    };
    let checked = document::parse(bytes, path)?;
    let doc = &checked.doc;
    for ext in doc.extensions_used() {
        if GEOMETRY_EXTENSIONS.contains(&ext) {
            cx.unsupported(format!("extension {ext}"))?;
        }
    }
    let buffers = crate::gltf::buffers::load(doc, checked.blob, base, path)?;
    let input = buffers.iter().fold(bytes.len(), |n, b| n.saturating_add(b.len()));
    let data = Data::new(buffers, input);
    let count = doc.nodes().len();
    let parent = &checked.parent;
    let in_scene = scene_nodes(doc);
    let instances: Vec<Instance<'_>> = doc
        .nodes()
        .filter(|n| in_scene[n.index()])
        .filter_map(|n| {
            n.mesh().map(|mesh| Instance {
                skin: n.skin(),
                mesh,
                node: n,
            })
        })
        .collect();
    if instances.is_empty() {
        return Err(cx.invalid("the scene", "has no mesh: there is nothing to skin or move"));
    }
    // The nodes whose model matrices the meshes need: every joint (or rigid mesh node) and
    // all its ancestors, in node order.
    let mut needed = vec![false; count];
    let mark = |mut n: usize, needed: &mut Vec<bool>| {
        while !needed[n] {
            needed[n] = true;
            match parent[n] {
                Some(p) => n = p,
                None => break,
            }
        }
    };
    for i in &instances {
        match &i.skin {
            Some(s) => s.joints().for_each(|j| mark(j.index(), &mut needed)),
            None => mark(i.node.index(), &mut needed),
        }
    }
    let nodes: Vec<usize> = (0..count).filter(|n| needed[*n]).collect();
    let mut joint_of = vec![usize::MAX; count];
    for (j, n) in nodes.iter().enumerate() {
        joint_of[*n] = j;
    }
    let parents: Vec<Option<usize>> = nodes.iter().map(|n| parent[*n].map(|p| joint_of[p])).collect();
    let skeleton = Skeleton::new(&parents).map_err(|e| match e {
        Error::InvalidInput { index, reason, .. } => {
            cx.invalid(format!("node {}", index.map_or(0, |j| nodes[j])), reason)
        }
        other => cx.invalid("the node hierarchy", other.to_string()),
    })?;
    let rest: Vec<Trs> = nodes.iter().map(|n| checked.rest[*n]).collect();
    let (skin, mesh, summary) = merge_meshes(&mut cx, &instances, &data, &joint_of, &skeleton)?;
    let extent = mesh
        .positions()
        .iter()
        .map(|p| f64::from(p.length()))
        .fold(0.0, f64::max);
    let fits = |reach: &[bounds::Reach], during: &str| {
        bounds::check(
            &parents,
            skeleton.order(),
            reach,
            skin.joints(),
            skin.inverse_bind(),
            extent,
        )
        .map_err(|o| {
            let node = nodes[o.joint];
            let name = doc
                .nodes()
                .nth(node)
                .and_then(|n| n.name())
                .map_or(String::new(), |n| format!(" ({n:?})"));
            let what = if o.skinned {
                "the vertices it skins (through its inverse bind matrix) can reach"
            } else {
                "its transform composed with its ancestors' reaches"
            };
            LoadError::Invalid {
                path: path.to_path_buf(),
                what: format!("nodes[{node}]{name}"),
                reason: format!(
                    "{what} {:.3e} {during}, beyond f32's range: the output would be infinite or NaN",
                    o.bound
                ),
            }
        })
    };
    let reach = bounds::rest(&rest);
    fits(&reach, "in the rest pose")?;
    let meshes = instances.iter().map(|i| i.mesh.clone());
    let triangles = crate::gltf::faces::merged(meshes, &data, |m, p| {
        format!("{} primitive {}", mesh_name(m), p.index())
    })
    .map_err(|(what, reason)| cx.invalid(what, reason))?;
    let mut clips = Vec::new();
    for a in doc.animations() {
        let (channels, sources) = channels(&mut cx, &a, &data, &joint_of)?;
        fits(
            &bounds::widen(&reach, &channels),
            &format!("in {}", animation_name(&a)),
        )?;
        clips.push(clip(&cx, &a, &rest, &channels, &sources)?);
    }
    let names = nodes
        .iter()
        .map(|n| doc.nodes().nth(*n).and_then(|x| x.name().map(str::to_string)))
        .collect();
    Ok(Model {
        path: path.to_path_buf(),
        nodes,
        names,
        skeleton,
        rest,
        skin,
        mesh,
        triangles,
        clips,
        ignored: cx.ignored,
        summary: Summary {
            nodes: count,
            ..summary
        },
    })
}

/// One skin and one mesh from every mesh instance: skinned ones keep their joints (offset into
/// the merged joint list), rigid ones follow their node with weight 1.
fn merge_meshes(
    cx: &mut Ctx<'_>,
    instances: &[Instance<'_>],
    buffers: &Data,
    joint_of: &[usize],
    skeleton: &Skeleton,
) -> Result<(Skin, SkinnedMesh, Summary), LoadError> {
    let mut joints: Vec<usize> = Vec::new();
    let mut inverse_bind: Vec<Mat4> = Vec::new();
    let mut skin_base: Vec<(usize, usize)> = Vec::new();
    let mut positions = Vec::new();
    let mut normals: Option<Vec<Vec3>> = Some(Vec::new());
    let mut indices: Vec<[u16; 4]> = Vec::new();
    let mut weights = Vec::new();
    let mut all_u8 = true;
    let mut summary = Summary::default();
    for inst in instances {
        let mname = mesh_name(&inst.mesh);
        let base = match &inst.skin {
            Some(s) => match skin_base.iter().find(|(i, _)| *i == s.index()) {
                Some((_, b)) => *b,
                None => {
                    let b = joints.len();
                    let what = format!("skin {}", s.index());
                    let ibm = match s.inverse_bind_matrices() {
                        Some(a) => floats(&a, buffers, Dimensions::Mat4, &[]).map_err(|r| {
                            cx.invalid(
                                format!("accessor {} (inverse bind matrices of {what})", a.index()),
                                r,
                            )
                        })?,
                        None => Mat4::IDENTITY.to_cols_array().repeat(s.joints().len()),
                    };
                    if ibm.len() < 16 * s.joints().len() {
                        return Err(cx.invalid(
                            what,
                            format!(
                                "has {} joints but {} inverse bind matrices",
                                s.joints().len(),
                                ibm.len() / 16
                            ),
                        ));
                    }
                    for (k, j) in s.joints().enumerate() {
                        let m = Mat4::from_cols_slice(&ibm[16 * k..16 * k + 16]);
                        crate::affine::check_affine(&m, "inverse_bind", Some(k)).map_err(|e| {
                            cx.invalid(format!("{what} inverse bind matrix {k}"), e.to_string())
                        })?;
                        joints.push(joint_of[j.index()]);
                        inverse_bind.push(m);
                    }
                    skin_base.push((s.index(), b));
                    summary.skins += 1;
                    b
                }
            },
            None => {
                joints.push(joint_of[inst.node.index()]);
                inverse_bind.push(Mat4::IDENTITY);
                joints.len() - 1
            }
        };
        let skin_joints = inst.skin.as_ref().map_or(1, |s| s.joints().len());
        if inst.mesh.weights().is_some_and(|w| !w.is_empty())
            || inst.mesh.primitives().any(|p| p.morph_targets().next().is_some())
        {
            let n = inst
                .mesh
                .primitives()
                .map(|p| p.morph_targets().count())
                .max()
                .unwrap_or(0);
            cx.unsupported(format!(
                "morph targets ({mname}, {n} targets): its base shape is skinned without them"
            ))?;
        }
        for p in inst.mesh.primitives() {
            let what = format!("{mname} primitive {}", p.index());
            let acc = |s: Semantic| p.get(&s);
            let pos = acc(Semantic::Positions).ok_or_else(|| cx.invalid(&what, "has no POSITION"))?;
            let pv = floats(&pos, buffers, Dimensions::Vec3, &[])
                .map_err(|r| cx.invalid(format!("accessor {} (POSITION of {what})", pos.index()), r))?;
            let n = pv.len() / 3;
            let start = positions.len();
            positions.extend(pv.chunks_exact(3).map(Vec3::from_slice));
            match (acc(Semantic::Normals), normals.as_mut()) {
                (Some(a), Some(out)) => {
                    let nv = floats(&a, buffers, Dimensions::Vec3, &[])
                        .map_err(|r| cx.invalid(format!("accessor {} (NORMAL of {what})", a.index()), r))?;
                    if nv.len() != 3 * n {
                        return Err(cx.invalid(&what, "NORMAL and POSITION have different counts"));
                    }
                    out.extend(nv.chunks_exact(3).map(Vec3::from_slice));
                }
                (None, Some(_)) => normals = None,
                _ => {}
            }
            if inst.skin.is_none() {
                indices.extend(std::iter::repeat_n([base as u16, 0, 0, 0], n));
                weights.extend(std::iter::repeat_n(Vec4::X, n));
                summary.rigid_vertices += n;
                summary.primitives += 1;
                continue;
            }
            if acc(Semantic::Joints(1)).is_some() || acc(Semantic::Weights(1)).is_some() {
                cx.unsupported(format!("more than four influences per vertex (JOINTS_1 / WEIGHTS_1 of {what}): only the first four are used"))?;
            }
            let (Some(ja), Some(wa)) = (acc(Semantic::Joints(0)), acc(Semantic::Weights(0))) else {
                return Err(cx.invalid(&what, "is skinned but lacks JOINTS_0 or WEIGHTS_0"));
            };
            all_u8 &= ja.data_type() == DataType::U8;
            let jv = uints(&ja, buffers, Dimensions::Vec4, &[DataType::U8, DataType::U16])
                .map_err(|r| cx.invalid(format!("accessor {} (JOINTS_0 of {what})", ja.index()), r))?;
            let wv = floats(&wa, buffers, Dimensions::Vec4, &[DataType::U8, DataType::U16])
                .map_err(|r| cx.invalid(format!("accessor {} (WEIGHTS_0 of {what})", wa.index()), r))?;
            if jv.len() != 4 * n || wv.len() != 4 * n {
                return Err(cx.invalid(&what, "JOINTS_0, WEIGHTS_0 and POSITION have different counts"));
            }
            for v in 0..n {
                let mut idx = [0u16; 4];
                for s in 0..4 {
                    let j = jv[4 * v + s] as usize;
                    // Zero-weight slots too: the specification asks for valid indices (0)
                    // there, and a validator rejects others.
                    if j >= skin_joints {
                        return Err(cx.invalid(
                            format!("{what} vertex {v}"),
                            format!(
                                "joint index {j} (slot {s}, weight {}) is past the skin's {skin_joints} joints",
                                wv[4 * v + s]
                            ),
                        ));
                    }
                    let merged = base + j;
                    idx[s] = u16::try_from(merged)
                        .map_err(|_| cx.invalid(&what, "more than 65,536 joints in all skins"))?;
                }
                indices.push(idx);
                weights.push(Vec4::from_slice(&wv[4 * v..4 * v + 4]));
            }
            summary.skinned_vertices += positions.len() - start;
            summary.primitives += 1;
        }
    }
    let skin =
        Skin::new(skeleton, &joints, &inverse_bind).map_err(|e| cx.invalid("the skins", e.to_string()))?;
    let storage = if all_u8 && joints.len() <= 256 {
        JointStorage::U8(indices.iter().map(|i| i.map(|j| j as u8)).collect())
    } else {
        JointStorage::U16(indices)
    };
    let mesh = SkinnedMesh::new(positions, normals, storage, weights, joints.len()).map_err(|e| match e {
        Error::InvalidInput {
            argument,
            index,
            reason,
        } => cx.invalid(
            format!("the merged mesh's {argument} at vertex {}", index.unwrap_or(0)),
            reason,
        ),
        other => cx.invalid("the merged mesh", other.to_string()),
    })?;
    summary.joints = joints.len();
    summary.meshes = instances.len();
    Ok((skin, mesh, summary))
}

/// The channels of one animation over the skeleton's joints, with the glTF channel each came
/// from; channels of nodes the meshes do not depend on are left out (they move nothing).
type Channels = (Vec<(usize, ChannelData)>, Vec<usize>);

fn channels(
    cx: &mut Ctx<'_>,
    a: &gltf::Animation<'_>,
    buffers: &Data,
    joint_of: &[usize],
) -> Result<Channels, LoadError> {
    let name = animation_name(a);
    let mut channels = Vec::new();
    let mut sources = Vec::new();
    for c in a.channels() {
        let what = format!("{name} channel {}", c.index());
        let target = c.target();
        let joint = joint_of[target.node().index()];
        // Every channel's keys are read and checked, also those left out.
        let s = c.sampler();
        let input = s.input();
        let times = floats(&input, buffers, Dimensions::Scalar, &[])
            .map_err(|r| cx.invalid(format!("accessor {} (input of {what})", input.index()), r))?;
        if let Some(k) = (1..times.len()).find(|k| times[*k] <= times[k - 1]) {
            return Err(cx.invalid(
                format!(
                    "animations[{}].samplers[{}].input (of {what})",
                    a.index(),
                    s.index()
                ),
                format!(
                    "key time {k} ({}) is not greater than key time {} ({}): times must increase",
                    times[k],
                    k - 1,
                    times[k - 1]
                ),
            ));
        }
        if target.property() == Property::MorphTargetWeights {
            cx.unsupported(format!("morph target weights ({what})"))?;
            continue;
        }
        let output = s.output();
        let (dims, norm): (Dimensions, &[DataType]) = match target.property() {
            Property::Rotation => (
                Dimensions::Vec4,
                &[DataType::I8, DataType::U8, DataType::I16, DataType::U16],
            ),
            _ => (Dimensions::Vec3, &[]),
        };
        let values = floats(&output, buffers, dims, norm)
            .map_err(|r| cx.invalid(format!("accessor {} (output of {what})", output.index()), r))?;
        let interpolation = match s.interpolation() {
            gltf::animation::Interpolation::Linear => Interpolation::Slerp,
            gltf::animation::Interpolation::Step => Interpolation::Step,
            gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
        };
        let per = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        let width = if dims == Dimensions::Vec4 { 4 } else { 3 };
        if values.len() != per * width * times.len() {
            return Err(cx.invalid(
                &what,
                format!(
                    "{} output values for {} key times ({} expected)",
                    values.len() / width,
                    times.len(),
                    per * times.len()
                ),
            ));
        }
        if joint == usize::MAX {
            continue;
        }
        let data = if width == 4 {
            let q: Vec<Quat> = values.chunks_exact(4).map(Quat::from_slice).collect();
            ChannelData::Rotation(split(times, q, interpolation))
        } else {
            let v: Vec<Vec3> = values.chunks_exact(3).map(Vec3::from_slice).collect();
            let ch = split(times, v, interpolation);
            if target.property() == Property::Scale {
                ChannelData::Scale(ch)
            } else {
                ChannelData::Translation(ch)
            }
        };
        channels.push((joint, data));
        sources.push(c.index());
    }
    Ok((channels, sources))
}

/// One animation as a clip over the skeleton's joints.
fn clip(
    cx: &Ctx<'_>,
    a: &gltf::Animation<'_>,
    rest: &[Trs],
    channels: &[(usize, ChannelData)],
    sources: &[usize],
) -> Result<Clip, LoadError> {
    let name = animation_name(a);
    Clip::new(
        a.name()
            .map(str::to_string)
            .or(Some(format!("animation {}", a.index()))),
        rest,
        channels,
    )
    .map_err(|e| match e {
        Error::InvalidInput {
            argument,
            index,
            reason,
        } => {
            // `channels[i]...` names the clip's channel: say which glTF channel it is.
            let at = argument
                .strip_prefix("channels[")
                .and_then(|r| r.split_once(']'))
                .and_then(|(i, rest)| Some((sources.get(i.parse::<usize>().ok()?)?, rest)));
            let what = match (at, index) {
                (Some((c, field)), Some(k)) => format!("{name} channel {c}{field} key {k}"),
                (Some((c, field)), None) => format!("{name} channel {c}{field}"),
                (None, Some(k)) if argument == "channels" => {
                    format!("{name} channel {}", sources.get(k).copied().unwrap_or(k))
                }
                _ => format!("{name} ({argument})"),
            };
            cx.invalid(what, reason)
        }
        other => cx.invalid(name.clone(), other.to_string()),
    })
}

/// A channel from glTF sampler output: values as they are, or for CUBICSPLINE the
/// (in-tangent, value, out-tangent) triples of each key.
fn split<K: Copy>(times: Vec<f32>, values: Vec<K>, interpolation: Interpolation) -> Channel<K> {
    if interpolation != Interpolation::CubicSpline {
        return Channel::new(times, values, interpolation);
    }
    let a = values.iter().step_by(3).copied().collect();
    let v = values.iter().skip(1).step_by(3).copied().collect();
    let b = values.iter().skip(2).step_by(3).copied().collect();
    Channel::cubic(times, v, a, b)
}
