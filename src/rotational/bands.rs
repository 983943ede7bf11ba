//! Step 5 of §5.1.2, the selection: which panel rows share a mold (paper
//! Fig. 10d, "each panel can be rotated into at least one mold").
//!
//! In: Ψ ([`Psi`]), the panel layout's rows as intervals of Ψ's parallels,
//! and a predicate telling whether a band of parallels is millable as one
//! mold. Out: the canonical position of a panel block ([`canonical_block`])
//! and the bands ([`greedy_bands`]), each a run of consecutive panel rows.
//!
//! Ψ is invariant under rotations about its axis, and the block of panel
//! nodes with rows `[a, b]` and first column `c` sits at angles
//! `jα + β_i`: rotated by `−(cα + β_a)` it becomes a piece of Ψ that
//! depends on the rows only. All blocks of one panel row therefore
//! coincide, and a band of rows `[A, B]` is one mold for every block inside
//! it (a block of rows `[a, b] ⊂ [A, B]` is the band piece's rows
//! `a..=b` turned by `β_a − β_A`).

use crate::mesh::Grid;
use crate::rotational::profile::Psi;
use crate::Vec3;

/// Ψ's nodes of rows `rows.0..=rows.1` and columns `cols.0..=cols.1`,
/// rotated about the axis by `−(cα + β_a)` with `c = cols.0`, `a = rows.0`:
/// the canonical piece of Ψ the block of panels in those rows is milled
/// from. Reversed ranges are swapped; rows past Ψ's last parallel are
/// dropped (a block needs two rows and two columns to have faces).
pub fn canonical_block(psi: &Psi, rows: (usize, usize), cols: (usize, usize)) -> Grid {
    let n = psi.r.len().min(psi.h.len()).min(psi.beta.len());
    let (a, b) = (rows.0.min(rows.1), rows.0.max(rows.1));
    let (c, d) = (cols.0.min(cols.1), cols.0.max(cols.1));
    if n == 0 || a >= n {
        return Grid {
            rows: 0,
            cols: d - c + 1,
            pts: Vec::new(),
        };
    }
    let b = b.min(n - 1);
    // Rotate Ψ's own nodes (as a panel block would be), not a re-sampled piece.
    let turn = -(c as f64 * psi.alpha + psi.beta[a]);
    let (s, co) = turn.sin_cos();
    let pts = (a..=b)
        .flat_map(|i| (c..=d).map(move |j| (i, j)))
        .map(|(i, j)| {
            let p = psi.node(i, j);
            Vec3::new(co * p.x - s * p.y, s * p.x + co * p.y, p.z)
        })
        .collect();
    Grid {
        rows: b - a + 1,
        cols: d - c + 1,
        pts,
    }
}

/// One mold band: the parallels `rows.0..=rows.1` it spans and the panel
/// rows it serves (indices into the `panel_rows` given to [`greedy_bands`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Band {
    pub rows: (usize, usize),
    pub panel_rows: Vec<usize>,
}

/// The fewest bands of consecutive panel rows such that every band with
/// more than one panel row is millable.
///
/// `panel_rows` are the panel rows as vertex-row intervals `(a, b)` (the
/// layout's: consecutive, sharing boundaries; they are taken in the order
/// of their starts). `fits(a, b)` tells whether the band over vertex rows
/// `a..=b` is millable. Greedy: open a band at the lowest uncovered panel
/// row and extend it over the following panel rows while `fits` holds. A
/// single panel row that does not fit still gets its own band; the caller
/// reports it.
///
/// Optimal when `fits` is monotone under shrinking (a sub-interval of a
/// millable band is millable, true of any mold-size or depth limit): by
/// induction the greedy's k-th band ends at or after the k-th band of any
/// valid cover, since that band starts no later than the greedy's and, cut
/// back to start there, still fits; so the greedy needs no more bands.
pub fn greedy_bands(
    panel_rows: &[(usize, usize)],
    fits: impl Fn(usize, usize) -> bool,
) -> Vec<Band> {
    let mut order: Vec<usize> = (0..panel_rows.len()).collect();
    order.sort_by_key(|&k| panel_rows[k]);
    let mut bands: Vec<Band> = Vec::new();
    let mut k = 0;
    while k < order.len() {
        let first = order[k];
        let (a, mut b) = panel_rows[first];
        let mut members = vec![first];
        k += 1;
        while k < order.len() {
            let next = panel_rows[order[k]].1.max(b);
            if !fits(a, next) {
                break;
            }
            b = next;
            members.push(order[k]);
            k += 1;
        }
        bands.push(Band {
            rows: (a.min(b), b),
            panel_rows: members,
        });
    }
    bands
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_rows_only() {
        let rows = [(0, 3), (3, 6), (6, 9)];
        let b = greedy_bands(&rows, |a, b| b - a <= 3);
        assert_eq!(b.len(), 3);
        assert_eq!(b[1].rows, (3, 6));
        assert_eq!(b[2].panel_rows, vec![2]);
        // Nothing fits: still one band per panel row.
        assert_eq!(greedy_bands(&rows, |_, _| false).len(), 3);
        // Everything fits: one band.
        let all = greedy_bands(&rows, |_, _| true);
        assert_eq!(
            all,
            vec![Band {
                rows: (0, 9),
                panel_rows: vec![0, 1, 2]
            }]
        );
        assert!(greedy_bands(&[], |_, _| true).is_empty());
    }

    #[test]
    fn blocks_of_one_row_coincide() {
        let psi = Psi {
            r: vec![1.5, 1.3, 1.2, 1.25],
            h: vec![0.0, 0.2, 0.4, 0.6],
            beta: vec![0.0, 0.1, 0.3, 0.2],
            alpha: 0.2,
        };
        let b0 = canonical_block(&psi, (1, 3), (0, 2));
        let b5 = canonical_block(&psi, (1, 3), (7, 9));
        assert_eq!((b0.rows, b0.cols), (3, 3));
        for (p, q) in b0.pts.iter().zip(&b5.pts) {
            assert!((p - q).norm() < 1e-12);
        }
        // The first node of a canonical block lies in the meridian plane y = 0.
        assert!(b5.pts[0].y.abs() < 1e-12 && b5.pts[0].x > 0.0);
        assert_eq!(canonical_block(&psi, (9, 12), (0, 1)).pts.len(), 0);
        assert_eq!(canonical_block(&psi, (3, 1), (0, 1)).rows, 3);
    }
}
