//! Parametrizations of a design mesh over the unit square, and the smooth
//! surface they resample the panels from (`docs/design.md`, "The pipeline").
//!
//! In: a [`PolyMesh`] (any polygons) and the layout's choice. Out: a
//! [`MeshSurface`], a [`ParamSurface`](crate::mesh::ParamSurface) over
//! `[0,1]²` that the grid layout cuts into `rows × cols` cells and the groups
//! layout samples whole.
//!
//! - [`triangulate`]: polygons → triangles.
//! - [`corners`]: the four boundary corners (sharpest turns, or given).
//! - [`harmonic`]: the harmonic map of a disk onto the square.
//! - [`uv`]: the mesh's texture coordinates as the parametrization.
//! - [`killing_coords`]: Killing coordinates (φ, τ) of a near-Killing field.
//! - [`direction_coords`]: a coordinate whose level sets follow a direction field.
//! - [`coord_grid`]: a grid at square steps of two coordinates (crop and resample).
//! - `pinned`: the one-pinned gradient least squares both coordinates solve.
//! - [`locate`]: point location in the parameter triangulation.
//! - [`resample`]: the smooth surface over the parameter domain.
//! - [`groups`]: one group of a mesh as a disk with four corners.

pub mod coord_grid;
pub mod corners;
pub mod direction_coords;
pub mod groups;
pub mod harmonic;
pub mod killing_coords;
pub mod locate;
pub(crate) mod pinned;
pub mod resample;
pub mod triangulate;
pub mod uv;

use std::path::Path;

use crate::mesh::topology::topology_of;
use crate::mesh::{PolyMesh, TriMesh};
use crate::{Error, Result, Vec3};

pub use resample::MeshSurface;

/// Which parametrization [`disk_surface`] computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// The mesh's texture coordinates.
    Uv,
    /// The harmonic map with the given corners (0-based vertex indices,
    /// counter-clockwise, the first to `(0,0)`), or the sharpest turns.
    Harmonic(Option<[usize; 4]>),
}

/// The whole design mesh (a topological disk) over the unit square, by
/// `method`; messages name `file`.
pub fn disk_surface(mesh: &PolyMesh, method: Method, file: &Path) -> Result<MeshSurface> {
    let n = mesh.vertices.len();
    let topo = topology_of(file, n, &mesh.faces)?;
    topo.require_disk(file)?;
    let tris = triangulate::triangulate(&mesh.vertices, &mesh.faces);
    let uv = match method {
        Method::Uv => {
            let Some(uv) = &mesh.uv else {
                return Err(Error::input(
                    file,
                    "layout.param = \"uv\", but not every vertex has texture coordinates (vt); \
                     export the surface with its UVs, or set layout.param = \"harmonic\"",
                ));
            };
            uv::uv_param(uv, &tris, file)?
        }
        Method::Harmonic(given) => {
            let lp = &topo.boundary_loops[0];
            require_four(lp, file, "")?;
            let pos = match given {
                Some(c) => corners::given_corners(lp, c, file)?,
                None => auto_corners(&mesh.vertices, &tris, lp),
            };
            map_harmonic(&mesh.vertices, &mesh.faces, &tris, lp, pos, file)?
        }
    };
    Ok(MeshSurface::new(
        mesh.vertices.clone(),
        &mesh.faces,
        tris,
        uv,
    ))
}

/// The four corners found automatically on the boundary loop `lp` (of at
/// least four vertices), as positions in `lp`, counter-clockwise: the
/// sharpest turns ([`corners::sharpest_corners`]), the one first in the file
/// first (R01C01's, as for a quad grid).
pub fn auto_corners(vertices: &[Vec3], tris: &[[usize; 3]], lp: &[usize]) -> [usize; 4] {
    let normals = TriMesh {
        vertices: vertices.to_vec(),
        triangles: tris.to_vec(),
    }
    .vertex_normals();
    let mut pos = corners::sharpest_corners(vertices, &normals, lp);
    let first = (0..4).min_by_key(|&k| lp[pos[k]]).unwrap_or(0);
    pos.rotate_left(first);
    pos
}

/// A boundary of fewer than four vertices has no four corners.
pub(crate) fn require_four(lp: &[usize], file: &Path, context: &str) -> Result<()> {
    if lp.len() < 4 {
        return Err(Error::input(
            file,
            format!(
                "{context}the boundary has only {} vertices, but mapping onto the square needs four corners; \
                 refine the mesh",
                lp.len()
            ),
        ));
    }
    Ok(())
}

/// [`harmonic::harmonic_map`], a failure blamed on the input.
pub(crate) fn map_harmonic(
    pts: &[Vec3],
    faces: &[Vec<usize>],
    tris: &[[usize; 3]],
    lp: &[usize],
    corners: [usize; 4],
    file: &Path,
) -> Result<Vec<[f64; 2]>> {
    let weighted = harmonic::weight_triangles(faces, tris);
    harmonic::harmonic_map_weighted(pts, tris, &weighted, lp, corners)
        .map(|(uv, _)| uv)
        .map_err(|e| {
            Error::input(
                file,
                format!(
                    "cannot map the surface onto the square ({e}); remove degenerate (zero-area) faces, \
                     or give other layout.corners"
                ),
            )
        })
}
