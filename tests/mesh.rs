//! Mesh layer: exact closest points, grid detection, refusals of bad input,
//! resampling accuracy, panel split, groups round trip, samples.

use isopanel::mesh::io::{read_mesh, read_obj, read_obj_grid, read_stl, write_obj_groups};
use isopanel::mesh::io::{write_obj_grid, write_obj_grid_with, ObjWriteOptions};
use isopanel::mesh::layout::{
    check_split, detect_grid, split_design_grid, split_grid, split_groups, GridSurface,
};
use isopanel::mesh::poly::PolyMesh;
use isopanel::mesh::samples::{self, ParamSurface, SpherePiece, WaveRoof};
use isopanel::mesh::{Grid, SurfaceIndex, TriMesh};
use isopanel::{Error, Vec3};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

fn samples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("samples")
}

// ---------------------------------------------------------------- closest point

/// Independent oracle: project onto the plane; inside → that point, else the
/// best of the three edge segments.
fn oracle_triangle(p: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> Vec3 {
    let n = (b - a).cross(&(c - a));
    let q = p - n * ((p - a).dot(&n) / n.norm_squared());
    let inside = [(a, b), (b, c), (c, a)]
        .iter()
        .all(|(x, y)| (*y - *x).cross(&(q - *x)).dot(&n) >= 0.0);
    if inside {
        return q;
    }
    let seg = |x: &Vec3, y: &Vec3| {
        let d = y - x;
        x + d * ((p - x).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
    };
    [seg(a, b), seg(b, c), seg(c, a)]
        .into_iter()
        .min_by(|u, v| (u - p).norm().total_cmp(&(v - p).norm()))
        .unwrap()
}

fn brute_force(m: &TriMesh, p: &Vec3) -> (f64, Vec3) {
    m.triangles
        .iter()
        .map(|t| {
            let q = oracle_triangle(p, &m.vertices[t[0]], &m.vertices[t[1]], &m.vertices[t[2]]);
            ((q - p).norm(), q)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap()
}

#[test]
fn closest_point_matches_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    // a curved grid, jittered so triangles are irregular
    let g = Grid::from_fn(25, 31, (0.0, 10.0), (0.0, 12.0), |u, v| {
        Vec3::new(u, v, 0.3 * (0.7 * u).sin() * (0.5 * v).cos())
    });
    let g = g.map(|p| p + Vec3::new(0.0, 0.0, 0.0));
    let mut jittered = g.clone();
    for p in jittered.pts.iter_mut() {
        *p += Vec3::new(
            rng.random_range(-0.1..0.1),
            rng.random_range(-0.1..0.1),
            rng.random_range(-0.1..0.1),
        );
    }
    for mesh in [TriMesh::from_grid(&g), TriMesh::from_grid(&jittered)] {
        let index = SurfaceIndex::new(mesh.clone());
        let mut worst: f64 = 0.0;
        for k in 0..2000 {
            // near the surface, far above it and off its sides
            let spread = if k % 3 == 0 { 20.0 } else { 1.0 };
            let p = Vec3::new(
                rng.random_range(-2.0..12.0),
                rng.random_range(-2.0..14.0),
                rng.random_range(-spread..spread),
            );
            let foot = index.closest(&p);
            let (d, q) = brute_force(&mesh, &p);
            worst = worst.max((foot.distance - d).abs());
            assert!(
                (foot.distance - d).abs() < 1e-12,
                "{p:?}: {} vs {d}",
                foot.distance
            );
            assert!((foot.distance - (foot.point - p).norm()).abs() < 1e-12);
            // the foot lies on its triangle
            let t = mesh.triangles[foot.triangle];
            let on = oracle_triangle(
                &foot.point,
                &mesh.vertices[t[0]],
                &mesh.vertices[t[1]],
                &mesh.vertices[t[2]],
            );
            assert!((on - foot.point).norm() < 1e-12);
            // the closest point is unique here unless two triangles tie
            if (q - foot.point).norm() > 1e-9 {
                let alt = (q - p).norm();
                assert!((alt - foot.distance).abs() < 1e-12);
            }
            assert!((foot.normal.norm() - 1.0).abs() < 1e-12);
        }
        eprintln!("closest point vs brute force: max |Δd| = {worst:.2e} over 2000 queries");
    }
}

#[test]
fn closest_point_normal_follows_winding() {
    let g = Grid::from_fn(5, 5, (0.0, 1.0), (0.0, 1.0), |u, v| Vec3::new(u, v, 0.0));
    let index = SurfaceIndex::from_grid(&g);
    let f = index.closest(&Vec3::new(0.3, 0.6, 2.0));
    assert!((f.normal - Vec3::z()).norm() < 1e-15);
    assert!((f.point - Vec3::new(0.3, 0.6, 0.0)).norm() < 1e-15);
    assert!((f.distance - 2.0).abs() < 1e-15);
    let (_, n) = index.closest_smooth_normal(&Vec3::new(0.3, 0.6, -1.0));
    assert!((n - Vec3::z()).norm() < 1e-12);
    assert!((TriMesh::from_grid(&g).area() - 1.0).abs() < 1e-14);
}

// ---------------------------------------------------------------- grid detection

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Write `g` as OBJ with vertices in a random order, faces permuted and each
/// face starting at a random corner (winding kept, or reversed for all).
fn write_shuffled(path: &Path, g: &Grid, seed: u64, reverse: bool) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = g.pts.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut rng);
    let mut new_index = vec![0; n];
    for (k, &v) in order.iter().enumerate() {
        new_index[v] = k;
    }
    let mut faces = g.faces();
    faces.shuffle(&mut rng);
    let mut s = String::new();
    for &v in &order {
        let p = g.pts[v];
        s += &format!("v {:.17e} {:.17e} {:.17e}\n", p.x, p.y, p.z);
    }
    for f in faces {
        let mut f: Vec<usize> = f.iter().map(|&v| new_index[v] + 1).collect();
        if reverse {
            f.reverse();
        }
        f.rotate_left(rng.random_range(0..4));
        s += &format!("f {} {} {} {}\n", f[0], f[1], f[2], f[3]);
    }
    std::fs::write(path, s).unwrap();
}

/// `h` equals `g` up to an orientation-preserving symmetry of the grid
/// (rotation of the index square; odd ones swap rows and columns).
fn same_oriented(g: &Grid, h: &Grid) -> bool {
    let (r, c) = (g.rows, g.cols);
    let maps: [(usize, usize, Box<dyn Fn(usize, usize) -> (usize, usize)>); 4] = [
        (r, c, Box::new(|i, j| (i, j))),
        (r, c, Box::new(move |i, j| (r - 1 - i, c - 1 - j))),
        // (i, j) of h ↦ (i', j') of g, rotating by 90°
        (c, r, Box::new(move |i, j| (j, c - 1 - i))),
        (c, r, Box::new(move |i, j| (r - 1 - j, i))),
    ];
    maps.iter().any(|(hr, hc, m)| {
        *hr == h.rows
            && *hc == h.cols
            && (0..h.rows).all(|i| {
                (0..h.cols).all(|j| {
                    let (gi, gj) = m(i, j);
                    h.at(i, j) == g.at(gi, gj)
                })
            })
    })
}

#[test]
fn detect_grid_recovers_shuffled_grids() {
    let d = tmp();
    let s = WaveRoof::default();
    for (k, (r, c)) in [(7usize, 11usize), (12, 5), (2, 9), (2, 2)]
        .into_iter()
        .enumerate()
    {
        let g = Grid::from_fn(r, c, (0.1, 0.7), (0.2, 0.9), |u, v| s.eval(u, v));
        for reverse in [false, true] {
            let p = d.path().join(format!("g{k}{reverse}.obj"));
            write_shuffled(&p, &g, 100 + k as u64, reverse);
            let h = read_obj_grid(&p).unwrap();
            assert_eq!(h.pts.len(), g.pts.len());
            if reverse {
                // reversed winding ⇒ the recovered grid's normals point the other way
                let h_t = Grid::new(
                    h.cols,
                    h.rows,
                    (0..h.cols)
                        .flat_map(|j| (0..h.rows).map(move |i| (i, j)))
                        .map(|(i, j)| h.at(i, j))
                        .collect(),
                );
                assert!(same_oriented(&g, &h_t), "{r}x{c} reversed");
            } else {
                assert!(same_oriented(&g, &h), "{r}x{c}");
            }
        }
    }
    // a grid written in order comes back identical
    let g = samples::sample_grid("hypar").unwrap();
    let p = d.path().join("hypar.obj");
    write_obj_grid_with(
        &p,
        &g,
        &ObjWriteOptions {
            digits: 17,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(read_obj_grid(&p).unwrap(), g);
}

// ---------------------------------------------------------------- refusals

fn expect_input(
    r: isopanel::Result<impl std::fmt::Debug>,
    file: &Path,
    needles: &[&str],
) -> String {
    match r {
        Err(e @ Error::Input { .. }) => {
            let Error::Input { file: f, msg } = &e else {
                unreachable!()
            };
            assert_eq!(f, file);
            let text = e.to_string();
            assert!(text.contains(&file.display().to_string()));
            for n in needles {
                assert!(msg.contains(n), "message `{msg}` lacks `{n}`");
            }
            assert_eq!(e.exit_code(), 2);
            eprintln!("refused: {text}");
            msg.clone()
        }
        other => panic!(
            "expected Error::Input for {}, got {other:?}",
            file.display()
        ),
    }
}

fn obj(d: &Path, name: &str, text: &str) -> PathBuf {
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const QUAD2: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nf 1 2 3 4\nf 2 5 6 3\n";

#[test]
fn obj_refusals_name_file_and_element() {
    let d = tmp();
    let d = d.path();
    let missing = d.join("nope.obj");
    expect_input(read_obj(&missing), &missing, &["not found"]);
    let p = obj(d, "empty.obj", "");
    expect_input(read_obj(&p), &p, &["empty"]);
    let p = obj(d, "comments.obj", "# only a comment\n\n");
    expect_input(read_obj(&p), &p, &["empty"]);
    let p = obj(d, "garbage.obj", "[project]\nname = \"x\"\n");
    expect_input(read_obj(&p), &p, &["not an OBJ file", "line 1"]);
    let p = d.join("binary.obj");
    std::fs::write(&p, [0x89u8, b'P', b'N', b'G', 0, 0xff, 0xfe, 1, 2]).unwrap();
    expect_input(read_obj(&p), &p, &["not a text OBJ"]);
    let p = obj(d, "nofaces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    expect_input(read_obj(&p), &p, &["no faces", "3 vertices"]);
    let p = obj(
        d,
        "nan.obj",
        "v 0 0 0\nv 1 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3 4\n",
    );
    expect_input(read_obj(&p), &p, &["vertex 3", "line 3", "non-finite"]);
    let p = obj(
        d,
        "inf.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\n# c\nv 0 1 -inf\nf 1 2 3 4\n",
    );
    expect_input(read_obj(&p), &p, &["vertex 4", "line 5", "non-finite"]);
    let p = obj(d, "badv.obj", "v 0 0 0\nv 1 zero 0\nf 1 2 3\n");
    expect_input(read_obj(&p), &p, &["vertex 2", "line 2"]);
    let p = obj(d, "repeat.obj", &format!("{QUAD2}f 1 2 2 4\n"));
    expect_input(
        read_obj(&p),
        &p,
        &["face 3", "line 9", "degenerate", "same point"],
    );
    // two file vertices at one position collapse an edge once welded
    let p = obj(d, "welded.obj", &format!("{QUAD2}v 1 0 0\nf 2 7 6 5\n"));
    expect_input(read_obj(&p), &p, &["face 3", "degenerate"]);
    let p = obj(d, "collinear.obj", &format!("{QUAD2}v 3 0 0\nf 2 5 7\n"));
    expect_input(read_obj(&p), &p, &["face 3", "zero area"]);
    let p = obj(d, "range.obj", &format!("{QUAD2}f 2 5 6 17\n"));
    expect_input(read_obj(&p), &p, &["face 3", "line 9", "`17`", "1..6"]);
    let p = obj(d, "zero.obj", &format!("{QUAD2}f 0 1 2\n"));
    expect_input(read_obj(&p), &p, &["face 3", "`0`"]);
    let p = obj(d, "relative.obj", &format!("{QUAD2}f -1 -2 -9\n"));
    expect_input(read_obj(&p), &p, &["face 3", "`-9`"]);
    let p = obj(d, "badf.obj", &format!("{QUAD2}f 1 x 3\n"));
    expect_input(read_obj(&p), &p, &["face 3", "line 9", "`x`"]);
    // the good part reads
    let p = obj(d, "good.obj", QUAD2);
    let m = read_obj(&p).unwrap();
    assert_eq!(m.faces, vec![vec![0, 1, 2, 3], vec![1, 4, 5, 2]]);
}

#[test]
fn grid_refusals_name_file_and_element() {
    let d = tmp();
    let d = d.path();
    // triangles present
    let p = obj(d, "tri.obj", &format!("{QUAD2}v 3 0 0\nf 5 7 6\n"));
    expect_input(read_obj_grid(&p), &p, &["face 3", "3 corners", "quads"]);
    // a hole: 3x3 quads without the middle one
    let g = Grid::from_fn(4, 4, (0.0, 3.0), (0.0, 3.0), |u, v| Vec3::new(u, v, 0.0));
    let mut m = PolyMesh {
        vertices: g.pts.clone(),
        faces: g.faces().iter().map(|f| f.to_vec()).collect(),
        groups: vec![],
        uv: None,
    };
    m.faces.remove(4);
    let p = d.join("hole.obj");
    let msg = expect_input(detect_grid(&m, &p), &p, &["vertex 6", "on 3 faces", "hole"]);
    assert!(msg.contains("(1, 1, 0)"), "{msg}");
    // two separate pieces
    let g2 = g.map(|p| p + Vec3::new(10.0, 0.0, 0.0));
    let mut two = String::new();
    for q in g.pts.iter().chain(&g2.pts) {
        two += &format!("v {} {} {}\n", q.x, q.y, q.z);
    }
    for (o, gg) in [(0, &g), (16, &g2)] {
        for f in gg.faces() {
            two += &format!(
                "f {} {} {} {}\n",
                f[0] + o + 1,
                f[1] + o + 1,
                f[2] + o + 1,
                f[3] + o + 1
            );
        }
    }
    let p = obj(d, "two.obj", &two);
    expect_input(
        read_obj_grid(&p),
        &p,
        &["8 corner vertices", "several pieces"],
    );
    // a closed strip (full cylinder) has no corner
    let cyl = Grid::from_fn(4, 9, (0.0, 1.0), (0.0, 1.0), |u, v| {
        let t = v * std::f64::consts::TAU;
        Vec3::new(t.cos(), t.sin(), u)
    });
    let mut s = String::new();
    for i in 0..4 {
        for j in 0..8 {
            let q = cyl.at(i, j);
            s += &format!("v {} {} {}\n", q.x, q.y, q.z);
        }
    }
    for i in 0..3 {
        for j in 0..8 {
            let a = |i: usize, j: usize| i * 8 + (j % 8) + 1;
            s += &format!(
                "f {} {} {} {}\n",
                a(i, j),
                a(i + 1, j),
                a(i + 1, j + 1),
                a(i, j + 1)
            );
        }
    }
    let p = obj(d, "cyl.obj", &s);
    expect_input(read_obj_grid(&p), &p, &["no corner", "cut it open"]);
    // an L-shaped outline: a corner on 3 faces
    let mut l = PolyMesh {
        vertices: g.pts.clone(),
        faces: g.faces().iter().map(|f| f.to_vec()).collect(),
        groups: vec![],
        uv: None,
    };
    l.faces.truncate(7);
    l.faces.remove(5);
    let p = d.join("ell.obj");
    expect_input(detect_grid(&l, &p), &p, &["on 3 faces"]);
    // a non-manifold fin
    let mut fin = PolyMesh {
        vertices: g.pts.clone(),
        faces: g.faces().iter().map(|f| f.to_vec()).collect(),
        groups: vec![],
        uv: None,
    };
    fin.vertices.push(Vec3::new(0.0, 0.0, 5.0));
    fin.vertices.push(Vec3::new(0.0, 1.0, 5.0));
    fin.faces.push(vec![5, 6, 17, 16]);
    let p = d.join("fin.obj");
    expect_input(
        detect_grid(&fin, &p),
        &p,
        &["vertices 6 and 7", "3 faces", "non-manifold"],
    );
    // more panels than quads
    let g = samples::sample_grid("sphere-piece").unwrap();
    let p = d.join("sphere.obj");
    assert!(check_split(&g, 96, 96, &p).is_ok());
    expect_input(
        check_split(&g, 97, 4, &p),
        &p,
        &["96 x 96 quads", "97 x 4 panels"],
    );
    expect_input(
        check_split(&g, 4, 200, &p),
        &p,
        &["at most 96 rows and 96 columns"],
    );
    expect_input(check_split(&g, 0, 4, &p), &p, &["at least 1"]);
    expect_input(split_design_grid(&g, 4, 97, 32, &p), &p, &["4 x 97 panels"]);
}

#[test]
fn stl_reading_and_refusals() {
    let d = tmp();
    let d = d.path();
    let g = samples::sample_grid("dome").unwrap();
    let m = TriMesh::from_grid(&g);
    let tris: Vec<stl_io::Triangle> = m
        .triangles
        .iter()
        .map(|t| stl_io::Triangle {
            normal: stl_io::Normal::new([0.0, 0.0, 1.0]),
            vertices: t.map(|v| {
                let p = m.vertices[v];
                stl_io::Vertex::new([p.x as f32, p.y as f32, p.z as f32])
            }),
        })
        .collect();
    let p = d.join("dome.stl");
    stl_io::write_stl(&mut std::fs::File::create(&p).unwrap(), tris.iter()).unwrap();
    let back = read_stl(&p).unwrap();
    assert_eq!(back.vertices.len(), g.pts.len());
    assert_eq!(back.triangles.len(), m.triangles.len());
    let rel = (back.area() / m.area() - 1.0).abs();
    assert!(rel < 1e-6, "area {rel:e}");
    assert_eq!(read_mesh(&p).unwrap().triangles.len(), m.triangles.len());
    // binary STL whose header starts with "solid"
    let mut bytes = std::fs::read(&p).unwrap();
    bytes[..6].copy_from_slice(b"solid ");
    let p2 = d.join("solidheader.stl");
    std::fs::write(&p2, &bytes).unwrap();
    assert_eq!(read_stl(&p2).unwrap().triangles.len(), m.triangles.len());

    let ascii = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n\
                 facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 2 0 0\nendloop\nendfacet\nendsolid t\n";
    let p = obj(d, "flat.stl", ascii);
    expect_input(read_stl(&p), &p, &["triangle 2", "degenerate", "zero area"]);
    let missing = d.join("none.stl");
    expect_input(read_stl(&missing), &missing, &["not found"]);
    let p = obj(d, "empty.stl", "");
    expect_input(read_stl(&p), &p, &["empty"]);
    let p = obj(d, "garbage.stl", "this is not a mesh at all, just words\n");
    expect_input(read_stl(&p), &p, &["not an STL file"]);
    let p = obj(
        d,
        "badascii.stl",
        "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 zz\n",
    );
    expect_input(read_stl(&p), &p, &["not a readable STL"]);
    // binary with a NaN coordinate
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&1u32.to_le_bytes());
    for x in [
        0.0f32,
        0.0,
        1.0,
        0.0,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        0.0,
        f32::NAN,
        0.0,
    ] {
        b.extend_from_slice(&x.to_le_bytes());
    }
    b.extend_from_slice(&[0, 0]);
    let p = d.join("nan.stl");
    std::fs::write(&p, &b).unwrap();
    expect_input(read_stl(&p), &p, &["triangle 1", "non-finite"]);
    let p = obj(d, "mesh.3ds", "ply\n");
    expect_input(read_mesh(&p), &p, &[".obj", ".stl", ".ply"]);
    // PLY is read now: a header alone is refused as truncated
    let p = obj(d, "mesh.ply", "ply\n");
    expect_input(read_mesh(&p), &p, &["no `end_header`", "truncated"]);
}

// ---------------------------------------------------------------- resampling

/// Gaussian curvature of a uniform-parameter grid at interior vertex (i, j) by
/// central differences (first and second fundamental forms) — an estimate
/// independent of the jets.
fn fd_curvature(g: &Grid, i: usize, j: usize) -> f64 {
    let p = |a: usize, b: usize| g.at(a, b);
    let pu = (p(i + 1, j) - p(i - 1, j)) / 2.0;
    let pv = (p(i, j + 1) - p(i, j - 1)) / 2.0;
    let puu = p(i + 1, j) - 2.0 * p(i, j) + p(i - 1, j);
    let pvv = p(i, j + 1) - 2.0 * p(i, j) + p(i, j - 1);
    let puv = (p(i + 1, j + 1) - p(i + 1, j - 1) - p(i - 1, j + 1) + p(i - 1, j - 1)) / 4.0;
    let n = pu.cross(&pv).normalize();
    let (e, f, gg) = (pu.dot(&pu), pu.dot(&pv), pv.dot(&pv));
    let (l, m, nn) = (puu.dot(&n), puv.dot(&n), pvv.dot(&n));
    (l * nn - m * m) / (e * gg - f * f)
}

#[test]
fn sphere_panels_lie_on_the_sphere() {
    let s = SpherePiece::default();
    let path = samples_dir().join("sphere-piece.obj");
    let grid = read_obj_grid(&path).unwrap();
    assert_eq!((grid.rows, grid.cols), (97, 97));
    let panels = split_design_grid(&grid, 7, 5, 32, &path).unwrap();
    assert_eq!(panels.len(), 35);
    let mut worst_radial: f64 = 0.0;
    let mut worst_k: f64 = 0.0;
    let k_true = 1.0 / (s.radius * s.radius);
    for p in &panels {
        for q in &p.grid.pts {
            worst_radial = worst_radial.max(((q - s.center).norm() / s.radius - 1.0).abs());
        }
        for i in 1..31 {
            for j in 1..31 {
                let k = fd_curvature(&p.grid, i, j);
                worst_k = worst_k.max((k / k_true - 1.0).abs());
            }
        }
    }
    eprintln!(
        "sphere-piece (97x97 grid, 0.25 m) resampled 7x5 panels of 32x32: max radial error {worst_radial:.2e} relative, max finite-difference K error {:.3}%",
        100.0 * worst_k
    );
    assert!(worst_radial < 1e-6, "radial error {worst_radial:e}");
    assert!(worst_k < 5e-3, "K error {worst_k:e}");
}

#[test]
fn grid_surface_is_c2_and_interpolates() {
    let g = samples::sample_grid("wave-roof").unwrap();
    let s = GridSurface::new(g.clone());
    // interpolation
    let mut worst: f64 = 0.0;
    for i in (0..g.rows).step_by(7) {
        for j in (0..g.cols).step_by(5) {
            let u = i as f64 / (g.rows - 1) as f64;
            let v = j as f64 / (g.cols - 1) as f64;
            worst = worst.max((s.eval(u, v) - g.at(i, j)).norm());
        }
    }
    assert!(worst < 1e-10, "interpolation error {worst:e}");
    // position, first and second derivatives continuous across knots
    let h = 1e-9;
    let scale = [1.0, 40.0, 40.0, 1600.0, 1600.0, 1600.0];
    for k in [1usize, 37, 80, 159] {
        let u = k as f64 / 160.0;
        let v = 0.3;
        let a = s.eval_derivatives(u - h, v);
        let b = s.eval_derivatives(u + h, v);
        for o in 0..6 {
            let jump = (a[o] - b[o]).norm() / scale[o];
            assert!(jump < 1e-6, "knot {k}, derivative {o}: jump {jump:e}");
        }
    }
    // derivatives agree with finite differences of eval
    let (u, v) = (0.4123, 0.6789);
    let d = s.eval_derivatives(u, v);
    let e = 1e-6;
    let pu = (s.eval(u + e, v) - s.eval(u - e, v)) / (2.0 * e);
    let pv = (s.eval(u, v + e) - s.eval(u, v - e)) / (2.0 * e);
    assert!((pu - d[1]).norm() < 1e-5 * d[1].norm());
    assert!((pv - d[2]).norm() < 1e-5 * d[2].norm());
    assert!((s.eval(u, v) - d[0]).norm() < 1e-12);
    // the spline reproduces the analytic surface between grid points
    let w = WaveRoof::default();
    let mut worst: f64 = 0.0;
    for a in 0..200 {
        for b in 0..200 {
            let (u, v) = (a as f64 / 199.0, b as f64 / 199.0);
            worst = worst.max((s.eval(u, v) - w.eval(u, v)).norm());
        }
    }
    eprintln!("wave-roof spline vs analytic surface: max deviation {worst:.2e} m");
    assert!(worst < 1e-5, "spline deviation {worst:e} m");
}

// ---------------------------------------------------------------- split and groups

#[test]
fn wave_roof_splits_into_400_panels_with_closed_seams() {
    let path = samples_dir().join("wave-roof.obj");
    let grid = read_obj_grid(&path).unwrap();
    assert_eq!((grid.rows, grid.cols), (161, 161));
    let panels = split_design_grid(&grid, 20, 20, 32, &path).unwrap();
    assert_eq!(panels.len(), 400);
    assert_eq!(panels[0].id, "R01C01");
    assert_eq!(panels[2].id, "R01C03");
    assert_eq!(panels[20].id, "R02C01");
    assert_eq!(panels[399].id, "R20C20");
    assert_eq!((panels[45].row, panels[45].col), (Some(2), Some(5)));
    let mut ids: Vec<&str> = panels.iter().map(|p| p.id.as_str()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), 400);
    for p in &panels {
        assert_eq!((p.grid.rows, p.grid.cols), (32, 32));
    }
    // seams: shared boundary points are bit-identical
    for r in 0..20 {
        for c in 0..19 {
            let a = &panels[r * 20 + c].grid;
            let b = &panels[r * 20 + c + 1].grid;
            for i in 0..32 {
                assert_eq!(a.at(i, 31), b.at(i, 0));
            }
        }
    }
    for r in 0..19 {
        let a = &panels[r * 20 + 7].grid;
        let b = &panels[(r + 1) * 20 + 7].grid;
        for j in 0..32 {
            assert_eq!(a.at(31, j), b.at(0, j));
        }
    }
    // panel corners at the design grid's corners
    assert!((panels[0].grid.at(0, 0) - grid.at(0, 0)).norm() < 1e-12);
    assert!((panels[399].grid.at(31, 31) - grid.at(160, 160)).norm() < 1e-12);
    // a split not on grid lines (160 quads / 7 panels)
    let odd = split_design_grid(&grid, 7, 3, 16, &path).unwrap();
    let w = WaveRoof::default();
    let q = odd[10].grid.at(5, 9);
    let foot = SurfaceIndex::from_grid(&samples::sample_grid("wave-roof").unwrap()).closest(&q);
    assert!(foot.distance < 1e-3);
    let (u, v) = (q.x / w.size, q.y / w.size);
    assert!((w.eval(u, v).z - q.z).abs() < 1e-6);
}

#[test]
fn wave_roof_has_all_three_curvature_kinds_and_gentle_radii() {
    let w = WaveRoof::default();
    let mut k_max: f64 = 0.0;
    for a in 0..=400 {
        for b in 0..=400 {
            let (k1, k2) = w.principal_curvatures(a as f64 / 400.0, b as f64 / 400.0);
            k_max = k_max.max(k1.abs()).max(k2.abs());
        }
    }
    eprintln!("wave-roof: smallest curvature radius {:.2} m", 1.0 / k_max);
    assert!(1.0 / k_max >= 15.0);
    // panel-centre K over a 20 x 20 split; |K|·area < 1e-3 counts as flat here
    let (mut pos, mut neg, mut flat) = (0, 0, 0);
    for r in 0..20 {
        for c in 0..20 {
            let k = w
                .gaussian_curvature((r as f64 + 0.5) / 20.0, (c as f64 + 0.5) / 20.0)
                .unwrap();
            if k.abs() * 4.0 < 1e-3 {
                flat += 1;
            } else if k > 0.0 {
                pos += 1;
            } else {
                neg += 1;
            }
        }
    }
    eprintln!("wave-roof 20x20 panels by centre K: {pos} K>0, {neg} K<0, {flat} flat");
    assert!(pos >= 40 && neg >= 40 && flat >= 40, "{pos} {neg} {flat}");
}

#[test]
fn split_grid_on_an_analytic_surface() {
    let s = SpherePiece::default();
    let panels = split_grid(&s, 2, 3, 5);
    assert_eq!(panels.len(), 6);
    assert_eq!(
        panels.iter().map(|p| p.id.as_str()).collect::<Vec<_>>(),
        ["R01C01", "R01C02", "R01C03", "R02C01", "R02C02", "R02C03"]
    );
    // panel (1, 2) covers u in [1/2, 1], v in [2/3, 1]
    assert!((panels[5].grid.at(0, 0) - s.eval(0.5, 2.0 / 3.0)).norm() < 1e-12);
    assert!((panels[5].grid.at(4, 4) - s.eval(1.0, 1.0)).norm() < 1e-12);
    assert!((panels[5].grid.at(2, 2) - s.eval(0.75, 5.0 / 6.0)).norm() < 1e-12);
}

#[test]
fn groups_round_trip() {
    let d = tmp();
    let s = samples::surface("dome").unwrap();
    let panels = split_grid(s.as_ref(), 3, 4, 9);
    let groups: Vec<(String, Grid)> = panels
        .iter()
        .map(|p| (p.id.clone(), p.grid.clone()))
        .collect();
    let path = d.path().join("groups.obj");
    write_obj_groups(
        &path,
        &groups,
        &ObjWriteOptions {
            digits: 17,
            ..Default::default()
        },
    )
    .unwrap();
    let mesh = read_obj(&path).unwrap();
    assert_eq!(mesh.groups.len(), 12);
    assert_eq!(mesh.faces.len(), 12 * 64);
    // seams welded: the used vertices form one 25 x 33 grid
    let mut used: Vec<usize> = mesh.faces.iter().flatten().copied().collect();
    used.sort();
    used.dedup();
    assert_eq!(used.len(), 25 * 33);
    let back = split_groups(&mesh, &path, 9).unwrap();
    assert_eq!(back.len(), 12);
    for (a, b) in panels.iter().zip(&back) {
        assert_eq!(a.id, b.id);
        assert_eq!((b.row, b.col), (None, None));
        let err = a
            .grid
            .pts
            .iter()
            .zip(&b.grid.pts)
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max);
        assert!(err < 1e-12, "{}: {err:e}", a.id);
    }
    // the welded whole is one grid too
    let whole = detect_grid(&mesh, &path).unwrap();
    assert_eq!(whole.pts.len(), 25 * 33);
    // finer resampling of each group stays on the dome (within the spline error)
    let fine = split_groups(&mesh, &path, 32).unwrap();
    let dome = samples::Dome::default();
    let mut worst: f64 = 0.0;
    for p in &fine {
        for q in &p.grid.pts {
            let z = dome.rise - q.x * q.x / (2.0 * dome.r_x) - q.y * q.y / (2.0 * dome.r_y);
            worst = worst.max((z - q.z).abs());
        }
    }
    eprintln!("dome groups of 9x9 resampled to 32x32: max height error {worst:.2e} m");
    assert!(worst < 1e-3);
    // a group that is no grid (a corner quad missing) but a disk is mapped
    // harmonically onto the square and resampled on the dome
    let mut notched = mesh.clone();
    notched.groups[5].1.pop().unwrap();
    let p = d.path().join("bad.obj");
    let back = split_groups(&notched, &p, 9).unwrap();
    let worst = back[5]
        .grid
        .pts
        .iter()
        .map(|q| {
            (dome.rise - q.x * q.x / (2.0 * dome.r_x) - q.y * q.y / (2.0 * dome.r_y) - q.z).abs()
        })
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "{worst}");
    // a group with a hole is refused by name
    let mut bad = mesh.clone();
    bad.groups[5].1.remove(27);
    expect_input(
        split_groups(&bad, &p, 9),
        &p,
        &["group `R02C02`", "disk", "holes"],
    );
    let mut badname = mesh.clone();
    badname.groups[0].0 = "a/b".into();
    expect_input(
        split_groups(&badname, &p, 9),
        &p,
        &["group `a/b`", "rename"],
    );
}

#[test]
fn obj_groups_are_kept_and_merged_by_name() {
    let d = tmp();
    let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nv 3 0 0\nv 3 1 0\n\
                f 1 2 3 4\ng A\nf 2 5 6 3\no B\nusemtl steel\nf 5 7 8 6\ng A\nf 4 3 7\n";
    let p = obj(d.path(), "g.obj", text);
    let m = read_obj(&p).unwrap();
    let names: Vec<&str> = m.groups.iter().map(|g| g.0.as_str()).collect();
    assert_eq!(names, ["default", "A", "B"]);
    assert_eq!(m.groups[1].1, vec![1, 3]);
    assert_eq!(m.groups[2].1, vec![2]);
    assert_eq!(m.faces[3], vec![3, 2, 6]);
    assert_eq!(m.faces[2], vec![4, 6, 7, 5]);
    let t = read_mesh(&p).unwrap();
    assert_eq!(t.triangles.len(), 2 + 2 + 2 + 1);
    assert!((t.area() - 3.5).abs() < 1e-12);
}

// ---------------------------------------------------------------- samples

#[test]
fn committed_samples_match_the_generator() {
    for info in samples::list() {
        let path = samples_dir().join(format!("{}.obj", info.name));
        let size = std::fs::metadata(&path).unwrap().len();
        assert!(size < 2_000_000, "{}: {size} bytes", info.name);
        let g = read_obj_grid(&path).unwrap();
        let want = samples::sample_grid(info.name).unwrap();
        assert_eq!((g.rows, g.cols), (want.rows, want.cols), "{}", info.name);
        let err = g
            .pts
            .iter()
            .zip(&want.pts)
            .map(|(p, q)| (p - q).norm() / q.norm().max(1.0))
            .fold(0.0, f64::max);
        assert!(err < 1e-8, "{}: {err:e}", info.name);
    }
}

#[test]
fn samples_have_their_curvature_sign() {
    // exact K over each sample, and a finite-difference check on the grid
    for (name, sign) in [
        ("dome", 1.0),
        ("hypar", -1.0),
        ("vault", 0.0),
        ("sphere-piece", 1.0),
        ("pseudosphere-piece", -1.0),
        ("helicoid-catenoid", -1.0),
    ] {
        let s = samples::surface(name).unwrap();
        let g = samples::sample_grid(name).unwrap();
        for &(a, b) in &[(0.5, 0.5), (0.1, 0.2), (0.9, 0.7), (0.3, 0.95)] {
            let k = s.gaussian_curvature(a, b).unwrap();
            let i = ((a * (g.rows - 1) as f64).round() as usize).clamp(1, g.rows - 2);
            let j = ((b * (g.cols - 1) as f64).round() as usize).clamp(1, g.cols - 2);
            let kg = s
                .gaussian_curvature(
                    i as f64 / (g.rows - 1) as f64,
                    j as f64 / (g.cols - 1) as f64,
                )
                .unwrap();
            let kfd = fd_curvature(&g, i, j);
            if sign == 0.0 {
                assert!(k.abs() < 1e-15 && kfd.abs() < 1e-9, "{name}: {kfd}");
            } else {
                assert!(k * sign > 0.0, "{name}: K = {k}");
                assert!((kfd / kg - 1.0).abs() < 1e-2, "{name}: fd {kfd} vs {kg}");
            }
        }
    }
    let p = samples::PseudospherePiece::default();
    let g = samples::sample_grid("pseudosphere-piece").unwrap();
    let k = fd_curvature(&g, 60, 40);
    assert!(
        (k * p.a * p.a + 1.0).abs() < 1e-3,
        "pseudosphere K a² = {}",
        k * p.a * p.a
    );
}

#[test]
fn sample_cli_lists_writes_and_refuses() {
    let exe = env!("CARGO_BIN_EXE_isopanel");
    let out = std::process::Command::new(exe)
        .args(["sample", "--list"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for n in samples::names() {
        assert!(
            text.lines().any(|l| l.starts_with(n)),
            "{n} missing from --list"
        );
    }
    assert_eq!(text.lines().count(), 7);
    let d = tmp();
    let p = d.path().join("v.obj");
    let out = std::process::Command::new(exe)
        .args(["sample", "vault", "-o"])
        .arg(&p)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(read_obj_grid(&p).unwrap().pts.len(), 121 * 101);
    let out = std::process::Command::new(exe)
        .args(["sample", "spere-piece", "-o"])
        .arg(d.path().join("x.obj"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("unknown sample `spere-piece`")
            && err.contains("sphere-piece, pseudosphere-piece")
    );
    assert!(!d.path().join("x.obj").exists());
}

#[test]
fn write_obj_grid_is_readable_with_nine_digits() {
    let d = tmp();
    let g = samples::sample_grid("pseudosphere-piece").unwrap();
    let p = d.path().join("p.obj");
    write_obj_grid(&p, &g).unwrap();
    let h = read_obj_grid(&p).unwrap();
    let err = g
        .pts
        .iter()
        .zip(&h.pts)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(err < 1e-7 && err > 0.0);
    // an unwritable destination is an output error, and leaves nothing behind
    let bad = d.path().join("no/such/dir/p.obj");
    assert!(matches!(
        write_obj_grid(&bad, &g),
        Err(Error::Output { .. })
    ));
}
