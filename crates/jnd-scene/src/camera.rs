//! Cameras: from the glTF file by node name, or framing the scene. A perspective camera is
//! a pinhole; an orthographic one (a plan or an elevation) sends parallel rays from a
//! rectangle, as glTF's `orthographic` with `xmag`, `ymag` (half the view's width and height).

use glam::{Mat4, Vec2, Vec3};

use crate::{Bounds, Ray};

/// How a camera maps the scene onto its image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// A pinhole.
    Perspective {
        /// Vertical field of view (radians).
        vertical_fov: f32,
    },
    /// Parallel rays along the viewing direction.
    Orthographic {
        /// Half the view's height (m); its half-width follows the image's aspect.
        half_height: f32,
    },
}

/// A camera.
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
    /// Perspective or orthographic.
    pub projection: Projection,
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
        Self {
            name: "default".into(),
            position,
            forward,
            up,
            projection: Projection::Perspective { vertical_fov: fov },
            aspect_ratio: None,
        }
    }

    /// The camera of a node with world transform `world`: at its origin, looking down its
    /// −Z with +Y up, as glTF places cameras.
    pub fn from_world(name: String, world: Mat4, projection: Projection, aspect_ratio: Option<f32>) -> Self {
        let forward = world.transform_vector3(Vec3::NEG_Z).normalize();
        let up = world.transform_vector3(Vec3::Y);
        let up = (up - up.dot(forward) * forward).normalize();
        Self { name, position: world.transform_point3(Vec3::ZERO), forward, up, projection, aspect_ratio }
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
        let (half, orthographic) = match self.projection {
            Projection::Perspective { vertical_fov } => ((0.5 * vertical_fov).tan(), false),
            Projection::Orthographic { half_height } => (half_height, true),
        };
        View {
            position: self.position,
            forward: self.forward,
            up: self.up,
            right: self.forward.cross(self.up).normalize(),
            half,
            orthographic,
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
    /// `tan(fov/2)` of a perspective view, the half-height (m) of an orthographic one.
    half: f32,
    orthographic: bool,
    aspect: f32,
    size: (f32, f32),
}

impl View {
    /// The ray through image position (x, y) in pixels (continuous, y down).
    #[inline]
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        let sx = (2.0 * x / self.size.0 - 1.0) * self.half * self.aspect;
        let sy = (1.0 - 2.0 * y / self.size.1) * self.half;
        let offset = sx * self.right + sy * self.up;
        if self.orthographic {
            Ray::new(self.position + offset, self.forward)
        } else {
            Ray::new(self.position, (self.forward + offset).normalize())
        }
    }

    /// How far along its pixel's ray world point `p` lies (m): from the eye for a
    /// perspective view, from the image plane for an orthographic one.
    #[inline]
    pub fn distance(&self, p: Vec3) -> f32 {
        if self.orthographic { (p - self.position).dot(self.forward) } else { (p - self.position).length() }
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
        let scale = if self.orthographic { self.half } else { z * self.half };
        let sx = d.dot(self.right) / (scale * self.aspect);
        let sy = d.dot(self.up) / scale;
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
        let Projection::Perspective { vertical_fov } = c.projection else { panic!("the framing is perspective") };
        for corner in [Vec3::splat(1.0), Vec3::splat(-1.0), Vec3::new(1.0, -1.0, 1.0)] {
            let d = (corner - c.position).normalize();
            assert!(d.dot(c.forward) > (0.5 * vertical_fov).cos());
        }
        let top = c.ray(50.0, 0.0, 100, 100).direction;
        assert!((top.dot(c.forward).acos() - 0.5 * vertical_fov).abs() < 1e-5);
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

    /// A plan view 4 m high from 10 m above: parallel rays straight down, each pixel's ray
    /// offset by its place on the 4 m × 8 m rectangle, and projection its inverse.
    #[test]
    fn an_orthographic_view_sends_parallel_rays_from_its_rectangle() {
        let look_down =
            Mat4::from_translation(Vec3::new(1.0, 10.0, 2.0)) * Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2);
        let c = Camera::from_world("plan".into(), look_down, Projection::Orthographic { half_height: 2.0 }, Some(2.0));
        let (w, h) = (200, 100);
        let centre = c.ray(100.0, 50.0, w, h);
        assert!(
            (centre.origin - Vec3::new(1.0, 10.0, 2.0)).length() < 1e-5
                && (centre.direction - Vec3::NEG_Y).length() < 1e-6
        );
        let corner = c.ray(0.0, 0.0, w, h);
        assert!((corner.direction - Vec3::NEG_Y).length() < 1e-6, "rays are parallel");
        // Image top is the camera's up (−Z in the world after the rotation), left is −X.
        assert!((corner.origin - Vec3::new(1.0 - 4.0, 10.0, 2.0 - 2.0)).length() < 1e-5, "{}", corner.origin);
        for (x, y) in [(10.3f32, 20.7f32), (150.0, 3.0), (199.9, 99.9)] {
            let r = c.ray(x, y, w, h);
            let (px, z) = c.project(r.origin + 7.5 * r.direction, w, h).unwrap();
            assert!((px - Vec2::new(x, y)).length() < 1e-3, "{px} vs {x} {y}");
            assert!((z - 7.5).abs() < 1e-4);
        }
    }
}
