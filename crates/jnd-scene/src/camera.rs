//! Perspective cameras: from the glTF file by node name, or framing the scene.

use glam::{Mat4, Vec2, Vec3};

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

    /// The camera of a node with world transform `world`: at its origin, looking down its
    /// −Z with +Y up, as glTF places cameras.
    pub fn from_world(name: String, world: Mat4, vertical_fov: f32, aspect_ratio: Option<f32>) -> Self {
        let forward = world.transform_vector3(Vec3::NEG_Z).normalize();
        let up = world.transform_vector3(Vec3::Y);
        let up = (up - up.dot(forward) * forward).normalize();
        Self { name, position: world.transform_point3(Vec3::ZERO), forward, up, vertical_fov, aspect_ratio }
    }

    /// Where world point `p` lands in a `width × height` image: continuous pixel
    /// coordinates (y down) and its depth along the viewing direction (m); `None` behind
    /// the camera.
    pub fn project(&self, p: Vec3, width: usize, height: usize) -> Option<(Vec2, f32)> {
        self.view(width, height).project(p)
    }

    /// The ray through image position (x, y) in pixels (continuous, y down) of a
    /// `width × height` image.
    pub fn ray(&self, x: f32, y: f32, width: usize, height: usize) -> Ray {
        self.view(width, height).ray(x, y)
    }

    /// The camera's rays and projection for a `width × height` image, with its frame
    /// computed once (for per-pixel loops).
    pub fn view(&self, width: usize, height: usize) -> View {
        View {
            position: self.position,
            forward: self.forward,
            up: self.up,
            right: self.forward.cross(self.up).normalize(),
            tan: (0.5 * self.vertical_fov).tan(),
            aspect: width as f32 / height as f32,
            size: (width as f32, height as f32),
        }
    }
}

/// A camera seen through an image of a given size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    position: Vec3,
    forward: Vec3,
    up: Vec3,
    right: Vec3,
    tan: f32,
    aspect: f32,
    size: (f32, f32),
}

impl View {
    /// The ray through image position (x, y) in pixels (continuous, y down).
    #[inline]
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        let sx = (2.0 * x / self.size.0 - 1.0) * self.tan * self.aspect;
        let sy = (1.0 - 2.0 * y / self.size.1) * self.tan;
        Ray::new(self.position, (self.forward + sx * self.right + sy * self.up).normalize())
    }

    /// Where world point `p` lands: continuous pixel coordinates (y down) and its depth along
    /// the viewing direction (m); `None` behind the camera.
    #[inline]
    pub fn project(&self, p: Vec3) -> Option<(Vec2, f32)> {
        let d = p - self.position;
        let z = d.dot(self.forward);
        if z <= 1e-6 {
            return None;
        }
        let sx = d.dot(self.right) / (z * self.tan * self.aspect);
        let sy = d.dot(self.up) / (z * self.tan);
        Some((Vec2::new(0.5 * (sx + 1.0) * self.size.0, 0.5 * (1.0 - sy) * self.size.1), z))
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

    #[test]
    fn projection_inverts_the_pixel_ray() {
        let b = Bounds { min: Vec3::splat(-1.0), max: Vec3::splat(1.0) };
        let c = Camera::framing(&b);
        for (x, y) in [(10.3f32, 20.7f32), (150.0, 3.0), (199.9, 99.9)] {
            let r = c.ray(x, y, 200, 100);
            let (px, z) = c.project(r.origin + 3.0 * r.direction, 200, 100).unwrap();
            assert!((px - Vec2::new(x, y)).length() < 1e-3, "{px} vs {x} {y}");
            assert!((z - 3.0 * r.direction.dot(c.forward)).abs() < 1e-5);
        }
        assert!(c.project(c.position - c.forward, 200, 100).is_none());
    }
}
