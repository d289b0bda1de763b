//! `vkxform info`: the real binary, run as a user runs it: devices, and glTF models with and
//! without skins.
mod characters;

use characters::rigid::{rigid, Rigid};
use std::process::{Command, Output};

fn info(args: &[&str], no_driver: bool) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_vkxform"));
    cmd.arg("info").args(args).env("VKXFORM_VALIDATION", "1");
    if no_driver {
        cmd.env("VK_DRIVER_FILES", "/nonexistent.json")
            .env("VK_ICD_FILENAMES", "/nonexistent.json");
    }
    cmd.output().expect("run vkxform info")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The names of the devices the library sees (the same loader and drivers as the binary).
fn device_names() -> Vec<String> {
    let (devices, _) = vkxform::enumerate_devices(&vkxform::GpuOptions::default()).expect("a Vulkan driver");
    assert!(!devices.is_empty(), "no Vulkan device for the tests");
    devices.into_iter().map(|d| d.name).collect()
}

#[test]
fn info_lists_every_device() {
    let out = info(&[], false);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "stdout:\n{stdout}\nstderr:\n{stderr}");
    for name in device_names() {
        assert!(stdout.contains(&name), "no `{name}` in:\n{stdout}");
    }
    assert!(stdout.contains("Vulkan device(s)"), "{stdout}");
}

#[test]
fn info_json_has_devices_and_chosen() {
    let out = info(&["--json"], false);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("info --json is JSON");
    let devices = v["devices"].as_array().expect("`devices` array");
    assert!(!devices.is_empty(), "{stdout}");
    let chosen = v["chosen"].as_u64().expect("`chosen` index");
    assert!((chosen as usize) < devices.len(), "{stdout}");
    let names: Vec<&str> = devices.iter().map(|d| d["name"].as_str().unwrap_or("")).collect();
    assert_eq!(names, device_names(), "{stdout}");
}

#[test]
fn malformed_environment_exits_2_naming_the_variable() {
    for (var, value) in [
        ("VKXFORM_MEMORY_BUDGET", "bogus"),
        ("VKXFORM_MEMORY_BUDGET", "16E"),
        ("VKXFORM_MEMORY_BUDGET", "-1"),
        ("VKXFORM_TIMEOUT_MS", "abc"),
        ("VKXFORM_ZERO_COPY", "banana"),
        ("VKXFORM_VALIDATION", "maybe"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_vkxform"))
            .arg("info")
            .env(var, value)
            .output()
            .expect("run vkxform info");
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{var}={value}: {stderr}");
        assert!(
            stderr.contains(var) && stderr.contains(value),
            "{var}={value}: {stderr}"
        );
    }
}

#[test]
fn info_without_driver_exits_2_with_install_hint() {
    let out = info(&[], true);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr:\n{stderr}");
    assert!(stderr.contains("mesa-vulkan-drivers"), "{stderr}");
    assert!(stderr.starts_with("vkxform: "), "{stderr}");
}

/// `info MODEL` and `info MODEL --json` on `glb`, which must succeed.
fn model_info(glb: &[u8]) -> (String, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.glb");
    std::fs::write(&path, glb).unwrap();
    let p = path.to_str().unwrap();
    let out = info(&[p], true);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{}", text(&out.stderr));
    let json = info(&[p, "--json"], true);
    assert_eq!(json.status.code(), Some(0), "stderr:\n{}", text(&json.stderr));
    (
        text(&out.stdout),
        serde_json::from_slice(&json.stdout).expect("info --json is JSON"),
    )
}

#[test]
fn info_describes_a_model_without_skins_and_its_rigid_animation() {
    let glb = rigid(Rigid {
        meshes: true,
        animation: true,
    })
    .glb();
    let (s, v) = model_info(&glb);
    for want in [
        "file: 3 node(s); scene 0 of 1: 3 node(s), 1 root(s), 3 level(s) deep",
        "meshes: 2 (2 instance(s) in the scene, 0 skinned)",
        "[0] \"triangle\": 1 primitive(s), 3 vertices, normals: no; 1 instance(s), 0 skinned",
        "[1] \"quad\": 1 primitive(s), 4 vertices, normals: yes",
        "skins: 0",
        "animations: 1",
        "[0] \"spin\": 2 channel(s) on 2 node(s) (translation 1, rotation 1, scale 0, weights 0), 0.000 s .. 2.000 s (2.000 s), LINEAR/STEP",
        "animate: rigid node animation: 7 vertices of 2 mesh instance(s) follow their nodes, 1 clip(s)",
        "vertices: 7 (0 skinned, 7 rigid)",
        "clips: 1",
    ] {
        assert!(s.contains(want), "no {want:?} in:\n{s}");
    }
    assert_eq!(v["animate"]["can"], "rigid", "{v}");
    let d = &v["document"];
    assert_eq!(
        (d["nodes"].as_u64(), d["depth"].as_u64()),
        (Some(3), Some(3)),
        "{v}"
    );
    assert_eq!(d["meshes"][1]["vertices"], 4, "{v}");
    assert_eq!(d["animations"][0]["channels"], 2, "{v}");
    assert_eq!(d["animations"][0]["duration"], 2.0, "{v}");
    assert_eq!(v["rigid_vertices"], 7, "{v}");
    assert_eq!(v["clips"][0]["name"], "spin", "{v}");
}

#[test]
fn info_says_when_there_is_nothing_to_animate() {
    let (s, v) = model_info(
        &rigid(Rigid {
            meshes: false,
            animation: false,
        })
        .glb(),
    );
    assert!(s.contains("meshes: 0") && s.contains("animations: 0"), "{s}");
    assert!(
        s.contains("animate: nothing to animate") && s.contains("has no mesh"),
        "{s}"
    );
    assert_eq!(v["animate"]["can"], "nothing", "{v}");
    assert!(v.get("vertices").is_none(), "{v}");
    let (s, v) = model_info(
        &rigid(Rigid {
            meshes: true,
            animation: false,
        })
        .glb(),
    );
    assert!(
        s.contains("nothing to animate: the file has no animations"),
        "{s}"
    );
    assert_eq!(v["animate"]["can"], "nothing", "{v}");
    assert_eq!(v["vertices"], 7, "{v}");
}

#[test]
fn info_on_a_skinned_model_says_animate_skins_it() {
    let ch = characters::character(
        3,
        characters::Shape {
            nodes: 8,
            vertices: 24,
            scale: true,
            interpolations: characters::ALL,
        },
    );
    let glb = characters::gltf::write(&ch, characters::gltf::Write::default()).glb();
    let (s, v) = model_info(&glb);
    assert!(
        s.contains(&format!(
            "animate: skinning: 24 skinned vertices on {} joints, 2 clip(s)",
            ch.skin_joints.len()
        )),
        "{s}"
    );
    assert!(
        s.contains(&format!(
            "[0] (unnamed): {} joints, 1 instance(s)",
            ch.skin_joints.len()
        )),
        "{s}"
    );
    assert_eq!(v["animate"]["can"], "skinning", "{v}");
    assert_eq!(v["document"]["skins"][0]["joints"], ch.skin_joints.len(), "{v}");
    assert_eq!(v["skin_joints"], ch.skin_joints.len(), "{v}");
}
