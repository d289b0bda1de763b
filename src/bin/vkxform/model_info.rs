//! `vkxform info MODEL`: what a glTF model holds for animation: clips, joints, vertices, and
//! what the loader skipped or could not use. Needs no device.

use crate::CliResult;
use std::path::Path;
use vkxform::gltf::{LoadOptions, Model};
use vkxform::Interpolation;

/// Prints the model's summary (or JSON).
pub fn run(path: &Path, json: bool) -> CliResult {
    // Reports what is unsupported instead of failing on it.
    let model = Model::open_with(
        path,
        LoadOptions {
            ignore_unsupported: true,
        },
    )?;
    let s = model.summary();
    let clips: Vec<serde_json::Value> = model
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
            serde_json::json!({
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
        .collect();
    if json {
        let value = serde_json::json!({
            "file": path.display().to_string(),
            "nodes": s.nodes,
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
        println!("{}", serde_json::to_string_pretty(&value)?);
        return Ok(());
    }
    println!("{}", path.display());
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
        println!(
            "    [{}] {:?}: {:.3} s .. {:.3} s ({:.3} s), animated rotations {} translations {} scales {}, {}",
            c["index"],
            c["name"].as_str().unwrap_or(""),
            c["start"].as_f64().unwrap_or(0.0),
            c["end"].as_f64().unwrap_or(0.0),
            c["duration"].as_f64().unwrap_or(0.0),
            c["animated"]["rotations"],
            c["animated"]["translations"],
            c["animated"]["scales"],
            c["interpolation"]
                .as_array()
                .map(|k| k.iter().filter_map(|x| x.as_str()).collect::<Vec<_>>().join("/"))
                .unwrap_or_default()
        );
    }
    for i in model.ignored() {
        println!("  unsupported (animate fails unless --ignore-unsupported): {i}");
    }
    Ok(())
}
