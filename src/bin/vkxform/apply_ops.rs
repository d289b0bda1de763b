//! The transform options of `vkxform apply` in command-line order, composed in f64 into
//! one affine matrix (glam's column-vector convention, p' = M p: applying A then B is
//! `B * A`).

use crate::apply_matrix::{parse_matrix, read_matrix_file, Convention};
use crate::coords::parse_axes;
use clap::ArgMatches;
use glam::{DMat4, DQuat, DVec3};

/// One transform option, as given on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Matrix,
    MatrixFile,
    Translate,
    Scale,
    RotateAxis,
    Angle,
    Quat,
    Axes,
}

impl Kind {
    const ALL: [Kind; 8] = [
        Kind::Matrix,
        Kind::MatrixFile,
        Kind::Translate,
        Kind::Scale,
        Kind::RotateAxis,
        Kind::Angle,
        Kind::Quat,
        Kind::Axes,
    ];

    /// The clap argument id.
    fn id(self) -> &'static str {
        match self {
            Kind::Matrix => "matrix",
            Kind::MatrixFile => "matrix_file",
            Kind::Translate => "translate",
            Kind::Scale => "scale",
            Kind::RotateAxis => "rotate_axis",
            Kind::Angle => "angle",
            Kind::Quat => "quat",
            Kind::Axes => "axes",
        }
    }

    /// The option as the user types it.
    fn flag(self) -> &'static str {
        match self {
            Kind::Matrix => "--matrix",
            Kind::MatrixFile => "--matrix-file",
            Kind::Translate => "--translate",
            Kind::Scale => "--scale",
            Kind::RotateAxis => "--rotate-axis",
            Kind::Angle => "--angle",
            Kind::Quat => "--quat",
            Kind::Axes => "--axes",
        }
    }
}

/// The transform options in command-line order, recovered from clap's argument indices.
pub fn ordered_ops(matches: &ArgMatches) -> Vec<(Kind, String)> {
    let mut ops: Vec<(usize, Kind, String)> = Vec::new();
    for kind in Kind::ALL {
        if let (Some(idx), Some(vals)) = (
            matches.indices_of(kind.id()),
            matches.get_many::<String>(kind.id()),
        ) {
            ops.extend(idx.zip(vals).map(|(i, v)| (i, kind, v.clone())));
        }
    }
    ops.sort_by_key(|op| op.0);
    ops.into_iter().map(|(_, k, v)| (k, v)).collect()
}

/// Parses a comma-separated list of finite numbers within the f32 range whose length is one
/// of `counts`, kept in f64 (the transform is composed in f64).
fn numbers(flag: &str, value: &str, counts: &[usize], what: &str) -> Result<Vec<f64>, String> {
    if value.starts_with("--") {
        // The values accept a leading `-` (negative numbers), so a forgotten value takes the
        // next option as its value.
        return Err(format!("{flag}: expected a value, found the option `{value}`"));
    }
    let parts: Vec<&str> = value.split(',').map(str::trim).collect();
    if !counts.contains(&parts.len()) {
        return Err(format!(
            "{flag} `{value}`: expected {what}, found {} number(s)",
            parts.len()
        ));
    }
    parts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let n = i + 1;
            let v: f64 = p
                .parse()
                .map_err(|_| format!("{flag} `{value}`: number {n} `{p}` is not a number"))?;
            if !v.is_finite() {
                return Err(format!("{flag} `{value}`: number {n} `{p}` is not finite"));
            }
            if !(v as f32).is_finite() {
                return Err(format!(
                    "{flag} `{value}`: number {n} `{p}` is outside the f32 range"
                ));
            }
            Ok(v)
        })
        .collect()
}

/// A unit vector from x,y,z (`flag` names the option in errors).
fn unit_axis(flag: &str, value: &str) -> Result<DVec3, String> {
    let v = numbers(flag, value, &[3], "3 comma-separated numbers x,y,z")?;
    let d = DVec3::new(v[0], v[1], v[2]);
    if d == DVec3::ZERO {
        return Err(format!("{flag} `{value}`: the axis is zero"));
    }
    Ok(d.normalize())
}

/// Composes the transform options, in command-line order, into one affine matrix in f64.
/// No option is an error unless `conversions` (a change of coordinates alone is a job).
pub fn compose(ops: &[(Kind, String)], convention: Convention, conversions: bool) -> Result<DMat4, String> {
    if ops.is_empty() && !conversions {
        return Err(
            "no transform given: expected at least one of --matrix, --matrix-file, --translate, --scale, \
                    --rotate-axis with --angle, --quat, --axes, or a coordinate conversion \
                    (--to-spherical...)"
                .to_string(),
        );
    }
    let mut m = DMat4::IDENTITY;
    let mut i = 0;
    while i < ops.len() {
        let (kind, value) = (ops[i].0, ops[i].1.as_str());
        let step = match kind {
            Kind::Matrix => parse_matrix(value, convention)?,
            Kind::MatrixFile => read_matrix_file(value, convention)?,
            Kind::Translate => {
                let v = numbers(kind.flag(), value, &[3], "3 comma-separated numbers x,y,z")?;
                DMat4::from_translation(DVec3::new(v[0], v[1], v[2]))
            }
            Kind::Scale => {
                let v = numbers(
                    kind.flag(),
                    value,
                    &[1, 3],
                    "3 comma-separated numbers x,y,z or one number",
                )?;
                let s = if v.len() == 1 {
                    DVec3::splat(v[0])
                } else {
                    DVec3::new(v[0], v[1], v[2])
                };
                DMat4::from_scale(s)
            }
            Kind::RotateAxis => {
                let axis = unit_axis(kind.flag(), value)?;
                let Some((Kind::Angle, angle)) = ops.get(i + 1) else {
                    return Err(format!(
                        "--rotate-axis `{value}` is not followed by --angle DEG: expected \
                         `--rotate-axis X,Y,Z --angle DEG`"
                    ));
                };
                let deg = numbers("--angle", angle, &[1], "one number (degrees)")?[0];
                i += 1;
                DMat4::from_axis_angle(axis, deg.to_radians())
            }
            Kind::Angle => {
                return Err(format!(
                    "--angle `{value}` does not follow a --rotate-axis: expected \
                     `--rotate-axis X,Y,Z --angle DEG`"
                ))
            }
            Kind::Quat => {
                let v = numbers(kind.flag(), value, &[4], "4 comma-separated numbers x,y,z,w")?;
                let q = DQuat::from_xyzw(v[0], v[1], v[2], v[3]);
                if q.length_squared() == 0.0 {
                    return Err(format!(
                        "--quat `{value}`: the quaternion is zero, expected a rotation \
                         (any non-zero length; it is normalised)"
                    ));
                }
                DMat4::from_quat(q.normalize())
            }
            Kind::Axes => parse_axes(value)?.to_dmat4(),
        };
        m = step * m;
        i += 1;
    }
    if !m.is_finite() || !m.as_mat4().is_finite() {
        return Err("the composed transform overflows f32 (an entry is infinite or NaN)".to_string());
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ops(list: &[(Kind, &str)]) -> Vec<(Kind, String)> {
        list.iter().map(|&(k, v)| (k, v.to_string())).collect()
    }

    #[test]
    fn order_is_kept() {
        let a = compose(
            &ops(&[(Kind::Translate, "1,0,0"), (Kind::Scale, "2")]),
            Convention::ColumnVectors,
            false,
        )
        .unwrap();
        let b = compose(
            &ops(&[(Kind::Scale, "2"), (Kind::Translate, "1,0,0")]),
            Convention::ColumnVectors,
            false,
        )
        .unwrap();
        assert_eq!(a.transform_point3(DVec3::ZERO), DVec3::new(2.0, 0.0, 0.0));
        assert_eq!(b.transform_point3(DVec3::ZERO), DVec3::new(1.0, 0.0, 0.0));
        // --axes composes in its place: a mirror, then the translation in the new axes.
        let c = compose(
            &ops(&[(Kind::Axes, "gltf:unity"), (Kind::Translate, "1,0,0")]),
            Convention::ColumnVectors,
            false,
        )
        .unwrap();
        assert_eq!(
            c.transform_point3(DVec3::new(3.0, 2.0, 1.0)),
            DVec3::new(-2.0, 2.0, 1.0)
        );
        // Composed in f64: a UTM-sized translation stays exact.
        let t = compose(
            &ops(&[(Kind::Translate, "-637000.123,0,0")]),
            Convention::ColumnVectors,
            false,
        )
        .unwrap();
        assert_eq!(t.w_axis.x, -637_000.123);
    }

    #[test]
    fn bad_values_are_named() {
        let e = numbers("--translate", "1,x,3", &[3], "3").unwrap_err();
        assert!(e.contains("--translate") && e.contains("`x`"), "{e}");
        let e = numbers("--scale", "1e39", &[1], "1").unwrap_err();
        assert!(e.contains("f32 range"), "{e}");
        let e = numbers("--scale", "nan", &[1], "1").unwrap_err();
        assert!(e.contains("not finite"), "{e}");
        let e = compose(&ops(&[(Kind::Angle, "90")]), Convention::ColumnVectors, false).unwrap_err();
        assert!(e.contains("--angle"), "{e}");
        let e = compose(
            &ops(&[(Kind::RotateAxis, "0,0,1")]),
            Convention::ColumnVectors,
            false,
        )
        .unwrap_err();
        assert!(e.contains("--angle"), "{e}");
        let e = compose(
            &ops(&[(Kind::RotateAxis, "0,0,0"), (Kind::Angle, "9")]),
            Convention::ColumnVectors,
            false,
        )
        .unwrap_err();
        assert!(e.contains("zero"), "{e}");
        let e = compose(&ops(&[(Kind::Quat, "0,0,0,0")]), Convention::ColumnVectors, false).unwrap_err();
        assert!(e.contains("zero"), "{e}");
        let e = compose(&ops(&[(Kind::Axes, "gltf")]), Convention::ColumnVectors, false).unwrap_err();
        assert!(e.contains("--axes") && e.contains("FROM:TO"), "{e}");
        assert!(compose(&[], Convention::ColumnVectors, false)
            .unwrap_err()
            .contains("no transform"));
        assert_eq!(compose(&[], Convention::ColumnVectors, true), Ok(DMat4::IDENTITY));
    }
}
