//! The optimiser's guarantees, checked in f64 without jagua-rs.

use super::check::{polygon_distance, violations};
use super::facade::facade_blanks;
use super::*;
use crate::config::StockRotation;

fn rules(gap: f64, margin: f64, rotation: StockRotation, mirror: bool, effort: u32) -> Rules {
    Rules {
        sheet: [3000.0, 1500.0],
        gap,
        edge_margin: margin,
        rotation,
        allow_mirror: mirror,
        effort,
    }
}

/// Facade panels plus L-shapes and triangles: concave and slanted parts.
fn mixed() -> Vec<Vec<[f64; 2]>> {
    let mut v = facade_blanks(2, 7, 3);
    for k in 0..4 {
        let a = 400.0 + 150.0 * k as f64;
        v.push(vec![
            [0.0, 0.0],
            [a, 0.0],
            [a, 200.0],
            [200.0, 200.0],
            [200.0, a],
            [0.0, a],
        ]);
        v.push(vec![[0.0, 0.0], [a + 300.0, 0.0], [0.0, 0.6 * a]]);
    }
    v
}

fn moved(o: &[[f64; 2]], p: &SheetPlacement) -> Vec<[f64; 2]> {
    o.iter().map(|&q| p.at.apply(q)).collect()
}

/// Least part-to-part distance and least part-to-edge distance of a nesting.
fn clearances(parts: &[Vec<[f64; 2]>], n: &Nesting, r: &Rules) -> (f64, f64) {
    let mut between = f64::INFINITY;
    let mut edge = f64::INFINITY;
    for (i, (a, pa)) in parts.iter().zip(&n.placements).enumerate() {
        let Some(pa) = pa else { continue };
        let ma = moved(a, pa);
        let b = bbox(&ma);
        edge = edge
            .min(b[0])
            .min(b[1])
            .min(r.sheet[0] - b[2])
            .min(r.sheet[1] - b[3]);
        for (b, pb) in parts.iter().zip(&n.placements).skip(i + 1) {
            let Some(pb) = pb else { continue };
            if pb.sheet == pa.sheet {
                between = between.min(polygon_distance(&ma, &moved(b, pb)));
            }
        }
    }
    (between, edge)
}

#[test]
fn parts_keep_the_gap_and_the_margin_in_f64() {
    let parts = mixed();
    // Margins below, equal to and above the gap: the container relation.
    for (gap, margin) in [(5.2, 10.0), (20.0, 0.0), (3.0, 50.0), (5.2, 5.2)] {
        let r = rules(gap, margin, StockRotation::Quarter, false, 30);
        let n = optimise(&parts, &r, &|_| {});
        assert!(n.placements.iter().all(|p| p.is_some()));
        let v = violations(&parts, &n, &r, 0.0);
        assert!(v.is_empty(), "gap {gap}, margin {margin}: {v:?}");
        // Tight but safe: the closest pair and the closest edge are within
        // a slide's tolerance of the limits, so nothing is over-inflated.
        let (between, edge) = clearances(&parts, &n, &r);
        assert!(
            between >= gap && between < gap + 0.6,
            "gap {gap}: {between}"
        );
        assert!(
            edge >= margin && edge < margin + 0.6,
            "margin {margin}: {edge}"
        );
    }
}

#[test]
fn free_rotation_and_mirroring_stay_valid() {
    let parts = mixed();
    let r = rules(5.2, 10.0, StockRotation::Free, true, 20);
    let n = optimise(&parts, &r, &|_| {});
    let v = violations(&parts, &n, &r, 0.0);
    assert!(v.is_empty(), "{v:?}");
    assert!(n.placements.iter().all(|p| p.is_some()));
}

#[test]
fn quarter_turns_only_and_no_mirror_unless_allowed() {
    let parts = mixed();
    let r = rules(5.2, 10.0, StockRotation::Quarter, false, 20);
    let n = optimise(&parts, &r, &|_| {});
    for p in n.placements.iter().flatten() {
        assert!(
            [0.0, 90.0, 180.0, 270.0].contains(&p.at.rotation_deg),
            "{p:?}"
        );
        assert!(!p.at.mirrored);
    }
    // With mirroring allowed, mirrored orientations are tried.
    let setup = fill::Setup::new(&rules(5.2, 10.0, StockRotation::Quarter, true, 0)).unwrap();
    let piece = setup.piece(0, &parts[0]).unwrap();
    assert_eq!(piece.orients.len(), 8);
    assert_eq!(piece.orients.iter().filter(|o| o.mirrored).count(), 4);
    let setup = fill::Setup::new(&r).unwrap();
    assert!(setup
        .piece(0, &parts[0])
        .unwrap()
        .orients
        .iter()
        .all(|o| !o.mirrored));
}

#[test]
fn an_oversize_part_gets_none_and_the_rest_are_nested() {
    let mut parts = mixed();
    parts.insert(
        2,
        vec![[0.0, 0.0], [3100.0, 0.0], [3100.0, 100.0], [0.0, 100.0]],
    );
    // Fits only turned by 45°, which "90" does not allow.
    parts.push(vec![
        [0.0, 0.0],
        [2990.0, 0.0],
        [2990.0, 1490.0],
        [0.0, 1490.0],
    ]);
    let r = rules(5.2, 10.0, StockRotation::Quarter, false, 10);
    let n = nest(&parts, &r, &|_| {});
    assert_eq!(n.placements[2], None);
    assert_eq!(*n.placements.last().unwrap(), None);
    let placed = n.placements.iter().filter(|p| p.is_some()).count();
    assert_eq!(placed, parts.len() - 2);
    assert!(violations(&parts, &n, &r, 0.0).is_empty());
}

#[test]
fn the_same_input_gives_the_same_nesting_on_any_thread_count() {
    let parts = mixed();
    let r = rules(5.2, 10.0, StockRotation::Free, false, 40);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| nest(&parts, &r, &|_| {}))
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(2));
    assert_eq!(one, nest(&parts, &r, &|_| {}));
}

#[test]
fn progress_reaches_the_effort() {
    let parts = mixed();
    let r = rules(5.2, 10.0, StockRotation::Quarter, false, 25);
    let last = std::cell::Cell::new(0u64);
    let calls = std::cell::Cell::new(0u32);
    nest(&parts, &r, &|k| {
        assert!(k >= last.get());
        last.set(k);
        calls.set(calls.get() + 1);
    });
    assert_eq!(last.get(), 25);
    assert!(calls.get() >= 2);
}

#[test]
fn never_worse_than_the_shelf_packing() {
    let parts = mixed();
    let r = rules(5.2, 10.0, StockRotation::Quarter, false, 0);
    let n = nest(&parts, &r, &|_| {});
    let s = shelf::shelf_pack(&parts, &r);
    assert!(n == s || better(&n, &s, &parts, &r));
    assert!(n.sheets <= s.sheets);
}

#[test]
fn a_facade_needs_at_most_92_percent_of_the_shelf_sheets() {
    // 50 panels of irregular bays, two or three to a 3000 × 1500 sheet.
    let parts = facade_blanks(5, 10, 11);
    let r = rules(5.2, 10.0, StockRotation::Quarter, false, 1000);
    let n = nest(&parts, &r, &|_| {});
    let s = shelf::shelf_pack(&parts, &r);
    assert!(n.placements.iter().all(|p| p.is_some()));
    assert!(violations(&parts, &n, &r, 0.0).is_empty());
    // Measured: 24 sheets against the shelf's 28.
    assert!(
        n.sheets as f64 <= 0.92 * s.sheets as f64,
        "{} vs {}",
        n.sheets,
        s.sheets
    );
    assert!(n.sheets <= 24, "{}", n.sheets);
}

#[test]
fn many_small_parts_share_a_sheet_in_bounded_time() {
    // 300 squares of 100 mm: 300 · 105.2² mm² is 75 % of a sheet's usable area.
    let parts: Vec<Vec<[f64; 2]>> = (0..300)
        .map(|_| vec![[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]])
        .collect();
    let r = rules(5.2, 10.0, StockRotation::Quarter, false, 20);
    let n = nest(&parts, &r, &|_| {});
    // A tie with the shelf packing keeps the shelf's, exact to rounding.
    assert!(violations(&parts, &n, &r, 1e-9).is_empty());
    assert!(n.placements.iter().all(|p| p.is_some()));
    assert_eq!(n.sheets, 1);
}

#[test]
fn jagua_rs_turns_and_mirrors_parts_as_placements_do() {
    // An L whose notch is [200, 600]²: a square fits in the notch and not on
    // the arm, wherever the L's placement (turned, mirrored) takes them.
    let l = vec![
        [0.0, 0.0],
        [600.0, 0.0],
        [600.0, 200.0],
        [200.0, 200.0],
        [200.0, 600.0],
        [0.0, 600.0],
    ];
    let sq = vec![[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]];
    let r = rules(5.2, 10.0, StockRotation::Quarter, true, 0);
    let setup = fill::Setup::new(&r).unwrap();
    let lp = setup.piece(0, &l).unwrap();
    let sp = setup.piece(1, &sq).unwrap();
    for o in 0..lp.orients.len() {
        let mut sheet = fill::SheetLayout::new(&setup);
        sheet.place(0, &lp, o, [1500.0, 750.0]);
        let at = lp.placement(o, [1500.0, 750.0]);
        let notch = at.apply([400.0, 400.0]);
        let arm = at.apply([100.0, 100.0]);
        assert!(sheet.feasible(&setup, &sp, 0, notch), "orientation {o}");
        assert!(!sheet.feasible(&setup, &sp, 0, arm), "orientation {o}");
    }
}
