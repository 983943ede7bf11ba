//! Parametrizations of design meshes (`docs/design.md`, "The pipeline"):
//! the harmonic map onto the square is a bijection on irregular and obtuse
//! triangulations; corners are found on zig-zag boundaries and given ones
//! land on the square's corners; the smooth resampling carries the design's
//! curvature; and the shipped wave roof gives the same molds and pass counts
//! whether it comes as a structured grid, triangulated, with irregular
//! vertices, with UVs, or as Rhino-style triangulated groups.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use isopanel::config::Config;
use isopanel::curvature::jets::{jets_on_grid, JetOptions};
use isopanel::mesh::io::read_obj_grid;
use isopanel::mesh::{Grid, ParamSurface, PolyMesh};
use isopanel::param::corners::{given_corners, sharpest_corners};
use isopanel::param::harmonic::{harmonic_map, signed_area2, Weights, WEIGHT_FLOOR};
use isopanel::param::{disk_surface, MeshSurface, Method};
use isopanel::pipeline::analyze::{analyze_panels, layout, Design};
use isopanel::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_isopanel");
const SQUARE: [[f64; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// A jittered `m × m` quad grid over `[-1,1]²`, each quad cut along a random
/// diagonal, stretched 3:1 and lifted onto a wavy surface: irregular
/// valences (2 to 8), and many obtuse triangles. Boundary vertices stay on
/// the square's sides. Vertex `(i, j)` is `i·(m+1) + j`.
fn irregular_disk(m: usize, seed: u64) -> (Vec<Vec3>, Vec<[usize; 3]>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let h = 2.0 / m as f64;
    let mut pts = Vec::with_capacity((m + 1) * (m + 1));
    for i in 0..=m {
        for j in 0..=m {
            let (mut x, mut y) = (-1.0 + h * i as f64, -1.0 + h * j as f64);
            if i > 0 && i < m {
                x += rng.random_range(-0.45..0.45) * h;
            }
            if j > 0 && j < m {
                y += rng.random_range(-0.45..0.45) * h;
            }
            let z = 0.4 * (2.0 * x).sin() * (1.5 * y).cos();
            pts.push(Vec3::new(3.0 * x, y, z));
        }
    }
    let id = |i: usize, j: usize| i * (m + 1) + j;
    let mut tris = Vec::with_capacity(2 * m * m);
    for i in 0..m {
        for j in 0..m {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if rng.random_bool(0.5) {
                tris.push([a, b, c]);
                tris.push([a, c, d]);
            } else {
                tris.push([a, b, d]);
                tris.push([b, c, d]);
            }
        }
    }
    (pts, tris)
}

/// The boundary loop of the grid disk, counter-clockwise from vertex 0.
fn grid_boundary(m: usize) -> Vec<usize> {
    let id = |i: usize, j: usize| i * (m + 1) + j;
    let mut lp = Vec::new();
    lp.extend((0..m).map(|i| id(i, 0)));
    lp.extend((0..m).map(|j| id(m, j)));
    lp.extend((0..m).map(|i| id(m - i, m)));
    lp.extend((0..m).map(|j| id(0, m - j)));
    lp
}

fn vertex_normals(pts: &[Vec3], tris: &[[usize; 3]]) -> Vec<Vec3> {
    isopanel::mesh::TriMesh {
        vertices: pts.to_vec(),
        triangles: tris.to_vec(),
    }
    .vertex_normals()
}

/// Edges whose plain cotangent weight is negative (where cotangent weights
/// alone could fold the map).
fn negative_cotangent_edges(pts: &[Vec3], tris: &[[usize; 3]]) -> usize {
    let mut w: BTreeMap<(usize, usize), f64> = BTreeMap::new();
    for t in tris {
        for k in 0..3 {
            let (i, j, o) = (t[(k + 1) % 3], t[(k + 2) % 3], t[k]);
            let (a, b) = (pts[i] - pts[o], pts[j] - pts[o]);
            *w.entry((i.min(j), i.max(j))).or_default() += 0.5 * a.dot(&b) / a.cross(&b).norm();
        }
    }
    w.values().filter(|&&x| x < 0.0).count()
}

#[test]
fn harmonic_map_is_a_bijection_on_irregular_obtuse_disks() {
    for (m, seed) in [(23, 1), (71, 2), (158, 3)] {
        let (pts, tris) = irregular_disk(m, seed);
        let lp = grid_boundary(m);
        let normals = vertex_normals(&pts, &tris);
        let corners = sharpest_corners(&pts, &normals, &lp);
        assert_eq!(corners, [0, m, 2 * m, 3 * m], "m = {m}");
        let negative = negative_cotangent_edges(&pts, &tris);
        let (uv, weights) = harmonic_map(&pts, &tris, &lp, corners).unwrap();
        let min_area = tris
            .iter()
            .map(|t| signed_area2(&uv, t))
            .fold(f64::INFINITY, f64::min);
        let total: f64 = tris.iter().map(|t| 0.5 * signed_area2(&uv, t)).sum();
        eprintln!(
            "{} triangles, {negative} negative cotangent weights (floored at {WEIGHT_FLOOR}), weights {weights:?}, \
             smallest 2·area {min_area:.2e}, total area {total:.15}",
            tris.len()
        );
        assert!((1_000..=50_000).contains(&tris.len()));
        assert!(
            negative > tris.len() / 50,
            "the test mesh has obtuse triangles"
        );
        assert_eq!(weights, Weights::Cotangent);
        // every triangle positive: no fold; areas summing to the square's: onto it
        assert!(min_area > 0.0, "a folded triangle: {min_area}");
        assert!((total - 1.0).abs() < 1e-9, "{total}");
        for (k, &c) in corners.iter().enumerate() {
            assert_eq!(uv[lp[c]], SQUARE[k]);
        }
    }
}

#[test]
fn given_corners_go_to_the_square_corners() {
    // corners at the middle of the sides instead of the sharp ones
    let m = 40;
    let (pts, tris) = irregular_disk(m, 7);
    let id = |i: usize, j: usize| i * (m + 1) + j;
    let mesh = PolyMesh {
        vertices: pts.clone(),
        faces: tris.iter().map(|t| t.to_vec()).collect(),
        groups: vec![("default".into(), (0..tris.len()).collect())],
        uv: None,
    };
    let given = [id(m / 2, 0), id(m, m / 2), id(m / 2, m), id(0, m / 2)];
    let file = Path::new("disk.obj");
    let s = disk_surface(&mesh, Method::Harmonic(Some(given)), file).unwrap();
    let uv = s.locator().uv();
    for k in 0..4 {
        assert_eq!(uv[given[k]], SQUARE[k], "corner {k}");
    }
    assert!(tris.iter().all(|t| signed_area2(uv, t) > 0.0));
    // the sharp corner between the first two given ones now lies on the
    // square's first side, inside it
    let q = uv[id(m, 0)];
    assert!(q[1] == 0.0 && q[0] > 0.2 && q[0] < 0.8, "{q:?}");
    // and the surface interpolates the mesh at its vertices
    for &v in &[id(3, 5), id(20, 20), id(m, m)] {
        let p = s.eval(uv[v][0], uv[v][1]);
        assert!((p - pts[v]).norm() < 1e-12, "{v}: {p:?} vs {:?}", pts[v]);
    }
    // given corners out of order, or off the boundary: named
    let lp = grid_boundary(m);
    let e = given_corners(&lp, [given[0], given[2], given[1], given[3]], file)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("layout.corners") && e.contains("counter-clockwise"),
        "{e}"
    );
    let e = disk_surface(
        &mesh,
        Method::Harmonic(Some([given[0], given[1], given[2], id(5, 5)])),
        file,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("layout.corners")
            && e.contains(&format!("vertex {} is not on the boundary", id(5, 5) + 1)),
        "{e}"
    );
}

#[test]
fn zig_zag_boundaries_keep_their_corners() {
    // A triangulated grid whose four sides zig-zag: along every side, every
    // other boundary triangle is removed, so boundary vertices alternate
    // between 1–2 and 3–4 faces.
    let m = 30;
    let id = |i: usize, j: usize| i * (m + 1) + j;
    let pts: Vec<Vec3> = (0..=m)
        .flat_map(|i| (0..=m).map(move |j| (i, j)))
        .map(|(i, j)| {
            let (x, y) = (i as f64 / m as f64, j as f64 / m as f64);
            Vec3::new(x * 10.0, y * 10.0, 2.0 * (x - 0.5) * (y - 0.5))
        })
        .collect();
    let mut tris = Vec::new();
    for i in 0..m {
        for j in 0..m {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            // triangle [a, b, d] touches side j = 0 or i = 0, [b, c, d] sides
            // i = m or j = m; every other one is dropped, away from the corners
            let inner = |t: usize| (2..=m - 3).contains(&t) && t % 2 == 1;
            let drop_abd = (j == 0 && inner(i)) || (i == 0 && inner(j));
            let drop_bcd = (j == m - 1 && inner(i)) || (i == m - 1 && inner(j));
            if !drop_abd {
                tris.push([a, b, d]);
            }
            if !drop_bcd {
                tris.push([b, c, d]);
            }
        }
    }
    let mesh = PolyMesh {
        vertices: pts.clone(),
        faces: tris.iter().map(|t| t.to_vec()).collect(),
        groups: vec![],
        uv: None,
    };
    let topo = isopanel::mesh::topology::topology(pts.len(), &mesh.faces).unwrap();
    assert!(topo.is_disk(), "{}", topo.describe());
    let lp = &topo.boundary_loops[0];
    // the boundary is longer than the square's 4m edges: it zig-zags
    assert!(lp.len() > 4 * m + 40, "{}", lp.len());
    let normals = vertex_normals(&pts, &tris);
    let c = sharpest_corners(&pts, &normals, lp);
    let mut got: Vec<usize> = c.iter().map(|&k| lp[k]).collect();
    got.sort_unstable();
    assert_eq!(got, vec![id(0, 0), id(0, m), id(m, 0), id(m, m)]);
    let s = disk_surface(&mesh, Method::Harmonic(None), Path::new("zz.obj")).unwrap();
    let uv = s.locator().uv();
    assert_eq!(
        uv[id(0, 0)],
        [0.0, 0.0],
        "the corner first in the file is (0,0)"
    );
    assert!(tris.iter().all(|t| signed_area2(uv, t) > 0.0));
}

/// A sphere cap of radius 10 on a `m × m` triangulated grid with its exact
/// parameters as UVs: the resampled surface lies on the sphere far more
/// closely than the facets, and its jets measure K = 1/100.
#[test]
fn resampling_carries_the_curvature() {
    let r = 10.0;
    let m = 24;
    let f = |u: f64, v: f64| {
        let (x, y) = (4.0 * u - 2.0, 4.0 * v - 2.0);
        Vec3::new(x, y, (r * r - x * x - y * y).sqrt())
    };
    let id = |i: usize, j: usize| i * (m + 1) + j;
    let mut pts = Vec::new();
    let mut uvs = Vec::new();
    for i in 0..=m {
        for j in 0..=m {
            let (u, v) = (i as f64 / m as f64, j as f64 / m as f64);
            pts.push(f(u, v));
            uvs.push([u, v]);
        }
    }
    let mut faces = Vec::new();
    for i in 0..m {
        for j in 0..m {
            faces.push(vec![id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            faces.push(vec![id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let mesh = PolyMesh {
        vertices: pts,
        faces,
        groups: vec![],
        uv: Some(uvs),
    };
    let s: MeshSurface = disk_surface(&mesh, Method::Uv, Path::new("cap.obj")).unwrap();
    let n = 64;
    let g = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| s.eval(u, v));
    let off = g
        .pts
        .iter()
        .map(|p| (p.norm() - r).abs())
        .fold(0.0, f64::max);
    // the facets' sag: h²/(8R) for the diagonal h = 4√2/24
    let sag = (4.0f64 * 2f64.sqrt() / m as f64).powi(2) / (8.0 * r);
    eprintln!("resampled cap: max off the sphere {off:.2e} (facet sag {sag:.2e})");
    assert!(off < 2e-3 * sag, "{off:.2e} vs sag {sag:.2e}");
    let jets = jets_on_grid(&g, &JetOptions::default());
    let worst = (0..n * n)
        .filter(|&k| !g.is_boundary(k))
        .map(|k| (jets[k].gauss * r * r - 1.0).abs())
        .fold(0.0, f64::max);
    eprintln!("resampled cap: max relative K error {worst:.2e}");
    assert!(worst < 0.05, "{worst}");
}

#[test]
fn folded_uvs_are_refused_with_the_harmonic_alternative() {
    let pts = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.5, 0.5, 0.0),
    ];
    let faces = vec![vec![0, 1, 4], vec![1, 2, 4], vec![2, 3, 4], vec![3, 0, 4]];
    // the middle vertex's uv pushed outside: two triangles fold
    let uv = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.5, 0.5]];
    let mesh = PolyMesh {
        vertices: pts,
        faces,
        groups: vec![],
        uv: Some(uv),
    };
    let e = disk_surface(&mesh, Method::Uv, Path::new("f.obj"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("fold over") && e.contains("layout.param = \"harmonic\""),
        "{e}"
    );
    // a single triangle has no four corners: refused, not a panic
    let one = PolyMesh {
        vertices: mesh.vertices[..3].to_vec(),
        faces: vec![vec![0, 1, 2]],
        groups: vec![],
        uv: None,
    };
    let e = disk_surface(&one, Method::Harmonic(None), Path::new("f.obj"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("four corners"), "{e}");
    let mut no_uv = mesh.clone();
    no_uv.uv = None;
    let e = disk_surface(&no_uv, Method::Uv, Path::new("f.obj"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("texture coordinates (vt)"), "{e}");
}

// ------------------------------------------------------------------ the wave roof

/// The wave roof's `161 × 161` grid, or the `81 × 81` block of it starting at
/// vertex `(64, 32)` (10 × 10 panels of 2 m, over the bump).
fn roof(full: bool) -> Grid {
    let g = read_obj_grid(&repo("samples/wave-roof.obj")).unwrap();
    if full {
        return g;
    }
    let (i0, j0, n) = (64, 32, 81);
    let pts = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| g.at(i0 + i, j0 + j))
        .collect();
    Grid::new(n, n, pts)
}

fn obj_vertices(out: &mut String, pts: &[Vec3]) {
    for p in pts {
        out.push_str(&format!("v {:?} {:?} {:?}\n", p.x, p.y, p.z));
    }
}

fn face_line(out: &mut String, f: &[usize]) {
    out.push('f');
    for v in f {
        out.push_str(&format!(" {}", v + 1));
    }
    out.push('\n');
}

/// The variants of the acceptance test, as OBJ text.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Variant {
    Grid,
    /// Every quad cut in two, the diagonal alternating.
    Triangulated,
    /// Quads with hexagons (two quads merged: two vertices on 3 faces) and
    /// quads cut in two (two vertices on 5 faces) spliced in.
    Irregular,
    /// The quad grid with `vt` = grid parameters, `param = "uv"`.
    Uv,
    /// One object per 2 m panel (8 × 8 quads, triangulated), vertices
    /// repeated per object (the reader welds them).
    Groups,
}

fn variant_obj(g: &Grid, v: Variant) -> String {
    let mut s = String::new();
    let quad = |i: usize, j: usize| g.face(i, j).to_vec();
    let (r, c) = (g.rows - 1, g.cols - 1);
    match v {
        Variant::Grid | Variant::Uv => {
            obj_vertices(&mut s, &g.pts);
            if v == Variant::Uv {
                for i in 0..g.rows {
                    for j in 0..g.cols {
                        s.push_str(&format!(
                            "vt {:?} {:?}\n",
                            i as f64 / r as f64,
                            j as f64 / c as f64
                        ));
                    }
                }
            }
            for i in 0..r {
                for j in 0..c {
                    let q = quad(i, j);
                    if v == Variant::Uv {
                        s.push_str(&format!(
                            "f {0}/{0} {1}/{1} {2}/{2} {3}/{3}\n",
                            q[0] + 1,
                            q[1] + 1,
                            q[2] + 1,
                            q[3] + 1
                        ));
                    } else {
                        face_line(&mut s, &q);
                    }
                }
            }
        }
        Variant::Triangulated => {
            obj_vertices(&mut s, &g.pts);
            for i in 0..r {
                for j in 0..c {
                    let q = quad(i, j);
                    if (i + j) % 2 == 0 {
                        face_line(&mut s, &[q[0], q[1], q[2]]);
                        face_line(&mut s, &[q[0], q[2], q[3]]);
                    } else {
                        face_line(&mut s, &[q[1], q[2], q[3]]);
                        face_line(&mut s, &[q[1], q[3], q[0]]);
                    }
                }
            }
        }
        Variant::Irregular => {
            obj_vertices(&mut s, &g.pts);
            let hexes = [(r / 3, c / 3), (r / 2, 2 * c / 3), (3 * r / 4, c / 5)];
            let splits = [(r / 2, c / 2), (r / 2 + 1, c / 2 + 1), (r / 5, 4 * c / 5)];
            for i in 0..r {
                for j in 0..c {
                    if hexes.iter().any(|&(a, b)| a == i && b + 1 == j) {
                        continue;
                    }
                    let q = quad(i, j);
                    if hexes.contains(&(i, j)) {
                        let n = quad(i, j + 1);
                        // q and its neighbour along j share the edge q[3]–q[2]
                        face_line(&mut s, &[q[0], q[1], q[2], n[2], n[3], q[3]]);
                    } else if splits.contains(&(i, j)) {
                        face_line(&mut s, &[q[0], q[1], q[2]]);
                        face_line(&mut s, &[q[0], q[2], q[3]]);
                    } else {
                        face_line(&mut s, &q);
                    }
                }
            }
        }
        Variant::Groups => {
            let p = 8;
            let mut base = 0;
            for pr in 0..r / p {
                for pc in 0..c / p {
                    s.push_str(&format!("o R{:02}C{:02}\n", pr + 1, pc + 1));
                    for a in 0..=p {
                        for b in 0..=p {
                            let q = g.at(pr * p + a, pc * p + b);
                            s.push_str(&format!("v {:?} {:?} {:?}\n", q.x, q.y, q.z));
                        }
                    }
                    let l = |a: usize, b: usize| base + a * (p + 1) + b;
                    for a in 0..p {
                        for b in 0..p {
                            let q = [l(a, b), l(a + 1, b), l(a + 1, b + 1), l(a, b + 1)];
                            if (a + b) % 2 == 0 {
                                face_line(&mut s, &[q[0], q[1], q[2]]);
                                face_line(&mut s, &[q[0], q[2], q[3]]);
                            } else {
                                face_line(&mut s, &[q[1], q[2], q[3]]);
                                face_line(&mut s, &[q[1], q[3], q[0]]);
                            }
                        }
                    }
                    base += (p + 1) * (p + 1);
                }
            }
        }
    }
    s
}

/// The wave roof's config for `variant` in `dir`.
fn variant_config(dir: &Path, v: Variant, panels: usize, g: &Grid) -> PathBuf {
    fs::write(dir.join("roof.obj"), variant_obj(g, v)).unwrap();
    let text = fs::read_to_string(repo("configs/wave-roof.toml")).unwrap();
    let mut layout = match v {
        Variant::Groups => "mode = \"groups\"\n".to_string(),
        _ => format!("mode = \"grid\"\nrows = {panels}\ncols = {panels}\n"),
    };
    if v == Variant::Uv {
        layout.push_str("param = \"uv\"\n");
    }
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with("path = ") {
            out.push_str("path = \"roof.obj\"\n");
        } else if line.starts_with("output = ") {
            out.push_str("output = \"out\"\n");
        } else if line.starts_with("mode = ") {
            out.push_str(&layout);
        } else if line.starts_with("[clustering]") {
            // The k-means molds these figures were measured with.
            out.push_str(line);
            out.push_str("\nmethod = \"kmeans\"\n");
        } else if !(line.starts_with("rows = ") || line.starts_with("cols = ")) {
            out.push_str(line);
            out.push('\n');
        }
    }
    let cfg = dir.join("roof.toml");
    fs::write(&cfg, out).unwrap();
    cfg
}

/// Figures of one run: (mold kinds → count, panels passing, L-err, δ_panel max mm).
#[derive(Debug)]
struct Figures {
    molds: BTreeMap<String, usize>,
    pass: usize,
    panels: usize,
    l_err: f64,
    delta_panel: f64,
    /// Failing panels and their checks (printed).
    #[allow(dead_code)]
    failing: Vec<String>,
}

/// `isopanel CMD CFG --out OUT --quiet`: exit status and stderr.
fn isopanel(cmd: &str, cfg: &Path, out: &Path) -> (Option<i32>, String) {
    let o = Command::new(BIN)
        .arg(cmd)
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn run_variant(v: Variant, full: bool) -> Figures {
    let g = roof(full);
    let dir = tempfile::tempdir().unwrap();
    let cfg = variant_config(dir.path(), v, if full { 20 } else { 10 }, &g);
    let out = dir.path().join("out");
    let (code, stderr) = isopanel("run", &cfg, &out);
    assert!(
        matches!(code, Some(0 | 1)),
        "{v:?}: exit {code:?}\n{stderr}"
    );
    let r: Value = serde_json::from_slice(&fs::read(out.join("report.json")).unwrap()).unwrap();
    let mut molds = BTreeMap::new();
    for m in r["molds"].as_array().unwrap() {
        *molds
            .entry(m["kind"].as_str().unwrap().to_string())
            .or_insert(0) += 1;
    }
    let s = &r["summary"];
    let panels = s["panels"].as_u64().unwrap() as usize;
    let pass = panels - s["failed"].as_u64().unwrap() as usize;
    let mut worst: Vec<(f64, String)> = r["panels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["l_err"].as_f64().unwrap(),
                p["id"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    worst.truncate(4);
    eprintln!("{v:?}: largest L-err {worst:?}");
    let f = Figures {
        molds,
        pass,
        panels,
        l_err: s["l_err"].as_f64().unwrap(),
        delta_panel: s["delta_panel_max"].as_f64().unwrap(),
        failing: r["panels"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["pass"] == false)
            .map(|p| format!("{}:{}", p["id"].as_str().unwrap(), p["failures"]))
            .collect(),
    };
    eprintln!(
        "{v:?} ({}): {f:?}",
        if full { "full roof" } else { "10 × 10 block" }
    );
    f
}

/// `f` against the grid run `base`: the same molds (kinds and counts), the
/// same passing panels, L-err within `l_err_factor` times, δ_panel within 1 mm.
fn assert_like(base: &Figures, f: &Figures, what: &str, l_err_factor: f64) {
    assert_eq!(f.panels, base.panels, "{what}");
    assert_eq!(f.molds, base.molds, "{what}: mold kinds and counts");
    assert_eq!(f.pass, base.pass, "{what}: passing panels");
    assert!(
        f.l_err <= l_err_factor * base.l_err,
        "{what}: L-err {} vs {}",
        f.l_err,
        base.l_err
    );
    assert!(
        (f.delta_panel - base.delta_panel).abs() <= 1.0,
        "{what}: δ_panel {} mm vs {} mm",
        f.delta_panel,
        base.delta_panel
    );
}

#[test]
fn wave_roof_block_in_every_form_gives_the_grid_molds() {
    let base = run_variant(Variant::Grid, false);
    // Groups keep the grid's cells (each group mapped onto its own square).
    // The triangulated and irregular meshes are mapped harmonically, whose
    // cells differ from the grid's by up to 0.3 panel widths (the map follows
    // the surface's metric, the grid the plan's uniform spacing). With
    // isometry first every form ends as isometric as the grid: measured
    // 1.00×, 1.01× and 1.04× the grid run's L-err (the target is 2×). The
    // UVs (the grid parameters as `vt`, read from the file) cut the grid's
    // own cells.
    for (v, factor) in [
        (Variant::Uv, 1.1),
        (Variant::Groups, 1.1),
        (Variant::Triangulated, 1.1),
        (Variant::Irregular, 1.15),
    ] {
        let f = run_variant(v, false);
        assert_like(&base, &f, &format!("{v:?}"), factor);
    }
}

#[test]
fn full_wave_roof_triangulated_gives_the_grid_molds() {
    let base = run_variant(Variant::Grid, true);
    let f = run_variant(Variant::Triangulated, true);
    assert_eq!(base.pass, 400);
    // Measured 1.02× the grid run's L-err (the target is 2×).
    assert_like(&base, &f, "triangulated full roof", 1.1);
}

/// UVs from the grid parameters: the `uv` layout cuts exactly the grid's
/// cells, so the panels' curvatures and molds are the grid run's.
#[test]
fn wave_roof_uv_layout_matches_the_grid_panels() {
    let g = roof(false);
    let dir = tempfile::tempdir().unwrap();
    let cfg_grid = variant_config(dir.path(), Variant::Grid, 10, &g);
    let cfg = Config::load(&cfg_grid).unwrap();
    let design = isopanel::pipeline::analyze::read_design(&cfg).unwrap();
    let grid_panels = layout(&cfg, &design).unwrap();
    // the same mesh with its grid parameters as texture coordinates
    let Design::Obj { path, mut mesh, .. } = design else {
        unreachable!()
    };
    let (r, c) = ((g.rows - 1) as f64, (g.cols - 1) as f64);
    mesh.uv = Some(
        (0..g.rows)
            .flat_map(|i| (0..g.cols).map(move |j| [i as f64 / r, j as f64 / c]))
            .collect(),
    );
    let mut cfg_uv = cfg.clone();
    cfg_uv.layout.param = Some(isopanel::config::ParamMode::Uv);
    let design = Design::Obj {
        path,
        mesh,
        grid: None,
    };
    let uv_panels = layout(&cfg_uv, &design).unwrap();
    assert_eq!(uv_panels.len(), 100);
    // the analytic roof sampled at the same parameters: the truth
    struct Block(Box<dyn ParamSurface>);
    impl ParamSurface for Block {
        fn eval(&self, u: f64, v: f64) -> Vec3 {
            self.0
                .eval((64.0 + 80.0 * u) / 160.0, (32.0 + 80.0 * v) / 160.0)
        }
    }
    let truth = Block(isopanel::mesh::samples::surface("wave-roof").unwrap());
    let roof_surface = isopanel::mesh::samples::surface("wave-roof").unwrap();
    let exact_panels = isopanel::mesh::split_grid(&truth, 10, 10, 32);
    let a = analyze_panels(&grid_panels);
    let b = analyze_panels(&uv_panels);
    let e = analyze_panels(&exact_panels);
    let (mut pos_grid, mut pos_uv, mut k_grid, mut k_uv) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for k in 0..100 {
        assert_eq!(grid_panels[k].id, uv_panels[k].id);
        for ((x, y), t) in grid_panels[k]
            .grid
            .pts
            .iter()
            .zip(&uv_panels[k].grid.pts)
            .zip(&exact_panels[k].grid.pts)
        {
            let _ = t;
            // height off the analytic graph z = f(x, y) (40 × 40 m)
            let off = |p: &Vec3| (p.z - roof_surface.eval(p.x / 40.0, p.y / 40.0).z).abs();
            pos_grid = pos_grid.max(off(x));
            pos_uv = pos_uv.max(off(y));
        }
        let ke = e[k].curvature.k_mean;
        k_grid = k_grid.max((a[k].curvature.k_mean - ke).abs());
        k_uv = k_uv.max((b[k].curvature.k_mean - ke).abs());
    }
    eprintln!(
        "panel points' height off the analytic roof: bicubic {pos_grid:.2e} m, uv resampling {pos_uv:.2e} m; \
         K_mean error: bicubic {k_grid:.2e}, uv resampling {k_uv:.2e} (1/m²)"
    );
    // the cubic blend stays within hundredths of a millimetre of the analytic
    // roof (its facets sag up to 0.8 mm), and its panel curvatures are off by
    // well under the 1% that separates the molds (merge_tolerance)
    assert!(pos_uv < 2e-5, "{pos_uv}");
    assert!(k_uv < 5e-6, "{k_uv}");
}

#[test]
fn grid_mode_refuses_a_mesh_with_a_hole_and_param_grid_on_triangles() {
    let g = roof(false);
    let dir = tempfile::tempdir().unwrap();
    let cfg = variant_config(dir.path(), Variant::Triangulated, 10, &g);
    // a hole: drop the faces of a 4 × 4 block of quads in the middle
    let text = fs::read_to_string(dir.path().join("roof.obj")).unwrap();
    let mut k = 0usize;
    let mut holed = String::new();
    for line in text.lines() {
        if line.starts_with("f ") {
            let (i, j) = ((k / 2) / 80, (k / 2) % 80);
            k += 1;
            if (38..42).contains(&i) && (38..42).contains(&j) {
                continue;
            }
        }
        holed.push_str(line);
        holed.push('\n');
    }
    fs::write(dir.path().join("roof.obj"), holed).unwrap();
    let (code, e) = isopanel("run", &cfg, &dir.path().join("out"));
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("roof.obj") && e.contains("fill the hole") && e.contains("groups"),
        "{e}"
    );
    assert!(!dir.path().join("out").exists());

    // param = "grid" on the triangulated roof: why it is no quad grid
    let cfg = variant_config(dir.path(), Variant::Triangulated, 10, &g);
    let text = fs::read_to_string(&cfg).unwrap();
    fs::write(
        &cfg,
        text.replace("mode = \"grid\"\n", "mode = \"grid\"\nparam = \"grid\"\n"),
    )
    .unwrap();
    let (code, e) = isopanel("run", &cfg, &dir.path().join("out"));
    assert_eq!(code, Some(2), "{e}");
    assert!(e.contains("face 1 has 3 corners"), "{e}");
}

/// `layout.corners` on a structured grid selects the harmonic map; corners
/// out of order exit 2 naming the key and the order to use.
#[test]
fn given_corners_select_the_harmonic_map() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(
        dir.path().join("two.obj"),
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nf 1 2 3 4\nf 2 5 6 3\n",
    )
    .unwrap();
    let cfg = dir.path().join("two.toml");
    let analyze = |corners: &str| {
        fs::write(
            &cfg,
            format!(
                "[project]\nunits = \"m\"\n[surface]\npath = \"two.obj\"\n[layout]\nrows = 1\ncols = 2\nresolution = 4\ncorners = {corners}\n"
            ),
        )
        .unwrap();
        isopanel("analyze", &cfg, &dir.path().join("out"))
    };
    // as a grid, 1 quad across cannot be cut into 2 columns; mapped with
    // these corners (v1 → v2 the 2 m side, along u) it can
    let (code, e) = analyze("[1, 5, 6, 3]");
    assert_eq!(code, Some(0), "{e}");
    let a: Value =
        serde_json::from_slice(&fs::read(dir.path().join("out/analysis.json")).unwrap()).unwrap();
    assert_eq!(a["panels"].as_array().unwrap().len(), 2);
    let (code, e) = analyze("[1, 3, 6, 5]");
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("layout.corners") && e.contains("1, 5, 6, 3"),
        "{e}"
    );
}
