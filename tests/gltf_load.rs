//! glTF loading: models written by the tests (serde_json, not the loader's crate) as .glb,
//! .gltf with an external .bin and with a data URI; u8 and u16 joints, float and normalised
//! weights, sparse positions, a rigid mesh, two clips; skinned on the device against the f64
//! reference of the character the file was written from; a model without skins, whose meshes
//! follow their nodes; `Overview` of what a file holds. Unsupported features are named.
mod characters;
mod common;

use characters::gltf::{write, Write, RIGID};
use characters::rigid::{rigid, Rigid, QUAD, REST, STEPS, TRIANGLE};
use characters::*;
use common::*;
use glam::Vec3;
use vkxform::cpu::clip as cc;
use vkxform::gltf::{LoadError, LoadOptions, Model, Overview};
use vkxform::{ClipOptions, Interpolation};

const SHAPE: Shape = Shape {
    nodes: 30,
    vertices: 403,
    scale: true,
    interpolations: ALL,
};

/// The loaded model's skinned positions on the device at `times` (`[time * vertices + v]`).
fn play(gpu: &vkxform::Gpu, model: &Model, clip: &vkxform::Clip, times: &[f32]) -> Vec<Vec3> {
    let skin = gpu
        .upload_skin(model.skeleton(), model.skin(), model.mesh())
        .unwrap();
    gpu.evaluate_clip(
        &gpu.upload_clip(clip).unwrap(),
        &skin,
        times,
        ClipOptions::default(),
    )
    .unwrap()
}

/// Skins the loaded model on the device and compares with the f64 reference of the character
/// it was written from (whose node numbering, skeleton and clip the loader had to recover).
fn check_against_character(model: &Model, ch: &Character) {
    let Some(gpu) = gpu() else { return };
    let (idx, clip) = model.clip("test").unwrap();
    assert_eq!(idx, 0);
    assert_eq!(model.clip("1").unwrap().1.name(), Some("slide"));
    let times = ch.times(5, 11);
    let opts = ClipOptions::default();
    let got = play(gpu, model, clip, &times);
    let v = ch.positions.len();
    // The reference: the character's own skeleton, skin and clip, with the mesh as loaded
    // (its weights may be quantised).
    let mesh = model.mesh();
    let skinned: Vec<usize> = (0..mesh.len()).filter(|i| *i < v).collect();
    let want = cc::exact::evaluate_clip(
        &ch.clip(),
        &ch.skeleton(),
        &ch.skin(),
        &sub_mesh(mesh, v, ch),
        &times,
        opts,
        false,
    )
    .unwrap();
    let got_skinned: Vec<Vec3> = (0..times.len())
        .flat_map(|c| skinned.iter().map(move |i| (c, *i)))
        .map(|(c, i)| got[c * mesh.len() + i])
        .collect();
    let e = worst_of_extent(&got_skinned, &want, v);
    println!("loaded model against the character's f64 reference: {e:.2e}");
    assert!(e < 1e-6, "{e:e}");
}

/// The first `v` vertices of the loaded mesh (the skinned ones) with the character's joint count.
fn sub_mesh(mesh: &vkxform::SkinnedMesh, v: usize, ch: &Character) -> vkxform::SkinnedMesh {
    let idx: Vec<[u16; 4]> = (0..v).map(|i| mesh.joint_indices().get(i)).collect();
    vkxform::SkinnedMesh::new(
        mesh.positions()[..v].to_vec(),
        mesh.normals().map(|n| n[..v].to_vec()),
        vkxform::JointStorage::U16(idx),
        mesh.weights()[..v].to_vec(),
        ch.skin_joints.len(),
    )
    .unwrap()
}

#[test]
fn glb_with_u16_joints_and_float_weights() {
    let ch = character(1, SHAPE);
    let files = write(&ch, Write::default());
    let model = Model::from_slice(&files.glb(), None, LoadOptions::default()).unwrap();
    let s = model.summary();
    assert_eq!(
        (s.skinned_vertices, s.rigid_vertices, s.skins, s.primitives),
        (403, 0, 1, 2)
    );
    assert_eq!(model.skin().len(), ch.skin_joints.len());
    assert!(matches!(
        model.mesh().joint_indices(),
        vkxform::JointIndices::U16(_)
    ));
    assert!(model.mesh().normals().is_some());
    assert_eq!(model.clips().len(), 2);
    assert!(model.ignored().is_empty());
    check_against_character(&model, &ch);
}

#[test]
fn gltf_with_an_external_bin_u8_joints_and_normalised_weights() {
    let ch = character(2, SHAPE);
    let files = write(
        &ch,
        Write {
            u8_joints: true,
            u8_weights: true,
            ..Write::default()
        },
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("my model.bin"), &files.bin).unwrap();
    let path = dir.path().join("model.gltf");
    std::fs::write(&path, files.gltf_with_uri("my%20model.bin")).unwrap();
    let model = Model::open(&path).unwrap();
    assert!(matches!(
        model.mesh().joint_indices(),
        vkxform::JointIndices::U8(_)
    ));
    // Normalised bytes: k / 255.
    let w = model.mesh().weights()[1];
    assert!((w.x * 255.0 - (w.x * 255.0).round()).abs() < 1e-3, "{w}");
    check_against_character(&model, &ch);
    std::fs::remove_file(dir.path().join("my model.bin")).unwrap();
    match Model::open(&path).unwrap_err() {
        LoadError::Io { what, .. } => assert!(what.contains("buffer 0"), "{what}"),
        other => panic!("{other}"),
    }
}

#[test]
fn gltf_with_a_data_uri_sparse_positions_and_a_rigid_mesh() {
    let ch = character(3, SHAPE);
    let on = ch.skin_joints[2];
    let files = write(
        &ch,
        Write {
            sparse_positions: true,
            rigid_on: Some(on),
            ..Write::default()
        },
    );
    let model = Model::from_slice(&files.gltf_embedded(), None, LoadOptions::default()).unwrap();
    assert_eq!(model.summary().rigid_vertices, 3);
    assert_eq!(model.mesh().len(), 406);
    assert!(model.mesh().normals().is_none(), "the rigid mesh has no normals");
    check_against_character(&model, &ch);
    // The rigid mesh follows its node: translated by 0.5 in y below the node.
    let Some(gpu) = gpu() else { return };
    let times = [0.3f32];
    let got = play(gpu, &model, model.clip("test").unwrap().1, &times);
    let world =
        cc::evaluate_clip_model(&ch.clip(), &ch.skeleton(), &times, ClipOptions::default()).unwrap()[on];
    for (k, p) in RIGID.iter().enumerate() {
        let want = world.transform_point3(*p + Vec3::new(0.0, 0.5, 0.0));
        assert!(got[403 + k].abs_diff_eq(want, 1e-4), "{} vs {want}", got[403 + k]);
    }
}

#[test]
fn cubic_step_and_linear_channels_load_with_their_interpolation() {
    for only in [&[Interpolation::CubicSpline][..], &[Interpolation::Step][..]] {
        let only: &'static [Interpolation] = if only[0] == Interpolation::Step {
            &[Interpolation::Step]
        } else {
            &[Interpolation::CubicSpline]
        };
        let ch = character(
            4,
            Shape {
                interpolations: only,
                ..SHAPE
            },
        );
        let model =
            Model::from_slice(&write(&ch, Write::default()).glb(), None, LoadOptions::default()).unwrap();
        check_against_character(&model, &ch);
    }
}

fn unsupported(e: LoadError) -> String {
    match e {
        LoadError::Unsupported { feature, .. } => feature,
        other => panic!("expected Unsupported, got {other}"),
    }
}

#[test]
fn unsupported_features_are_named() {
    let ch = character(
        6,
        Shape {
            nodes: 10,
            vertices: 20,
            ..SHAPE
        },
    );
    let glb = |w: Write| write(&ch, w).glb();
    let morph = glb(Write {
        morph_target: true,
        ..Write::default()
    });
    let f = unsupported(Model::from_slice(&morph, None, LoadOptions::default()).unwrap_err());
    assert!(f.contains("morph targets"), "{f}");
    let m = Model::from_slice(
        &morph,
        None,
        LoadOptions {
            ignore_unsupported: true,
        },
    )
    .unwrap();
    assert!(
        m.ignored().iter().any(|i| i.contains("morph targets")),
        "{:?}",
        m.ignored()
    );
    let f = unsupported(
        Model::from_slice(
            &glb(Write {
                second_influences: true,
                ..Write::default()
            }),
            None,
            LoadOptions::default(),
        )
        .unwrap_err(),
    );
    assert!(f.contains("JOINTS_1"), "{f}");
    let f = unsupported(
        Model::from_slice(
            &glb(Write {
                required_extension: Some("KHR_draco_mesh_compression"),
                ..Write::default()
            }),
            None,
            LoadOptions {
                ignore_unsupported: true,
            },
        )
        .unwrap_err(),
    );
    assert!(f.contains("KHR_draco_mesh_compression"), "{f}");
    let files = write(&ch, Write::default());
    let f = unsupported(
        Model::from_slice(
            &files.gltf_with_uri("https://example.com/model.bin"),
            None,
            LoadOptions::default(),
        )
        .unwrap_err(),
    );
    assert!(f.contains("https"), "{f}");
}

#[test]
fn bad_data_is_named_by_its_gltf_object() {
    let ch = character(
        7,
        Shape {
            nodes: 10,
            vertices: 20,
            ..SHAPE
        },
    );
    let files = write(&ch, Write::default());
    let invalid = |json: &serde_json::Value| match Model::from_slice(
        &characters::gltf::Files {
            json: json.clone(),
            bin: files.bin.clone(),
        }
        .glb(),
        None,
        LoadOptions::default(),
    )
    .unwrap_err()
    {
        LoadError::Invalid { what, reason, .. } => format!("{what}: {reason}"),
        other => panic!("expected Invalid, got {other}"),
    };
    let mut j = files.json.clone();
    let pos = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize;
    j["accessors"][pos]["count"] = serde_json::json!(100_000);
    let m = invalid(&j);
    assert!(
        m.contains(&format!(
            "accessors[{pos}] (meshes[0].primitives[0].attributes.POSITION)"
        )) && m.contains("100000 elements"),
        "{m}"
    );
    let mut j = files.json.clone();
    j["skins"][0]["joints"] = serde_json::json!(ch.skin_joints[..3]);
    let m = invalid(&j);
    assert!(
        m.contains("vertex") && m.contains("past the skin's 3 joints"),
        "{m}"
    );
    match Model::from_slice(b"{\"asset\": 1}", None, LoadOptions::default()).unwrap_err() {
        LoadError::Malformed { .. } => {}
        other => panic!("{other}"),
    }
}

#[test]
fn a_model_without_skins_moves_its_meshes_with_their_nodes() {
    let files = rigid(Rigid {
        meshes: true,
        animation: true,
    });
    let model = Model::from_slice(&files.glb(), None, LoadOptions::default()).unwrap();
    let s = model.summary();
    assert_eq!(
        (
            s.skins,
            s.meshes,
            s.skinned_vertices,
            s.rigid_vertices,
            s.primitives
        ),
        (0, 2, 0, 7, 2)
    );
    assert_eq!(model.skeleton().len(), 3);
    assert!(model.mesh().normals().is_none(), "the triangle has no normals");
    let (_, clip) = model.clip("spin").unwrap();
    assert_eq!((clip.start(), clip.end()), (0.0, 2.0));
    let Some(gpu) = gpu() else { return };
    let times = [-1.0f32, 0.0, 0.4, 0.5, 0.75, 1.0, 1.49, 1.5, 2.0, 3.0];
    let got = play(gpu, &model, clip, &times);
    for (c, &t) in times.iter().enumerate() {
        // LINEAR turns about one axis: the angle is linear in time, held past the keys.
        let root = glam::Mat4::from_translation(REST[0])
            * glam::Mat4::from_quat(glam::Quat::from_rotation_y(0.5 * t.clamp(0.0, 2.0)));
        let arm = root * glam::Mat4::from_translation(REST[1]);
        let step = if t < 1.5 { STEPS[0] } else { STEPS[1] };
        let hand = arm * glam::Mat4::from_translation(step);
        let want: Vec<Vec3> = TRIANGLE
            .iter()
            .map(|p| arm.transform_point3(*p))
            .chain(QUAD.iter().map(|p| hand.transform_point3(*p)))
            .collect();
        for (v, w) in want.iter().enumerate() {
            let g = got[c * 7 + v];
            assert!(g.abs_diff_eq(*w, 1e-5), "time {t} vertex {v}: {g} vs {w}");
        }
    }
}

#[test]
fn overview_describes_what_a_file_holds() {
    let o = Overview::from_slice(
        &rigid(Rigid {
            meshes: true,
            animation: true,
        })
        .glb(),
        None,
    )
    .unwrap();
    assert_eq!(
        (o.nodes, o.scenes, o.scene, o.scene_nodes, o.roots, o.depth),
        (3, 1, Some(0), 3, 1, 3)
    );
    let m: Vec<_> = o
        .meshes
        .iter()
        .map(|m| (m.name.as_deref(), m.vertices, m.normals, m.instances))
        .collect();
    assert_eq!(m, [(Some("triangle"), 3, false, 1), (Some("quad"), 4, true, 1)]);
    assert!(o.skins.is_empty());
    let a = &o.animations[0];
    assert_eq!(
        (a.channels, a.nodes, a.rotation, a.translation, a.scale),
        (2, 2, 1, 1, 0)
    );
    assert_eq!((a.start, a.end, a.duration()), (0.0, 2.0, 2.0));
    assert_eq!(a.interpolations, ["LINEAR", "STEP"]);
    // Without meshes: described, but nothing to load.
    let bare = rigid(Rigid {
        meshes: false,
        animation: false,
    })
    .glb();
    let o = Overview::from_slice(&bare, None).unwrap();
    assert_eq!((o.nodes, o.meshes.len(), o.animations.len()), (3, 0, 0));
    match Model::from_slice(&bare, None, LoadOptions::default()).unwrap_err() {
        LoadError::Invalid { what, reason, .. } => {
            assert!(
                what == "the scene" && reason.contains("has no mesh"),
                "{what}: {reason}"
            )
        }
        other => panic!("{other}"),
    }
    // A skinned character.
    let ch = character(8, SHAPE);
    let o = Overview::from_slice(&write(&ch, Write::default()).glb(), None).unwrap();
    assert_eq!(o.skins[0].joints, ch.skin_joints.len());
    assert_eq!(
        (o.meshes[0].vertices, o.meshes[0].skinned_instances),
        (SHAPE.vertices, 1)
    );
    assert_eq!(o.animations.len(), 2);
    assert_eq!(o.animations[0].start, ch.clip().start());
    assert_eq!(o.animations[0].end, ch.clip().end());
}

/// Writes a model and this library's skinned positions for the optional three.js cross-check
/// (`scripts/threejs-crosscheck/`): `VKXFORM_CROSSCHECK_DIR=DIR cargo test --release --test
/// gltf_load -- --ignored write_threejs_crosscheck`.
#[test]
#[ignore = "writes files for the optional three.js cross-check"]
fn write_threejs_crosscheck() {
    let Some(gpu) = gpu() else { return };
    let dir =
        std::path::PathBuf::from(std::env::var("VKXFORM_CROSSCHECK_DIR").expect("VKXFORM_CROSSCHECK_DIR"));
    let mut ch = character(
        11,
        Shape {
            nodes: 40,
            vertices: 2_000,
            ..SHAPE
        },
    );
    // three.js gives vertices of no influence full weight on their first joint (this library
    // keeps them in the bind pose), and its clips start at 0: make both agree.
    for (w, i) in ch.weights.iter_mut().zip(&mut ch.joints) {
        if *w == glam::Vec4::ZERO {
            *w = glam::Vec4::X;
            i[0] = 0;
        }
    }
    let start = ch.clip().start();
    for (_, data) in &mut ch.channels {
        let times = match data {
            vkxform::ChannelData::Rotation(c) => &mut c.times,
            vkxform::ChannelData::Translation(c) | vkxform::ChannelData::Scale(c) => &mut c.times,
        };
        times.iter_mut().for_each(|t| *t -= start);
    }
    let glb = write(&ch, Write::default()).glb();
    std::fs::write(dir.join("model.glb"), &glb).unwrap();
    let model = Model::from_slice(&glb, None, LoadOptions::default()).unwrap();
    let clip = model.clip("test").unwrap().1;
    let d = clip.duration();
    let times: Vec<f32> = (0..=40).map(|k| d * k as f32 / 36.0).collect();
    let got = play(gpu, &model, clip, &times);
    let flat: Vec<f32> = got.iter().flat_map(|p| p.to_array()).collect();
    let json = serde_json::json!({"times": times, "vertices": model.mesh().len(), "positions": flat});
    std::fs::write(dir.join("expected.json"), serde_json::to_vec(&json).unwrap()).unwrap();
}
