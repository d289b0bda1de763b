//! glTF files a loader must refuse, each with an error that names what is wrong: buffer URIs
//! that leave the model's folder or name something other than a regular file (and never read
//! past a buffer's `byteLength`), indices out of range (named by their JSON path), strides the
//! specification forbids, node graphs that are not a forest, joint indices past the skin, and
//! transforms whose composition overflows f32. Images are never read.
mod characters;
mod largest_alloc;

use characters::gltf::{write, Files, Write};
use characters::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Duration;
use vkxform::gltf::{LoadError, LoadOptions, Model};

const SMALL: Shape = Shape {
    nodes: 10,
    vertices: 30,
    scale: true,
    interpolations: ALL,
};

fn files() -> (Character, Files) {
    let ch = character(21, SMALL);
    let f = write(&ch, Write::default());
    (ch, f)
}

fn load(json: &Value, bin: &[u8]) -> Result<Model, LoadError> {
    let glb = Files {
        json: json.clone(),
        bin: bin.to_vec(),
    }
    .glb();
    Model::from_slice(&glb, None, LoadOptions::default())
}

/// The error's message; loading must fail.
fn refused(r: Result<Model, LoadError>) -> String {
    match r {
        Ok(_) => panic!("loaded, but must be refused"),
        Err(e) => format!("{e} [{e:?}]"),
    }
}

/// Runs `f` on a thread and fails if it takes longer than 20 s (a blocked read).
fn within<T: Send + 'static>(what: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(20))
        .unwrap_or_else(|_| panic!("{what}: still loading after 20 s (blocked on a read?)"))
}

/// A folder `m` inside a temporary folder, with the model's buffer as `m/model.bin` and a
/// copy outside it as `secret.bin`.
struct Folder {
    tmp: tempfile::TempDir,
    files: Files,
}

impl Folder {
    fn new() -> Folder {
        let (_, files) = self::files();
        let tmp = tempfile::tempdir().unwrap();
        std::fs::create_dir(tmp.path().join("m")).unwrap();
        std::fs::write(tmp.path().join("m/model.bin"), &files.bin).unwrap();
        std::fs::write(tmp.path().join("secret.bin"), &files.bin).unwrap();
        Folder { tmp, files }
    }

    fn m(&self) -> PathBuf {
        self.tmp.path().join("m")
    }

    /// Writes `m/model.gltf` with buffer 0 at `uri` and loads it.
    fn open(&self, uri: &str) -> Result<Model, LoadError> {
        let path = self.m().join("model.gltf");
        std::fs::write(&path, self.files.gltf_with_uri(uri)).unwrap();
        Model::open(&path)
    }

    fn open_within(&self, uri: &str) -> Result<Model, LoadError> {
        let path = self.m().join("model.gltf");
        std::fs::write(&path, self.files.gltf_with_uri(uri)).unwrap();
        within(uri, move || Model::open(&path))
    }
}

fn mkfifo(p: &Path) {
    let ok = std::process::Command::new("mkfifo").arg(p).status().unwrap();
    assert!(ok.success(), "mkfifo {}", p.display());
}

/// The error of a URI that must be refused: `Invalid` naming `buffers[0].uri`, with `why`.
fn uri_refused(r: Result<Model, LoadError>, why: &str) {
    match r {
        Err(LoadError::Invalid { what, reason, .. }) => {
            assert_eq!(what, "buffers[0].uri", "{reason}");
            assert!(reason.contains(why), "expected {why:?} in: {reason}");
        }
        Err(e) => panic!("expected Invalid naming buffers[0].uri ({why}), got {e}"),
        Ok(_) => panic!("loaded, but must be refused ({why})"),
    }
}

#[test]
fn buffer_uris_outside_the_folder_are_refused() {
    let f = Folder::new();
    let secret = f.tmp.path().join("secret.bin");
    uri_refused(f.open("../secret.bin"), "outside the model's folder");
    uri_refused(f.open("%2E%2E/secret.bin"), "outside the model's folder");
    uri_refused(f.open("%2e%2e%2fsecret.bin"), "outside the model's folder");
    std::fs::create_dir(f.m().join("sub")).unwrap();
    uri_refused(f.open("sub/../../secret.bin"), "outside the model's folder");
    uri_refused(f.open(secret.to_str().unwrap()), "absolute");
    uri_refused(
        f.open(&format!("%2F{}", &secret.to_str().unwrap()[1..])),
        "absolute",
    );
    std::os::unix::fs::symlink(&secret, f.m().join("link.bin")).unwrap();
    uri_refused(f.open("link.bin"), "outside the model's folder");
    std::os::unix::fs::symlink(f.tmp.path(), f.m().join("up")).unwrap();
    uri_refused(f.open("up/secret.bin"), "outside the model's folder");
    // A query or fragment is not part of a file name.
    uri_refused(f.open("model.bin?x=1"), "query");
}

#[test]
fn files_inside_the_folder_load_through_links_escapes_and_dot_dots() {
    let f = Folder::new();
    f.open("model.bin").unwrap();
    f.open("m%6Fdel.bin").unwrap();
    std::fs::create_dir(f.m().join("sub")).unwrap();
    f.open("sub/../model.bin").unwrap();
    f.open("./model.bin").unwrap();
    std::os::unix::fs::symlink("model.bin", f.m().join("alias.bin")).unwrap();
    f.open("alias.bin").unwrap();
    // A model opened by a relative path finds its buffer too.
    let cwd = std::env::current_dir().unwrap();
    let rel = pathdiff(&f.m().join("model.gltf"), &cwd);
    Model::open(&rel).unwrap();
    std::fs::remove_file(f.m().join("model.bin")).unwrap();
    match f.open("model.bin").unwrap_err() {
        LoadError::Io { what, .. } => assert!(
            what.contains("buffers[0].uri") && what.contains("buffer 0"),
            "{what}"
        ),
        other => panic!("{other}"),
    }
}

/// `to` relative to `from` through `..` steps.
fn pathdiff(to: &Path, from: &Path) -> PathBuf {
    let ups = from.components().count() - 1;
    let mut p = PathBuf::new();
    for _ in 0..ups {
        p.push("..");
    }
    p.join(to.strip_prefix("/").unwrap())
}

#[test]
fn devices_fifos_and_folders_are_refused_without_reading_them() {
    let f = Folder::new();
    uri_refused(f.open_within("/dev/zero"), "absolute");
    std::os::unix::fs::symlink("/dev/zero", f.m().join("zero.bin")).unwrap();
    uri_refused(f.open_within("zero.bin"), "outside the model's folder");
    mkfifo(&f.m().join("fifo.bin"));
    uri_refused(f.open_within("fifo.bin"), "a FIFO, not a regular file");
    std::fs::create_dir(f.m().join("dir.bin")).unwrap();
    uri_refused(f.open_within("dir.bin"), "a directory, not a regular file");
}

#[test]
fn a_short_file_is_refused_and_a_long_one_read_only_to_byte_length() {
    let f = Folder::new();
    let n = f.files.bin.len();
    std::fs::write(f.m().join("short.bin"), &f.files.bin[..n - 4]).unwrap();
    uri_refused(
        f.open("short.bin"),
        &format!("fewer than the buffer's byteLength {n}"),
    );
    // 256 MiB past byteLength (a sparse file): never read.
    let long = f.m().join("long.bin");
    std::fs::write(&long, &f.files.bin).unwrap();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&long)
        .unwrap()
        .set_len(n as u64 + (256 << 20))
        .unwrap();
    let (model, largest) = largest_alloc::largest_during(|| f.open("long.bin"));
    let model = model.unwrap();
    assert_eq!(model.mesh().len(), SMALL.vertices);
    assert!(largest < (4 << 20), "the load allocated {largest} bytes at once");
}

#[test]
fn data_uris_still_load_and_a_short_one_is_refused() {
    let (_, files) = files();
    Model::from_slice(&files.gltf_embedded(), None, LoadOptions::default()).unwrap();
    let mut short = files.json.clone();
    let data = base64::Engine::encode(&base64::engine::general_purpose::STANDARD, &files.bin[..16]);
    short["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{data}"));
    let m = refused(Model::from_slice(
        &serde_json::to_vec(&short).unwrap(),
        None,
        LoadOptions::default(),
    ));
    assert!(m.contains("buffers[0]") && m.contains("holds 16 bytes"), "{m}");
}

#[test]
fn a_model_in_memory_reads_files_only_from_the_folder_it_is_given() {
    let f = Folder::new();
    let gltf = f.files.gltf_with_uri("model.bin");
    uri_refused(
        Model::from_slice(&gltf, None, LoadOptions::default()),
        "has no folder",
    );
    Model::from_slice(&gltf, Some(&f.m()), LoadOptions::default()).unwrap();
    uri_refused(
        Model::from_slice(
            &f.files.gltf_with_uri("../secret.bin"),
            Some(&f.m()),
            LoadOptions::default(),
        ),
        "outside the model's folder",
    );
}

#[test]
fn image_uris_are_never_read() {
    let f = Folder::new();
    mkfifo(&f.m().join("fifo.png"));
    let mut j = f.files.json.clone();
    j["buffers"][0]["uri"] = json!("model.bin");
    j["images"] = json!([{"uri": "/dev/zero"}, {"uri": "../secret.bin"}, {"uri": "fifo.png"}, {"uri": "data:image/png;base64,!!"}]);
    j["textures"] = json!([{"source": 2}]);
    j["materials"] = json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
    j["meshes"][0]["primitives"][0]["material"] = json!(0);
    let path = f.m().join("model.gltf");
    std::fs::write(&path, serde_json::to_vec(&j).unwrap()).unwrap();
    within("images", move || Model::open(&path)).unwrap();
}

/// Sets `json` at the JSON pointer `at` (RFC 6901, `/a/0/b`) to `v`, adding the last key
/// where it is missing.
fn set(json: &mut Value, at: &str, v: Value) {
    let (parent, key) = at.rsplit_once('/').unwrap();
    let parent = json.pointer_mut(parent).unwrap_or_else(|| panic!("no {parent}"));
    match parent {
        Value::Array(a) => a[key.parse::<usize>().unwrap()] = v,
        Value::Object(o) => {
            o.insert(key.to_string(), v);
        }
        _ => panic!("{at}: not in an array or object"),
    }
}

#[test]
fn out_of_range_indices_are_errors_naming_the_json_path_and_index() {
    let (ch, files) = files();
    let j = &files.json;
    let body = ch.parents.len();
    let parent = (0..body).find(|n| j["nodes"][*n]["children"].is_array()).unwrap();
    let fixed = |p: &str, v: Value, at: &str| (p.to_string(), v, at.to_string());
    let cases = vec![
        fixed(
            "/animations/0/channels/2/target/node",
            json!(50),
            "animations[0].channels[2].target.node",
        ),
        fixed(
            "/meshes/0/primitives/0/attributes/POSITION",
            json!(99),
            "meshes[0].primitives[0].attributes.POSITION",
        ),
        fixed(
            "/meshes/0/primitives/1/attributes/JOINTS_0",
            json!(1000),
            "meshes[0].primitives[1].attributes.JOINTS_0",
        ),
        (
            format!("/nodes/{parent}/children/0"),
            json!(body + 7),
            format!("nodes[{parent}].children[0]"),
        ),
        (
            format!("/nodes/{body}/mesh"),
            json!(5),
            format!("nodes[{body}].mesh"),
        ),
        (
            format!("/nodes/{body}/skin"),
            json!(3),
            format!("nodes[{body}].skin"),
        ),
        (
            format!("/nodes/{body}/camera"),
            json!(0),
            format!("nodes[{body}].camera"),
        ),
        fixed("/skins/0/joints/1", json!(77), "skins[0].joints[1]"),
        fixed("/skins/0/skeleton", json!(77), "skins[0].skeleton"),
        fixed(
            "/skins/0/inverseBindMatrices",
            json!(500),
            "skins[0].inverseBindMatrices",
        ),
        fixed("/accessors/0/bufferView", json!(999), "accessors[0].bufferView"),
        fixed("/bufferViews/0/buffer", json!(1), "bufferViews[0].buffer"),
        fixed(
            "/animations/0/channels/0/sampler",
            json!(999),
            "animations[0].channels[0].sampler",
        ),
        fixed(
            "/animations/0/samplers/0/input",
            json!(999),
            "animations[0].samplers[0].input",
        ),
        fixed(
            "/animations/1/samplers/0/output",
            json!(999),
            "animations[1].samplers[0].output",
        ),
        fixed("/scene", json!(4), "scene"),
        fixed("/scenes/0/nodes/0", json!(999), "scenes[0].nodes[0]"),
        fixed(
            "/meshes/0/primitives/0/indices",
            json!(999),
            "meshes[0].primitives[0].indices",
        ),
        fixed(
            "/meshes/0/primitives/0/material",
            json!(0),
            "meshes[0].primitives[0].material",
        ),
    ];
    for (pointer, bad, path) in cases {
        let mut m = j.clone();
        set(&mut m, &pointer, bad.clone());
        let msg = refused(load(&m, &files.bin));
        assert!(
            msg.contains(&format!("{path}: index {bad}")) && msg.contains("BadIndex"),
            "{pointer} = {bad}: {msg}"
        );
    }
    let mut m = j.clone();
    m["textures"] = json!([{"source": 3}]);
    let msg = refused(load(&m, &files.bin));
    assert!(msg.contains("textures[0].source: index 3"), "{msg}");
    // Sparse accessors' views.
    let sparse = write(
        &ch,
        Write {
            sparse_positions: true,
            ..Write::default()
        },
    );
    let pos = sparse.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap();
    for field in ["indices", "values"] {
        let mut m = sparse.json.clone();
        set(
            &mut m,
            &format!("/accessors/{pos}/sparse/{field}/bufferView"),
            json!(4000),
        );
        let msg = refused(load(&m, &sparse.bin));
        assert!(
            msg.contains(&format!("accessors[{pos}].sparse.{field}.bufferView: index 4000")),
            "{msg}"
        );
    }
}

/// The accessor of `meshes[0].primitives[0].attributes[name]`, and its buffer view.
fn attribute(j: &Value, name: &str) -> (usize, usize) {
    let a = j["meshes"][0]["primitives"][0]["attributes"][name]
        .as_u64()
        .unwrap() as usize;
    (a, j["accessors"][a]["bufferView"].as_u64().unwrap() as usize)
}

#[test]
fn strides_the_specification_forbids_are_errors() {
    let (_, files) = files();
    // Smaller than the 12-byte element.
    let (pos, view) = attribute(&files.json, "POSITION");
    let mut m = files.json.clone();
    m["bufferViews"][view]["byteStride"] = json!(8);
    let msg = refused(load(&m, &files.bin));
    assert!(
        msg.contains(&format!("accessors[{pos}]")) && msg.contains("byteStride is 8, smaller"),
        "{msg}"
    );
    // Not a multiple of 4.
    m["bufferViews"][view]["byteStride"] = json!(14);
    let msg = refused(load(&m, &files.bin));
    assert!(msg.contains(&format!("bufferViews[{view}].byteStride")), "{msg}");
    // On the inverse bind matrices' view (not a vertex attribute), even a correct one.
    let ibm = files.json["skins"][0]["inverseBindMatrices"].as_u64().unwrap() as usize;
    let view = files.json["accessors"][ibm]["bufferView"].as_u64().unwrap() as usize;
    let mut m = files.json.clone();
    m["bufferViews"][view]["byteStride"] = json!(64);
    let msg = refused(load(&m, &files.bin));
    assert!(
        msg.contains("skins[0].inverseBindMatrices")
            && msg.contains("byteStride only on views of vertex attributes"),
        "{msg}"
    );
    // On an animation's key times.
    let input = files.json["animations"][0]["samplers"][0]["input"]
        .as_u64()
        .unwrap() as usize;
    let view = files.json["accessors"][input]["bufferView"].as_u64().unwrap() as usize;
    let mut m = files.json.clone();
    m["bufferViews"][view]["byteStride"] = json!(4);
    let msg = refused(load(&m, &files.bin));
    assert!(msg.contains("animations[0].samplers[0].input"), "{msg}");
    // A stride on vertex attributes is fine: the same positions, interleaved with padding.
    let (_, view) = attribute(&files.json, "POSITION");
    let v = &files.json["bufferViews"][view];
    let (off, len) = (
        v["byteOffset"].as_u64().unwrap() as usize,
        v["byteLength"].as_u64().unwrap() as usize,
    );
    let mut bin = files.bin.clone();
    let at = bin.len();
    for p in files.bin[off..off + len].chunks(12) {
        bin.extend_from_slice(p);
        bin.extend_from_slice(&[0; 4]);
    }
    let mut m = files.json.clone();
    m["bufferViews"][view] =
        json!({"buffer": 0, "byteOffset": at, "byteLength": len / 12 * 16, "byteStride": 16});
    m["buffers"][0]["byteLength"] = json!(bin.len());
    let a = load(&m, &bin).unwrap();
    let b = load(&files.json, &files.bin).unwrap();
    assert_eq!(a.mesh().positions(), b.mesh().positions());
}

#[test]
fn node_graphs_that_are_not_a_forest_are_errors() {
    let (ch, files) = files();
    let body = ch.parents.len();
    // The skinned mesh's node (not a joint) is its own child.
    let mut m = files.json.clone();
    m["nodes"][body]["children"] = json!([body]);
    let msg = refused(load(&m, &files.bin));
    assert!(
        msg.contains(&format!("nodes[{body}].children[0]")) && msg.contains("its own child"),
        "{msg}"
    );
    // A joint is its own child.
    let joint = ch.skin_joints[0];
    let mut m = files.json.clone();
    let mut c = m["nodes"][joint]["children"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    c.push(json!(joint));
    m["nodes"][joint]["children"] = json!(c);
    let msg = refused(load(&m, &files.bin));
    assert!(msg.contains("its own child"), "{msg}");
    // A cycle of three nodes outside the scene.
    let mut m = files.json.clone();
    let n = body + 1;
    let nodes = m["nodes"].as_array_mut().unwrap();
    nodes.push(json!({"children": [n + 1]}));
    nodes.push(json!({"children": [n + 2]}));
    nodes.push(json!({"children": [n]}));
    let msg = refused(load(&m, &files.bin));
    assert!(msg.contains("cycle"), "{msg}");
    // Two parents.
    let mut m = files.json.clone();
    let child = (0..body).find(|c| ch.parents[*c].is_some()).unwrap();
    m["nodes"][body]["children"] = json!([child]);
    let msg = refused(load(&m, &files.bin));
    assert!(
        msg.contains(&format!("node {child} is already a child of node")),
        "{msg}"
    );
    // A scene that lists a node with a parent.
    let mut m = files.json.clone();
    m["scenes"][0]["nodes"].as_array_mut().unwrap().push(json!(child));
    let msg = refused(load(&m, &files.bin));
    assert!(
        msg.contains("scenes[0].nodes[") && msg.contains("root nodes only"),
        "{msg}"
    );
}

#[test]
fn node_transforms_must_be_finite_and_matrices_trs() {
    let (ch, files) = files();
    let joint = ch.skin_joints[0];
    let mut m = files.json.clone();
    m["nodes"][joint]["translation"] = json!([1e39, 0, 0]);
    let msg = refused(load(&m, &files.bin));
    assert!(msg.contains(&format!("nodes[{joint}].translation")), "{msg}");
    // The skinned mesh's node, not animated.
    let body = ch.parents.len();
    let with_matrix = |node: usize, matrix: Value| {
        let mut m = files.json.clone();
        let n = m["nodes"][node].as_object_mut().unwrap();
        for k in ["translation", "rotation", "scale"] {
            n.remove(k);
        }
        n.insert("matrix".into(), matrix);
        m
    };
    let mut m = with_matrix(body, json!([1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]));
    let msg = refused(load(&m, &files.bin));
    assert!(
        msg.contains(&format!("nodes[{body}].matrix")) && msg.contains("shear"),
        "{msg}"
    );
    m["nodes"][body]["scale"] = json!([1, 1, 1]);
    let msg = refused(load(&m, &files.bin));
    assert!(msg.contains("both a matrix and"), "{msg}");
    // An animated node given as a matrix.
    let animated = files.json["animations"][0]["channels"][0]["target"]["node"]
        .as_u64()
        .unwrap() as usize;
    let m = with_matrix(animated, json!([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]));
    let msg = refused(load(&m, &files.bin));
    assert!(
        msg.contains("animated nodes must use translation, rotation and scale"),
        "{msg}"
    );
}

/// The byte of `attributes[name]` element `v` component `c` in `bin` (tightly packed).
fn component_at(j: &Value, name: &str, v: usize, c: usize, size: usize) -> usize {
    let (a, view) = attribute(j, name);
    let off = j["bufferViews"][view]["byteOffset"].as_u64().unwrap() as usize
        + j["accessors"][a]["byteOffset"].as_u64().unwrap_or(0) as usize;
    off + (4 * v + c) * size
}

#[test]
fn a_joint_index_past_the_skin_is_an_error_even_with_weight_zero() {
    let (ch, files) = files();
    // Vertex 1 has one influence: slots 1..3 have weight 0.
    assert_eq!(ch.weights[1].y, 0.0);
    let at = component_at(&files.json, "JOINTS_0", 1, 2, 2);
    let mut bin = files.bin.clone();
    bin[at..at + 2].copy_from_slice(&200u16.to_le_bytes());
    let msg = refused(load(&files.json, &bin));
    assert!(
        msg.contains("vertex 1") && msg.contains("joint index 200") && msg.contains("weight 0"),
        "{msg}"
    );
}

/// Appends `values` to the buffer as a new float accessor of `kind`; returns its index.
fn append(j: &mut Value, bin: &mut Vec<u8>, values: &[f32], kind: &str, count: usize, bounds: bool) -> usize {
    let at = bin.len();
    bin.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    let views = j["bufferViews"].as_array_mut().unwrap();
    views.push(json!({"buffer": 0, "byteOffset": at, "byteLength": 4 * values.len()}));
    let view = views.len() - 1;
    let mut a = json!({"bufferView": view, "componentType": 5126, "type": kind, "count": count});
    if bounds {
        a["min"] = json!([values[0]]);
        a["max"] = json!([values[values.len() - 1]]);
    }
    let accessors = j["accessors"].as_array_mut().unwrap();
    accessors.push(a);
    let index = accessors.len() - 1;
    j["buffers"][0]["byteLength"] = json!(bin.len());
    index
}

#[test]
fn composed_transforms_that_overflow_f32_are_errors_naming_the_node() {
    let (ch, files) = files();
    // The deepest skin joint and its ancestors.
    let depth = |mut j: usize| {
        let mut d = 0;
        while let Some(p) = ch.parents[j] {
            j = p;
            d += 1;
        }
        d
    };
    let deep = *ch.skin_joints.iter().max_by_key(|j| depth(**j)).unwrap();
    let mut chain = vec![deep];
    while let Some(p) = ch.parents[*chain.last().unwrap()] {
        chain.push(p);
    }
    chain.reverse();
    assert!(chain.len() >= 4, "{chain:?}");
    // Every scale is finite; their product is not.
    let mut m = files.json.clone();
    for n in &chain {
        m["nodes"][*n]["scale"] = json!([1e13, 1e13, 1e13]);
    }
    let msg = refused(load(&m, &files.bin));
    assert!(
        msg.contains(&format!("nodes[{}]", chain[2])) && msg.contains("rest pose") && msg.contains("f32"),
        "{msg}"
    );
    // The rest pose fits, an animation's scale keys do not.
    let mut m = files.json.clone();
    let mut bin = files.bin.clone();
    m["nodes"][chain[0]]["scale"] = json!([1e13, 1e13, 1e13]);
    m["nodes"][chain[1]]["scale"] = json!([1e13, 1e13, 1e13]);
    let t = append(&mut m, &mut bin, &[0.0, 1.0], "SCALAR", 2, true);
    let s = append(
        &mut m,
        &mut bin,
        &[1.0, 1.0, 1.0, 1e13, 1e13, 1e13],
        "VEC3",
        2,
        false,
    );
    m["animations"].as_array_mut().unwrap().push(json!({
        "name": "grow",
        "samplers": [{"input": t, "output": s}],
        "channels": [{"sampler": 0, "target": {"node": chain[2], "path": "scale"}}]
    }));
    load(&files.json, &files.bin).unwrap();
    let msg = refused(load(&m, &bin));
    assert!(
        msg.contains(&format!("nodes[{}]", chain[2])) && msg.contains("animation 2 (\"grow\")"),
        "{msg}"
    );
}
