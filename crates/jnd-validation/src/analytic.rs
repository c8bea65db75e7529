//! Closed-form answers for the analytic cases (Myszkowski 2002, §3.2; docs/validation.md).
//!
//! - Point source: `E = I cos θ / d²`.
//! - An enclosure of area A and uniform reflectance ρ holding a source of flux Φ: every
//!   lumen is received `1 + ρ + ρ² + … = 1/(1 − ρ)` times, so the area-mean illuminance is
//!   `Φ / (A (1 − ρ))` and its interreflected part `Φ ρ / (A (1 − ρ))` (exact for the mean).
//! - Furnace: every surface emitting exitance M with reflectance ρ: `E = M / (1 − ρ)`.
//! - Diffuse sphere of radius R: the exchange kernel `cos θ cos θ' / (π d²)` between any two
//!   points inside a sphere is the constant `1 / (4π R²)`, so the interreflected light is
//!   uniform, `E_i = Φ ρ / (4π R² (1 − ρ))`, wherever the source is.
//! - A sphere cut by perfect mirrors through its centre is the whole sphere with the source's
//!   mirror images: at a point of the diffuse part, `E = Σ_images I cos θ / d²` plus n times
//!   the sphere's indirect term (n = 2 for a hemisphere, 4 for a quarter sphere).
//! - A Lambertian rectangle of luminance L: `E = π L F`; for an a × b rectangle parallel to
//!   the receiver at height c with the receiver's normal through a corner,
//!   `F = (1/2π) [X/√(1+X²) atan(Y/√(1+X²)) + Y/√(1+Y²) atan(X/√(1+Y²))]`, X = a/c, Y = b/c
//!   (Howell's catalogue, factor B-3); other positions by adding and subtracting corner
//!   rectangles.

use std::f64::consts::PI;

use glam::DVec3;

/// Illuminance (lux) at `p` with unit normal `n` from an isotropic source of `intensity` cd
/// at `source`, unoccluded.
pub fn point_source(intensity: f64, source: DVec3, p: DVec3, n: DVec3) -> f64 {
    let to = source - p;
    let d2 = to.length_squared();
    intensity * (n.dot(to) / d2.sqrt()).max(0.0) / d2
}

/// Mean interreflected illuminance in a closed enclosure (lux).
pub fn enclosure_mean_indirect(flux: f64, area: f64, reflectance: f64) -> f64 {
    flux * reflectance / (area * (1.0 - reflectance))
}

/// Illuminance everywhere in a furnace (lux): every surface of exitance `exitance`.
pub fn furnace(exitance: f64, reflectance: f64) -> f64 {
    exitance / (1.0 - reflectance)
}

/// Uniform interreflected illuminance inside a diffuse sphere (lux).
pub fn sphere_indirect(flux: f64, radius: f64, reflectance: f64) -> f64 {
    flux * reflectance / (4.0 * PI * radius * radius * (1.0 - reflectance))
}

/// A source and its images in mirror planes through the origin with the given unit normals
/// (perpendicular to one another): 2 for one plane, 4 for two.
pub fn image_sources(source: DVec3, mirror_normals: &[DVec3]) -> Vec<DVec3> {
    let mut images = vec![source];
    for n in mirror_normals {
        let reflected: Vec<DVec3> = images.iter().map(|s| *s - 2.0 * s.dot(*n) * *n).collect();
        images.extend(reflected);
    }
    images
}

/// Configuration factor from a receiver to an `a × b` rectangle parallel to it at height
/// `c`, the receiver's normal through a corner.
pub fn rectangle_corner_factor(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

/// Configuration factor from a receiver at `(px, pz)` on the plane y = 0 (normal +y) to the
/// rectangle `[x0, x1] × [z0, z1]` at height `c` facing down, by corner rectangles.
pub fn rectangle_factor(px: f64, pz: f64, (x0, x1): (f64, f64), (z0, z1): (f64, f64), c: f64) -> f64 {
    // Signed corner factor of the rectangle from the receiver's foot to (x, z).
    let corner = |x: f64, z: f64| {
        let (dx, dz) = (x - px, z - pz);
        if dx == 0.0 || dz == 0.0 {
            return 0.0;
        }
        dx.signum() * dz.signum() * rectangle_corner_factor(dx.abs(), dz.abs(), c)
    };
    corner(x1, z1) - corner(x0, z1) - corner(x1, z0) + corner(x0, z0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Midpoint-rule integral of `cos θ cos θ' / (π d²)` over a rectangle at height c above
    /// the origin (normal +y), facing down.
    fn numeric_rectangle(x: (f64, f64), z: (f64, f64), c: f64) -> f64 {
        let n = 600;
        let (dx, dz) = ((x.1 - x.0) / n as f64, (z.1 - z.0) / n as f64);
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let q = DVec3::new(x.0 + (i as f64 + 0.5) * dx, c, z.0 + (j as f64 + 0.5) * dz);
                let d2 = q.length_squared();
                sum += (c / d2.sqrt()) * (c / d2.sqrt()) / (PI * d2) * dx * dz;
            }
        }
        sum
    }

    #[test]
    fn the_rectangle_factors_match_numerical_integration() {
        assert!((rectangle_corner_factor(1.0, 1.0, 1.0) - 0.138_532).abs() < 1e-6);
        assert!((rectangle_corner_factor(1.0, 1.0, 1.0) - numeric_rectangle((0.0, 1.0), (0.0, 1.0), 1.0)).abs() < 1e-5);
        for (x, z) in [((-0.5, 0.5), (-0.5, 0.5)), ((0.3, 1.3), (-0.2, 0.7)), ((-2.0, -1.0), (1.0, 1.5))] {
            let f = rectangle_factor(0.0, 0.0, x, z, 1.2);
            let numeric = numeric_rectangle(x, z, 1.2);
            assert!((f - numeric).abs() < 1e-5 * numeric.max(1.0), "{x:?} {z:?}: {f} vs {numeric}");
        }
    }

    #[test]
    fn the_sphere_kernel_is_constant_so_its_indirect_light_is_uniform() {
        // ∫ cos θ cos θ' / (π d²) dA' over the sphere from any point: 1, with the integrand
        // 1 / (4π R²) everywhere (a sphere is a closed surface).
        let r = 1.7;
        let p = DVec3::new(0.0, -r, 0.0);
        let n = 400;
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let cos_t = -1.0 + 2.0 * (i as f64 + 0.5) / n as f64;
                let phi = 2.0 * PI * (j as f64 + 0.5) / n as f64;
                let s = (1.0 - cos_t * cos_t).sqrt();
                let q = r * DVec3::new(s * phi.cos(), cos_t, s * phi.sin());
                let d = q - p;
                let d2 = d.length_squared();
                if d2 < 1e-12 {
                    continue;
                }
                let kernel = (-p / r).dot(d) * (-q / r).dot(-d) / (d2 * d2 * PI);
                assert!((kernel - 1.0 / (4.0 * PI * r * r)).abs() < 1e-9, "kernel {kernel}");
                sum += kernel * 4.0 * PI * r * r / (n * n) as f64;
            }
        }
        assert!((sum - 1.0).abs() < 1e-3, "{sum}");
        // The Neumann series of a uniform kernel: first bounce ρΦ/(4πR²), then ×ρ each time.
        let (flux, rho) = (1000.0, 0.6f64);
        let series: f64 = (1..200).map(|k| flux * rho.powi(k) / (4.0 * PI * r * r)).sum();
        assert!((series - sphere_indirect(flux, r, rho)).abs() < 1e-9 * series);
    }

    #[test]
    fn a_closed_cube_receives_all_the_flux_of_its_point_source() {
        // ∫ I cos θ / d² over the inside of a 2 m cube = 4π I, so the mean direct is Φ / A.
        let n = 300;
        let mut sum = 0.0;
        for axis in 0..3 {
            for side in [-1.0, 1.0] {
                for i in 0..n {
                    for j in 0..n {
                        let mut p = [0.0; 3];
                        p[axis] = side;
                        p[(axis + 1) % 3] = -1.0 + 2.0 * (i as f64 + 0.5) / n as f64;
                        p[(axis + 2) % 3] = -1.0 + 2.0 * (j as f64 + 0.5) / n as f64;
                        let p = DVec3::from(p);
                        let mut normal = [0.0; 3];
                        normal[axis] = -side;
                        sum += point_source(1.0, DVec3::ZERO, p, DVec3::from(normal)) * (2.0 / n as f64).powi(2);
                    }
                }
            }
        }
        assert!((sum - 4.0 * PI).abs() < 1e-3, "{sum}");
        assert!((enclosure_mean_indirect(4.0 * PI, 24.0, 0.5) - 4.0 * PI / 24.0).abs() < 1e-12);
        assert!((furnace(10.0, 0.75) - 40.0).abs() < 1e-12);
    }

    #[test]
    fn a_mirrored_hemisphere_receives_its_sources_flux_from_the_source_and_its_image() {
        // Over the diffuse hemisphere, the direct light of the source and its image integrates
        // to the source's whole flux: what goes down is reflected up by the mirror.
        let source = DVec3::new(0.1, 0.3, -0.2);
        for mirrors in [vec![DVec3::Y], vec![DVec3::Y, DVec3::X]] {
            let images = image_sources(source, &mirrors);
            assert_eq!(images.len(), 2 * mirrors.len());
            let n = 500;
            let mut sum = 0.0;
            for i in 0..n {
                for j in 0..n {
                    let cos_t = (i as f64 + 0.5) / n as f64;
                    let phi = 2.0 * PI * (j as f64 + 0.5) / n as f64;
                    let s = (1.0 - cos_t * cos_t).sqrt();
                    let q = DVec3::new(s * phi.cos(), cos_t, s * phi.sin());
                    if mirrors.len() == 2 && q.x < 0.0 {
                        continue;
                    }
                    let e: f64 = images.iter().map(|&m| point_source(1.0, m, q, -q)).sum();
                    sum += e * 2.0 * PI / (n * n) as f64;
                }
            }
            assert!((sum / (4.0 * PI) - 1.0).abs() < 2e-3, "{} mirrors: {sum} lm of 4π", mirrors.len());
        }
    }
}
