//! Camera paths: a camera whose node (or any of its ancestors) is moved by glTF animation
//! channels, as a walkthrough is authored.
//!
//! glTF 2.0 (§3.11, "Animations") animates a node's `translation`, `rotation` and `scale`
//! by samplers of key times (seconds) and values with one of three interpolations:
//! - `STEP`: the value of the last key at or before t;
//! - `LINEAR`: linear between keys, and for rotations the spherical linear interpolation of
//!   the unit quaternions (shortest arc);
//! - `CUBICSPLINE`: cubic Hermite between keys, each key storing an in-tangent, a value and
//!   an out-tangent: `p(s) = (2s³−3s²+1) v_k + (s³−2s²+s) Δt b_k + (−2s³+3s²) v_{k+1} +
//!   (s³−s²) Δt a_{k+1}` with s the fraction of the interval Δt, rotations normalised after.
//!
//! Before the first key and after the last the ends are held. The camera at time t is
//! the node's world transform from the chain of its ancestors, each at its animated (or
//! static) local transform, applied to the camera's −Z view direction and +Y up.

use glam::{Mat4, Quat, Vec3};

use crate::Camera;

/// How a sampler interpolates between keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// Hold the previous key.
    Step,
    /// Linear (slerp for rotations).
    Linear,
    /// Cubic Hermite with the keys' tangents.
    CubicSpline,
}

/// One animated property: key times and values (for `CubicSpline`, three values per key:
/// in-tangent, value, out-tangent).
#[derive(Debug, Clone, PartialEq)]
pub struct Keyframes<T> {
    /// Key times, seconds, increasing.
    pub times: Vec<f32>,
    /// Values, as glTF stores them.
    pub values: Vec<T>,
    /// The interpolation.
    pub interpolation: Interpolation,
}

/// What can be interpolated.
pub trait Animatable: Copy {
    /// Linear interpolation (slerp for rotations).
    fn lerp(a: Self, b: Self, t: f32) -> Self;
    /// `Σ w_i x_i` for the Hermite basis, normalised where the type needs it.
    fn hermite(v0: Self, b0: Self, v1: Self, a1: Self, weights: [f32; 4]) -> Self;
}

impl Animatable for Vec3 {
    fn lerp(a: Self, b: Self, t: f32) -> Self {
        a.lerp(b, t)
    }
    fn hermite(v0: Self, b0: Self, v1: Self, a1: Self, w: [f32; 4]) -> Self {
        w[0] * v0 + w[1] * b0 + w[2] * v1 + w[3] * a1
    }
}

impl Animatable for Quat {
    fn lerp(a: Self, b: Self, t: f32) -> Self {
        // Shortest arc.
        let b = if a.dot(b) < 0.0 { -b } else { b };
        a.slerp(b, t)
    }
    fn hermite(v0: Self, b0: Self, v1: Self, a1: Self, w: [f32; 4]) -> Self {
        let q = Quat::from_vec4(
            w[0] * glam::Vec4::from(v0)
                + w[1] * glam::Vec4::from(b0)
                + w[2] * glam::Vec4::from(v1)
                + w[3] * glam::Vec4::from(a1),
        );
        q.normalize()
    }
}

impl<T: Animatable> Keyframes<T> {
    /// Whether the times increase and the values fit them (three per key for cubic splines).
    pub fn is_consistent(&self) -> bool {
        let per_key = if self.interpolation == Interpolation::CubicSpline { 3 } else { 1 };
        !self.times.is_empty()
            && self.values.len() == per_key * self.times.len()
            && self.times.iter().all(|t| t.is_finite())
            && self.times.windows(2).all(|w| w[1] > w[0])
    }

    /// The value at time `t` seconds.
    pub fn at(&self, t: f32) -> T {
        let value = |k: usize| match self.interpolation {
            Interpolation::CubicSpline => self.values[3 * k + 1],
            _ => self.values[k],
        };
        let n = self.times.len();
        if t <= self.times[0] {
            return value(0);
        }
        if t >= self.times[n - 1] {
            return value(n - 1);
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let s = (t - t0) / dt;
        match self.interpolation {
            Interpolation::Step => value(k),
            Interpolation::Linear => T::lerp(value(k), value(k + 1), s),
            Interpolation::CubicSpline => {
                let (s2, s3) = (s * s, s * s * s);
                let w = [2.0 * s3 - 3.0 * s2 + 1.0, (s3 - 2.0 * s2 + s) * dt, -2.0 * s3 + 3.0 * s2, (s3 - s2) * dt];
                T::hermite(value(k), self.values[3 * k + 2], value(k + 1), self.values[3 * (k + 1)], w)
            }
        }
    }

    fn end(&self) -> f32 {
        *self.times.last().expect("keyframes are not empty")
    }
}

/// A node's local transform, static or animated per property.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeMotion {
    /// Static translation, rotation and scale.
    pub rest: (Vec3, Quat, Vec3),
    /// Animated translation, if any.
    pub translation: Option<Keyframes<Vec3>>,
    /// Animated rotation, if any.
    pub rotation: Option<Keyframes<Quat>>,
    /// Animated scale, if any.
    pub scale: Option<Keyframes<Vec3>>,
}

impl NodeMotion {
    fn local(&self, t: f32) -> Mat4 {
        let tr = self.translation.as_ref().map_or(self.rest.0, |k| k.at(t));
        let ro = self.rotation.as_ref().map_or(self.rest.1, |k| k.at(t));
        let sc = self.scale.as_ref().map_or(self.rest.2, |k| k.at(t));
        Mat4::from_scale_rotation_translation(sc, ro, tr)
    }

    fn end(&self) -> f32 {
        [
            self.translation.as_ref().map(Keyframes::end),
            self.rotation.as_ref().map(Keyframes::end),
            self.scale.as_ref().map(Keyframes::end),
        ]
        .into_iter()
        .flatten()
        .fold(0.0, f32::max)
    }

    fn is_animated(&self) -> bool {
        self.translation.is_some() || self.rotation.is_some() || self.scale.is_some()
    }
}

/// A camera moving along the animation of its node chain.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraPath {
    /// The camera at rest (its name, field of view and aspect ratio hold for the whole path).
    pub camera: Camera,
    /// The node chain from the scene root down to the camera's node.
    pub chain: Vec<NodeMotion>,
}

impl CameraPath {
    /// Whether any node of the chain is animated.
    pub fn is_animated(&self) -> bool {
        self.chain.iter().any(NodeMotion::is_animated)
    }

    /// The time of the last key, seconds.
    pub fn duration(&self) -> f32 {
        self.chain.iter().map(NodeMotion::end).fold(0.0, f32::max)
    }

    /// The number of frames at `fps` frames per second: one at t = 0 and one per 1/fps up to
    /// the last key.
    pub fn frame_count(&self, fps: f64) -> usize {
        (f64::from(self.duration()) * fps + 1e-6).floor() as usize + 1
    }

    /// The camera at time `t` seconds.
    pub fn at(&self, t: f32) -> Camera {
        let world = self.chain.iter().fold(Mat4::IDENTITY, |m, n| m * n.local(t));
        Camera::from_world(self.camera.name.clone(), world, self.camera.projection, self.camera.aspect_ratio)
    }

    /// The camera of frame `frame` at `fps` frames per second.
    pub fn frame(&self, frame: usize, fps: f64) -> Camera {
        self.at((frame as f64 / fps) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys<T>(times: &[f32], values: Vec<T>, interpolation: Interpolation) -> Keyframes<T> {
        Keyframes { times: times.to_vec(), values, interpolation }
    }

    #[test]
    fn step_linear_and_cubic_interpolate_as_gltf_says() {
        let v = vec![Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0)];
        let step = keys(&[0.0, 1.0], v.clone(), Interpolation::Step);
        assert_eq!(step.at(0.99), Vec3::ZERO);
        assert_eq!(step.at(1.0), Vec3::new(2.0, 0.0, 0.0));
        let linear = keys(&[0.0, 1.0], v, Interpolation::Linear);
        assert!((linear.at(0.25).x - 0.5).abs() < 1e-6);
        assert_eq!(linear.at(-1.0), Vec3::ZERO);
        assert_eq!(linear.at(5.0).x, 2.0);
        // Tangents of a straight line at constant speed (2 m/s) reproduce it exactly.
        let t = Vec3::new(2.0, 0.0, 0.0);
        let cubic =
            keys(&[0.0, 1.0], vec![t, Vec3::ZERO, t, t, Vec3::new(2.0, 0.0, 0.0), t], Interpolation::CubicSpline);
        for s in [0.1f32, 0.5, 0.8] {
            assert!((cubic.at(s).x - 2.0 * s).abs() < 1e-5, "{s}");
        }
        // Zero tangents: ease in and out, the midpoint halfway.
        let ease = keys(
            &[0.0, 2.0],
            vec![Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, t, Vec3::ZERO],
            Interpolation::CubicSpline,
        );
        assert!((ease.at(1.0).x - 1.0).abs() < 1e-6);
        assert!(ease.at(0.2).x < 0.2 * 1.0);
    }

    #[test]
    fn rotations_take_the_shortest_arc() {
        let a = Quat::from_rotation_y(0.0);
        let b = -Quat::from_rotation_y(1.0); // the same rotation, opposite sign
        let k = keys(&[0.0, 1.0], vec![a, b], Interpolation::Linear);
        let mid = k.at(0.5);
        assert!(mid.angle_between(Quat::from_rotation_y(0.5)) < 1e-5);
    }

    #[test]
    fn a_camera_chain_composes_parent_and_child_motion() {
        let rest = (Vec3::ZERO, Quat::IDENTITY, Vec3::ONE);
        let parent = NodeMotion {
            rest,
            translation: Some(keys(&[0.0, 4.0], vec![Vec3::ZERO, Vec3::new(4.0, 0.0, 0.0)], Interpolation::Linear)),
            rotation: None,
            scale: None,
        };
        let child = NodeMotion {
            rest: (Vec3::new(0.0, 1.0, 0.0), Quat::IDENTITY, Vec3::ONE),
            translation: None,
            rotation: Some(keys(
                &[0.0, 4.0],
                vec![Quat::IDENTITY, Quat::from_rotation_y(std::f32::consts::FRAC_PI_2)],
                Interpolation::Linear,
            )),
            scale: None,
        };
        let camera =
            Camera::from_world("c".into(), Mat4::IDENTITY, crate::Projection::Perspective { vertical_fov: 1.0 }, None);
        let path = CameraPath { camera, chain: vec![parent, child] };
        assert!(path.is_animated());
        assert_eq!(path.duration(), 4.0);
        assert_eq!(path.frame_count(25.0), 101);
        let end = path.at(4.0);
        assert!((end.position - Vec3::new(4.0, 1.0, 0.0)).length() < 1e-5);
        // −Z turned a quarter about +Y looks down −X.
        assert!((end.forward - Vec3::NEG_X).length() < 1e-5);
    }
}
