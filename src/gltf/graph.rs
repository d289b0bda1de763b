//! The node hierarchy of a glTF document checked as the specification asks (glTF 2.0, 3.5):
//! a forest (no node its own child, no cycle, at most one parent), scenes listing root nodes
//! once, skins naming distinct joints below their `skeleton`, each animation target used
//! once, and node transforms that are finite and, given as a matrix, a translation, rotation
//! and scale (and not animated).

use crate::anim::Trs;
use crate::gltf::error::LoadError;
use glam::{Mat4, Quat, Vec3};
use gltf::json::animation::Property;
use gltf::json::validation::Checked;
use gltf::json::Root;
use std::path::Path;

fn fail(path: &Path, what: String, reason: String) -> LoadError {
    LoadError::Invalid {
        path: path.to_path_buf(),
        what,
        reason,
    }
}

/// Checks the hierarchy, scenes, skins and animation targets of `root` (whose indices are
/// valid) and returns each node's parent.
pub(crate) fn check(root: &Root, path: &Path) -> Result<Vec<Option<usize>>, LoadError> {
    let n = root.nodes.len();
    let mut parent: Vec<Option<usize>> = vec![None; n];
    for (i, node) in root.nodes.iter().enumerate() {
        for (k, c) in node.children.iter().flatten().enumerate() {
            let c = c.value();
            let what = || format!("nodes[{i}].children[{k}]");
            if c == i {
                return Err(fail(path, what(), format!("node {i} is its own child")));
            }
            match parent[c] {
                Some(p) if p == i => {
                    return Err(fail(path, what(), format!("node {c} is listed twice")));
                }
                Some(p) => {
                    return Err(fail(
                        path,
                        what(),
                        format!("node {c} is already a child of node {p} (a node has at most one parent)"),
                    ));
                }
                None => parent[c] = Some(i),
            }
        }
    }
    no_cycles(&parent, path)?;
    for (s, scene) in root.scenes.iter().enumerate() {
        let mut seen = vec![false; n];
        for (k, node) in scene.nodes.iter().enumerate() {
            let node = node.value();
            let what = || format!("scenes[{s}].nodes[{k}]");
            if let Some(p) = parent[node] {
                return Err(fail(
                    path,
                    what(),
                    format!("node {node} is a child of node {p}: a scene lists root nodes only"),
                ));
            }
            if std::mem::replace(&mut seen[node], true) {
                return Err(fail(path, what(), format!("node {node} is listed twice")));
            }
        }
    }
    skins(root, &parent, path)?;
    targets(root, path)?;
    Ok(parent)
}

/// With at most one parent per node, a cycle is a walk up the parents that comes back.
fn no_cycles(parent: &[Option<usize>], path: &Path) -> Result<(), LoadError> {
    // 0: not seen, 1: on the current walk, 2: known to reach a root.
    let mut state = vec![0u8; parent.len()];
    for start in 0..parent.len() {
        let mut walk = Vec::new();
        let mut at = Some(start);
        while let Some(j) = at {
            match state[j] {
                2 => break,
                1 => {
                    let from = walk.iter().position(|w| *w == j).unwrap_or(0);
                    let cycle: Vec<String> = walk[from..].iter().map(|w| format!("node {w}")).collect();
                    return Err(fail(
                        path,
                        format!("nodes[{j}]"),
                        format!(
                            "is in a cycle of the node hierarchy: {}, whose parent is node {j} again",
                            cycle.join(", whose parent is ")
                        ),
                    ));
                }
                _ => {
                    state[j] = 1;
                    walk.push(j);
                    at = parent[j];
                }
            }
        }
        for w in walk {
            state[w] = 2;
        }
    }
    Ok(())
}

/// Entry and exit times of a depth-first walk of the forest: `a` is an ancestor of (or is)
/// `d` where `enter[a] <= enter[d] && leave[d] <= leave[a]`.
fn walk_times(parent: &[Option<usize>]) -> (Vec<usize>, Vec<usize>) {
    let n = parent.len();
    let mut children = vec![Vec::new(); n];
    for (c, p) in parent.iter().enumerate() {
        if let Some(p) = p {
            children[*p].push(c);
        }
    }
    let (mut enter, mut leave) = (vec![0; n], vec![0; n]);
    let mut clock = 0;
    for r in (0..n).filter(|r| parent[*r].is_none()) {
        let mut stack = vec![(r, false)];
        while let Some((j, done)) = stack.pop() {
            clock += 1;
            if done {
                leave[j] = clock;
                continue;
            }
            enter[j] = clock;
            stack.push((j, true));
            stack.extend(children[j].iter().map(|c| (*c, false)));
        }
    }
    (enter, leave)
}

fn skins(root: &Root, parent: &[Option<usize>], path: &Path) -> Result<(), LoadError> {
    let mut seen = vec![usize::MAX; root.nodes.len()];
    let times = root
        .skins
        .iter()
        .any(|s| s.skeleton.is_some())
        .then(|| walk_times(parent));
    for (s, skin) in root.skins.iter().enumerate() {
        if skin.joints.is_empty() {
            return Err(fail(path, format!("skins[{s}].joints"), "is empty".into()));
        }
        for (k, j) in skin.joints.iter().enumerate() {
            let j = j.value();
            if seen[j] == s {
                return Err(fail(
                    path,
                    format!("skins[{s}].joints[{k}]"),
                    format!("node {j} is listed twice"),
                ));
            }
            seen[j] = s;
            if let (Some(r), Some((enter, leave))) = (skin.skeleton.map(|r| r.value()), &times) {
                if !(enter[r] <= enter[j] && leave[j] <= leave[r]) {
                    return Err(fail(
                        path,
                        format!("skins[{s}].skeleton"),
                        format!("node {r} is not joint node {j} (joints[{k}]) nor one of its ancestors"),
                    ));
                }
            }
        }
    }
    Ok(())
}

fn targets(root: &Root, path: &Path) -> Result<(), LoadError> {
    for (a, anim) in root.animations.iter().enumerate() {
        let mut first = std::collections::HashMap::new();
        for (k, ch) in anim.channels.iter().enumerate() {
            let node = ch.target.node.value();
            let Checked::Valid(property) = ch.target.path else {
                continue;
            };
            let name = match property {
                Property::Translation => "translation",
                Property::Rotation => "rotation",
                Property::Scale => "scale",
                Property::MorphTargetWeights => "weights",
            };
            if let Some(k0) = first.insert((node, name), k) {
                return Err(fail(
                    path,
                    format!("animations[{a}].channels[{k}].target"),
                    format!("node {node}'s {name} is already the target of channels[{k0}]"),
                ));
            }
            if property != Property::MorphTargetWeights && root.nodes[node].matrix.is_some() {
                return Err(fail(
                    path,
                    format!("animations[{a}].channels[{k}].target.node"),
                    format!(
                        "node {node} has a matrix: animated nodes must use translation, rotation and scale"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Every node's local transform as translation, rotation and scale: a matrix must be one
/// (within 1e-4 of the recomposed TRS, relative to its largest entry), and every component
/// finite.
pub(crate) fn rest(root: &Root, path: &Path) -> Result<Vec<Trs>, LoadError> {
    let mut out = Vec::with_capacity(root.nodes.len());
    for (i, node) in root.nodes.iter().enumerate() {
        let has_trs = node.translation.is_some() || node.rotation.is_some() || node.scale.is_some();
        let finite = |field: &str, v: &[f32]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(fail(
                    path,
                    format!("nodes[{i}].{field}"),
                    format!("{v:?} has a component too large for f32"),
                ))
            }
        };
        let trs = match node.matrix {
            Some(_) if has_trs => {
                return Err(fail(
                    path,
                    format!("nodes[{i}]"),
                    "has both a matrix and translation, rotation or scale".into(),
                ));
            }
            Some(m) => {
                finite("matrix", &m)?;
                decompose(&m).ok_or_else(|| {
                    fail(
                        path,
                        format!("nodes[{i}].matrix"),
                        "is not a translation, rotation and scale (it has shear, a projection or a singular part)"
                            .into(),
                    )
                })?
            }
            None => {
                let t = node.translation.unwrap_or([0.0; 3]);
                let r = node.rotation.map_or([0.0, 0.0, 0.0, 1.0], |q| q.0);
                let s = node.scale.unwrap_or([1.0; 3]);
                finite("translation", &t)?;
                finite("rotation", &r)?;
                finite("scale", &s)?;
                if r == [0.0; 4] {
                    return Err(fail(path, format!("nodes[{i}].rotation"), "is zero".into()));
                }
                Trs::new(Vec3::from(t), Quat::from_array(r), Vec3::from(s))
            }
        };
        out.push(trs);
    }
    Ok(out)
}

/// A column-major matrix as TRS, or `None` where it is not one.
fn decompose(m: &[f32; 16]) -> Option<Trs> {
    let mat = Mat4::from_cols_array(m);
    if mat.row(3) != glam::Vec4::W {
        return None;
    }
    let upper = [
        mat.x_axis.truncate(),
        mat.y_axis.truncate(),
        mat.z_axis.truncate(),
    ];
    let t = mat.w_axis.truncate();
    if upper.iter().all(|c| *c == Vec3::ZERO) {
        return Some(Trs::new(t, Quat::IDENTITY, Vec3::ZERO));
    }
    if mat.determinant() == 0.0 {
        return None;
    }
    let (s, r, t) = mat.to_scale_rotation_translation();
    let back = Mat4::from_scale_rotation_translation(s, r, t);
    let scale = m.iter().fold(1.0f32, |a, x| a.max(x.abs()));
    let close = back
        .to_cols_array()
        .iter()
        .zip(m)
        .all(|(a, b)| (a - b).abs() <= 1e-4 * scale);
    (close && r.is_finite() && s.is_finite()).then(|| Trs::new(t, r, s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrices_decompose_or_are_refused() {
        let m = Mat4::from_scale_rotation_translation(
            Vec3::new(2.0, -3.0, 0.5),
            Quat::from_rotation_y(0.7),
            Vec3::new(1.0, 2.0, 3.0),
        );
        let trs = decompose(&m.to_cols_array()).unwrap();
        assert!(trs.to_mat4().abs_diff_eq(m, 1e-5));
        let mut shear = Mat4::IDENTITY.to_cols_array();
        shear[4] = 0.5;
        assert!(decompose(&shear).is_none());
        let mut projection = Mat4::IDENTITY.to_cols_array();
        projection[3] = 0.1;
        assert!(decompose(&projection).is_none());
        let zero = Mat4::from_translation(Vec3::X).to_cols_array().map(|x| x * 0.0);
        let mut zero = zero;
        zero[15] = 1.0;
        assert_eq!(decompose(&zero).unwrap().scale, Vec3::ZERO);
    }
}
