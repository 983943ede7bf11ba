//! Fabrication outputs checked in Rust: mold solids are closed 2-manifolds
//! with outward normals and exact top surfaces; cut files are deterministic;
//! flattening of developable panels is exact; outline offsets keep their
//! distance.

use isopanel::fabricate::mold_stl::{
    pseudosphere_mold_with, sphere_mold, sphere_mold_with, CapSize, MoldSolid, PanelSide, Solid,
};
use isopanel::Vec3;

/// Read the STL bytes back with stl_io (which merges vertices by position)
/// and run its own hole / orientation / zero-area validation.
fn stl_roundtrip_valid(s: &Solid) {
    let bytes = s.stl_bytes();
    assert_eq!(bytes.len(), 84 + 50 * s.triangles.len());
    let mesh = stl_io::read_stl(&mut std::io::Cursor::new(bytes)).unwrap();
    assert_eq!(mesh.faces.len(), s.triangles.len());
    assert_eq!(
        mesh.vertices.len(),
        s.vertices.len(),
        "f32 rounding merged vertices"
    );
    mesh.validate().unwrap();
}

fn min_z(s: &Solid) -> f64 {
    s.vertices.iter().map(|p| p.z).fold(f64::INFINITY, f64::min)
}

/// Largest depth of a top triangle below the sphere of radius `r` about `c`:
/// `r − dist(c, plane)` bounds the gap between the facet and the sphere.
fn sphere_sag(m: &MoldSolid, c: &Vec3, r: f64) -> f64 {
    let s = &m.solid;
    s.triangles
        .iter()
        .filter(|t| t.iter().all(|&k| k < m.top_vertices))
        .map(|t| {
            let [a, b, d] = t.map(|k| s.vertices[k]);
            let n = (b - a).cross(&(d - a)).normalize();
            r - (a - c).dot(&n).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn sphere_molds_closed_exact_and_finely_faceted() {
    let (radius, offset, base) = (1500.0, 3.0, 12.0);
    for convex in [true, false] {
        let m = sphere_mold(
            radius,
            CapSize::FootprintRadius(400.0),
            offset,
            convex,
            base,
        )
        .unwrap();
        let s = &m.solid;
        s.check_closed().unwrap();
        stl_roundtrip_valid(s);
        assert_eq!(min_z(s), 0.0);
        let rm = if convex {
            radius - offset
        } else {
            radius + offset
        };
        // Centre of the sphere in STL coordinates.
        let c = m.placement.translation.vector;
        let mut worst = 0.0f64;
        for p in &s.vertices[..m.top_vertices] {
            worst = worst.max(((p - c).norm() - rm).abs());
        }
        assert!(worst < 1e-9, "top vertex off the sphere by {worst} mm");
        let sag = sphere_sag(&m, &c, rm);
        assert!(sag < 0.01, "faceting {sag} mm");
        assert!(sag > 1e-4, "faceting {sag} mm: far finer than needed");
        // Lowest top point sits at the base thickness, the rim's footprint radius is 400.
        let top_min = s.vertices[..m.top_vertices]
            .iter()
            .map(|p| p.z)
            .fold(f64::INFINITY, f64::min);
        assert!((top_min - base).abs() < 1e-9);
        let rim = s.vertices[m.top_vertices - 1];
        assert!(((rim - c).xy().norm() - 400.0).abs() < 1e-9);
        // Volume: a cylinder of the footprint plus the cap segment (dome) or
        // minus the bowl's hollow; the faceted solid is within the sag of it.
        let rho = 400.0f64;
        let hc = rm - (rm * rm - rho * rho).sqrt();
        let cap = std::f64::consts::PI * hc * hc * (3.0 * rm - hc) / 3.0;
        let cyl = std::f64::consts::PI * rho * rho * (base + hc);
        let exact = if convex {
            cyl - std::f64::consts::PI * rho * rho * hc + cap
        } else {
            cyl - cap
        };
        let v = s.signed_volume();
        assert!(v > 0.0);
        assert!(
            (v - exact).abs() < 0.01 * std::f64::consts::PI * rho * rho,
            "volume {v} vs {exact}"
        );
        println!(
            "sphere convex={convex}: {} triangles, resolution {:?}, sag {sag:.5} mm, volume {v:.0} vs {exact:.0} mm³",
            s.triangles.len(),
            m.resolution
        );
    }
}

#[test]
fn sphere_mold_bytes_are_deterministic_and_sag_tracks_tolerance() {
    let a = sphere_mold(800.0, CapSize::HalfAngle(0.2), 2.0, true, 8.0).unwrap();
    let b = sphere_mold(800.0, CapSize::HalfAngle(0.2), 2.0, true, 8.0).unwrap();
    assert_eq!(a.solid.stl_bytes(), b.solid.stl_bytes());
    let coarse = sphere_mold_with(800.0, CapSize::HalfAngle(0.2), 2.0, true, 8.0, 0.1).unwrap();
    let c = coarse.placement.translation.vector;
    let sag = sphere_sag(&coarse, &c, 798.0);
    assert!(sag < 0.1 && sag > 0.01, "sag {sag} for tolerance 0.1");
}

/// Distance from a point (canonical coordinates) to the pseudosphere of scale
/// `a`, and the sign of the side (+ away from the axis), by a dense search and
/// golden-section refinement on the tractrix in the point's meridian plane.
fn pseudosphere_distance(a: f64, q: &Vec3, t_lo: f64, t_hi: f64) -> f64 {
    let rho = (q.x * q.x + q.z * q.z).sqrt();
    let f = |t: f64| {
        let (r, y) = (a / t.cosh(), a * (t - t.tanh()));
        ((r - rho).powi(2) + (y - q.y).powi(2)).sqrt()
    };
    let n = 400;
    let mut best = (f64::INFINITY, t_lo);
    for k in 0..=n {
        let t = t_lo + (t_hi - t_lo) * k as f64 / n as f64;
        let v = f(t);
        if v < best.0 {
            best = (v, t);
        }
    }
    let h = (t_hi - t_lo) / n as f64;
    let (mut lo, mut hi) = ((best.1 - h).max(1e-9), best.1 + h);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..100 {
        let (m1, m2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if f(m1) < f(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let t = 0.5 * (lo + hi);
    // Side: outward normal of the meridian (tanh t, sech t) in (ρ, y).
    let (r, y) = (a / t.cosh(), a * (t - t.tanh()));
    let side = (rho - r) * t.tanh() + (q.y - y) / t.cosh();
    f(t) * side.signum()
}

#[test]
fn pseudosphere_mold_closed_exact_and_finely_faceted() {
    let (a, t, hw, offset, base) = (1200.0, [0.6, 1.4], 0.35, 2.5, 10.0);
    for side in [PanelSide::Outside, PanelSide::Inside] {
        let m = pseudosphere_mold_with(a, t, hw, offset, side, base, 0.01).unwrap();
        let s = &m.solid;
        s.check_closed().unwrap();
        stl_roundtrip_valid(s);
        assert_eq!(min_z(s), 0.0);
        assert!(s.signed_volume() > 0.0);
        let inv = m.placement.inverse();
        // Milled surface is offset away from the panel: inside for an outside panel.
        let expect = match side {
            PanelSide::Outside => -offset,
            PanelSide::Inside => offset,
        };
        let mut worst_vertex = 0.0f64;
        for p in &s.vertices[..m.top_vertices] {
            let q = inv * nalgebra::Point3::from(*p);
            let d = pseudosphere_distance(a, &q.coords, 0.3, 1.8);
            worst_vertex = worst_vertex.max((d - expect).abs());
        }
        assert!(
            worst_vertex < 1e-6,
            "top vertex off the offset pseudosphere by {worst_vertex} mm"
        );
        // Faceting: centroids and edge midpoints of top triangles, sampled.
        let mut sag = 0.0f64;
        for tri in s
            .triangles
            .iter()
            .filter(|t| t.iter().all(|&k| k < m.top_vertices))
            .step_by(37)
        {
            let [p0, p1, p2] = tri.map(|k| s.vertices[k]);
            for x in [
                (p0 + p1 + p2) / 3.0,
                (p0 + p1) / 2.0,
                (p1 + p2) / 2.0,
                (p0 + p2) / 2.0,
            ] {
                let q = inv * nalgebra::Point3::from(x);
                let d = pseudosphere_distance(a, &q.coords, 0.3, 1.8);
                sag = sag.max((d - expect).abs());
            }
        }
        assert!(sag < 0.01, "faceting {sag} mm");
        // Mean normal up: the top triangles' area-weighted normal is +z.
        let mut n = Vec3::zeros();
        for tri in s
            .triangles
            .iter()
            .filter(|t| t.iter().all(|&k| k < m.top_vertices))
        {
            let [p0, p1, p2] = tri.map(|k| s.vertices[k]);
            n += (p1 - p0).cross(&(p2 - p0));
        }
        let n = n.normalize();
        assert!(n.z > 0.99, "mean top normal {n:?}");
        println!(
            "pseudosphere {side:?}: {} triangles, resolution {:?}, vertex error {worst_vertex:.2e} mm, sag {sag:.5} mm",
            s.triangles.len(),
            m.resolution
        );
    }
}

// ---------------------------------------------------------------- flattening

use isopanel::fabricate::flatten::{flatten, offset_outline, signed_area, FlattenOptions};
use isopanel::mesh::Grid;

/// Max relative difference between corresponding edge lengths of two grids.
fn edge_len_err(a: &Grid, b: &Grid) -> f64 {
    a.edges()
        .iter()
        .map(|&(i, j)| {
            let l = (a.pts[i] - a.pts[j]).norm();
            ((b.pts[i] - b.pts[j]).norm() - l).abs() / l
        })
        .fold(0.0, f64::max)
}

/// Discretely developable panels — one grid direction along the rulings, so
/// every face is planar and the angles around each interior vertex sum to
/// 2π — sampled with deliberately uneven spacing: a cone piece and a cylinder
/// with a wavy cross-section (mm sizes). Their flattening must reproduce every
/// edge length and face diagonal.
#[test]
fn flattening_of_developable_panels_is_exact() {
    let cone = Grid::from_fn(32, 32, (0.0, 1.0), (0.0, 1.0), |u, v| {
        // apex at the origin, half-angle 35°; rulings are v = const
        let (s, th) = (1.0 + 0.8 * u + 0.1 * u * v, 1.2 * v + 0.3 * v * v);
        let a = 35f64.to_radians();
        Vec3::new(s * a.sin() * th.cos(), s * a.sin() * th.sin(), s * a.cos())
    });
    let wavy = Grid::from_fn(24, 40, (0.0, 1.0), (0.0, 1.0), |u, v| {
        // rulings along y at x = x(v); y may vary freely along them
        let x = 1200.0 * v + 40.0 * (3.0 * v).sin();
        let y = 800.0 * u + 100.0 * v * v + 30.0 * (2.0 * u + v).sin();
        Vec3::new(x, y, 150.0 * (x / 300.0).sin())
    });
    for (name, g) in [("cone", cone), ("wavy cylinder", wavy)] {
        let f = flatten(&g, &FlattenOptions::default()).unwrap();
        let e = edge_len_err(&g, &f.flat);
        println!(
            "{name}: L-err {:.2e}, max edge err {e:.2e}, diag err {:.2e}, {} iterations",
            f.l_err, f.diag_err, f.report.iterations
        );
        assert!(f.flat.pts.iter().all(|p| p.z == 0.0));
        assert!(f.l_err < 1e-9, "{name}: L-err {}", f.l_err);
        assert!(e < 1e-8, "{name}: edge err {e}");
        assert!(f.diag_err < 1e-8, "{name}: diagonal err {}", f.diag_err);
        assert!((f.edge_err_max - e).abs() < 1e-12);
    }
}

/// A non-developable panel (a piece of a sphere of radius 3 m, 0.8 m across,
/// in mm): the flattening is a compromise, far better than projecting.
#[test]
fn flattening_of_a_sphere_piece_beats_projection() {
    let r = 3000.0;
    let g = Grid::from_fn(32, 32, (-0.13, 0.13), (-0.13, 0.13), |u, v| {
        Vec3::new(r * u.sin() * v.cos(), r * v.sin(), r * u.cos() * v.cos())
    });
    let f = flatten(&g, &FlattenOptions::default()).unwrap();
    let projected = g.map(|p| Vec3::new(p.x, p.y, 0.0));
    let lp = isopanel::isometry::metrics::l_err(&g, &projected);
    println!(
        "sphere piece: flattening L-err {:.3e}, projection {:.3e}, converged {}",
        f.l_err, lp, f.report.converged
    );
    assert!(f.report.converged);
    assert!(
        f.l_err < 0.3 * lp,
        "flattening {} vs projection {lp}",
        f.l_err
    );
    // A disk of geodesic radius ρ on a sphere cannot be flattened with strains
    // below ~ρ²/(8R²)·(a few); here ρ²/R² ≈ 0.034 ⇒ an L-err of order 1e-3.
    assert!(f.l_err < 1.2e-3, "L-err {}", f.l_err);
    // Same input, same bytes.
    let g2 = flatten(&g, &FlattenOptions::default()).unwrap();
    assert_eq!(f.flat, g2.flat);
}

/// Shortest distance from `p` to the closed polygon's boundary.
fn dist_to_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|k| {
            let (a, b) = (poly[k], poly[(k + 1) % n]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t =
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

fn point_in_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let n = poly.len();
    let mut inside = false;
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

#[test]
fn outline_offset_keeps_its_distance() {
    // Square: mitre corners give the exact bigger square.
    let sq = [[0.0, 0.0], [100.0, 0.0], [100.0, 60.0], [0.0, 60.0]];
    let mut o = offset_outline(&sq, 5.0).unwrap();
    assert_eq!(o.len(), 4);
    o.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let want = [[-5.0, -5.0], [-5.0, 65.0], [105.0, -5.0], [105.0, 65.0]];
    for (p, q) in o.iter().zip(want) {
        assert!(
            (p[0] - q[0]).abs() < 1e-6 && (p[1] - q[1]).abs() < 1e-6,
            "{p:?} vs {q:?}"
        );
    }
    // Clockwise input gives the same (counter-clockwise) result.
    let mut cw = sq.to_vec();
    cw.reverse();
    let o2 = offset_outline(&cw, 5.0).unwrap();
    assert!(signed_area(&o2) > 0.0);
    assert!((signed_area(&o2) - 110.0 * 70.0).abs() < 1e-4);

    // A flattened panel outline (many nearly collinear points) and an L shape
    // (a reflex corner): every point of the offset boundary is at least the
    // margin away, the original lies inside, and the offset edges sit at the
    // margin from the original edges.
    let g = Grid::from_fn(32, 32, (-0.13, 0.13), (-0.13, 0.13), |u, v| {
        Vec3::new(
            3000.0 * u.sin() * v.cos(),
            3000.0 * v.sin(),
            3000.0 * u.cos() * v.cos(),
        )
    });
    let panel = flatten(&g, &FlattenOptions::default()).unwrap().outline();
    let ell = vec![
        [0.0, 0.0],
        [300.0, 0.0],
        [300.0, 100.0],
        [100.0, 100.0],
        [100.0, 250.0],
        [0.0, 250.0],
    ];
    for (name, poly, margin) in [("panel", panel, 12.5), ("L", ell, 7.0)] {
        let o = offset_outline(&poly, margin).unwrap();
        let n = o.len();
        let mut min_d = f64::INFINITY;
        for k in 0..n {
            for s in 0..8 {
                let t = s as f64 / 8.0;
                let (a, b) = (o[k], o[(k + 1) % n]);
                let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                min_d = min_d.min(dist_to_polygon(p, &poly));
            }
        }
        assert!(
            min_d > margin * (1.0 - 1e-6),
            "{name}: offset boundary {min_d} from the outline"
        );
        assert!(
            poly.iter().all(|&p| point_in_polygon(p, &o)),
            "{name}: outline not inside"
        );
        // Midpoints of original edges are exactly `margin` from the offset.
        let m = poly.len();
        let mut worst = 0.0f64;
        for k in 0..m {
            let (a, b) = (poly[k], poly[(k + 1) % m]);
            let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
            worst = worst.max((dist_to_polygon(mid, &o) - margin).abs());
        }
        println!("offset {name}: {} → {n} points, min distance {min_d:.6}, edge-midpoint error {worst:.2e}", poly.len());
        assert!(
            worst < 1e-6 * margin.max(1.0),
            "{name}: edge offset error {worst}"
        );
    }
}

// ---------------------------------------------------------------- cut files

use isopanel::fabricate::dxf::{
    part_dxf_bytes, setup_dxf_bytes, write_part_dxf, DrillHole, SetupSheet,
};
use isopanel::fabricate::part::Part;

/// A cut file reads back (dxf crate) with the outline's coordinates to the
/// 12 decimals the crate writes (1e-12 mm), in mm, R2000, on the part's
/// layers only; the setup sheet holds the 3-D trim line; and the same panel
/// gives the same bytes.
#[test]
fn cut_dxf_roundtrips_exactly_and_is_deterministic() {
    let g = Grid::from_fn(16, 20, (-0.1, 0.1), (-0.1, 0.1), |u, v| {
        Vec3::new(
            2000.0 * u.sin(),
            2000.0 * v.sin(),
            2000.0 * u.cos() * v.cos(),
        )
    });
    let f = flatten(&g, &FlattenOptions::default()).unwrap();
    let blank = offset_outline(&f.outline(), 15.0).unwrap();
    let cut = Part {
        panel_id: "R03C07".into(),
        mold_id: "S2".into(),
        outline: blank.clone(),
        drill: vec![DrillHole {
            at: [blank[0][0], blank[0][1]],
            diameter: 8.0,
        }],
        marks: vec![(f.outline(), true)],
        labels: Vec::new(),
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("R03C07.dxf");
    write_part_dxf(&path, &cut).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), part_dxf_bytes(&cut).unwrap());
    let d = dxf::Drawing::load_file(&path).unwrap();
    assert_eq!(d.header.version, dxf::enums::AcadVersion::R2000);
    assert_eq!(
        d.header.default_drawing_units,
        dxf::enums::Units::Millimeters
    );
    let mut cut_lines = 0;
    let mut marks = 0;
    for e in d.entities() {
        assert!(
            ["CUT", "DRILL", "MARK", "LABEL"].contains(&e.common.layer.as_str()),
            "{}",
            e.common.layer
        );
        match &e.specific {
            dxf::entities::EntityType::LwPolyline(lw) if e.common.layer == "CUT" => {
                cut_lines += 1;
                assert!(lw.is_closed());
                assert_eq!(lw.vertices.len(), blank.len());
                let worst = lw
                    .vertices
                    .iter()
                    .zip(&blank)
                    .map(|(v, p)| (v.x - p[0]).abs().max((v.y - p[1]).abs()))
                    .fold(0.0, f64::max);
                assert!(
                    worst < 1e-9,
                    "outline moved {worst} mm in the text round trip"
                );
            }
            dxf::entities::EntityType::LwPolyline(lw) if e.common.layer == "MARK" => {
                marks += 1;
                assert!(lw.is_closed());
                assert_eq!(lw.vertices.len(), g.boundary_loop().len());
            }
            _ => {}
        }
    }
    assert_eq!((cut_lines, marks), (1, 1));
    let circles: Vec<(f64, f64, f64)> = d
        .entities()
        .filter(|e| e.common.layer == "DRILL")
        .filter_map(|e| match &e.specific {
            dxf::entities::EntityType::Circle(c) => Some((c.center.x, c.center.y, c.radius)),
            _ => None,
        })
        .collect();
    assert_eq!(circles.len(), 1);
    let (x, y, r) = circles[0];
    assert!((x - blank[0][0]).abs() < 1e-9 && (y - blank[0][1]).abs() < 1e-9 && r == 4.0);
    let trim_3d: Vec<[f64; 3]> = g
        .boundary_loop()
        .iter()
        .map(|&k| [g.pts[k].x, g.pts[k].y, g.pts[k].z])
        .collect();
    let sheet = SetupSheet {
        panel_id: "R03C07".into(),
        mold_id: "S2".into(),
        trim: f.outline(),
        trim_3d: Some(trim_3d.clone()),
        mold_outline: blank.clone(),
        holes: vec![(
            "H1".into(),
            DrillHole {
                at: blank[0],
                diameter: 8.0,
            },
        )],
    };
    let bytes = setup_dxf_bytes(&sheet).unwrap();
    assert_eq!(bytes, setup_dxf_bytes(&sheet).unwrap());
    let setup = dir.path().join("setup.dxf");
    std::fs::write(&setup, &bytes).unwrap();
    let d = dxf::Drawing::load_file(&setup).unwrap();
    let lines: Vec<Vec<[f64; 3]>> = d
        .entities()
        .filter(|e| e.common.layer == "TRIM_3D")
        .filter_map(|e| match &e.specific {
            dxf::entities::EntityType::Polyline(pl) if pl.is_closed() && pl.is_3d_polyline() => {
                Some(
                    pl.vertices()
                        .map(|v| [v.location.x, v.location.y, v.location.z])
                        .collect(),
                )
            }
            _ => None,
        })
        .collect();
    assert_eq!(lines.len(), 1);
    assert_eq!(lines[0].len(), trim_3d.len());
    let worst = lines[0]
        .iter()
        .zip(&trim_3d)
        .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()))
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "3-D trim line moved {worst} mm");
}

/// Vertices of `s` within `r + 0.01` mm of a dowel's mouth centre `c`, on its joint plane.
fn mouth_ring(s: &Solid, c: &Vec3, axis: usize, r: f64) -> Vec<Vec3> {
    s.vertices
        .iter()
        .filter(|p| (p[axis] - c[axis]).abs() < 1e-3 && (*p - c).norm() < r + 0.01)
        .copied()
        .collect()
}

#[test]
fn split_molds_into_closed_blocks_that_fit_with_matching_dowels() {
    use isopanel::fabricate::blocks::{split, DowelSpec, DOWEL_SIDES};
    use isopanel::fabricate::mold_stl::{height_field_mold, Footprint};
    let dowel = DowelSpec {
        diameter_mm: 10.0,
        depth_mm: 40.0,
    };
    let r = 0.5 * dowel.diameter_mm;
    // A sphere cap (disk footprint, fan base), a pseudosphere band (grid
    // base) and a hypar slab, each on a small machine.
    let cap = sphere_mold(2500.0, CapSize::FootprintRadius(700.0), 2.0, true, 30.0).unwrap();
    let band = isopanel::fabricate::mold_stl::pseudosphere_mold(
        1500.0,
        [0.7, 1.3],
        0.3,
        2.0,
        PanelSide::Outside,
        30.0,
    )
    .unwrap();
    let hypar = height_field_mold(
        &Footprint::Rect {
            x: (-700.0, 500.0),
            y: (-300.0, 350.0),
        },
        5.0,
        |x, y| 80.0 + 0.0001 * (x * x - y * y),
    )
    .unwrap();
    let hypar = MoldSolid {
        top_vertices: hypar.vertices.len() / 2,
        solid: hypar,
        placement: nalgebra::Isometry3::identity(),
        resolution: (0, 0),
    };
    let env = [600.0, 400.0, 300.0];
    for (name, m, want) in [("cap", &cap, 12), ("band", &band, 0), ("hypar", &hypar, 6)] {
        let whole = m.solid.signed_volume();
        let sp = split(m, env, &dowel, &[]).unwrap();
        assert!(sp.blocks.len() >= 2, "{name}: {} blocks", sp.blocks.len());
        if want > 0 {
            assert_eq!(sp.blocks.len(), want, "{name}");
        }
        let mut sum = 0.0;
        for (k, b) in sp.blocks.iter().enumerate() {
            b.solid
                .check_closed()
                .unwrap_or_else(|e| panic!("{name} B{}: {e}", k + 1));
            let v = b.solid.signed_volume();
            assert!(v > 0.0, "{name} B{}: volume {v}", k + 1);
            sum += v;
            let s = b.size();
            let (lo, hi) = (s[0].min(s[1]), s[0].max(s[1]));
            assert!(
                lo <= 400.0 && hi <= 600.0 && s[2] <= 300.0,
                "{name} B{}: {s:?}",
                k + 1
            );
            assert_eq!(b.lo.z, 0.0, "{name} B{}: base", k + 1);
        }
        // Dowel holes remove a little volume: 2 · depth · polygon area each.
        let poly =
            0.5 * DOWEL_SIDES as f64 * r * r * (std::f64::consts::TAU / DOWEL_SIDES as f64).sin();
        let holes = sp.dowels.len() as f64 * 2.0 * dowel.depth_mm * poly;
        assert!(
            ((sum + holes) - whole).abs() <= 1e-6 * whole,
            "{name}: blocks {sum} + holes {holes} vs whole {whole}"
        );
        assert!(
            (sum - whole).abs() <= 5e-3 * whole,
            "{name}: {sum} vs {whole}"
        );
        // Every joint has at least two dowels, whose mouths coincide on both sides.
        let mut per_joint = std::collections::BTreeMap::new();
        for d in &sp.dowels {
            assert_ne!(d.blocks[0], d.blocks[1], "{name}: dowel {d:?}");
            *per_joint.entry(d.blocks).or_insert(0) += 1;
            let a = mouth_ring(&sp.blocks[d.blocks[0]].solid, &d.centre, d.axis, r);
            let b = mouth_ring(&sp.blocks[d.blocks[1]].solid, &d.centre, d.axis, r);
            assert_eq!(a.len(), DOWEL_SIDES, "{name}: dowel {d:?}");
            assert_eq!(b.len(), DOWEL_SIDES, "{name}: dowel {d:?}");
            for p in &a {
                let near = b
                    .iter()
                    .map(|q| (p - q).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(near <= 0.01, "{name}: mouths {near} mm apart");
            }
        }
        assert!(!per_joint.is_empty(), "{name}: no dowels");
        assert!(
            per_joint.values().all(|&n| n >= 2),
            "{name}: {per_joint:?} {:?}",
            sp.notes
        );
        println!(
            "{name}: {} blocks, {} dowels, {} joints, notes {:?}",
            sp.blocks.len(),
            sp.dowels.len(),
            per_joint.len(),
            sp.notes
        );
    }
}

#[test]
fn pin_holes_drilled_in_a_cap_and_a_slab_are_closed_and_to_size() {
    use isopanel::fabricate::blocks::{split, DowelSpec, PinHole};
    use isopanel::fabricate::drill::{drill, PIN_SIDES};
    use isopanel::fabricate::mold_stl::{height_field_mold, Footprint};
    use isopanel::fabricate::top_height::TopHeight;
    let cap = sphere_mold(2500.0, CapSize::FootprintRadius(700.0), 2.0, true, 30.0).unwrap();
    let slab = height_field_mold(
        &Footprint::Rect {
            x: (0.0, 400.0),
            y: (0.0, 300.0),
        },
        10.0,
        |_, _| 50.0,
    )
    .unwrap();
    let slab = MoldSolid {
        top_vertices: slab.vertices.len() / 2,
        solid: slab,
        placement: nalgebra::Isometry3::identity(),
        resolution: (0, 0),
    };
    let (d, depth) = (8.0, 20.0);
    for (name, m, holes) in [
        (
            "cap",
            &cap,
            vec![[0.0, 0.0], [123.4, -56.7], [-300.0, 250.0]],
        ),
        ("slab", &slab, vec![[200.0, 150.0], [57.3, 81.9]]),
    ] {
        let top = TopHeight::new(m);
        let pins: Vec<PinHole> = holes
            .iter()
            .map(|&[x, y]| PinHole {
                x,
                y,
                diameter: d,
                depth,
            })
            .collect();
        let s = drill(m, &pins).unwrap();
        s.check_closed().unwrap_or_else(|e| panic!("{name}: {e}"));
        stl_roundtrip_valid(&s);
        let removed = m.solid.signed_volume() - s.signed_volume();
        let poly = 0.5
            * PIN_SIDES as f64
            * 0.25
            * d
            * d
            * (std::f64::consts::TAU / PIN_SIDES as f64).sin();
        let want = pins.len() as f64 * poly * depth;
        // Flat: exact; on the cap the mouth follows the surface (±0.3 %).
        let tol = if name == "slab" { 1e-9 } else { 3e-3 };
        assert!(
            (removed - want).abs() <= tol * want,
            "{name}: removed {removed}, want {want}"
        );
        for p in &pins {
            let h0 = top.at(p.x, p.y).unwrap();
            let inside: Vec<&Vec3> = s
                .vertices
                .iter()
                .filter(|v| {
                    (v.x - p.x).hypot(v.y - p.y) <= 0.5 * d + 1e-9 && v.z > 0.0 && v.z < h0 + 1.0
                })
                .collect();
            let zb = inside.iter().map(|v| v.z).fold(f64::INFINITY, f64::min);
            assert!((h0 - zb - depth).abs() < 1e-9, "{name}: depth {}", h0 - zb);
            let rim = inside
                .iter()
                .filter(|v| v.z > zb)
                .map(|v| (v.x - p.x).hypot(v.y - p.y))
                .fold(0.0, f64::max);
            assert!((rim - 0.5 * d).abs() < 1e-9, "{name}: radius {rim}");
        }
    }
    // A drilled cap splits with its cut planes clear of the holes.
    let pins = [PinHole {
        x: 0.0,
        y: 0.0,
        diameter: d,
        depth,
    }];
    let dowel = DowelSpec {
        diameter_mm: 10.0,
        depth_mm: 40.0,
    };
    let sp = split(&cap, [600.0, 400.0, 300.0], &dowel, &pins).unwrap();
    let mut with_hole = 0;
    for b in &sp.blocks {
        b.solid.check_closed().unwrap();
        with_hole += usize::from(
            b.lo.x < -0.5 * d && b.hi.x > 0.5 * d && b.lo.y < -0.5 * d && b.hi.y > 0.5 * d,
        );
    }
    assert_eq!(with_hole, 1, "the hole lies inside exactly one block");
    // Holes off the surface or through the base are refused by name.
    let e = drill(
        &slab,
        &[PinHole {
            x: 900.0,
            y: 0.0,
            diameter: d,
            depth,
        }],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("off the mold's top surface"), "{e}");
    let e = drill(
        &slab,
        &[PinHole {
            x: 200.0,
            y: 150.0,
            diameter: d,
            depth: 60.0,
        }],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("through the base"), "{e}");
}
