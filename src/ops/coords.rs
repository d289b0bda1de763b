//! Coordinate conversions of points: Cartesian (x, y, z) to and from cylindrical
//! (rho, phi, z) and spherical (r, theta, phi) coordinates, angles in radians.
//!
//! Conventions (the same in [`crate::cpu::coords`], its f64 references included):
//! - **Cylindrical** (rho, phi, z): rho = sqrt(x² + y²) >= 0, phi the azimuth, z unchanged.
//! - **Spherical**, ISO 80000-2 (the physics convention): r = |p| >= 0; the polar angle theta
//!   is measured from +z, in [0, pi]; the azimuth phi is measured in the xy-plane from +x
//!   toward +y. Mathematics texts often swap the names theta and phi; only the names differ.
//! - **Azimuth** phi = atan2(y, x) in (-pi, pi]: the float nearest -pi (which lies below -pi)
//!   is returned as +pi, so a point on the -x axis gets +pi whatever the sign of its y zero.
//!   A point on the z axis (x = y = 0, zeros of either sign) gets phi = +0; the origin gives
//!   (0, 0, 0) in both systems. Elsewhere phi keeps the sign of a zero y (phi = -0 on the +x
//!   axis when y = -0), and the conversions back give sin(-0) = -0, so such a y round-trips.
//! - **Latitude / elevation**: the elevation above the xy-plane (geographic latitude on a
//!   sphere, a scanner's elevation angle) is pi/2 - theta, in [-pi/2, pi/2]; longitude (or
//!   azimuth) is phi, east of +x when +z is north. These are spherical, not geodetic (WGS 84)
//!   latitudes.
//! - Subnormal components (below 1.2e-38) count as zero in the conversions to angles, on
//!   every device: many GPUs flush them, so the angle of such a point would otherwise depend
//!   on the device.
//! - Converting back accepts any finite values: negative r or rho, and angles outside their
//!   ranges, go through the formulas as they are (sin and cos are periodic). sin and cos are
//!   accurate to ~1e-7 for |angle| < 8192 rad. NaN propagates; nothing is rejected.
//!
//! Accuracy, against f64 conversions of the same f32 inputs: angles within 2e-7 rad
//! (measured 1.24e-7: half an ulp of pi plus 5e-9), r and rho within 2 ulp, a round trip
//! within 1e-6 of |p| (measured 2.3e-7). The shaders use their own atan2 (GLSL's `atan` on
//! lavapipe is off by 3.3e-6), computed in pairs of floats with every division and square
//! root corrected by its exact residual, so the accuracy does not depend on the device's
//! division or sqrt (Vulkan allows a few ulp); it needs +, - and * that round to nearest, as
//! every common device has. Near the z axis phi stays accurate for the given x and y, but it
//! is the direction of a vector that is tiny against z, so it carries little meaning there.

use crate::context::Gpu;
use crate::error::Result;
use crate::exec::call::Launch;
use crate::exec::spec::{input, output, spirv, KernelSpec, Modes};
use crate::ops::forms::forms;
use glam::Vec3;

/// One of the four conversions of packed xyz items (a mode).
pub(crate) const COORDS: KernelSpec = KernelSpec {
    name: "coords",
    spirv: spirv!("coords"),
    bindings: &[input("src", 12), output("dst", 12)],
    checks: &[],
    wide_items: 4,
    params: 0,
};

/// Modes of [`COORDS`].
#[derive(Clone, Copy)]
enum Conversion {
    CartesianToCylindrical,
    CylindricalToCartesian,
    CartesianToSpherical,
    SphericalToCartesian,
}

impl Modes for Conversion {
    fn values(&self) -> [u32; 4] {
        [*self as u32, 0, 0, 0]
    }
}

fn launch(c: Conversion) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(c))
}

fn to_cylindrical_launch(_: &Gpu) -> Result<Launch<'static>> {
    launch(Conversion::CartesianToCylindrical)
}

fn from_cylindrical_launch(_: &Gpu) -> Result<Launch<'static>> {
    launch(Conversion::CylindricalToCartesian)
}

fn to_spherical_launch(_: &Gpu) -> Result<Launch<'static>> {
    launch(Conversion::CartesianToSpherical)
}

fn from_spherical_launch(_: &Gpu) -> Result<Launch<'static>> {
    launch(Conversion::SphericalToCartesian)
}

forms! {
    /// Cylindrical coordinates (rho, phi, z) of Cartesian points (see the module doc for the
    /// ranges and the special points).
    inout CARTESIAN_TO_CYLINDRICAL: cartesian_to_cylindrical, cartesian_to_cylindrical_into, cartesian_to_cylindrical_in_place, cartesian_to_cylindrical_buf;
    kernel COORDS, launch to_cylindrical_launch();
    [] [p: Vec3 => "src"] [] -> "dst"; cpu crate::cpu::coords::cartesian_to_cylindrical
}

forms! {
    /// Cartesian points of cylindrical coordinates (rho, phi, z): (rho cos phi, rho sin phi, z).
    inout CYLINDRICAL_TO_CARTESIAN: cylindrical_to_cartesian, cylindrical_to_cartesian_into, cylindrical_to_cartesian_in_place, cylindrical_to_cartesian_buf;
    kernel COORDS, launch from_cylindrical_launch();
    [] [c: Vec3 => "src"] [] -> "dst"; cpu crate::cpu::coords::cylindrical_to_cartesian
}

forms! {
    /// Spherical coordinates (r, theta, phi) of Cartesian points, ISO 80000-2: theta from +z
    /// in [0, pi], phi from +x toward +y in (-pi, pi]; the origin gives (0, 0, 0) and the z
    /// axis phi = 0 (see the module doc).
    inout CARTESIAN_TO_SPHERICAL: cartesian_to_spherical, cartesian_to_spherical_into, cartesian_to_spherical_in_place, cartesian_to_spherical_buf;
    kernel COORDS, launch to_spherical_launch();
    [] [p: Vec3 => "src"] [] -> "dst"; cpu crate::cpu::coords::cartesian_to_spherical
}

forms! {
    /// Cartesian points of spherical coordinates (r, theta, phi):
    /// (r sin theta cos phi, r sin theta sin phi, r cos theta).
    inout SPHERICAL_TO_CARTESIAN: spherical_to_cartesian, spherical_to_cartesian_into, spherical_to_cartesian_in_place, spherical_to_cartesian_buf;
    kernel COORDS, launch from_spherical_launch();
    [] [s: Vec3 => "src"] [] -> "dst"; cpu crate::cpu::coords::spherical_to_cartesian
}
