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
    let n = 2000;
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
