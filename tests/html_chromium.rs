//! report.html rendered by an independent client: headless Chromium (Debian
//! package `chromium`), offline, screenshot decoded and checked not blank —
//! many colours, real contrast, and the map's sphere red and pseudosphere
//! blue on screen; and printed to PDF on A3 landscape (the page's print
//! stylesheet), read back with poppler's `pdfinfo` and `pdftotext`: every
//! column of the panel table and every failing panel's failed checks are on
//! paper.

use isopanel::mesh::Grid;
use isopanel::molds::MoldKind;
use isopanel::report::seams::{seams, SeamOptions};
use isopanel::report::{
    build, html, seam_rows, EdgeSums, MoldMeasure, PanelMeasure, Tolerances, Units,
};
use isopanel::Vec3;

mod common;
mod print;
use common::{decode_rgb, screenshot};

/// A 6 × 8 layout of panels on a wave roof, kinds by the sign of the
/// curvature of `z = 0.4 sin x sin y`, a few panels failing.
fn synthetic() -> (isopanel::report::Report, Vec<Vec<Vec3>>) {
    let (rows, cols) = (6usize, 8usize);
    let f = |x: f64, y: f64| Vec3::new(x, y, 0.4 * (x * 0.5).sin() * (y * 0.5).sin());
    let mut panels = Vec::new();
    let mut outlines = Vec::new();
    let mut grids = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let (x0, y0) = (c as f64 * 1.5, r as f64 * 1.5);
            let g = Grid::from_fn(9, 9, (x0, x0 + 1.5), (y0, y0 + 1.5), f);
            outlines.push(g.boundary_loop().iter().map(|&k| g.pts[k]).collect());
            grids.push(g.clone());
            let (xm, ym) = ((x0 + 0.75) * 0.5, (y0 + 0.75) * 0.5);
            let k = -(xm.sin() * ym.sin()).powi(2) + (xm.cos() * ym.cos()).powi(2);
            let (kind, mold) = if k.abs() < 0.1 {
                (MoldKind::Plane, "F")
            } else if k > 0.0 {
                (MoldKind::Sphere, "S1")
            } else {
                (MoldKind::Pseudosphere, "N1")
            };
            let i = r * cols + c;
            panels.push(PanelMeasure {
                id: format!("R{:02}C{:02}", r + 1, c + 1),
                mold: mold.into(),
                kind,
                k_mean: k * 0.01,
                delta_panel_max: 0.001 * (1.0 + (i % 7) as f64),
                delta_panel_avg: 0.0004 * (1.0 + (i % 5) as f64),
                delta_mold_max: 0.0001 * (1.0 + (i % 9) as f64),
                delta_mold_avg: 0.00003 * (1.0 + (i % 4) as f64),
                bbox_diagonal: g.bbox_diagonal(),
                vertices: g.vertex_count(),
                edges: EdgeSums {
                    diff_sq: 1e-9 * (1 + i % 11) as f64,
                    len_sq: 1.0,
                },
                diag_err: 1e-5,
                kink_max_deg: 0.2 * (i % 6) as f64,
                gap_max: 0.0002,
                iterations: 10,
                converged: i != 17,
                dxf: format!("cut/R{:02}C{:02}.dxf", r + 1, c + 1),
            });
        }
    }
    let molds = vec![
        MoldMeasure {
            id: "F".into(),
            kind: MoldKind::Plane,
            curvature: 0.0,
            radius: None,
            stl: None,
            profile: None,
            angle_range: None,
        },
        MoldMeasure {
            id: "S1".into(),
            kind: MoldKind::Sphere,
            curvature: 0.004,
            radius: Some(15.8),
            stl: Some("molds/S1.stl".into()),
            profile: None,
            angle_range: None,
        },
        MoldMeasure {
            id: "N1".into(),
            kind: MoldKind::Pseudosphere,
            curvature: -0.004,
            radius: Some(15.8),
            stl: Some("molds/N1.stl".into()),
            profile: None,
            angle_range: None,
        },
    ];
    let units = Units {
        model: "m".into(),
        mm_per_unit: 1000.0,
    };
    let mut report = build(&panels, &molds, &Tolerances::default(), &units);
    let ids: Vec<String> = report.panels.iter().map(|p| p.id.clone()).collect();
    let found = seams(&grids, &SeamOptions::default());
    report.seams = seam_rows(&found, None, &ids, units.mm_per_unit);
    report.set_jet_kinks(&found);
    assert_eq!(report.seams.len(), rows * (cols - 1) + cols * (rows - 1));
    (report, outlines)
}

/// The synthetic report written as `report.html` in a fresh folder.
fn synthetic_page() -> (
    isopanel::report::Report,
    tempfile::TempDir,
    std::path::PathBuf,
) {
    let (report, outlines) = synthetic();
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("report.html");
    html::write_html(&page, &report, &outlines).unwrap();
    (report, dir, page)
}

#[test]
fn report_renders_in_headless_chromium() {
    let (report, dir, page) = synthetic_page();
    assert!(
        report.summary.failed > 0 && report.summary.positive > 0 && report.summary.negative > 0
    );
    let shot = screenshot(&page, dir.path(), 1280, 4000);
    if let Some(keep) = std::env::var_os("ISOPANEL_KEEP_SCREENSHOT") {
        std::fs::copy(&shot, keep).unwrap();
    }
    let (w, h, px) = decode_rgb(&shot);
    assert_eq!((w, h), (1280, 4000));

    // Not blank: many colours and real contrast.
    let mut colours: Vec<[u8; 3]> = px.clone();
    colours.sort_unstable();
    colours.dedup();
    let lum: Vec<f64> = px
        .iter()
        .map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64)
        .collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    let var = lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len() as f64;
    // Pixels of the map fills (within ±10 per channel of the page's colours).
    let near = |hex: &str| {
        let c: Vec<i32> = (0..3)
            .map(|i| i32::from_str_radix(&hex[1 + 2 * i..3 + 2 * i], 16).unwrap())
            .collect();
        px.iter()
            .filter(|p| (0..3).all(|i| (p[i] as i32 - c[i]).abs() <= 10))
            .count()
    };
    let red = near(html::COLOR_SPHERE);
    let blue = near(html::COLOR_PSEUDOSPHERE);
    let green = near(html::COLOR_PASS);
    let orange = near(html::COLOR_FAIL);
    eprintln!(
        "screenshot {w}×{h}: {} colours, luminance mean {mean:.1} variance {var:.1}, sphere red {red} px, pseudosphere blue {blue} px, pass green {green} px, fail orange {orange} px",
        colours.len()
    );
    assert!(
        colours.len() > 50,
        "only {} distinct colours",
        colours.len()
    );
    assert!(var > 100.0, "luminance variance {var}");
    // The map's sphere red and pseudosphere blue, and the pass green.
    assert!(red > 2000, "sphere red on screen: {red} px");
    assert!(blue > 2000, "pseudosphere blue on screen: {blue} px");
    assert!(green > 2000, "pass green on screen: {green} px");
    assert!(orange > 200, "fail orange on screen: {orange} px");
}

#[test]
fn report_prints_every_column_on_a3_landscape() {
    let (report, dir, page) = synthetic_page();
    let json = serde_json::to_value(&report).unwrap();
    let pages = print::assert_prints_every_row(&page, dir.path(), &json);
    // Identification and summary, panel map, two pages of maps, molds and
    // histograms, the 48-row table: measured 6 pages.
    assert!((5..=7).contains(&pages), "{pages} pages");
    assert!(
        report.panels.iter().any(|p| !p.pass),
        "no failing row checked"
    );
}

#[test]
fn a_missing_browser_fails_with_the_install_command() {
    let (_, dir, page) = synthetic_page();
    let missing = dir.path().join("no-such-chromium");
    let err = std::panic::catch_unwind(|| print::print_pdf_with(&missing, &page, dir.path()))
        .expect_err("printing without a browser must fail");
    let msg = err.downcast_ref::<String>().cloned().unwrap_or_default();
    assert!(
        msg.contains("apt-get install -y chromium poppler-utils")
            && msg.contains("no-such-chromium"),
        "{msg}"
    );
}
