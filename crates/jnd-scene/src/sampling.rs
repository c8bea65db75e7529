//! Direction sampling on the sphere and hemisphere, and orthonormal frames.

use glam::Vec3;

/// An orthonormal basis whose third axis is `n` (Duff et al. 2017, branchless).
pub fn frame(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// A cosine-distributed direction about `n` from two uniform numbers (pdf cos θ / π).
pub fn cosine_hemisphere(n: Vec3, r1: f32, r2: f32) -> Vec3 {
    let (t, b) = frame(n);
    let phi = 2.0 * std::f32::consts::PI * r1;
    let r = r2.sqrt();
    (r * phi.cos() * t + r * phi.sin() * b + (1.0 - r2).max(0.0).sqrt() * n).normalize()
}

/// A uniformly distributed direction on the unit sphere (pdf 1 / 4π).
pub fn uniform_sphere(r1: f32, r2: f32) -> Vec3 {
    let z = 1.0 - 2.0 * r1;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * r2;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A direction within angle `theta_max` of `axis`, uniform in solid angle.
pub fn uniform_cone(axis: Vec3, cos_theta_max: f32, r1: f32, r2: f32) -> Vec3 {
    let (t, b) = frame(axis);
    let cos_theta = 1.0 - r1 * (1.0 - cos_theta_max);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * r2;
    sin_theta * phi.cos() * t + sin_theta * phi.sin() * b + cos_theta * axis
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_orthonormal() {
        for n in [Vec3::Z, -Vec3::Z, Vec3::X, Vec3::new(0.3, -0.5, 0.81).normalize()] {
            let (t, b) = frame(n);
            assert!(t.dot(b).abs() < 1e-6 && t.dot(n).abs() < 1e-6 && b.dot(n).abs() < 1e-6);
            assert!((t.length() - 1.0).abs() < 1e-5 && (b.length() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn cosine_samples_have_mean_cosine_two_thirds() {
        let n = Vec3::new(0.2, 0.9, -0.3).normalize();
        let k = 200;
        let mut sum = 0.0;
        for i in 0..k {
            for j in 0..k {
                let d = cosine_hemisphere(n, (i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32);
                assert!(d.dot(n) >= -1e-6);
                sum += d.dot(n) as f64;
            }
        }
        // E[cos θ] under pdf cos θ / π is 2/3.
        assert!((sum / (k * k) as f64 - 2.0 / 3.0).abs() < 1e-3);
    }
}
