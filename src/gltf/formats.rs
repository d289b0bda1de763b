//! The accessor formats glTF 2.0 allows for each use (sections 3.7.2.1, 3.7.3 and 3.11),
//! checked on every use in the document, so that what the loader reads and what it leaves
//! aside are held to the same rules: vertex attributes (all of one primitive with the same
//! count), indices, inverse bind matrices, and animation samplers (key times as scalar floats,
//! outputs as their target's type with one value per key, three for CUBICSPLINE).

use crate::gltf::error::LoadError;
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::animation::{Interpolation, Property};
use gltf::json::mesh::Semantic;
use gltf::json::validation::Checked;
use gltf::json::{Index, Root};
use std::path::Path;

/// What a use allows: element types, float or normalised component types, integer types.
struct Allowed {
    types: &'static [Type],
    /// Component types read as floats: `F32`, and these when `normalized`.
    normalized: &'static [ComponentType],
    /// Component types read as integers (not normalised); empty where floats are asked for.
    integers: &'static [ComponentType],
}

use ComponentType::{F32, I16, I8, U16, U32, U8};

const FLOAT: &[ComponentType] = &[];
const UNSIGNED: &[ComponentType] = &[U8, U16];
const ALL_NORMALIZED: &[ComponentType] = &[I8, U8, I16, U16];

const fn floats(types: &'static [Type], normalized: &'static [ComponentType]) -> Allowed {
    Allowed {
        types,
        normalized,
        integers: &[],
    }
}

fn attribute(s: &Semantic) -> Option<Allowed> {
    Some(match s {
        Semantic::Positions | Semantic::Normals => floats(&[Type::Vec3], FLOAT),
        Semantic::Tangents => floats(&[Type::Vec4], FLOAT),
        Semantic::TexCoords(_) => floats(&[Type::Vec2], UNSIGNED),
        Semantic::Colors(_) => floats(&[Type::Vec3, Type::Vec4], UNSIGNED),
        Semantic::Joints(_) => Allowed {
            types: &[Type::Vec4],
            normalized: &[],
            integers: UNSIGNED,
        },
        Semantic::Weights(_) => floats(&[Type::Vec4], UNSIGNED),
        #[allow(unreachable_patterns)]
        _ => return None,
    })
}

struct Formats<'a> {
    root: &'a Root,
    path: &'a Path,
}

impl Formats<'_> {
    fn fail(&self, what: String, reason: String) -> LoadError {
        LoadError::Invalid {
            path: self.path.to_path_buf(),
            what,
            reason,
        }
    }

    /// The accessor `a` used as `what` must be as `allowed` says; returns its count.
    fn check(
        &self,
        a: &Index<gltf::json::Accessor>,
        allowed: &Allowed,
        what: impl Fn() -> String,
    ) -> Result<u64, LoadError> {
        let acc = &self.root.accessors[a.value()];
        let (Checked::Valid(t), Checked::Valid(c)) = (acc.type_, acc.component_type) else {
            return Err(self.fail(what(), "has an invalid type or componentType".into()));
        };
        let c = c.0;
        let fits = if allowed.integers.is_empty() {
            c == F32 && !acc.normalized || acc.normalized && allowed.normalized.contains(&c)
        } else {
            !acc.normalized && allowed.integers.contains(&c)
        };
        if !allowed.types.contains(&t) || !fits {
            let norm = if acc.normalized { "normalized " } else { "" };
            return Err(self.fail(
                what(),
                format!(
                    "accessors[{}] is {t:?} of {norm}{c:?}, which this use does not allow",
                    a.value()
                ),
            ));
        }
        Ok(acc.count.0)
    }
}

/// Checks every use of an accessor in `root`. Vertex attributes are not checked where
/// `KHR_mesh_quantization` is used (it allows other formats; the loader names it unsupported).
pub(crate) fn check(root: &Root, path: &Path) -> Result<(), LoadError> {
    let f = Formats { root, path };
    let quantized = root.extensions_used.iter().any(|e| e == "KHR_mesh_quantization");
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let at = |field: String| format!("meshes[{m}].primitives[{p}].{field}");
            if let Some(i) = &prim.indices {
                let allowed = Allowed {
                    types: &[Type::Scalar],
                    normalized: &[],
                    integers: &[U8, U16, U32],
                };
                f.check(i, &allowed, || at("indices".into()))?;
            }
            if quantized {
                continue;
            }
            let mut count: Option<(u64, String)> = None;
            for (name, a) in &prim.attributes {
                let Checked::Valid(s) = name else { continue };
                let Some(allowed) = attribute(s) else { continue };
                let field = format!("attributes.{}", s.to_string());
                let n = f.check(a, &allowed, || at(field.clone()))?;
                match &count {
                    Some((c, first)) if *c != n => {
                        return Err(f.fail(
                            at(field),
                            format!("accessors[{}] has {n} elements, {first} has {c}", a.value()),
                        ))
                    }
                    Some(_) => {}
                    None => count = Some((n, field)),
                }
            }
        }
    }
    for (s, skin) in root.skins.iter().enumerate() {
        if let Some(a) = &skin.inverse_bind_matrices {
            f.check(a, &floats(&[Type::Mat4], FLOAT), || {
                format!("skins[{s}].inverseBindMatrices")
            })?;
        }
    }
    for (n, anim) in root.animations.iter().enumerate() {
        for (k, ch) in anim.channels.iter().enumerate() {
            let Checked::Valid(property) = ch.target.path else {
                return Err(f.fail(
                    format!("animations[{n}].channels[{k}].target.path"),
                    "is not translation, rotation, scale or weights".into(),
                ));
            };
            let s = ch.sampler.value();
            let sampler = &anim.samplers[s];
            let at = |field: &str| format!("animations[{n}].samplers[{s}].{field} (of channels[{k}])");
            let keys = f.check(&sampler.input, &floats(&[Type::Scalar], FLOAT), || at("input"))?;
            let output = match property {
                Property::Translation | Property::Scale => floats(&[Type::Vec3], FLOAT),
                Property::Rotation => floats(&[Type::Vec4], ALL_NORMALIZED),
                Property::MorphTargetWeights => floats(&[Type::Scalar], ALL_NORMALIZED),
            };
            let values = f.check(&sampler.output, &output, || at("output"))?;
            let cubic = sampler.interpolation == Checked::Valid(Interpolation::CubicSpline);
            let per = if cubic { 3 } else { 1 };
            // Morph target weights have one value per target and key.
            let expected = keys.saturating_mul(per);
            let right = if property == Property::MorphTargetWeights {
                expected > 0 && values % expected == 0
            } else {
                values == expected
            };
            if !right {
                return Err(f.fail(
                    at("output"),
                    format!("has {values} values for {keys} key times ({expected} expected)"),
                ));
            }
        }
    }
    Ok(())
}
