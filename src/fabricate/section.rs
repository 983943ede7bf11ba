//! Plane regions bounded by closed polylines, as triangles: the caps of a
//! block's cut (a cross-section with its dowel holes) and the ring between a
//! pin hole's mouth and the surface around it.
//!
//! In: a constrained Delaunay triangulation (spade) whose constraint edges
//! are the closed polylines. Out: the triangles at odd nesting depth (inside
//! the outer loop, outside the holes), found by a flood fill from the
//! outside that counts the constraint edges it crosses.

use std::collections::{HashMap, VecDeque};

use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use crate::Vec3;

/// The triangles (vertex indices of the triangulation) at odd depth.
pub(crate) fn odd_depth_triangles(
    cdt: &ConstrainedDelaunayTriangulation<Point2<f64>>,
) -> Vec<[usize; 3]> {
    let crossing = |e: spade::handles::FixedDirectedEdgeHandle| {
        u32::from(cdt.is_constraint_edge(e.as_undirected()))
    };
    let mut depth: Vec<Option<u32>> = vec![None; cdt.num_all_faces()];
    let faces: Vec<_> = cdt.inner_faces().collect();
    let slot: HashMap<usize, usize> = faces
        .iter()
        .enumerate()
        .map(|(k, f)| (f.fix().index(), k))
        .collect();
    for f in &faces {
        for e in f.adjacent_edges() {
            if e.rev().face().is_outer() {
                let d = crossing(e.fix());
                let i = f.fix().index();
                if depth[i].is_none_or(|o| d < o) {
                    depth[i] = Some(d);
                }
            }
        }
    }
    let mut seeds: Vec<usize> = (0..depth.len()).filter(|&i| depth[i].is_some()).collect();
    seeds.sort_by_key(|&i| depth[i]);
    let mut queue: VecDeque<usize> = seeds.into();
    while let Some(i) = queue.pop_front() {
        let d = depth[i].expect("queued faces have a depth");
        for e in faces[slot[&i]].adjacent_edges() {
            let Some(g) = e.rev().face().as_inner() else {
                continue;
            };
            let j = g.fix().index();
            if depth[j].is_none() {
                depth[j] = Some(d + crossing(e.fix()));
                queue.push_back(j);
            }
        }
    }
    faces
        .iter()
        .filter(|f| depth[f.fix().index()].is_some_and(|d| d % 2 == 1))
        .map(|f| f.vertices().map(|v| v.fix().index()))
        .collect()
}

/// Add a triangle wound so that its normal points along `want`.
pub(crate) fn push_facing(v: &[Vec3], tris: &mut Vec<[usize; 3]>, t: [usize; 3], want: &Vec3) {
    let n = (v[t[1]] - v[t[0]]).cross(&(v[t[2]] - v[t[0]]));
    if n.dot(want) >= 0.0 {
        tris.push(t);
    } else {
        tris.push([t[0], t[2], t[1]]);
    }
}
