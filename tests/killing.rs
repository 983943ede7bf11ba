//! Near-Killing vector fields (paper §3.2): the number of eigenvalues of K
//! (7) far below the rest is dim 𝒦 — three on constant-curvature pieces,
//! one on a surface of revolution with non-constant K, none on a generic
//! freeform — and the sparse shift-invert eigenpairs match a dense oracle.

use isopanel::isometry::killing::{
    dense_smallest_eigenpairs, killing_fields, killing_matrix, smallest_eigenpairs, KillingFields,
    KillingOptions, Tangency,
};
use isopanel::mesh::Grid;
use isopanel::Vec3;

/// Parameter lines skewed against meridians and parallels, so no grid
/// polyline follows a symmetry direction.
fn skew(u: f64, v: f64) -> (f64, f64) {
    (u + 0.3 * v, v - 0.25 * u)
}

fn sphere_piece(n: usize) -> Grid {
    Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
        let (a, b) = skew(u, v);
        let (th, ph) = (0.7 + 0.8 * a, 0.9 * b);
        Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
    })
}

/// Unit pseudosphere: meridian r = sech t, y = t − tanh t, about the y axis.
fn pseudosphere_piece(n: usize) -> Grid {
    Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
        let (a, b) = skew(u, v);
        let (t, ph) = (0.4 + a, 1.2 * b);
        let r = 1.0 / t.cosh();
        Vec3::new(r * ph.cos(), t - t.tanh(), r * ph.sin())
    })
}

/// Surface of revolution about the y axis, radius r(y) = 1 + 0.3 cos 2.5y:
/// K changes sign along the meridian (positive at y = 0, negative at |y| > 0.63).
fn revolution_piece(n: usize) -> Grid {
    Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
        let (a, b) = skew(u, v);
        let (y, ph) = (-0.6 + 1.2 * a, 1.2 * b);
        let r = 1.0 + 0.3 * (2.5 * y).cos();
        Vec3::new(r * ph.cos(), y, r * ph.sin())
    })
}

/// Unit tangent of the parallel circle through p (rotation about the y axis).
fn parallel_direction(p: &Vec3) -> Vec3 {
    Vec3::new(-p.z, 0.0, p.x).normalize()
}

fn freeform(n: usize) -> Grid {
    Grid::from_fn(n, n, (-1.0, 1.0), (-1.0, 1.0), |x, y| {
        let z = 0.5 * (2.1 * x + 0.3).sin() * (1.9 * y).cos()
            + 0.3 * x * y * y
            + 0.2 * (3.0 * x * y).sin();
        Vec3::new(x, y, z)
    })
}

fn show(name: &str, k: &KillingFields) {
    println!(
        "{name}: eigenvalues {:?}, gaps {:?}, dim {}",
        k.eigenvalues
            .iter()
            .map(|x| format!("{x:.3e}"))
            .collect::<Vec<_>>(),
        k.gaps.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>(),
        k.dimension
    );
}

/// Largest angle (degrees) between field `w` and the parallels at interior vertices.
fn worst_parallel_angle(g: &Grid, w: &[Vec3]) -> (f64, f64) {
    let (mut worst, mut sum, mut cnt) = (0.0f64, 0.0, 0.0);
    for (i, wi) in w.iter().enumerate() {
        if g.is_boundary(i) {
            continue;
        }
        let t = parallel_direction(&g.pts[i]);
        let a = (wi.dot(&t).abs() / wi.norm()).min(1.0).acos().to_degrees();
        worst = worst.max(a);
        sum += a;
        cnt += 1.0;
    }
    (worst, sum / cnt)
}

#[test]
fn sphere_piece_has_three_killing_fields() {
    let k = killing_fields(&sphere_piece(32), &KillingOptions::default()).unwrap();
    show("sphere piece", &k);
    let e = &k.eigenvalues;
    assert!(e[3] / e[2] > 100.0, "ω4/ω3 = {}", e[3] / e[2]);
    assert!(
        e[2] / e[0] < 100.0,
        "the three small eigenvalues belong together"
    );
    assert_eq!(k.dimension, 3);
}

#[test]
fn pseudosphere_piece_has_three_killing_fields() {
    let k = killing_fields(&pseudosphere_piece(32), &KillingOptions::default()).unwrap();
    show("pseudosphere piece", &k);
    let e = &k.eigenvalues;
    assert!(e[3] / e[2] > 100.0, "ω4/ω3 = {}", e[3] / e[2]);
    assert!(e[2] / e[0] < 100.0);
    assert_eq!(k.dimension, 3);
}

#[test]
fn surface_of_revolution_has_exactly_one_killing_field_along_the_parallels() {
    let g = revolution_piece(32);
    let k = killing_fields(&g, &KillingOptions::default()).unwrap();
    show("surface of revolution", &k);
    let e = &k.eigenvalues;
    assert!(e[1] / e[0] > 100.0, "ω2/ω1 = {}", e[1] / e[0]);
    assert_eq!(k.dimension, 1);
    // K is constant along the parallels, so they are the K-isolines
    let (worst, mean) = worst_parallel_angle(&g, &k.fields[0]);
    println!("angle to the parallels: max {worst:.4}°, mean {mean:.4}°");
    assert!(worst < 2.0, "Killing field off the parallels by {worst}°");
}

/// A developable piece (K = 0 is constant): three Killing fields, one of them
/// (the translation along the axis) exactly zero on this axis-aligned grid —
/// the gap must be read from the rounding floor, not from 0.
#[test]
fn cylinder_piece_has_three_killing_fields() {
    let g = Grid::from_fn(32, 32, (0.0, 1.5), (-0.7, 0.7), |x, th| {
        Vec3::new(x, th.sin(), 1.0 - th.cos())
    });
    let k = killing_fields(&g, &KillingOptions::default()).unwrap();
    show("cylinder piece", &k);
    println!("noise floor {:.3e}", k.noise_floor);
    assert!(k.eigenvalues[0] <= k.noise_floor);
    assert!(k.eigenvalues[3] / k.eigenvalues[2].max(k.noise_floor) > 100.0);
    assert_eq!(k.dimension, 3);
}

#[test]
fn generic_freeform_has_no_killing_field() {
    let k = killing_fields(&freeform(32), &KillingOptions::default()).unwrap();
    show("freeform", &k);
    assert_eq!(k.dimension, 0);
    let worst_gap = k.gaps.iter().take(3).fold(0.0f64, |m, &g| m.max(g));
    assert!(worst_gap < 10.0, "unexpected gap {worst_gap}");
}

fn cylinder_piece(n: usize) -> Grid {
    Grid::from_fn(n, n, (0.0, 1.0), (-1.2, 1.2), |x, th| {
        Vec3::new(x, th.sin(), 1.0 - th.cos())
    })
}

/// The fairness weight scales with the resolution (module docs), so the
/// same surfaces get the same dimension on coarse and fine grids.
#[test]
fn dimension_does_not_depend_on_resolution() {
    for n in [12, 48] {
        let cases: [(&str, Grid, usize); 5] = [
            ("sphere", sphere_piece(n), 3),
            ("pseudosphere", pseudosphere_piece(n), 3),
            ("cylinder", cylinder_piece(n), 3),
            ("revolution", revolution_piece(n), 1),
            ("freeform", freeform(n), 0),
        ];
        for (name, g, dim) in cases {
            let k = killing_fields(&g, &KillingOptions::default()).unwrap();
            show(&format!("{n}×{n} {name}"), &k);
            assert_eq!(k.dimension, dim, "{n}×{n} {name}");
        }
    }
}

#[test]
fn face_tangency_is_more_accurate_than_vertex_normals() {
    let g = revolution_piece(32);
    let face = killing_fields(&g, &KillingOptions::default()).unwrap();
    let vertex = killing_fields(
        &g,
        &KillingOptions {
            tangency: Tangency::Vertex,
            ..Default::default()
        },
    )
    .unwrap();
    show("revolution, vertex normals", &vertex);
    let (af, _) = worst_parallel_angle(&g, &face.fields[0]);
    let (av, mv) = worst_parallel_angle(&g, &vertex.fields[0]);
    println!("max angle to parallels: face form {af:.4}°, vertex form {av:.4}° (mean {mv:.4}°)");
    assert_eq!(vertex.dimension, 1);
    assert!(af < av / 10.0);
    // the vertex form still separates the sphere's three fields
    let s = killing_fields(
        &sphere_piece(32),
        &KillingOptions {
            tangency: Tangency::Vertex,
            ..Default::default()
        },
    )
    .unwrap();
    show("sphere, vertex normals", &s);
    assert_eq!(s.dimension, 3);
}

#[test]
fn eigenvalues_do_not_depend_on_model_units() {
    let g = revolution_piece(20);
    let moved = g.map(|p| p * 250.0 + Vec3::new(1e3, -40.0, 7.0));
    let o = KillingOptions::default();
    let (a, b) = (
        killing_fields(&g, &o).unwrap(),
        killing_fields(&moved, &o).unwrap(),
    );
    for (x, y) in a.eigenvalues.iter().zip(&b.eigenvalues) {
        assert!((x - y).abs() <= 1e-6 * y.abs().max(1e-12), "{x} vs {y}");
    }
}

/// Largest principal-angle sine between the spans of two orthonormal sets.
fn subspace_distance(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let mut worst = 0.0f64;
    for u in a {
        let mut p = vec![0.0; u.len()];
        for v in b {
            let d: f64 = u.iter().zip(v).map(|(x, y)| x * y).sum();
            p.iter_mut().zip(v).for_each(|(x, y)| *x += d * y);
        }
        let r: f64 = u.iter().zip(&p).map(|(x, y)| (x - y) * (x - y)).sum();
        worst = worst.max(r.sqrt());
    }
    worst
}

#[test]
fn sparse_eigenpairs_match_dense_oracle() {
    for (name, g) in [
        ("sphere", sphere_piece(12)),
        ("revolution", revolution_piece(12)),
        ("freeform", freeform(12)),
    ] {
        let gn = g.normalized(&g.normalization());
        let k = killing_matrix(&gn, &KillingOptions::default());
        assert_eq!(k.nrows(), 432);
        let s = smallest_eigenpairs(&k, 6, None).unwrap();
        let d = dense_smallest_eigenpairs(&k, 7).unwrap();
        let scale = d.values[6];
        let mut worst_val = 0.0f64;
        for i in 0..6 {
            worst_val = worst_val.max((s.values[i] - d.values[i]).abs() / scale);
        }
        // compare eigenvectors through the spans of eigenvalue clusters:
        // eigenvalues closer than 1e-3·ω7 form one cluster (an individual
        // vector is only determined to ~eps·‖K‖/gap, in the oracle too)
        let split = |a: f64, b: f64| b - a > 1e-3 * scale;
        let mut worst_vec = 0.0f64;
        let mut start = 0;
        for i in 1..=6 {
            if i == 6 || split(d.values[i - 1], d.values[i]) {
                let end = i;
                if end < 6 || split(d.values[5], d.values[6]) {
                    worst_vec = worst_vec.max(subspace_distance(
                        &s.vectors[start..end],
                        &d.vectors[start..end],
                    ));
                }
                start = i;
            }
        }
        println!(
            "{name}: sparse {:?} dense {:?}; max |Δω|/ω7 = {worst_val:.2e}, max subspace distance {worst_vec:.2e}",
            s.values.iter().map(|x| format!("{x:.6e}")).collect::<Vec<_>>(),
            d.values[..6].iter().map(|x| format!("{x:.6e}")).collect::<Vec<_>>()
        );
        assert!(worst_val < 1e-9);
        assert!(worst_vec < 1e-5);
    }
}

// ---- CLI: `isopanel killing MESH.obj [--count N] [-o DIR]` ----

fn isopanel(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_isopanel"))
        .args(args)
        .output()
        .expect("run isopanel")
}

#[test]
fn cli_killing_writes_json_and_vtk() {
    let dir = tempfile::tempdir().unwrap();
    // a sphere piece in model units (radius 5 m), as a quad-grid OBJ
    let g = sphere_piece(20).map(|p| p * 5.0 + Vec3::new(10.0, 0.0, 3.0));
    let obj = dir.path().join("sphere.obj");
    isopanel::mesh::io::write_obj_grid(&obj, &g).unwrap();
    let out = dir.path().join("out");
    let r = isopanel(&[
        "killing",
        obj.to_str().unwrap(),
        "--count",
        "5",
        "-o",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    println!("{stdout}{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(r.status.code(), Some(0));
    assert!(stdout.contains("estimated dim 𝒦 = 3"));

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("killing.json")).unwrap()).unwrap();
    assert_eq!(json["dimension"], 3);
    assert_eq!(json["rows"], 20);
    let ev: Vec<f64> = json["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(ev.len(), 5);
    assert!(ev[3] / ev[2] > 100.0);
    // the same numbers as the library (OBJ written with 9 digits)
    let lib = killing_fields(
        &g,
        &KillingOptions {
            count: 5,
            ..Default::default()
        },
    )
    .unwrap();
    for (a, b) in ev.iter().zip(&lib.eigenvalues) {
        assert!((a - b).abs() < 1e-3 * lib.eigenvalues[4], "{a} vs {b}");
    }
    let fields = json["fields"].as_array().unwrap();
    assert_eq!(fields.len(), 5);
    for f in fields {
        let f = f.as_array().unwrap();
        assert_eq!(f.len(), 400);
        let norm2: f64 = f
            .iter()
            .flat_map(|w| {
                w.as_array()
                    .unwrap()
                    .iter()
                    .map(|c| c.as_f64().unwrap().powi(2))
            })
            .sum();
        assert!(
            (norm2 - 1.0).abs() < 1e-9,
            "fields are unit vectors in R^3|V|"
        );
    }
    let vtk = std::fs::read_to_string(out.join("killing.vtk")).unwrap();
    assert!(vtk.starts_with("# vtk DataFile Version 3.0\n"));
    assert!(vtk.contains("DATASET POLYDATA\nPOINTS 400 double\n"));
    assert!(vtk.contains("POLYGONS 361 1805\n"));
    assert!(vtk.contains("POINT_DATA 400\n"));
    for k in 1..=5 {
        assert!(vtk.contains(&format!("VECTORS killing_{k} double\n")));
    }
    assert_eq!(vtk.lines().count(), 5 + 400 + 1 + 361 + 1 + 5 * 401);
}

#[test]
fn cli_killing_refuses_meshes_that_are_not_quad_grids() {
    let dir = tempfile::tempdir().unwrap();
    let tri = dir.path().join("tri.obj");
    std::fs::write(
        &tri,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4\nf 1 4 3\n",
    )
    .unwrap();
    let r = isopanel(&[
        "killing",
        tri.to_str().unwrap(),
        "-o",
        dir.path().to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("{err}");
    assert_eq!(r.status.code(), Some(2));
    assert!(err.contains("tri.obj") && err.contains("quads"));
    assert!(!dir.path().join("killing.json").exists());
    let r = isopanel(&["killing", tri.to_str().unwrap(), "--count", "1"]);
    assert_eq!(r.status.code(), Some(2));
    let stl = dir.path().join("x.stl");
    std::fs::write(&stl, "solid x\nendsolid x\n").unwrap();
    let r = isopanel(&["killing", stl.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("quad-grid OBJ"));
}
