//! Registration of panels to molds (issue 4): global placement, Algorithm 1
//! with and without the panel free to move, registration up to scale.

use isopanel::curvature::jets::{jets_on_grid, JetOptions};
use isopanel::curvature::panel::{panel_curvature, PanelCurvature};
use isopanel::mesh::Grid;
use isopanel::molds::{pseudosphere, Mold, PlacedMold};
use isopanel::registration::global::place;
use isopanel::Vec3;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

fn moved(g: &Grid, m: &Isometry3<f64>) -> Grid {
    g.map(|p| m.transform_point(&Point3::from(*p)).coords)
}

fn some_motion() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(3.0, -1.0, 7.5),
        UnitQuaternion::from_scaled_axis(Vec3::new(0.3, -1.1, 0.7)),
    )
}

/// A piece of the sphere of radius `r`: about 1.2 × 1.0 model units.
fn sphere_piece(n: usize, r: f64) -> Grid {
    let (du, dv) = (0.6 / r, 0.5 / r);
    let g = Grid::from_fn(n, n, (-du, du), (-dv, dv), |u, v| {
        Vec3::new(r * u.cos() * v.sin(), r * u.sin(), r * u.cos() * v.cos())
    });
    moved(&g, &some_motion())
}

/// A piece of the pseudosphere of scale `a`, `t ∈ [0.6, 1.4]`, `φ ∈ ±0.4`.
fn pseudosphere_piece(n: usize, a: f64) -> Grid {
    let g = Grid::from_fn(n, n, (0.6, 1.4), (-0.4, 0.4), |t, phi| {
        pseudosphere::point(a, t, phi)
    });
    moved(&g, &some_motion())
}

fn curvature_of(g: &Grid) -> PanelCurvature {
    panel_curvature(g, &jets_on_grid(g, &JetOptions::default()))
}

fn max_distance(g: &Grid, m: &PlacedMold) -> f64 {
    g.pts
        .iter()
        .map(|p| m.closest(p).signed_distance.abs())
        .fold(0.0, f64::max)
}

#[test]
fn global_sphere_fit_finds_the_sphere_of_the_panel() {
    let g = sphere_piece(32, 3.0);
    let m = place(&g, &curvature_of(&g), &Mold::Sphere { radius: 3.0 });
    let c = m.to_world(&Vec3::zeros());
    let truth = some_motion().translation.vector;
    assert!(
        (c - truth).norm() < 1e-10,
        "centre off by {}",
        (c - truth).norm()
    );
    assert!(max_distance(&g, &m) < 1e-10);
    // A radius a little off: the centre stays on the concave side.
    let m2 = place(&g, &curvature_of(&g), &Mold::Sphere { radius: 3.3 });
    assert!((m2.to_world(&Vec3::zeros()) - truth).norm() < 0.5);
}

#[test]
fn global_plane_fit_is_the_pca_plane() {
    let g = moved(
        &Grid::from_fn(16, 16, (0.0, 1.0), (0.0, 2.0), |u, v| Vec3::new(u, v, 0.0)),
        &some_motion(),
    );
    let m = place(&g, &curvature_of(&g), &Mold::Plane);
    assert!(max_distance(&g, &m) < 1e-12);
}

#[test]
fn global_pseudosphere_placement_by_principal_curvatures() {
    let a = 2.0;
    let g = pseudosphere_piece(32, a);
    let pc = curvature_of(&g);
    let start = isopanel::registration::global::place_pseudosphere_by_curvature(&g, &pc, a);
    let d0 = max_distance(&g, &start) / g.bbox_diagonal();
    let m = place(&g, &pc, &Mold::Pseudosphere { scale: a });
    let d1 = max_distance(&g, &m) / g.bbox_diagonal();
    eprintln!("pseudosphere placement: curvature start {d0:.3e}, after ICP {d1:.3e}");
    assert!(d0 < 2e-2);
    assert!(d1 < 1e-8);
}
