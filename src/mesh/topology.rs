//! The topology of a polygon mesh: is it a manifold, how many pieces,
//! boundary loops and handles — what the grid layout needs to know before it
//! maps a surface onto the square (`docs/design.md`, "Data model").
//!
//! In: a vertex count and faces (vertex indices, any number of corners).
//! Out: a [`Topology`] — used vertices, edges, faces, connected pieces, the
//! boundary loops (each a vertex cycle running with the faces' orientation,
//! so counter-clockwise seen from the side the normals point to), and the
//! Euler characteristic χ = V − E + F; or a [`Defect`] naming the first
//! vertex or edge where the mesh is not an oriented 2-manifold.
//!
//! Manifold means: every edge lies on one or two faces, two faces sharing an
//! edge run it in opposite directions, and the faces around every vertex
//! form one fan (joined across shared edges). Vertices no face uses are
//! ignored. A connected oriented surface with `b` boundary loops and genus
//! `g` has χ = 2 − 2g − b, so a disk is one piece with one loop and χ = 1.

use std::path::Path;

use crate::{Error, Result};

/// Topological summary of a manifold polygon mesh.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Topology {
    /// Vertices used by at least one face.
    pub vertices: usize,
    pub edges: usize,
    pub faces: usize,
    /// Connected pieces (joined across shared edges).
    pub components: usize,
    /// Boundary loops, longest first (ties: lowest first vertex), each
    /// starting at its lowest vertex index.
    pub boundary_loops: Vec<Vec<usize>>,
}

/// Where a mesh fails to be an oriented 2-manifold (indices 0-based).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Defect {
    /// A face with fewer than 3 corners or a repeated corner.
    DegenerateFace { face: usize },
    /// An edge on more than two faces.
    NonManifoldEdge { a: usize, b: usize, faces: usize },
    /// Two faces run a shared edge in the same direction: their normals
    /// disagree (or the surface is non-orientable, like a Möbius strip).
    InconsistentOrientation { a: usize, b: usize },
    /// The faces around a vertex form several fans touching only there.
    NonManifoldVertex { v: usize },
}

impl Defect {
    /// What is wrong and what to do, with 1-based indices as in the file.
    pub fn message(&self) -> String {
        match *self {
            Defect::DegenerateFace { face } => format!(
                "face {} has fewer than 3 different corners; remove it in the modelling tool",
                face + 1
            ),
            Defect::NonManifoldEdge { a, b, faces } => format!(
                "the edge between vertices {} and {} lies on {faces} faces (a surface edge has at most 2); \
                 remove the extra faces or split the surface there",
                a + 1,
                b + 1
            ),
            Defect::InconsistentOrientation { a, b } => format!(
                "the two faces on the edge between vertices {} and {} face opposite ways; \
                 unify the normals in the modelling tool (or the surface is one-sided, like a Möbius strip)",
                a + 1,
                b + 1
            ),
            Defect::NonManifoldVertex { v } => format!(
                "vertex {} joins pieces of surface that share no edge there (a pinch point); \
                 split the vertex or join the pieces along an edge",
                v + 1
            ),
        }
    }
}

impl Topology {
    /// Euler characteristic χ = V − E + F.
    pub fn euler(&self) -> i64 {
        self.vertices as i64 - self.edges as i64 + self.faces as i64
    }

    /// Genus of a one-piece surface (χ = 2 − 2g − b); `None` for several pieces.
    pub fn genus(&self) -> Option<i64> {
        (self.components == 1).then(|| (2 - self.euler() - self.boundary_loops.len() as i64) / 2)
    }

    /// One piece, one boundary loop, no handle.
    pub fn is_disk(&self) -> bool {
        self.components == 1 && self.boundary_loops.len() == 1 && self.euler() == 1
    }

    /// Holes: boundary loops besides the outer (longest) one.
    pub fn holes(&self) -> usize {
        self.boundary_loops.len().saturating_sub(1)
    }

    /// One line for `check`: "disk", "disk with 2 holes", "closed, genus 1", …
    pub fn describe(&self) -> String {
        let b = self.boundary_loops.len();
        let shape = match (self.components, b, self.genus()) {
            (c, _, _) if c != 1 => format!("{c} separate pieces"),
            (_, 0, Some(0)) => "closed surface (sphere-like)".to_string(),
            (_, 0, Some(g)) => format!("closed surface of genus {g}"),
            (_, 1, Some(0)) => "disk".to_string(),
            (_, 2, Some(0)) => "annulus (a disk with a hole, or an open tube)".to_string(),
            (_, b, Some(0)) => format!("disk with {} holes", b - 1),
            (_, b, Some(g)) => format!("surface of genus {g} with {b} boundary loops"),
            (_, _, None) => unreachable!("one piece always has a genus"),
        };
        format!(
            "{shape}: {} vertices, {} edges, {} faces, {b} boundary loop{}",
            self.vertices,
            self.edges,
            self.faces,
            if b == 1 { "" } else { "s" }
        )
    }

    /// Refuse, naming `file`, a surface that is not a topological disk, with
    /// what to do: join the pieces, fill the hole, cut it open, or use groups.
    pub fn require_disk(&self, file: &Path) -> Result<()> {
        if self.is_disk() {
            return Ok(());
        }
        let groups = "or use layout.mode = \"groups\" with one group per panel";
        let b = self.boundary_loops.len();
        let what = if self.components != 1 {
            format!(
                "is {} separate pieces; grid mode maps one disk onto the square: join them into one surface, {groups}",
                self.components
            )
        } else if b == 0 {
            format!(
                "is closed (it has no boundary{}); grid mode maps a disk onto the square: \
                 cut it open along a seam in the modelling tool, {groups}",
                match self.genus() {
                    Some(g) if g > 0 => format!(", genus {g}"),
                    _ => String::new(),
                }
            )
        } else if self.genus() == Some(0) {
            let inner: usize = self.boundary_loops[1..].iter().map(Vec::len).sum();
            format!(
                "has {b} boundary loops: {} hole{} besides the outer boundary ({} boundary vertices), \
                 or it is a tube open at both ends; grid mode maps a disk onto the square: fill the hole{}, \
                 cut a tube open along a seam from one end to the other, {groups}",
                b - 1,
                if b == 2 { "" } else { "s" },
                inner,
                if b == 2 { "" } else { "s" },
            )
        } else {
            format!(
                "has {} handle(s) (genus {}) and {b} boundary loop(s); grid mode maps a disk onto the square: \
                 cut the handles open in the modelling tool, {groups}",
                self.genus().unwrap_or(0),
                self.genus().unwrap_or(0)
            )
        };
        Err(Error::input(file, format!("the design surface {what}")))
    }
}

struct UnionFind(Vec<usize>);

impl UnionFind {
    fn new(n: usize) -> Self {
        UnionFind((0..n).collect())
    }
    fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] != i {
            self.0[i] = self.0[self.0[i]];
            i = self.0[i];
        }
        i
    }
    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            // the smaller root wins, so the result does not depend on order
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            self.0[hi] = lo;
        }
    }
}

/// The topology of `faces` over `vertex_count` vertices, or the first defect.
/// Sorting the half-edges once does all the edge lookups: O(n log n) time
/// and linear memory in the number of corners, no hashing.
pub fn topology(
    vertex_count: usize,
    faces: &[Vec<usize>],
) -> std::result::Result<Topology, Defect> {
    // corner c = (face, position) numbered consecutively
    let mut corner_start = Vec::with_capacity(faces.len() + 1);
    let mut face_of: Vec<u32> = Vec::new();
    let mut corners = 0usize;
    for (fi, f) in faces.iter().enumerate() {
        let repeated = f.iter().enumerate().any(|(i, v)| f[..i].contains(v));
        if f.len() < 3 || repeated || f.iter().any(|&v| v >= vertex_count) {
            return Err(Defect::DegenerateFace { face: fi });
        }
        corner_start.push(corners);
        corners += f.len();
        face_of.resize(corners, fi as u32);
    }
    corner_start.push(corners);
    let vertex_at = |c: usize| {
        let fi = face_of[c] as usize;
        faces[fi][c - corner_start[fi]]
    };
    let next_in_face = |c: usize| {
        let fi = face_of[c] as usize;
        corner_start[fi] + (c - corner_start[fi] + 1) % faces[fi].len()
    };

    // half-edges (a, b, corner of a), sorted: a repeat is a defect
    let mut half: Vec<(usize, usize, usize)> = (0..corners)
        .map(|c| (vertex_at(c), vertex_at(next_in_face(c)), c))
        .collect();
    half.sort_unstable();
    if let Some(w) = half
        .windows(2)
        .find(|w| (w[0].0, w[0].1) == (w[1].0, w[1].1))
    {
        let (a, b) = (w[0].0, w[0].1);
        let on_edge = |x: usize, y: usize| {
            half.partition_point(|h| (h.0, h.1) < (x, y + 1))
                - half.partition_point(|h| (h.0, h.1) < (x, y))
        };
        let faces = on_edge(a, b) + on_edge(b, a);
        return Err(if faces > 2 {
            Defect::NonManifoldEdge { a, b, faces }
        } else {
            Defect::InconsistentOrientation { a, b }
        });
    }
    let twin = |a: usize, b: usize| {
        let i = half.partition_point(|h| (h.0, h.1) < (b, a));
        (i < half.len() && (half[i].0, half[i].1) == (b, a)).then(|| half[i].2)
    };

    let mut fans = UnionFind::new(corners);
    let mut pieces = UnionFind::new(vertex_count);
    let mut edges = 0usize;
    const NONE: usize = usize::MAX;
    let mut boundary_next = vec![NONE; vertex_count];
    let mut boundary_starts = Vec::new();
    for &(a, b, ca) in &half {
        pieces.union(a, b);
        match twin(a, b) {
            Some(cb) => {
                if a < b {
                    edges += 1;
                }
                // across the edge, a's corners (and b's) are one fan
                fans.union(ca, next_in_face(cb));
            }
            None => {
                edges += 1;
                if boundary_next[a] != NONE {
                    return Err(Defect::NonManifoldVertex { v: a });
                }
                boundary_next[a] = b;
                boundary_starts.push(a);
            }
        }
    }

    // one fan per vertex
    let mut fan_of = vec![NONE; vertex_count];
    for c in 0..corners {
        let (v, root) = (vertex_at(c), fans.find(c));
        if fan_of[v] == NONE {
            fan_of[v] = root;
        } else if fan_of[v] != root {
            return Err(Defect::NonManifoldVertex { v });
        }
    }
    let used: Vec<usize> = (0..vertex_count).filter(|&v| fan_of[v] != NONE).collect();
    let mut roots: Vec<usize> = used.iter().map(|&v| pieces.find(v)).collect();
    roots.sort_unstable();
    roots.dedup();

    // boundary loops: follow boundary half-edges from each unvisited start
    // (the starts are sorted, so every loop starts at its lowest vertex)
    let mut seen = vec![false; vertex_count];
    let mut loops = Vec::new();
    for s in boundary_starts {
        if seen[s] {
            continue;
        }
        let mut lp = vec![s];
        seen[s] = true;
        let mut v = boundary_next[s];
        // a manifold boundary always closes; the fan test above makes it so
        while v != s && lp.len() <= vertex_count {
            seen[v] = true;
            lp.push(v);
            v = boundary_next[v];
        }
        loops.push(lp);
    }
    loops.sort_by(|x, y| y.len().cmp(&x.len()).then(x[0].cmp(&y[0])));

    Ok(Topology {
        vertices: used.len(),
        edges,
        faces: faces.len(),
        components: roots.len(),
        boundary_loops: loops,
    })
}

/// [`topology`] of a mesh read from `file`, a defect refused naming the file.
pub fn topology_of(file: &Path, vertex_count: usize, faces: &[Vec<usize>]) -> Result<Topology> {
    topology(vertex_count, faces).map_err(|d| Error::input(file, d.message()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_faces(n: usize, m: usize) -> Vec<Vec<usize>> {
        let mut f = Vec::new();
        for i in 0..n - 1 {
            for j in 0..m - 1 {
                let k = i * m + j;
                f.push(vec![k, k + 1, k + m + 1, k + m]);
            }
        }
        f
    }

    #[test]
    fn disk_hole_tube_closed() {
        let f = grid_faces(4, 4);
        let t = topology(16, &f).unwrap();
        assert!(t.is_disk());
        assert_eq!((t.vertices, t.edges, t.faces), (16, 24, 9));
        assert_eq!(t.boundary_loops.len(), 1);
        assert_eq!(t.boundary_loops[0].len(), 12);
        // the loop runs with the faces: 0 → 1 along the first row
        let l = &t.boundary_loops[0];
        assert_eq!((l[0], l[1]), (0, 1));

        let mut holed = f.clone();
        holed.remove(4);
        let t = topology(16, &holed).unwrap();
        assert_eq!(
            (t.boundary_loops.len(), t.holes(), t.genus()),
            (2, 1, Some(0))
        );
        assert!(t
            .require_disk(Path::new("h.obj"))
            .unwrap_err()
            .to_string()
            .contains("fill the hole"));

        // a tube: wrap a 4 × 5 grid's columns around
        let m = 4;
        let mut tube = Vec::new();
        for i in 0..3 {
            for j in 0..m {
                let (a, b) = (i * m + j, i * m + (j + 1) % m);
                tube.push(vec![a, b, b + m, a + m]);
            }
        }
        let t = topology(16, &tube).unwrap();
        assert_eq!((t.components, t.boundary_loops.len(), t.euler()), (1, 2, 0));
        assert!(t
            .require_disk(Path::new("t.obj"))
            .unwrap_err()
            .to_string()
            .contains("tube"));

        // a closed cube
        let cube = vec![
            vec![0, 3, 2, 1],
            vec![4, 5, 6, 7],
            vec![0, 1, 5, 4],
            vec![1, 2, 6, 5],
            vec![2, 3, 7, 6],
            vec![3, 0, 4, 7],
        ];
        let t = topology(8, &cube).unwrap();
        assert_eq!(
            (t.boundary_loops.len(), t.euler(), t.genus()),
            (0, 2, Some(0))
        );
        assert!(t
            .require_disk(Path::new("c.obj"))
            .unwrap_err()
            .to_string()
            .contains("closed"));
    }

    #[test]
    fn defects() {
        let mut f = grid_faces(3, 3);
        f.push(vec![1, 0, 9]);
        f.push(vec![0, 1, 10]);
        assert_eq!(
            topology(11, &f),
            Err(Defect::NonManifoldEdge {
                a: 0,
                b: 1,
                faces: 3
            })
        );
        let mut flipped = grid_faces(3, 3);
        flipped[0].reverse();
        assert!(matches!(
            topology(9, &flipped),
            Err(Defect::InconsistentOrientation { .. })
        ));
        // two triangles touching at one vertex (a bow tie)
        let bow = vec![vec![0, 1, 2], vec![0, 3, 4]];
        assert_eq!(topology(5, &bow), Err(Defect::NonManifoldVertex { v: 0 }));
        assert_eq!(
            topology(3, &[vec![0, 1, 1]]),
            Err(Defect::DegenerateFace { face: 0 })
        );
    }
}
