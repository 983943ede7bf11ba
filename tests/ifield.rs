//! i-velocity fields (paper §3.1): r-fields satisfy (4) exactly, the null
//! space of `C` (dense SVD oracle) contains them and has dimension ≥ 6, and
//! the sparse projection / basis agree with the oracle.

use faer::Mat;
use isopanel::isometry::ifield::{r_field, r_field_basis, IFieldSpace};
use isopanel::isometry::terms::orth::orth_matrix;
use isopanel::lsq::sparse::sp_mul;
use isopanel::mesh::Grid;
use isopanel::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A smooth freeform with a random perturbation of every vertex.
fn random_freeform(rows: usize, cols: usize, seed: u64) -> Grid {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let g = Grid::from_fn(rows, cols, (-1.0, 1.0), (-1.0, 1.0), |x, y| {
        Vec3::new(
            x,
            y,
            0.4 * (1.3 * x).sin() * (0.9 * y + 0.2).cos() + 0.2 * x * y,
        )
    });
    let h = 2.0 / (rows - 1) as f64;
    let pts = g
        .pts
        .iter()
        .map(|p| {
            let d = Vec3::new(
                rng.random::<f64>(),
                rng.random::<f64>(),
                rng.random::<f64>(),
            );
            p + 0.2 * h * (d - Vec3::repeat(0.5))
        })
        .collect();
    Grid::new(rows, cols, pts)
}

fn flat(f: &[Vec3]) -> Vec<f64> {
    f.iter().flat_map(|w| [w.x, w.y, w.z]).collect()
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|a| a * a).sum::<f64>().sqrt()
}

fn dense(c: &faer::sparse::SparseColMat<usize, f64>) -> Mat<f64> {
    c.as_ref().to_dense()
}

#[test]
fn r_fields_satisfy_orthogonality_to_machine_precision() {
    let g = random_freeform(24, 20, 7);
    let c = orth_matrix(&g);
    assert_eq!(c.nrows(), 3 * g.face_count());
    assert_eq!(c.ncols(), 3 * g.vertex_count());
    let mut worst: f64 = 0.0;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut fields = r_field_basis(&g);
    for _ in 0..4 {
        let a = Vec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - Vec3::repeat(1.0);
        let b = Vec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - Vec3::repeat(1.0);
        fields.push(flat(&r_field(&g, a, b)));
    }
    for w in &fields {
        let r = sp_mul(&c, w);
        // relative to the size of the individual products |d|·|Δw| ~ h·h
        let rel = r.iter().fold(0.0f64, |m, x| m.max(x.abs())) / norm(w);
        worst = worst.max(rel);
    }
    println!("max |C w| / |w| over r-fields: {worst:.3e}");
    assert!(worst < 1e-14, "r-fields violate (4): {worst:e}");
}

#[test]
fn null_space_of_c_contains_r_fields_and_has_dimension_at_least_six() {
    let g = random_freeform(7, 6, 3);
    let c = dense(&orth_matrix(&g));
    let svd = c.svd().unwrap();
    let s = svd.S().column_vector();
    let smax = s[0];
    let rank = (0..s.nrows()).filter(|&i| s[i] > 1e-10 * smax).count();
    let n = c.ncols();
    let nullity = n - rank;
    println!(
        "C is {}×{}, rank {rank}, nullity {nullity} (3(r+c−1) = {}), smallest kept σ/σmax = {:.3e}",
        c.nrows(),
        n,
        3 * (g.rows + g.cols - 1),
        s[rank - 1] / smax
    );
    assert!(nullity >= 6);
    // a generic grid has full row rank: the i-fields are exactly 3(r+c−1)-dimensional
    assert_eq!(nullity, 3 * (g.rows + g.cols - 1));
    // every r-field lies in the numerical null space spanned by V[:, rank..]
    let v = svd.V();
    for w in r_field_basis(&g) {
        let mut p = vec![0.0; n];
        for k in rank..n {
            let d: f64 = (0..n).map(|i| v[(i, k)] * w[i]).sum();
            for i in 0..n {
                p[i] += d * v[(i, k)];
            }
        }
        let err = norm(&p.iter().zip(&w).map(|(a, b)| a - b).collect::<Vec<_>>()) / norm(&w);
        assert!(err < 1e-12, "r-field outside the null space: {err:e}");
    }
}

#[test]
fn projection_matches_dense_oracle() {
    let g = random_freeform(8, 9, 5);
    let space = IFieldSpace::new(&g).unwrap();
    let c = dense(space.matrix());
    let svd = c.svd().unwrap();
    let s = svd.S().column_vector();
    let rank = (0..s.nrows()).filter(|&i| s[i] > 1e-10 * s[0]).count();
    let n = c.ncols();
    let v = svd.V();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let w: Vec<f64> = (0..n).map(|_| rng.random::<f64>() - 0.5).collect();
    let p = space.project(&w);
    let mut oracle = vec![0.0; n];
    for k in rank..n {
        let d: f64 = (0..n).map(|i| v[(i, k)] * w[i]).sum();
        for i in 0..n {
            oracle[i] += d * v[(i, k)];
        }
    }
    let err = norm(
        &p.iter()
            .zip(&oracle)
            .map(|(a, b)| a - b)
            .collect::<Vec<_>>(),
    ) / norm(&w);
    let res = norm(&space.residual(&p)) / norm(&w);
    println!("projection vs dense oracle: {err:.3e}, |C Pw|/|w| = {res:.3e}");
    assert!(err < 1e-9);
    assert!(res < 1e-12);
    // r-fields are fixed points
    for r in r_field_basis(&g) {
        let pr = space.project(&r);
        let e = norm(&pr.iter().zip(&r).map(|(a, b)| a - b).collect::<Vec<_>>()) / norm(&r);
        assert!(e < 1e-12);
    }
}

#[test]
fn projection_on_a_flat_rank_deficient_grid() {
    // flat grid: every normal field is an i-field, C is rank deficient
    let g = Grid::from_fn(10, 10, (0.0, 1.0), (0.0, 1.0), |u, v| {
        Vec3::new(u, v + 0.1 * u, 0.0)
    });
    let space = IFieldSpace::new(&g).unwrap();
    let n = 3 * g.vertex_count();
    let w: Vec<f64> = (0..n).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
    let p = space.project(&w);
    let res = norm(&space.residual(&p)) / norm(&w);
    // the normal (z) components are untouched: they are i-fields of a plane
    let z_err = (0..g.vertex_count())
        .map(|k| (p[3 * k + 2] - w[3 * k + 2]).abs())
        .fold(0.0, f64::max);
    println!("flat grid: |C Pw|/|w| = {res:.3e}, normal components changed by {z_err:.3e}");
    assert!(res < 1e-10);
    assert!(z_err < 1e-10);
}

#[test]
fn basis_is_orthonormal_and_spans_the_null_space() {
    let g = Grid::from_fn(12, 12, (-1.0, 1.0), (-1.0, 1.0), |x, y| {
        Vec3::new(
            x,
            y,
            0.4 * (1.3 * x).sin() * (0.9 * y + 0.2).cos() + 0.2 * x * y,
        )
    });
    let space = IFieldSpace::new(&g).unwrap();
    let nullity = 3 * (g.rows + g.cols - 1);
    let b = space.basis(nullity).unwrap();
    assert_eq!(b.len(), nullity);
    let mut worst_res: f64 = 0.0;
    let mut worst_orth: f64 = 0.0;
    for (i, u) in b.iter().enumerate() {
        worst_res = worst_res.max(norm(&space.residual(u)));
        for (j, v) in b.iter().enumerate() {
            let d: f64 = u.iter().zip(v).map(|(a, b)| a * b).sum();
            worst_orth = worst_orth.max((d - if i == j { 1.0 } else { 0.0 }).abs());
        }
    }
    println!("basis of {nullity}: max |C b| = {worst_res:.3e}, max |BᵀB − I| = {worst_orth:.3e}");
    assert!(worst_res < 1e-12);
    assert!(worst_orth < 1e-10);
    // complete: every r-field lies in the span of the basis
    let span_err = |r: &[f64], b: &[Vec<f64>]| {
        let mut p = vec![0.0; r.len()];
        for u in b {
            let d: f64 = u.iter().zip(r).map(|(a, b)| a * b).sum();
            p.iter_mut().zip(u).for_each(|(a, b)| *a += d * b);
        }
        norm(&p.iter().zip(r).map(|(a, b)| a - b).collect::<Vec<_>>()) / norm(r)
    };
    let rb = r_field_basis(&g);
    for r in &rb {
        let e = span_err(r, &b);
        assert!(e < 1e-9, "r-field outside the span of the basis: {e:e}");
    }
    // fairest first: zero fairness energy has the translations and, on this
    // graph grid over a regular xy-grid (second differences are vertical),
    // the rotation about z: they are the first four
    for r in rb[3..].iter().chain(&rb[2..3]) {
        let e = span_err(r, &b[..4]);
        println!("translation / z-rotation distance to span(b0..b3): {e:.3e}");
        assert!(e < 1e-5);
    }
}
