//! Perspective cameras: from the glTF file by node name, or framing the scene.

use glam::Vec3;

use crate::{Bounds, Ray};

/// A pinhole camera.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// The name of its node (or `"default"`).
    pub name: String,
    /// Eye position (m).
    pub position: Vec3,
    /// Unit viewing direction.
    pub forward: Vec3,
    /// Unit up vector, perpendicular to `forward`.
    pub up: Vec3,
    /// Vertical field of view (radians).
    pub vertical_fov: f32,
    /// Width over height from the file, if it gives one.
    pub aspect_ratio: Option<f32>,
}

impl Camera {
    /// A camera looking at `bounds` from its front (+z side), 10° above, framing all of it
    /// with a 45° vertical field of view.
    pub fn framing(bounds: &Bounds) -> Self {
        let fov = 45f32.to_radians();
        let radius = 0.5 * bounds.size().length().max(1e-3);
        let distance = radius / (0.5 * fov).sin();
        let forward = Vec3::new(0.0, -(10f32.to_radians().sin()), -(10f32.to_radians().cos())).normalize();
        let position = bounds.centre() - distance * forward;
        let up = forward.cross(Vec3::Y).cross(forward).normalize();
        Self { name: "default".into(), position, forward, up, vertical_fov: fov, aspect_ratio: None }
    }

    /// The ray through image position (x, y) in pixels (continuous, y down) of a
    /// `width × height` image.
    pub fn ray(&self, x: f32, y: f32, width: usize, height: usize) -> Ray {
        let aspect = width as f32 / height as f32;
        let tan = (0.5 * self.vertical_fov).tan();
        let right = self.forward.cross(self.up).normalize();
        let sx = (2.0 * x / width as f32 - 1.0) * tan * aspect;
        let sy = (1.0 - 2.0 * y / height as f32) * tan;
        Ray::new(self.position, (self.forward + sx * right + sy * self.up).normalize())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_centre_ray_looks_forward_and_the_framing_sees_the_box() {
        let b = Bounds { min: Vec3::splat(-1.0), max: Vec3::splat(1.0) };
        let c = Camera::framing(&b);
        let r = c.ray(50.0, 50.0, 100, 100);
        assert!((r.direction - c.forward).length() < 1e-6);
        // The box's centre is straight ahead; its corners are inside the field of view.
        for corner in [Vec3::splat(1.0), Vec3::splat(-1.0), Vec3::new(1.0, -1.0, 1.0)] {
            let d = (corner - c.position).normalize();
            assert!(d.dot(c.forward) > (0.5 * c.vertical_fov).cos());
        }
        let top = c.ray(50.0, 0.0, 100, 100).direction;
        assert!((top.dot(c.forward).acos() - 0.5 * c.vertical_fov).abs() < 1e-5);
    }
}
