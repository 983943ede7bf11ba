//! A mold's assembly drawing, `molds/<mold>/assembly.dxf` (`docs/design.md`,
//! "Fabrication outputs").
//!
//! In: the mold's blocks (their solids, in STL mm) and dowels. Out: an ASCII
//! DXF in millimetres seen from above: each block's footprint (the boundary
//! of its base) on layer `BLOCK`, labelled `B1`, `B2`, … on `LABEL`; each
//! dowel on layer `DOWEL` as the outline of its hole seen from above (a
//! rectangle of the dowel's diameter by twice its depth, across the joint)
//! and a circle of its diameter at the joint.

use std::collections::HashMap;

use super::blocks::{Block, Dowel, DowelSpec};
use super::dxf::{closed_loop, Sheet};
use super::mold_stl::Solid;
use crate::error::{Error, Result};

/// Layer of the block outlines.
pub const LAYER_BLOCK: &str = "BLOCK";
/// Layer of the dowels.
pub const LAYER_DOWEL: &str = "DOWEL";

/// The footprint of a block: the longest boundary loop of its base faces
/// (those at `z = 0`) seen from above.
pub fn block_outline(s: &Solid) -> Vec<[f64; 2]> {
    let base: Vec<&[usize; 3]> = s
        .triangles
        .iter()
        .filter(|t| t.iter().all(|&k| s.vertices[k].z == 0.0))
        .collect();
    let mut directed: HashMap<(usize, usize), ()> = HashMap::with_capacity(3 * base.len());
    for t in &base {
        for e in 0..3 {
            directed.insert((t[e], t[(e + 1) % 3]), ());
        }
    }
    // Boundary edges, in triangle order (deterministic).
    let mut next: HashMap<usize, usize> = HashMap::new();
    let mut starts = Vec::new();
    for t in &base {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            if !directed.contains_key(&(b, a)) {
                next.insert(a, b);
                starts.push(a);
            }
        }
    }
    let mut best: Vec<usize> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for &s0 in &starts {
        if seen.contains(&s0) {
            continue;
        }
        let mut lp = vec![s0];
        seen.insert(s0);
        let mut k = s0;
        while let Some(&n) = next.get(&k) {
            if n == s0 || !seen.insert(n) {
                break;
            }
            lp.push(n);
            k = n;
        }
        if lp.len() > best.len() {
            best = lp;
        }
    }
    best.iter()
        .map(|&k| [s.vertices[k].x, s.vertices[k].y])
        .collect()
}

/// The bytes of a mold's assembly drawing.
pub fn assembly_dxf_bytes(
    mold_id: &str,
    blocks: &[Block],
    dowels: &[Dowel],
    spec: &DowelSpec,
) -> Result<Vec<u8>> {
    let mut sheet = Sheet::new(&format!("assembly/{mold_id}"));
    sheet.layer(LAYER_BLOCK, 4);
    sheet.layer(LAYER_DOWEL, 6);
    for (k, b) in blocks.iter().enumerate() {
        let outline = block_outline(&b.solid);
        let outline = closed_loop(
            &outline,
            &format!("outline of block B{} of mold {mold_id}", k + 1),
        )?;
        sheet.polyline_2d(&outline, LAYER_BLOCK);
        sheet.label(&outline, &format!("B{}", k + 1));
    }
    let r = 0.5 * spec.diameter_mm;
    for d in dowels {
        let c = [d.centre.x, d.centre.y];
        if !c.iter().all(|v| v.is_finite()) {
            return Err(Error::Numerical(format!(
                "a dowel of mold {mold_id} is not finite"
            )));
        }
        let (ex, ey) = if d.axis == 0 {
            (spec.depth_mm, r)
        } else {
            (r, spec.depth_mm)
        };
        let rect = [
            [c[0] - ex, c[1] - ey],
            [c[0] + ex, c[1] - ey],
            [c[0] + ex, c[1] + ey],
            [c[0] - ex, c[1] + ey],
        ];
        sheet.polyline_2d(&rect, LAYER_DOWEL);
        sheet.circle(c, r, LAYER_DOWEL);
    }
    sheet.bytes()
}
