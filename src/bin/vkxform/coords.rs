//! What `vkxform apply` does to each chunk beyond the affine transform: axis conventions
//! (`--axes FROM:TO`), coordinate conversions (`--from-*`, `--to-*`), the f64 path with a
//! local origin for double files (`--origin`), and moving normals and camera poses.

use glam::{DMat4, DVec3, Mat4, Vec3};
use vkxform::cpu::coords::exact;
use vkxform::{Axes, AxisChange, Gpu, LocalOrigin, LocalOriginTransform};

/// Parses `--axes FROM:TO`: two presets or signed lists (`blender:gltf`, `x,-z,y:unity`).
pub fn parse_axes(value: &str) -> Result<AxisChange, String> {
    let Some((from, to)) = value.split_once(':') else {
        return Err(format!(
            "--axes `{value}`: expected FROM:TO, two presets or signed axis lists such as \
             blender:gltf or x,-z,y:unity"
        ));
    };
    let parse = |side: &str, what: &str| {
        side.parse::<Axes>()
            .map_err(|e| format!("--axes `{value}`: {what} `{side}`: {}", reason(&e)))
    };
    Ok(parse(from, "FROM")?.to(&parse(to, "TO")?))
}

/// The reason of a library error, without the argument prefix.
fn reason(e: &vkxform::Error) -> String {
    match e {
        vkxform::Error::InvalidInput { reason, .. } => reason.clone(),
        other => other.to_string(),
    }
}

/// Parses `--origin auto|X,Y,Z|none`.
pub fn parse_origin(value: &str) -> Result<LocalOrigin, String> {
    match value.trim().to_ascii_lowercase().as_str() {
        "auto" => return Ok(LocalOrigin::Auto),
        "none" => return Ok(LocalOrigin::Zero),
        _ => {}
    }
    let parts: Vec<&str> = value.split(',').map(str::trim).collect();
    let nums: Option<Vec<f64>> = parts
        .iter()
        .map(|p| p.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect();
    match nums {
        Some(v) if v.len() == 3 => Ok(LocalOrigin::At(DVec3::new(v[0], v[1], v[2]))),
        _ => Err(format!(
            "--origin `{value}`: expected auto, none or three finite numbers X,Y,Z"
        )),
    }
}

/// A change of coordinates of the positions' three columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Conversion {
    /// (r, theta, phi) to (x, y, z).
    FromSpherical,
    /// (rho, phi, z) to (x, y, z).
    FromCylindrical,
    /// (x, y, z) to (r, theta, phi).
    ToSpherical,
    /// (x, y, z) to (rho, phi, z).
    ToCylindrical,
}

impl Conversion {
    /// The flag that asks for it.
    pub fn flag(self) -> &'static str {
        match self {
            Conversion::FromSpherical => "--from-spherical",
            Conversion::FromCylindrical => "--from-cylindrical",
            Conversion::ToSpherical => "--to-spherical",
            Conversion::ToCylindrical => "--to-cylindrical",
        }
    }

    /// On the device, in f32.
    fn apply_f32(self, gpu: &Gpu, p: &mut [Vec3]) -> vkxform::Result<()> {
        match self {
            Conversion::FromSpherical => gpu.spherical_to_cartesian_in_place(p),
            Conversion::FromCylindrical => gpu.cylindrical_to_cartesian_in_place(p),
            Conversion::ToSpherical => gpu.cartesian_to_spherical_in_place(p),
            Conversion::ToCylindrical => gpu.cartesian_to_cylindrical_in_place(p),
        }
    }

    /// On the host in f64: the device would round double coordinates to f32.
    fn apply_f64(self, p: &mut [DVec3]) {
        let f = match self {
            Conversion::FromSpherical => exact::from_spherical,
            Conversion::FromCylindrical => exact::from_cylindrical,
            Conversion::ToSpherical => exact::to_spherical,
            Conversion::ToCylindrical => exact::to_cylindrical,
        };
        p.iter_mut().for_each(|q| *q = f(*q));
    }
}

/// Everything done to one chunk's positions, normals and camera poses.
pub struct ChunkTransform<'g> {
    gpu: &'g Gpu,
    m: DMat4,
    m32: Mat4,
    /// Whether the transforms compose to the identity (only conversions were asked for).
    identity: bool,
    from: Option<Conversion>,
    to: Option<Conversion>,
    /// The f64 path, for chunks of doubles (and of floats when `--origin` was given).
    f64_path: LocalOriginTransform<'g>,
    /// Whether f32 chunks go through the f64 path too.
    widen_f32: bool,
}

impl<'g> ChunkTransform<'g> {
    /// `origin` is `--origin` as given (`None`: the default, auto for doubles only).
    pub fn new(
        gpu: &'g Gpu,
        m: DMat4,
        from: Option<Conversion>,
        to: Option<Conversion>,
        origin: Option<LocalOrigin>,
    ) -> vkxform::Result<Self> {
        Ok(ChunkTransform {
            gpu,
            m,
            m32: m.as_mat4(),
            identity: m == DMat4::IDENTITY,
            from,
            to,
            f64_path: LocalOriginTransform::new(gpu, &m, origin.unwrap_or_default())?,
            widen_f32: matches!(origin, Some(LocalOrigin::Auto | LocalOrigin::At(_))),
        })
    }

    /// Positions in f32: conversions and the affine transform on the device.
    pub fn points_f32(&mut self, pos: &mut [[f32; 3]]) -> vkxform::Result<()> {
        if self.widen_f32 {
            let mut wide: Vec<DVec3> = pos.iter().map(|p| Vec3::from_array(*p).as_dvec3()).collect();
            self.points_f64(&mut wide)?;
            for (p, w) in pos.iter_mut().zip(&wide) {
                *p = w.as_vec3().to_array();
            }
            return Ok(());
        }
        let p = bytemuck::cast_slice_mut::<[f32; 3], Vec3>(pos);
        if let Some(c) = self.from {
            c.apply_f32(self.gpu, p)?;
        }
        if !self.identity {
            self.gpu.transform_points_in_place(&self.m32, p)?;
        }
        if let Some(c) = self.to {
            c.apply_f32(self.gpu, p)?;
        }
        Ok(())
    }

    /// Positions in f64: conversions on the host in f64, the transform through the f64 path.
    pub fn points_f64(&mut self, pos: &mut [DVec3]) -> vkxform::Result<()> {
        if let Some(c) = self.from {
            c.apply_f64(pos);
        }
        if !self.identity {
            self.f64_path.apply_in_place(pos)?;
        }
        if let Some(c) = self.to {
            c.apply_f64(pos);
        }
        Ok(())
    }

    /// Unit normals in f32: the inverse transpose on the device, then renormalised.
    pub fn normals_f32(&self, n: &mut [[f32; 3]]) -> vkxform::Result<()> {
        self.gpu
            .transform_normals_in_place(&self.m32, bytemuck::cast_slice_mut::<[f32; 3], Vec3>(n))?;
        renormalise(n);
        Ok(())
    }

    /// Unit normals in f64, the same way (through f32: unit vectors lose nothing there).
    pub fn normals_f64(&self, n: &mut [DVec3]) -> vkxform::Result<()> {
        let mut v: Vec<[f32; 3]> = n.iter().map(|d| d.as_vec3().to_array()).collect();
        self.normals_f32(&mut v)?;
        for (d, s) in n.iter_mut().zip(&v) {
            *d = Vec3::from_array(*s).as_dvec3();
        }
        Ok(())
    }

    /// Camera poses: the viewpoint as a point, the axes by the rotation part of the matrix
    /// (on the host in f64: there are few).
    pub fn cameras_f64(&self, positions: &mut [DVec3], axes: &mut [DVec3]) {
        let (_, rotation, _) = self.m.to_scale_rotation_translation();
        for p in positions {
            *p = self.m.transform_point3(*p);
        }
        for a in axes {
            *a = rotation * *a;
        }
    }

    /// [`ChunkTransform::cameras_f64`] for f32 poses.
    pub fn cameras_f32(&self, positions: &mut [[f32; 3]], axes: &mut [[f32; 3]]) {
        let widen =
            |v: &[[f32; 3]]| -> Vec<DVec3> { v.iter().map(|p| Vec3::from_array(*p).as_dvec3()).collect() };
        let (mut p, mut a) = (widen(positions), widen(axes));
        self.cameras_f64(&mut p, &mut a);
        for (dst, src) in positions.iter_mut().zip(&p).chain(axes.iter_mut().zip(&a)) {
            *dst = src.as_vec3().to_array();
        }
    }
}

/// Scales every non-zero vector to unit length.
pub fn renormalise(normals: &mut [[f32; 3]]) {
    for n in normals {
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len > 0.0 {
            for c in n.iter_mut() {
                *c /= len;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_and_origins_parse() {
        let c = parse_axes("blender:gltf").unwrap();
        assert_eq!(
            c.convert_vec3(Vec3::new(1.0, 2.0, 3.0)),
            Vec3::new(1.0, 3.0, -2.0)
        );
        assert_eq!(parse_axes("x,-z,y:gltf").unwrap(), c);
        assert!(parse_axes("blender").unwrap_err().contains("FROM:TO"));
        let e = parse_axes("blender:x,x,y").unwrap_err();
        assert!(e.contains("TO") && e.contains("twice"), "{e}");
        assert_eq!(parse_origin("auto"), Ok(LocalOrigin::Auto));
        assert_eq!(parse_origin("NONE"), Ok(LocalOrigin::Zero));
        assert_eq!(
            parse_origin("637000.5, 5e6,0"),
            Ok(LocalOrigin::At(DVec3::new(637_000.5, 5e6, 0.0)))
        );
        assert!(parse_origin("1,2").is_err() && parse_origin("1,nan,2").is_err());
    }

    #[test]
    fn renormalise_keeps_zero() {
        let mut n = [[0.0, 3.0, 4.0], [0.0, 0.0, 0.0]];
        renormalise(&mut n);
        assert_eq!(n, [[0.0, 0.6, 0.8], [0.0, 0.0, 0.0]]);
    }
}
