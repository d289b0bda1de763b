//! `vkxform info MODEL`: what a glTF file holds (nodes, meshes and their vertices, skins,
//! animations and their channels), what `vkxform animate` can do with it (skinning, rigid
//! node animation, or nothing and why), and what the loader skipped or could not use. Needs no
//! device.

use crate::CliResult;
use serde_json::{json, Value};
use std::path::Path;
use vkxform::gltf::{LoadOptions, Model, Overview};
use vkxform::Interpolation;

/// What `animate` can do with the model: `skinning`, `rigid` or `nothing`, and a sentence.
fn animate(path: &Path, model: &Result<Model, vkxform::gltf::LoadError>) -> (&'static str, String) {
    match model {
        Err(e) => {
            let e = e.to_string();
            let why = e.strip_prefix(&format!("{}: ", path.display())).unwrap_or(&e);
            ("nothing", format!("nothing to animate: {why}"))
        }
        Ok(m) => {
            let s = m.summary();
            let clips = m.clips().len();
            if clips == 0 {
                return (
                    "nothing",
                    format!(
                        "nothing to animate: the file has no animations (its {} vertices stay in their rest pose)",
                        m.mesh().len()
                    ),
                );
            }
            if s.skinned_vertices > 0 {
                let rigid = if s.rigid_vertices > 0 {
                    format!(", and {} rigid vertices following their nodes", s.rigid_vertices)
                } else {
                    String::new()
                };
                let what = format!(
                    "skinning: {} skinned vertices on {} joints{rigid}, {clips} clip(s)",
                    s.skinned_vertices, s.joints
                );
                ("skinning", what)
            } else {
                let what = format!(
                    "rigid node animation: {} vertices of {} mesh instance(s) follow their nodes, {clips} clip(s)",
                    s.rigid_vertices, s.meshes
                );
                ("rigid", what)
            }
        }
    }
}

/// The file's contents as JSON.
fn document(o: &Overview) -> Value {
    json!({
        "nodes": o.nodes,
        "scenes": o.scenes,
        "scene": o.scene,
        "scene_nodes": o.scene_nodes,
        "roots": o.roots,
        "depth": o.depth,
        "meshes": o.meshes.iter().map(|m| json!({
            "index": m.index,
            "name": m.name,
            "primitives": m.primitives,
            "vertices": m.vertices,
            "normals": m.normals,
            "morph_targets": m.morph_targets,
            "instances": m.instances,
            "skinned_instances": m.skinned_instances,
        })).collect::<Vec<_>>(),
        "skins": o.skins.iter().map(|s| json!({
            "index": s.index,
            "name": s.name,
            "joints": s.joints,
            "instances": s.instances,
        })).collect::<Vec<_>>(),
        "animations": o.animations.iter().map(|a| json!({
            "index": a.index,
            "name": a.name,
            "channels": a.channels,
            "nodes": a.nodes,
            "translation": a.translation,
            "rotation": a.rotation,
            "scale": a.scale,
            "weights": a.weights,
            "start": a.start,
            "end": a.end,
            "duration": a.duration(),
            "interpolation": a.interpolations,
        })).collect::<Vec<_>>(),
        "cameras": o.cameras,
        "materials": o.materials,
        "images": o.images,
    })
}

/// The clips of a loaded model as JSON.
fn clips(model: &Model) -> Vec<Value> {
    model
        .clips()
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let tracks = c.tracks();
            let animated = |t: &[u32]| t.windows(2).filter(|w| w[1] - w[0] > 1).count();
            let mut kinds: Vec<&str> = Vec::new();
            for k in c.interpolations_used() {
                kinds.push(match k {
                    Interpolation::Step => "STEP",
                    Interpolation::CubicSpline => "CUBICSPLINE",
                    _ => "LINEAR",
                });
            }
            json!({
                "index": i,
                "name": c.name(),
                "start": c.start(),
                "end": c.end(),
                "duration": c.duration(),
                "animated": {
                    "rotations": animated(tracks.rotations().offsets()),
                    "translations": animated(tracks.translations().offsets()),
                    "scales": animated(tracks.scales().offsets()),
                },
                "interpolation": kinds,
            })
        })
        .collect()
}

fn name(n: &Option<String>) -> String {
    n.as_deref().map_or("(unnamed)".into(), |n| format!("{n:?}"))
}

/// Prints the model's summary (or JSON).
pub fn run(path: &Path, json: bool) -> CliResult {
    let overview = Overview::open(path)?;
    // Reports what is unsupported instead of failing on it.
    let model = Model::open_with(
        path,
        LoadOptions {
            ignore_unsupported: true,
        },
    );
    let (can, what) = animate(path, &model);
    let clips = model.as_ref().map(clips).unwrap_or_default();
    if json {
        let mut value = json!({
            "file": path.display().to_string(),
            "nodes": overview.nodes,
            "document": document(&overview),
            "animate": {"can": can, "what": what},
        });
        if let Ok(model) = &model {
            let s = model.summary();
            let loaded = json!({
                "skeleton_joints": model.skeleton().len(),
                "skeleton_depth": model.skeleton().depth(),
                "skin_joints": s.joints,
                "skins": s.skins,
                "meshes": s.meshes,
                "primitives": s.primitives,
                "vertices": model.mesh().len(),
                "skinned_vertices": s.skinned_vertices,
                "rigid_vertices": s.rigid_vertices,
                "normals": model.mesh().normals().is_some(),
                "joint_indices": match model.mesh().joint_indices() {
                    vkxform::JointIndices::U8(_) => "u8",
                    vkxform::JointIndices::U16(_) => "u16",
                },
                "clips": clips,
                "unsupported": model.ignored(),
            });
            if let (Value::Object(v), Value::Object(l)) = (&mut value, loaded) {
                v.extend(l);
            }
        }
        println!("{}", serde_json::to_string_pretty(&value)?);
        return Ok(());
    }
    let o = &overview;
    println!("{}", path.display());
    let scene = match o.scene {
        Some(s) => format!("scene {s} of {}", o.scenes),
        None => "no scene (every node counts)".into(),
    };
    println!(
        "  file: {} node(s); {scene}: {} node(s), {} root(s), {} level(s) deep",
        o.nodes, o.scene_nodes, o.roots, o.depth
    );
    println!(
        "  meshes: {} ({} instance(s) in the scene, {} skinned)",
        o.meshes.len(),
        o.mesh_instances(),
        o.skinned_instances()
    );
    for m in &o.meshes {
        let targets = if m.morph_targets > 0 {
            format!(", {} morph target(s)", m.morph_targets)
        } else {
            String::new()
        };
        println!(
            "    [{}] {}: {} primitive(s), {} vertices, normals: {}{targets}; {} instance(s), {} skinned",
            m.index,
            name(&m.name),
            m.primitives,
            m.vertices,
            if m.normals { "yes" } else { "no" },
            m.instances,
            m.skinned_instances
        );
    }
    println!("  skins: {}", o.skins.len());
    for s in &o.skins {
        println!(
            "    [{}] {}: {} joints, {} instance(s)",
            s.index,
            name(&s.name),
            s.joints,
            s.instances
        );
    }
    println!("  animations: {}", o.animations.len());
    for a in &o.animations {
        println!(
            "    [{}] {}: {} channel(s) on {} node(s) (translation {}, rotation {}, scale {}, weights {}), {:.3} s .. {:.3} s ({:.3} s), {}",
            a.index,
            name(&a.name),
            a.channels,
            a.nodes,
            a.translation,
            a.rotation,
            a.scale,
            a.weights,
            a.start,
            a.end,
            a.duration(),
            a.interpolations.join("/")
        );
    }
    println!(
        "  not loaded: {} camera(s), {} material(s), {} image(s)",
        o.cameras, o.materials, o.images
    );
    println!("  animate: {what}");
    let Ok(model) = &model else { return Ok(()) };
    let s = model.summary();
    println!(
        "  nodes: {} ({} in the skeleton, {} levels deep)",
        s.nodes,
        model.skeleton().len(),
        model.skeleton().depth()
    );
    println!("  skin joints: {} ({} skin(s))", s.joints, s.skins);
    println!(
        "  vertices: {} ({} skinned, {} rigid) in {} primitive(s) of {} mesh instance(s); normals: {}",
        model.mesh().len(),
        s.skinned_vertices,
        s.rigid_vertices,
        s.primitives,
        s.meshes,
        if model.mesh().normals().is_some() {
            "yes"
        } else {
            "no"
        }
    );
    println!("  clips: {}", clips.len());
    for c in &clips {
        let a = &c["animated"];
        let still = [&a["rotations"], &a["translations"], &a["scales"]]
            .iter()
            .all(|n| n.as_u64() == Some(0));
        println!(
            "    [{}] {:?}: {:.3} s .. {:.3} s ({:.3} s), animated rotations {} translations {} scales {}, {}{}",
            c["index"],
            c["name"].as_str().unwrap_or(""),
            c["start"].as_f64().unwrap_or(0.0),
            c["end"].as_f64().unwrap_or(0.0),
            c["duration"].as_f64().unwrap_or(0.0),
            a["rotations"],
            a["translations"],
            a["scales"],
            c["interpolation"]
                .as_array()
                .map(|k| k.iter().filter_map(|x| x.as_str()).collect::<Vec<_>>().join("/"))
                .unwrap_or_default(),
            if still {
                " (no motion of anything drawn)"
            } else {
                ""
            }
        );
    }
    for i in model.ignored() {
        println!("  unsupported (animate fails unless --ignore-unsupported): {i}");
    }
    Ok(())
}
