//! The polygon mesh of an OBJ design surface (`docs/design.md`, "Data
//! model").
//!
//! In: vertices, faces and groups as the OBJ reader recovers them
//! ([`crate::mesh::io::read_obj`]). Out: a [`PolyMesh`], its triangulation
//! (for closest points) and sub-meshes of some faces (one panel per OBJ
//! group). The panel layout ([`crate::mesh::layout`]) reads its
//! connectivity; it lives apart from the file reader so that layout and
//! reader do not depend on each other.

use std::collections::HashMap;

use crate::mesh::TriMesh;
use crate::Vec3;

/// A polygon mesh as read from an OBJ file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PolyMesh {
    /// Every `v` record in file order (vertex `k` of the file is `vertices[k-1]`).
    pub vertices: Vec<Vec3>,
    /// Faces in file order, as indices into `vertices`; coincident vertices are
    /// welded to the first one in the file.
    pub faces: Vec<Vec<usize>>,
    /// OBJ groups/objects in order of first appearance with their face indices;
    /// faces outside any group are in group `default`.
    pub groups: Vec<(String, Vec<usize>)>,
    /// Texture coordinates per vertex (`vt` of an OBJ), when every vertex
    /// used by a face has exactly one.
    pub uv: Option<Vec<[f64; 2]>>,
}

impl PolyMesh {
    /// The triangulation: quads split along `v0–v2` (as
    /// [`Grid::triangles`](crate::mesh::Grid::triangles)),
    /// larger polygons as fans from their first corner.
    pub fn triangulated(&self) -> TriMesh {
        let mut triangles = Vec::with_capacity(2 * self.faces.len());
        for f in &self.faces {
            for k in 1..f.len() - 1 {
                triangles.push([f[0], f[k], f[k + 1]]);
            }
        }
        TriMesh {
            vertices: self.vertices.clone(),
            triangles,
        }
    }

    /// The sub-mesh of the given faces, with only the vertices they use
    /// (renumbered in order of first use).
    pub fn submesh(&self, faces: &[usize]) -> PolyMesh {
        let mut map: HashMap<usize, usize> = HashMap::new();
        let mut vertices = Vec::new();
        let mut old_of_new = Vec::new();
        let mut out = Vec::with_capacity(faces.len());
        for &f in faces {
            let face = self.faces[f]
                .iter()
                .map(|&v| {
                    *map.entry(v).or_insert_with(|| {
                        vertices.push(self.vertices[v]);
                        old_of_new.push(v);
                        vertices.len() - 1
                    })
                })
                .collect();
            out.push(face);
        }
        PolyMesh {
            vertices,
            faces: out,
            groups: vec![("default".into(), (0..faces.len()).collect())],
            uv: self
                .uv
                .as_ref()
                .map(|uv| old_of_new.iter().map(|&v| uv[v]).collect()),
        }
    }
}
