//! Everything the lighting, image-based rendering and validation crates ask of a scene: glTF meshes flattened to world space, Lambertian, mirror, glossy, dielectric and measured materials, point, spot, directional, area and IES goniometric lights in photometric units, cameras, and a BVH with closest-hit and occlusion queries callable from many threads.
//!
//! This crate holds only its documentation until its issue lands.
#![deny(missing_docs)]
