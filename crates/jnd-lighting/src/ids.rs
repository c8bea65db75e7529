//! Typed indices into the lighting mesh: a vertex, an element and a surface are numbered
//! apart, so one cannot be passed where another is meant.
//!
//! Each is a `u32` (a mesh of four billion elements is beyond any memory this crate plans
//! for), stored as such in the mesh's tables and in lighting files.

macro_rules! mesh_id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
        #[repr(transparent)]
        pub struct $name(pub u32);

        impl $name {
            /// The index into the mesh's table of these.
            pub fn index(self) -> usize {
                self.0 as usize
            }

            /// The id of table entry `index`.
            ///
            /// # Panics
            /// When `index` does not fit in 32 bits.
            pub fn from_index(index: usize) -> Self {
                Self(u32::try_from(index).expect("mesh tables hold fewer than 2³² entries"))
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                self.0.fmt(f)
            }
        }
    };
}

mesh_id!(
    /// A vertex of the lighting mesh ([`crate::LightingMesh::vertices`]).
    VertexId
);
mesh_id!(
    /// An element of the lighting mesh, split or not ([`crate::LightingMesh::elements`]).
    ElementId
);
mesh_id!(
    /// A surface: a connected set of welded elements ([`crate::MeshVertex::surface`]).
    SurfaceId
);
