//! One group of a mesh (groups layout: one panel per group) as a disk with
//! four corners, mapped harmonically onto the square (`docs/design.md`,
//! "The pipeline").
//!
//! In: the whole [`PolyMesh`] (coincident vertices welded by the reader, so
//! neighbouring groups share their seam vertices) and one group's faces.
//! Out: a [`MeshSurface`] of that group over `[0,1]²`.
//!
//! Corners: every boundary edge of the group is labelled with what lies
//! across it — the group on the other side, or nothing (the outer boundary).
//! Where the label changes along the group's boundary, the seam meets
//! another seam: a corner shared with the neighbours. More than four such
//! vertices (a T-junction, a group bordering two neighbours along one side):
//! the four sharpest of them ([`corners::turning_angles`]); fewer (a group
//! on the outer boundary, whose outer corners see no change, or groups whose
//! seams were not welded): completed by the sharpest turns. The corner
//! that becomes `(0,0)` is chosen so that the panel's first row direction
//! `S_u` points along the whole mesh's first principal axis as closely as
//! possible: neighbouring panels then share their orientation wherever the
//! layout is grid-like.

use std::collections::HashMap;
use std::path::Path;

use crate::mesh::pca::principal_axes;
use crate::mesh::topology::topology;
use crate::mesh::{PolyMesh, TriMesh};
use crate::param::{corners, map_harmonic, triangulate, MeshSurface};
use crate::{Error, Result, Vec3};

/// What every group's corner search needs of the whole mesh.
pub struct GroupContext {
    /// Undirected edge → the groups of its faces (at most two distinct kept).
    edge_groups: HashMap<(usize, usize), Vec<usize>>,
    /// The whole mesh's first principal axis.
    axis: Vec3,
}

impl GroupContext {
    pub fn new(mesh: &PolyMesh) -> GroupContext {
        let mut edge_groups: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
        for (g, (_, faces)) in mesh.groups.iter().enumerate() {
            for &f in faces {
                let face = &mesh.faces[f];
                for k in 0..face.len() {
                    let (a, b) = (face[k], face[(k + 1) % face.len()]);
                    let e = edge_groups.entry((a.min(b), a.max(b))).or_default();
                    if !e.contains(&g) {
                        e.push(g);
                    }
                }
            }
        }
        GroupContext {
            edge_groups,
            axis: principal_axes(&mesh.vertices).axes[0],
        }
    }

    /// The other group across edge `(a, b)` of group `g`, if any.
    fn across(&self, g: usize, a: usize, b: usize) -> Option<usize> {
        self.edge_groups
            .get(&(a.min(b), a.max(b)))
            .and_then(|gs| gs.iter().copied().find(|&x| x != g))
    }
}

/// Group `g` of `mesh` (`name` for messages) over the unit square.
pub fn group_surface(
    mesh: &PolyMesh,
    g: usize,
    ctx: &GroupContext,
    file: &Path,
) -> Result<MeshSurface> {
    let (name, face_ids) = &mesh.groups[g];
    let err = |msg: String| Error::input(file, format!("group `{name}`: {msg}"));
    let faces: Vec<Vec<usize>> = face_ids.iter().map(|&f| mesh.faces[f].clone()).collect();
    // topology in the file's numbering, so messages name the file's vertices
    let topo = topology(mesh.vertices.len(), &faces).map_err(|d| err(d.message()))?;
    if !topo.is_disk() {
        return Err(err(format!(
            "a panel must be one piece of surface with one boundary (a disk), but this group is a {}; \
             split it into disk-shaped groups or fill its holes",
            topo.describe()
        )));
    }
    // compact the group's vertices
    let mut local = HashMap::new();
    let mut pts = Vec::new();
    let mut global = Vec::new();
    let faces: Vec<Vec<usize>> = faces
        .iter()
        .map(|f| {
            f.iter()
                .map(|&v| {
                    *local.entry(v).or_insert_with(|| {
                        pts.push(mesh.vertices[v]);
                        global.push(v);
                        pts.len() - 1
                    })
                })
                .collect()
        })
        .collect();
    let lp: Vec<usize> = topo.boundary_loops[0].iter().map(|v| local[v]).collect();
    crate::param::require_four(&lp, file, &format!("group `{name}`: "))?;
    let tris = triangulate::triangulate(&pts, &faces);
    let normals = TriMesh {
        vertices: pts.clone(),
        triangles: tris.clone(),
    }
    .vertex_normals();
    let turns = corners::turning_angles(&pts, &normals, &lp);
    let n = lp.len();
    // label of the boundary edge leaving loop position k
    let label: Vec<Option<usize>> = (0..n)
        .map(|k| ctx.across(g, global[lp[k]], global[lp[(k + 1) % n]]))
        .collect();
    let seams: Vec<usize> = (0..n)
        .filter(|&k| label[(k + n - 1) % n] != label[k])
        .collect();
    let (s, total) = crate::param::corners::arc_lengths(&pts, &lp);
    let mut pos = if seams.len() > 4 {
        let score: Vec<f64> = (0..n)
            .map(|k| {
                if seams.contains(&k) {
                    turns[k]
                } else {
                    f64::NEG_INFINITY
                }
            })
            .collect();
        corners::pick_spread(&score, &s, total, &[])
    } else {
        corners::pick_spread(&turns, &s, total, &seams)
    };
    // orientation: S_u (corner 0 → 1, and 3 → 2) along the principal axis
    let c = |k: usize| pts[lp[pos[k]]];
    let first = (0..4)
        .max_by(|&a, &b| {
            let du = |r: usize| {
                ((c((r + 1) % 4) - c(r)) + (c((r + 2) % 4) - c((r + 3) % 4))).dot(&ctx.axis)
            };
            du(a).total_cmp(&du(b)).then(b.cmp(&a))
        })
        .expect("four corners");
    pos.rotate_left(first);
    let uv = map_harmonic(&pts, &faces, &tris, &lp, pos, file).map_err(|e| err(e.to_string()))?;
    Ok(MeshSurface::new(pts, &faces, tris, uv))
}
