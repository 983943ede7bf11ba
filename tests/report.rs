//! The tolerance report: aggregation and pass/fail on synthetic panels,
//! the report.json keys (`docs/design.md`, "The report"), report.csv, seam kink and gap,
//! and the HTML page's content.

mod common;
use common::{MOLD_KEYS, PANEL_KEYS, SUMMARY_KEYS};
use isopanel::mesh::Grid;
use isopanel::molds::MoldKind;
use isopanel::report::json::{from_json, to_csv, to_json, CSV_HEADER};
use isopanel::report::seams::{seams, SeamOptions};
use isopanel::report::{
    build, html, ClusteringRow, EdgeSums, InputFile, JointRow, MoldMeasure, PanelMeasure, Report,
    RunId, SeamKinks, SeamRow, Tolerances, Units, CHECKS,
};
use isopanel::Vec3;
use std::path::Path;

fn metres() -> Units {
    Units {
        model: "m".into(),
        mm_per_unit: 1000.0,
    }
}

fn tol() -> Tolerances {
    Tolerances {
        delta_panel_max_mm: 5.0,
        delta_mold_max_mm: 0.5,
        l_err_max: 1e-3,
        kink_max_deg: 2.0,
        gap_max_mm: 1.0,
    }
}

/// A panel within every tolerance (values in metres).
fn good(id: &str, mold: &str, kind: MoldKind, vertices: usize, diag: f64) -> PanelMeasure {
    PanelMeasure {
        id: id.into(),
        mold: mold.into(),
        kind,
        k_mean: 0.01,
        delta_panel_max: 0.002,
        delta_panel_avg: 0.001,
        delta_mold_max: 0.0002,
        delta_mold_avg: 0.0001,
        bbox_diagonal: diag,
        vertices,
        edges: EdgeSums {
            diff_sq: 1e-8,
            len_sq: 1.0,
        },
        diag_err: 1e-5,
        kink_max_deg: 0.5,
        gap_max: 0.0001,
        iterations: 10,
        converged: true,
        dxf: format!("cut/{id}.dxf"),
    }
}

fn molds() -> Vec<MoldMeasure> {
    vec![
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
            curvature: 0.01,
            radius: Some(10.0),
            stl: Some("molds/S1.stl".into()),
            profile: None,
            angle_range: None,
        },
        MoldMeasure {
            id: "N1".into(),
            kind: MoldKind::Pseudosphere,
            curvature: -0.04,
            radius: Some(5.0),
            stl: Some("molds/N1.stl".into()),
            profile: None,
            angle_range: None,
        },
    ]
}

/// Five panels: two pass, three fail for different reasons.
fn sample() -> (Vec<PanelMeasure>, Report) {
    let mut p = vec![
        good("R01C01", "F", MoldKind::Plane, 100, 2.0),
        good("R01C02", "S1", MoldKind::Sphere, 300, 4.0),
        good("R01C03", "S1", MoldKind::Sphere, 100, 2.0),
        good("R02C01", "N1", MoldKind::Pseudosphere, 100, 2.0),
        good("R02C02", "N1", MoldKind::Pseudosphere, 400, 2.0),
    ];
    // R01C03: too far from its mold (0.6 mm > 0.5 mm) and a 3° kink.
    p[2].delta_mold_max = 0.0006;
    p[2].kink_max_deg = 3.0;
    // R02C01: did not converge, and L-err 2e-3.
    p[3].converged = false;
    p[3].edges = EdgeSums {
        diff_sq: 4e-6,
        len_sq: 1.0,
    };
    // R02C02: a NaN distance and a 1.5 mm gap.
    p[4].delta_panel_max = f64::NAN;
    p[4].gap_max = 0.0015;
    p[4].delta_panel_avg = 0.003;
    let r = build(&p, &molds(), &tol(), &metres());
    (p, r)
}

#[test]
fn pass_fail_and_failures() {
    let (_, r) = sample();
    let f: Vec<(&str, bool, Vec<&str>)> = r
        .panels
        .iter()
        .map(|p| {
            (
                p.id.as_str(),
                p.pass,
                p.failures.iter().map(|s| s.as_str()).collect(),
            )
        })
        .collect();
    assert_eq!(
        f,
        vec![
            ("R01C01", true, vec![]),
            ("R01C02", true, vec![]),
            ("R01C03", false, vec!["delta_mold_max", "kink_max_deg"]),
            ("R02C01", false, vec!["converged", "l_err"]),
            ("R02C02", false, vec!["delta_panel_max", "gap_max_mm"]),
        ]
    );
    // Every failure name is one of the documented checks.
    for p in &r.panels {
        for n in &p.failures {
            assert!(CHECKS.contains(&n.as_str()), "{n}");
        }
    }
    // Exactly at the limit passes; just above fails.
    let mut edge = good("X", "F", MoldKind::Plane, 10, 1.0);
    edge.delta_panel_max = 0.005;
    edge.gap_max = 0.001;
    let r1 = build(&[edge.clone()], &molds(), &tol(), &metres());
    assert!(r1.panels[0].pass, "{:?}", r1.panels[0].failures);
    edge.gap_max = 0.001 * (1.0 + 1e-9);
    let r2 = build(&[edge], &molds(), &tol(), &metres());
    assert_eq!(r2.panels[0].failures, vec!["gap_max_mm".to_string()]);
}

#[test]
fn summary_aggregation() {
    let (p, r) = sample();
    let s = &r.summary;
    assert_eq!((s.panels, s.molds), (5, 3));
    assert_eq!((s.flat, s.positive, s.negative), (1, 2, 2));
    assert_eq!((s.failed, s.pass), (3, false));
    // Maxima in mm; the NaN distance propagates to the summary maximum.
    assert!(s.delta_panel_max.is_nan());
    assert!((s.delta_mold_max - 0.6).abs() < 1e-12);
    assert!((s.kink_max_deg - 3.0).abs() < 1e-12);
    assert!((s.gap_max_mm - 1.5).abs() < 1e-12);
    // Vertex-weighted averages: weights 100, 300, 100, 100, 400 of 1000.
    let dp_avg = (0.001 * 600.0 + 0.003 * 400.0) / 1000.0 * 1000.0;
    assert!(
        (s.delta_panel_avg - dp_avg).abs() < 1e-12,
        "{}",
        s.delta_panel_avg
    );
    assert!((s.delta_mold_avg - 0.1).abs() < 1e-12);
    // _rel: divided by the mean panel diagonal (2+4+2+2+2)/5 = 2.4 m.
    assert!((s.normalization_mm - 2400.0).abs() < 1e-9);
    assert!((s.delta_mold_max_rel - 0.0006 / 2.4).abs() < 1e-15);
    assert!((s.delta_panel_avg_rel - dp_avg / 1000.0 / 2.4).abs() < 1e-15);
    assert!((s.delta_mold_avg_rel - 0.0001 / 2.4).abs() < 1e-15);
    assert!((r.panels[1].delta_mold_avg_rel - 0.0001 / 2.4).abs() < 1e-15);
    // L-err over all edges: sqrt((4·1e-8 + 4e-6) / 5), not the mean of ratios.
    let l = ((4.0 * 1e-8 + 4e-6) / 5.0f64).sqrt();
    assert!((s.l_err - l).abs() < 1e-15, "{} vs {l}", s.l_err);
    assert!((r.panels[0].l_err - 1e-4).abs() < 1e-15);
    assert!((r.panels[3].l_err - 2e-3).abs() < 1e-15);
    // Panel values converted to mm.
    assert!((r.panels[0].delta_panel_max - 2.0).abs() < 1e-12);
    assert!((r.panels[4].gap_max_mm - 1.5).abs() < 1e-12);
    // Molds: radius in mm, panels listed in panel order.
    assert_eq!(r.molds[1].radius_mm, Some(10000.0));
    assert_eq!(r.molds[0].radius_mm, None);
    assert_eq!(r.molds[1].panels, vec!["R01C02", "R01C03"]);
    assert_eq!(r.molds[2].panels, vec!["R02C01", "R02C02"]);
    // All passing: summary passes.
    let ok: Vec<PanelMeasure> = p[..2].to_vec();
    let r = build(&ok, &molds(), &tol(), &metres());
    assert!(r.summary.pass && r.summary.failed == 0);
}

#[test]
fn edge_sums_from_grids() {
    let m = Grid::from_fn(8, 6, (0.0, 1.0), (0.0, 2.0), |u, v| {
        Vec3::new(u, v, 0.3 * u * v)
    });
    let mp = m.map(|p| p * 1.001);
    let e = EdgeSums::from_grids(&m, &mp);
    assert!((e.l_err() - 1e-3).abs() < 1e-12, "{}", e.l_err());
    // Two panels with different errors aggregate as one edge set.
    let mq = m.map(|p| p * 1.003);
    let e2 = EdgeSums::from_grids(&m, &mq);
    let both = e.add(&e2);
    let expect = ((1e-6 + 9e-6) / 2.0f64).sqrt();
    assert!((both.l_err() - expect).abs() < 1e-12);
    assert_eq!(EdgeSums::from_grids(&m, &m).l_err(), 0.0);
}

/// Beyond the issue's keys, this report also carries these.
const EXTRA_SUMMARY_KEYS: [&str; 1] = ["normalization_mm"];
const EXTRA_PANEL_KEYS: [&str; 1] = ["failures"];

fn keys(v: &serde_json::Value) -> Vec<String> {
    v.as_object().expect("object").keys().cloned().collect()
}

#[test]
fn json_keys_as_issue_lists() {
    let (mut p, with_nan) = sample();
    p[4].delta_panel_max = 0.007;
    let r = build(&p, &molds(), &tol(), &metres());
    let text = to_json(&r);
    assert_eq!(text, to_json(&r), "deterministic text");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for k in ["summary", "tolerances", "units", "molds", "panels"] {
        assert!(v.get(k).is_some(), "top-level key {k}");
    }
    let s = keys(&v["summary"]);
    for k in SUMMARY_KEYS.iter().chain(&EXTRA_SUMMARY_KEYS) {
        assert!(s.contains(&k.to_string()), "summary.{k} missing");
    }
    assert_eq!(v["molds"].as_array().unwrap().len(), 3);
    for m in v["molds"].as_array().unwrap() {
        let mk = keys(m);
        for k in MOLD_KEYS {
            assert!(mk.contains(&k.to_string()), "molds[].{k} missing");
        }
    }
    assert_eq!(v["panels"].as_array().unwrap().len(), 5);
    for p in v["panels"].as_array().unwrap() {
        let pk = keys(p);
        for k in PANEL_KEYS.iter().chain(&EXTRA_PANEL_KEYS) {
            assert!(pk.contains(&k.to_string()), "panels[].{k} missing");
        }
    }
    // Types and values that consumers rely on.
    assert_eq!(v["summary"]["pass"], serde_json::json!(false));
    assert_eq!(v["summary"]["failed"], serde_json::json!(3));
    assert_eq!(v["molds"][1]["kind"], serde_json::json!("sphere"));
    assert_eq!(v["molds"][0]["kind"], serde_json::json!("plane"));
    assert_eq!(v["molds"][0]["stl"], serde_json::Value::Null);
    assert_eq!(v["molds"][1]["stl"], serde_json::json!("molds/S1.stl"));
    assert_eq!(
        v["molds"][2]["panels"],
        serde_json::json!(["R02C01", "R02C02"])
    );
    assert_eq!(v["panels"][3]["converged"], serde_json::json!(false));
    assert_eq!(v["panels"][0]["dxf"], serde_json::json!("cut/R01C01.dxf"));
    assert_eq!(
        v["panels"][2]["delta_mold_max"].as_f64(),
        Some(r.panels[2].delta_mold_max)
    );
    assert_eq!(v["tolerances"]["gap_max_mm"].as_f64(), Some(1.0));
    // Key order in the text is the struct order (the issue's order).
    let summary_text =
        &text[text.find("\"summary\"").unwrap()..text.find("\"tolerances\"").unwrap()];
    let pos: Vec<usize> = SUMMARY_KEYS
        .iter()
        .chain(&EXTRA_SUMMARY_KEYS)
        .map(|k| summary_text.find(&format!("\"{k}\":")).unwrap())
        .collect();
    assert!(
        pos.windows(2).all(|w| w[0] < w[1]),
        "summary keys out of order"
    );
    // Round trip: equal values; with a NaN (written as null) equal bytes.
    let back = from_json(&text, Path::new("report.json")).unwrap();
    assert_eq!(back, r);
    let nan_text = to_json(&with_nan);
    assert!(nan_text.contains("\"delta_panel_max\": null"));
    let back = from_json(&nan_text, Path::new("report.json")).unwrap();
    assert!(back.summary.delta_panel_max.is_nan());
    assert_eq!(to_json(&back), nan_text);
}

/// The CSV column of each JSON panel key: the key with its unit.
fn csv_column(json_key: &str) -> String {
    match json_key {
        "k_mean" => "k_mean_per_m2".into(),
        "l_err" | "diag_err" => format!("{json_key}_ratio"),
        k if k.starts_with("delta_") && !k.ends_with("_rel") => format!("{k}_mm"),
        k => k.into(),
    }
}

/// A run identification as the pipeline fills it in.
fn run_id() -> RunId {
    RunId {
        project: "wave, roof".into(),
        tool: "isopanel".into(),
        version: "9.9.9".into(),
        inputs: vec![
            InputFile {
                role: "config".into(),
                file: "wave.toml".into(),
                sha256: "ab".repeat(32),
            },
            InputFile {
                role: "surface".into(),
                file: "wave.obj".into(),
                sha256: "cd".repeat(32),
            },
        ],
        sample: None,
    }
}

#[test]
fn csv_header_and_rows() {
    let (_, mut r) = sample();
    r.run = run_id();
    // Curvature in 1/m² whatever the model unit: the same panels in mm.
    let mut r_mm = r.clone();
    r_mm.units = Units {
        model: "mm".into(),
        mm_per_unit: 1.0,
    };
    for p in &mut r_mm.panels {
        p.k_mean *= 1e-6;
    }
    let text = to_csv(&r);
    // The identification: `#` lines first, without commas, then the table.
    let preamble: Vec<&str> = text.lines().take_while(|l| l.starts_with('#')).collect();
    assert_eq!(preamble.len(), 4, "{text}");
    assert!(preamble.iter().all(|l| !l.contains(',')), "{preamble:?}");
    assert_eq!(
        preamble[0],
        "# isopanel 9.9.9 tolerance report; project wave  roof"
    );
    assert_eq!(
        preamble[1],
        format!("# config wave.toml sha256 {}", "ab".repeat(32))
    );
    assert_eq!(
        preamble[2],
        format!("# surface wave.obj sha256 {}", "cd".repeat(32))
    );
    let mut rd = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header, CSV_HEADER.to_vec());
    for k in PANEL_KEYS {
        let c = csv_column(k);
        assert!(header.contains(&c), "csv column {c} (JSON {k}) missing");
    }
    // Every measured column names its unit.
    for h in &header {
        let unitless = [
            "id",
            "mold",
            "kind",
            "iterations",
            "converged",
            "pass",
            "failures",
            "dxf",
            "cause",
            "suggestion",
        ];
        assert!(
            unitless.contains(&h.as_str())
                || ["_mm", "_deg", "_per_m2", "_rel", "_ratio"]
                    .iter()
                    .any(|u| h.ends_with(u)),
            "column {h} has no unit"
        );
    }
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), r.panels.len());
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    for (row, p) in rows.iter().zip(&r.panels) {
        assert_eq!(&row[col("id")], p.id);
        assert_eq!(row[col("pass")].parse::<bool>().unwrap(), p.pass);
        assert_eq!(row[col("l_err_ratio")].parse::<f64>().unwrap(), p.l_err);
        assert_eq!(row[col("gap_max_mm")].parse::<f64>().unwrap(), p.gap_max_mm);
        assert_eq!(row[col("k_mean_per_m2")].parse::<f64>().unwrap(), p.k_mean);
        assert_eq!(row[col("failures")], p.failures.join(";"));
    }
    // The NaN distance is an empty field, not a made-up number.
    assert_eq!(&rows[4][col("delta_panel_max_mm")], "");
    assert_eq!(&rows[2][col("kind")], "sphere");
    // A model in mm: K = 1e-8 /mm² is 0.01 /m².
    let text_mm = to_csv(&r_mm);
    let mut rd = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_reader(text_mm.as_bytes());
    let k: f64 = rd.records().next().unwrap().unwrap()[col("k_mean_per_m2")]
        .parse()
        .unwrap();
    assert!((k - 0.01).abs() < 1e-15, "{k}");
}

/// A planar `n × n` panel spanning `[0, s]²` in the frame (origin, e1, e2).
fn planar(n: usize, m: usize, o: Vec3, e1: Vec3, e2: Vec3, s: f64) -> Grid {
    Grid::from_fn(n, m, (0.0, s), (0.0, s), |u, v| o + e1 * u + e2 * v)
}

#[test]
fn seam_kink_ten_degrees() {
    let a10 = 10f64.to_radians();
    // A in z = 0 on x ∈ [-1, 0]; B folded 10° about the y axis at x = 0.
    let a = planar(11, 11, Vec3::new(-1.0, 0.0, 0.0), Vec3::x(), Vec3::y(), 1.0);
    let b = planar(
        11,
        11,
        Vec3::zeros(),
        Vec3::new(a10.cos(), 0.0, a10.sin()),
        Vec3::y(),
        1.0,
    );
    let s = seams(&[a.clone(), b.clone()], &SeamOptions::default());
    assert_eq!(s.seams.len(), 1);
    assert_eq!((s.seams[0].a, s.seams[0].b), (0, 1));
    assert_eq!(s.seams[0].edges, 20, "10 seam edges on each side");
    for k in &s.kink_max_deg {
        assert!((k - 10.0).abs() < 0.01, "kink {k}");
    }
    assert!(s.gap_max.iter().all(|&g| g < 1e-12));

    // Opposite winding (B transposed) and a finer resampling of B along the
    // seam: still one seam, still 10°.
    let bt = Grid::from_fn(17, 9, (0.0, 1.0), (0.0, 1.0), |u, v| {
        Vec3::new(v * a10.cos(), u, v * a10.sin())
    });
    let s = seams(&[a.clone(), bt], &SeamOptions::default());
    assert_eq!(s.seams.len(), 1);
    assert!(
        (s.kink_max_deg[0] - 10.0).abs() < 0.01,
        "{}",
        s.kink_max_deg[0]
    );
    assert!(s.gap_max[0] < 1e-12, "{}", s.gap_max[0]);
}

#[test]
fn seam_known_gap() {
    // B coplanar with A but lifted by 2 mm (panels in metres): gap 0.002.
    let a = planar(11, 11, Vec3::new(-1.0, 0.0, 0.0), Vec3::x(), Vec3::y(), 1.0);
    let b = planar(
        11,
        11,
        Vec3::new(0.0, 0.0, 0.002),
        Vec3::x(),
        Vec3::y(),
        1.0,
    );
    let s = seams(&[a, b], &SeamOptions::default());
    assert_eq!(s.seams.len(), 1);
    assert!((s.gap_max[0] - 0.002).abs() < 1e-12, "{}", s.gap_max[0]);
    assert!((s.gap_max[1] - 0.002).abs() < 1e-12);
    assert!(s.kink_max_deg[0] < 1e-9);

    // B pulled apart in the plane by 3 mm: gap 0.003 (between the boundaries).
    let a = planar(11, 11, Vec3::new(-1.0, 0.0, 0.0), Vec3::x(), Vec3::y(), 1.0);
    let b = planar(
        11,
        11,
        Vec3::new(0.003, 0.0, 0.0),
        Vec3::x(),
        Vec3::y(),
        1.0,
    );
    let s = seams(&[a, b], &SeamOptions::default());
    assert!((s.gap_max[0] - 0.003).abs() < 1e-12, "{}", s.gap_max[0]);

    // A joint of any width, boundary to nearest boundary: 10 cm (an edge,
    // far more than the quarter edge within which boundaries match) and
    // 24 cm are gaps of one seam; a kink across it is measured too.
    for w in [0.1, 0.24] {
        let a = planar(11, 11, Vec3::new(-1.0, 0.0, 0.0), Vec3::x(), Vec3::y(), 1.0);
        let b = planar(11, 11, Vec3::new(w, 0.0, 0.0), Vec3::x(), Vec3::y(), 1.0);
        let s = seams(&[a, b], &SeamOptions::default());
        assert_eq!(s.seams.len(), 1, "{w}");
        assert!((s.gap_max[0] - w).abs() < 1e-12, "{w}: {}", s.gap_max[0]);
        assert!((s.gap_max[1] - w).abs() < 1e-12, "{w}: {}", s.gap_max[1]);
        assert!(s.kink_max_deg[0] < 1e-9);
    }
    let a10 = 10f64.to_radians();
    let a = planar(11, 11, Vec3::new(-1.0, 0.0, 0.0), Vec3::x(), Vec3::y(), 1.0);
    let e1 = Vec3::new(a10.cos(), 0.0, a10.sin());
    let b = planar(11, 11, Vec3::new(0.1, 0.0, 0.0), e1, Vec3::y(), 1.0);
    let s = seams(&[a, b], &SeamOptions::default());
    assert!((s.gap_max[0] - 0.1).abs() < 1e-12, "{}", s.gap_max[0]);
    assert!(
        (s.kink_max_deg[0] - 10.0).abs() < 1e-9,
        "{}",
        s.kink_max_deg[0]
    );
    // Beyond a quarter of the panel's side (30 cm of 1 m): a hole between
    // panels, not a joint.
    let a = planar(11, 11, Vec3::new(-1.0, 0.0, 0.0), Vec3::x(), Vec3::y(), 1.0);
    let b = planar(11, 11, Vec3::new(0.3, 0.0, 0.0), Vec3::x(), Vec3::y(), 1.0);
    let s = seams(&[a, b], &SeamOptions::default());
    assert!(s.seams.is_empty());
    // Side by side along the surface's outer boundary, panels do not see
    // each other's outer edges as a joint (they look outwards, off the panel).
    let a = planar(11, 11, Vec3::new(-1.0, 0.0, 0.0), Vec3::x(), Vec3::y(), 1.0);
    let b = planar(11, 11, Vec3::new(0.0, 0.0, 0.0), Vec3::x(), Vec3::y(), 1.0);
    let s = seams(&[a, b], &SeamOptions::default());
    assert_eq!(s.seams.len(), 1);
    assert!(s.gap_max.iter().all(|&g| g < 1e-12), "{:?}", s.gap_max);
}

#[test]
fn seam_corner_contact_is_not_a_seam() {
    // A 2 × 2 layout of a cylinder split at the same parameter lines: four
    // seams (the two diagonal pairs meet at one point only). The kink at a
    // seam is the angle between neighbouring boundary faces, here the angle
    // subtended by one face across the seam on the radius-5 cylinder.
    let r = 5.0;
    let n = 9;
    let piece = |i: usize, j: usize| {
        let (t0, y0) = (i as f64 * 0.2, j as f64 * 1.0);
        Grid::from_fn(n, n, (t0, t0 + 0.2), (y0, y0 + 1.0), |t, y| {
            Vec3::new(r * t.sin(), y, r * t.cos())
        })
    };
    let panels = vec![piece(0, 0), piece(0, 1), piece(1, 0), piece(1, 1)];
    let s = seams(&panels, &SeamOptions::default());
    let pairs: Vec<(usize, usize)> = s.seams.iter().map(|s| (s.a, s.b)).collect();
    assert_eq!(pairs, vec![(0, 1), (0, 2), (1, 3), (2, 3)]);
    // Across the t-seam the boundary faces' normals differ by one face step
    // in t (0.2/8 rad); across the y-seam the faces are parallel in t.
    let step = (0.2f64 / 8.0).to_degrees();
    let across_t = &s.seams[1];
    assert!(
        (across_t.kink_max_deg - step).abs() < 1e-9,
        "{}",
        across_t.kink_max_deg
    );
    assert!(
        s.seams[0].kink_max_deg < 1e-9,
        "{}",
        s.seams[0].kink_max_deg
    );
    assert!(s.gap_max.iter().all(|&g| g < 1e-12));
}

#[test]
fn html_page_content() {
    let (_, mut r) = sample();
    r.panels[0].id = "<script>alert('x')</script>&".into();
    let outlines: Vec<Vec<Vec3>> = (0..r.panels.len())
        .map(|i| {
            let g = planar(
                5,
                5,
                Vec3::new(i as f64 * 1.0, 0.0, 0.0),
                Vec3::x(),
                Vec3::y(),
                1.0,
            );
            g.boundary_loop().iter().map(|&k| g.pts[k]).collect()
        })
        .collect();
    let page = html::render(&r, &outlines);
    assert_eq!(page, html::render(&r, &outlines), "deterministic");
    assert!(page.starts_with("<!DOCTYPE html>"));
    assert!(page.contains("FAIL — 3 of 5 panels outside tolerance"));
    // Escaped, never raw.
    assert!(!page.contains("<script>alert"));
    assert!(page.contains("&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt;&amp;"));
    // Self-contained: no external resources.
    for bad in ["src=", "href=", "@import", "url("] {
        assert!(
            !page.contains(bad),
            "page refers to an external resource: {bad}"
        );
    }
    // Five maps with a polygon per panel (the panel map outlines the 3
    // failing panels once more), each with a north arrow's head; seven
    // histograms.
    assert_eq!(page.matches("<polygon").count(), 5 * r.panels.len() + 3 + 5);
    assert_eq!(page.matches("class=\"hist\"").count(), 7);
    assert!(page.contains(html::COLOR_SPHERE) && page.contains(html::COLOR_PSEUDOSPHERE));
    // Failing panels first in the table, then by id.
    let table = &page[page.find("<h2>Panels</h2>").unwrap()..];
    let at = |id: &str| table.find(&format!(">{id}<")).unwrap();
    assert!(at("R01C03") < at("R02C01"));
    assert!(at("R02C01") < at("R02C02"));
    assert!(at("R02C02") < at("R01C02"));
    // A passing report says so.
    let ok = build(
        &[good("A", "F", MoldKind::Plane, 4, 1.0)],
        &molds(),
        &tol(),
        &metres(),
    );
    let page = html::render(&ok, &[]);
    assert!(page.contains("PASS — all 1 panels within tolerance"));
}

#[test]
fn seams_of_a_full_layout() {
    // 20 × 20 panels of 32 × 32 vertices split at the same parameter lines
    // of a wave roof: exactly the 2·20·19 edge-sharing pairs, no gap, and
    // kinks no larger than the largest angle between neighbouring faces of
    // the underlying fine grid.
    let (n, res) = (20usize, 32usize);
    let f = |x: f64, y: f64| Vec3::new(x, y, 2.0 * (x * 0.3).sin() * (y * 0.2).cos());
    let mut panels = Vec::new();
    for r in 0..n {
        for c in 0..n {
            let (x0, y0) = (c as f64 * 2.0, r as f64 * 2.0);
            panels.push(Grid::from_fn(res, res, (x0, x0 + 2.0), (y0, y0 + 2.0), f));
        }
    }
    let t = std::time::Instant::now();
    let s = seams(&panels, &SeamOptions::default());
    eprintln!(
        "seams of {} panels of {res}×{res}: {:?}",
        panels.len(),
        t.elapsed()
    );
    assert_eq!(s.seams.len(), 2 * n * (n - 1));
    for seam in &s.seams {
        let (ra, ca, rb, cb) = (seam.a / n, seam.a % n, seam.b / n, seam.b % n);
        assert_eq!(ra.abs_diff(rb) + ca.abs_diff(cb), 1, "{seam:?}");
        assert_eq!(seam.edges, 2 * (res - 1));
    }
    assert!(s.gap_max.iter().all(|&g| g < 1e-12));
    // Oracle: largest angle between faces adjacent across any grid line of
    // the whole surface sampled at the panels' spacing.
    let h = 2.0 / (res - 1) as f64;
    let normal = |x: f64, y: f64| {
        let g = Grid::from_fn(2, 2, (x, x + h), (y, y + h), f);
        g.face_normal(g.face(0, 0))
    };
    let mut oracle: f64 = 0.0;
    for k in 1..n {
        let seam_x = k as f64 * 2.0;
        for j in 0..(n * (res - 1)) {
            let y = j as f64 * h;
            let (a, b) = (normal(seam_x - h, y), normal(seam_x, y));
            oracle = oracle.max(a.angle(&b).to_degrees());
            let (a, b) = (normal(y, seam_x - h), normal(y, seam_x));
            oracle = oracle.max(a.angle(&b).to_degrees());
        }
    }
    let kmax = s.kink_max_deg.iter().copied().fold(0.0, f64::max);
    eprintln!("kink max {kmax:.6}° (oracle {oracle:.6}°)");
    assert!(
        (kmax - oracle).abs() < 1e-6 * oracle.max(1.0),
        "{kmax} vs {oracle}"
    );
}

/// Adjacent unit squares in a row along x (panel `i` at x = i), or in the
/// xz plane (a facade facing -y) when `facade`.
fn row_outlines(n: usize, facade: bool) -> Vec<Vec<Vec3>> {
    (0..n)
        .map(|i| {
            let e2 = if facade { Vec3::z() } else { Vec3::y() };
            let g = planar(5, 5, Vec3::new(i as f64, 0.0, 0.0), Vec3::x(), e2, 1.0);
            g.boundary_loop().iter().map(|&k| g.pts[k]).collect()
        })
        .collect()
}

/// The `data-max` of the `k`-th colour legend.
fn legend_max(page: &str, k: usize) -> f64 {
    let key = "data-max=\"";
    let at = page.match_indices(key).nth(k).expect("a legend").0 + key.len();
    page[at..at + page[at..].find('"').unwrap()]
        .parse()
        .unwrap()
}

#[test]
fn html_identifies_the_run_and_draws_the_maps() {
    let (mut p, _) = sample();
    p[1].mold = "S2".into();
    let mut m = molds();
    m.push(MoldMeasure {
        id: "S2".into(),
        kind: MoldKind::Sphere,
        curvature: 0.02,
        radius: Some(7.0),
        stl: Some("molds/S2.stl".into()),
        profile: None,
        angle_range: None,
    });
    let mut r = build(&p, &m, &tol(), &metres());
    r.run = run_id();
    r.seams = vec![
        SeamRow {
            a: "R01C01".into(),
            b: "R01C02".into(),
            kink_max_deg: 0.5,
            gap_max_mm: 0.1,
            ..Default::default()
        },
        SeamRow {
            a: "R01C02".into(),
            b: "R01C03".into(),
            kink_max_deg: 3.0,
            gap_max_mm: 0.1,
            ..Default::default()
        },
    ];
    let outlines = row_outlines(r.panels.len(), false);
    let page = html::render(&r, &outlines);
    // The run: project, version and every input's sha256, before the banner.
    let banner = page.find("class=\"banner").unwrap();
    for needle in [
        "wave, roof".to_string(),
        "isopanel 9.9.9".into(),
        format!("wave.toml <span class=\"sha\">sha256 {}", "ab".repeat(32)),
        format!("wave.obj <span class=\"sha\">sha256 {}", "cd".repeat(32)),
    ] {
        let at = page
            .find(&needle)
            .unwrap_or_else(|| panic!("{needle} missing"));
        assert!(at < banner, "{needle} after the banner");
    }
    // Deviation legend: 0 to the largest finite δ_panel,max (mm); kink
    // legend: 0 to the largest seam kink.
    let dmax = r
        .panels
        .iter()
        .map(|p| p.delta_panel_max)
        .filter(|d| d.is_finite())
        .fold(0.0, f64::max);
    assert_eq!(dmax, 2.0, "the sample's largest finite δ_panel,max");
    assert_eq!(legend_max(&page, 0), dmax);
    assert_eq!(legend_max(&page, 1), 3.0);
    assert!(page.contains(">2 mm</text>") && page.contains(">3 °</text>"));
    // The kink and jet kink maps draw each seam once, along the shared edge.
    assert_eq!(page.matches("<polyline").count(), 2 * 2);
    // Every id is written on the panel map, not only in a hover title.
    let map = &page[page.find("class=\"map panels\"").unwrap()..];
    let map = &map[..map.find("</svg>").unwrap()];
    for p in &r.panels {
        let label = format!(">{}</text>", html::escape(&p.id));
        assert!(map.contains(&label), "label {label} missing");
    }
    // Axes in metres (0 to 5 along the row) and a north arrow.
    assert!(map.contains(">5</text>") && map.contains(">m</text>"));
    assert_eq!(map.matches("class=\"north\"").count(), 1);
    // Molds told apart: four molds, four distinct swatch colours, the
    // spheres' two in different hues.
    let molds_table = &page[page.find("<h2>Molds</h2>").unwrap()..];
    let molds_table = &molds_table[..molds_table.find("</table>").unwrap()];
    let mut swatches: Vec<&str> = molds_table
        .match_indices("background:")
        .map(|(i, _)| &molds_table[i + 11..i + 18])
        .collect();
    assert_eq!(swatches.len(), 4, "{molds_table}");
    swatches.sort_unstable();
    swatches.dedup();
    assert_eq!(swatches.len(), 4, "{swatches:?}");
    // Per-mold worst values: S1 holds only R01C03 now.
    let s1 = r.molds.iter().find(|m| m.id == "S1").unwrap();
    assert_eq!(s1.panels, ["R01C03"]);
    assert_eq!(s1.delta_mold_max, r.panels[2].delta_mold_max);
    assert_eq!(s1.kink_max_deg, 3.0);
    assert_eq!(s1.failed, 1);
    let n1 = r.molds.iter().find(|m| m.id == "N1").unwrap();
    assert!(
        n1.delta_panel_max.is_nan(),
        "a NaN panel makes its mold NaN"
    );
    assert_eq!(n1.l_err_max, r.panels[3].l_err);
    // A facade facing south: no north on the page plane, so no arrow.
    let page = html::render(&r, &row_outlines(r.panels.len(), true));
    assert!(!page.contains("class=\"north\""));
    // The identification is in report.json, and reads back.
    let text = to_json(&r);
    let back = from_json(&text, Path::new("report.json")).unwrap();
    assert_eq!(back.run, r.run);
    assert_eq!(back.seams, r.seams);
}

/// The sample with two seams and their jet kinks, `joint` with the kinks
/// before a joint seam step that lowered them.
fn jet_sample(joint: bool) -> (Report, Vec<Vec<Vec3>>) {
    let (_, mut r) = sample();
    let seam = |a: &str, b: &str, kink: f64, jet: f64, before: (f64, f64)| SeamRow {
        a: a.into(),
        b: b.into(),
        kink_max_deg: kink,
        gap_max_mm: 0.01,
        kink_jet_max_deg: jet,
        kink_jet_mean_deg: jet / 2.0,
        before: joint.then_some(SeamKinks {
            kink_max_deg: before.0,
            kink_jet_max_deg: before.1,
            kink_jet_mean_deg: before.1 / 2.0,
        }),
    };
    // The largest jet kink before the step (1.5°) and after it (0.25°) are
    // on different seams.
    r.seams = vec![
        seam("R01C01", "R01C02", 0.4, 0.25, (0.9, 0.6)),
        seam("R01C02", "R01C03", 3.0, 0.125, (3.5, 1.5)),
    ];
    for (p, jet) in r.panels.iter_mut().zip([0.25, 0.25, 0.125, f64::NAN, 0.0]) {
        p.kink_jet_max_deg = jet;
    }
    r.summary.kink_jet_max_deg = 0.25;
    r.summary.kink_jet_mean_deg = 0.0625;
    if joint {
        r.joint_seams = Some(JointRow {
            sweeps: 2,
            windows_solved: 7,
            windows_kept: 5,
            windows_left_alone: 3,
            skip_below_deg: 0.05,
            before: SeamKinks {
                kink_max_deg: 3.5,
                kink_jet_max_deg: 1.5,
                kink_jet_mean_deg: 0.375,
            },
        });
    }
    let outlines = row_outlines(r.panels.len(), false);
    (r, outlines)
}

/// The summary row `name` of a page: its value cell.
fn summary_value<'a>(page: &'a str, name: &str) -> &'a str {
    let key = format!("<tr><td class=\"t\">{name}</td><td>");
    let at = page
        .find(&key)
        .unwrap_or_else(|| panic!("row {name} missing"))
        + key.len();
    &page[at..at + page[at..].find("</td>").unwrap()]
}

#[test]
fn html_shows_the_kinks_before_and_after_the_joint_seam_step() {
    let (r, outlines) = jet_sample(true);
    let page = html::render(&r, &outlines);
    assert_eq!(page, html::render(&r, &outlines), "deterministic");
    // Summary: before → after; the jet rows carry no tolerance.
    assert_eq!(summary_value(&page, "kink angle max (°)"), "3.5 → 3");
    assert_eq!(summary_value(&page, "jet kink max (°)"), "1.5 → 0.25");
    assert_eq!(summary_value(&page, "jet kink mean (°)"), "0.375 → 0.0625");
    assert!(page.contains("jet kink max (°)</td><td>1.5 → 0.25</td><td></td><td></td>"));
    assert!(page.contains("The kink tolerance judges the face-normal kink"));
    assert!(page.contains(
        "The joint seam step ran 2 sweeps, solved 7 windows of which 5 were kept, left 3 alone (seams kinking less than 0.05°); its run time is in manifest.json."
    ));
    // The face-normal kink map, then the jet kink before and after.
    let at = |class: &str| {
        page.find(&format!("class=\"map {class}\""))
            .unwrap_or_else(|| panic!("map {class} missing"))
    };
    assert!(at("kink") < at("kink-jet-before") && at("kink-jet-before") < at("kink-jet-after"));
    assert!(!page.contains("class=\"map kink-jet\""));
    // Legends: deviation, face kink, jet before, jet after; the two jet
    // maps on one scale, the largest jet kink before or after the step.
    assert_eq!(legend_max(&page, 1), 3.0);
    assert_eq!(legend_max(&page, 2), 1.5);
    assert_eq!(legend_max(&page, 3), 1.5);
    // So the same seam kink reads the same colour in both: the 0.25° seam
    // after the step is in the second class of eight (0.25 / 1.5 · 8 = 1.3).
    let after = &page[at("kink-jet-after")..];
    let after = &after[..after.find("</svg>").unwrap()];
    assert!(after.contains(&format!("stroke=\"{}\"", html::KINK_SCALE[1])));
    // Each map draws each seam once.
    assert_eq!(page.matches("<polyline").count(), 3 * 2);
    // The panel table has the jet kink beside the kink.
    assert!(page.contains("<th>kink °</th><th>jet kink °</th>"));
    assert!(page.contains(r#"<td data-v="3e0" class="bad">3</td><td data-v="1.25e-1">0.125</td>"#));
    // It round-trips through report.json.
    let back = from_json(&to_json(&r), Path::new("report.json")).unwrap();
    assert_eq!(back.seams, r.seams);
    assert_eq!(back.joint_seams, r.joint_seams);
}

#[test]
fn html_without_the_joint_seam_step_has_one_jet_kink_map() {
    let (r, outlines) = jet_sample(false);
    let page = html::render(&r, &outlines);
    assert_eq!(summary_value(&page, "kink angle max (°)"), "3");
    assert_eq!(summary_value(&page, "jet kink max (°)"), "0.25");
    assert_eq!(summary_value(&page, "jet kink mean (°)"), "0.0625");
    assert!(!page.contains("joint seam step ran"));
    assert_eq!(page.matches("class=\"map kink-jet\"").count(), 1);
    assert!(!page.contains("kink-jet-before") && !page.contains("kink-jet-after"));
    // Its scale: 0 to the largest jet kink, no tolerance line (that judges
    // the face-normal kink, whose legend keeps it).
    assert_eq!(legend_max(&page, 2), 0.25);
    let legend = |k: usize| {
        let l = &page[page.match_indices("class=\"legend\"").nth(k).unwrap().0..];
        &l[..l.find("</svg>").unwrap()]
    };
    assert!(legend(1).contains("tol 2"));
    assert!(!legend(2).contains("tol") && !legend(2).contains("tolerance"));
    assert_eq!(page.matches("<polyline").count(), 2 * 2);
}

/// A 100 × 100-panel wave roof at resolution 8 through the report writer:
/// its seams found as in a run, the page under 10 MB.
#[test]
fn report_of_10000_panels_stays_under_10_mb() {
    let (rows, cols, res) = (100usize, 100usize, 8usize);
    let f = |x: f64, y: f64| Vec3::new(x, y, 2.0 * (x * 0.05).sin() * (y * 0.05).sin());
    let mut grids = Vec::new();
    let mut panels = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let (x0, y0) = (c as f64, r as f64);
            let g = Grid::from_fn(res, res, (x0, x0 + 1.0), (y0, y0 + 1.0), f);
            let i = r * cols + c;
            let (kind, mold) = match i % 3 {
                0 => (MoldKind::Plane, "F"),
                1 => (MoldKind::Sphere, "S1"),
                _ => (MoldKind::Pseudosphere, "N1"),
            };
            let mut p = good(&format!("R{:03}C{:03}", r + 1, c + 1), mold, kind, 64, 1.4);
            p.delta_panel_max = 0.0003 * (1 + i % 13) as f64;
            p.delta_mold_max = 0.00001 * (1 + i % 17) as f64;
            // One panel in 50 fails.
            if i % 50 == 7 {
                p.delta_mold_max = 0.0009;
            }
            panels.push(p);
            grids.push(g);
        }
    }
    let s = seams(&grids, &SeamOptions::default());
    let outlines: Vec<Vec<Vec3>> = grids
        .iter()
        .map(|g| g.boundary_loop().iter().map(|&k| g.pts[k]).collect())
        .collect();
    let mut r = build(&panels, &molds(), &tol(), &metres());
    let ids: Vec<String> = r.panels.iter().map(|p| p.id.clone()).collect();
    r.seams = isopanel::report::seam_rows(&s, None, &ids, 1000.0);
    assert_eq!(r.seams.len(), 2 * rows * (cols - 1), "grid seams");
    assert_eq!(r.summary.failed, 200);
    // As `clustering.method = "fewest"` reports it: every curved panel has
    // its interval of mold curvatures (×4 each way around its K*), so the
    // page holds a bar per curved panel as well.
    for (i, p) in r.panels.iter_mut().enumerate() {
        let k = match p.kind {
            MoldKind::Sphere => 0.01,
            MoldKind::Pseudosphere => -0.04,
            MoldKind::Plane | MoldKind::Revolution => continue,
        } * (1.0 + 0.1 * (i % 7) as f64);
        let (a, b) = (k / 4.0, k * 4.0);
        p.k_interval = Some([a.min(b), a.max(b)]);
        p.k_star = Some(k);
    }
    let t = std::time::Instant::now();
    let page = html::render(&r, &outlines);
    assert_eq!(page.matches("<rect class=\"ivb\"").count(), 6666);
    let took = t.elapsed();
    let kinks = page.matches("<polyline").count();
    eprintln!(
        "10 000 panels: report.html {} bytes in {took:.2?}, {kinks} seam polylines, report.json {} bytes, report.csv {} bytes",
        page.len(),
        to_json(&r).len(),
        to_csv(&r).len()
    );
    assert!(page.len() < 10_000_000, "{} bytes", page.len());
    // Every seam drawn, every id labelled.
    assert!(kinks >= r.seams.len(), "{kinks} polylines");
    assert!(page.matches("</text>").count() >= 10_000);
    // The table: failing panels and the worst ones in full, the rest
    // compact, every panel once.
    let table = &page[page.find("<h2>Panels</h2>").unwrap()..];
    let full = table.matches("<tr").count() - 1;
    let compact = &table[table.find("<pre class=\"compact\">").unwrap()..];
    let compact = &compact[..compact.find("</pre>").unwrap()];
    // Its first line is the column header.
    let compact_lines = compact.lines().count() - 1;
    assert!(
        full >= 200 && full <= 200 + 5 * html::WORST_N,
        "{full} rows"
    );
    assert_eq!(full + compact_lines, 10_000, "{full} + {compact_lines}");
    for p in r.panels.iter().filter(|p| !p.pass) {
        assert!(table.contains(&format!("<td class=\"t\">{}</td>", p.id)));
    }
    // With the joint seam step the page has one seam map more (the jet
    // kink before and after it).
    for e in &mut r.seams {
        e.before = Some(SeamKinks {
            kink_max_deg: 2.0 * e.kink_max_deg,
            kink_jet_max_deg: 2.0 * e.kink_jet_max_deg,
            kink_jet_mean_deg: 2.0 * e.kink_jet_mean_deg,
        });
    }
    r.joint_seams = Some(JointRow {
        sweeps: 2,
        windows_solved: 2500,
        windows_kept: 2400,
        windows_left_alone: 0,
        skip_below_deg: 0.0,
        before: SeamKinks::default(),
    });
    let t = std::time::Instant::now();
    let joint = html::render(&r, &outlines);
    eprintln!(
        "10 000 panels with the joint seam step: report.html {} bytes in {:.2?}, {} seam polylines",
        joint.len(),
        t.elapsed(),
        joint.matches("<polyline").count()
    );
    assert!(joint.len() < 10_000_000, "{} bytes", joint.len());
}

#[test]
fn failing_panels_get_a_cause_and_a_split() {
    use isopanel::report::cause::{Cause, CurvatureSpan, MoldFailure};
    let (mut p, _) = sample();
    // R01C01: a kink only (a finer split does not cure it).
    p[0].kink_max_deg = 3.0;
    let mut r = build(&p, &molds(), &tol(), &metres());
    // Every panel's K within ±1e-4 of its mold's, but R02C01's spans
    // −0.2 … 0.1 around the mold's −0.04.
    let mold_k = [0.0, 0.01, 0.01, -0.04, -0.04];
    let mut spans: Vec<CurvatureSpan> = mold_k
        .iter()
        .zip(&p)
        .map(|(&k, pm)| CurvatureSpan {
            k_min: k - 1e-4,
            k_max: k + 1e-4,
            k_mold: k,
            kappa: 0.2,
            diagonal: pm.bbox_diagonal,
        })
        .collect();
    spans[3].k_min = -0.2;
    spans[3].k_max = 0.1;
    spans[3].kappa = 0.4;
    // The mold S1 is refused as too large: its panels fail with that cause.
    let why = "mold S1 (sphere, 2 panels) cannot be milled: its cap reaches 85° from the pole";
    r.fail_mold(
        "S1",
        &MoldFailure {
            cause: Cause::TooLargeForMold,
            why: why.into(),
            split: Some(4),
        },
    );
    r.diagnose(&spans, Some((2, 3)));
    let got: Vec<(Option<Cause>, Option<usize>)> =
        r.panels.iter().map(|p| (p.cause, p.split)).collect();
    assert_eq!(
        got,
        [
            (Some(Cause::Tolerance), None),
            (Some(Cause::TooLargeForMold), Some(4)),
            (Some(Cause::TooLargeForMold), Some(4)),
            // Tolerated over 2 m: 24e-3/4 + 0.4·8·0.005/4 + (0.01)² = 0.0101;
            // half its spread 0.15 is 14.9 times that: ⌈∛14.9⌉ = 3.
            (Some(Cause::CurvatureRange), Some(3)),
            // A NaN δ_panel and a gap: the worst finite ratio 0.4 → at least 2.
            (Some(Cause::Tolerance), Some(2)),
        ]
    );
    assert_eq!(r.panels[1].cause_detail.as_deref(), Some(why));
    let c = &r.panels[3];
    assert_eq!(c.k_range, Some([-0.2, 0.1]));
    let t = c.k_tolerated.unwrap();
    assert!(
        (t[0] + 0.0501).abs() < 1e-12 && (t[1] + 0.0299).abs() < 1e-12,
        "{t:?}"
    );
    assert!(
        c.cause_detail.as_ref().unwrap().contains("-0.2 … 0.1"),
        "{c:?}"
    );
    assert_eq!(
        c.suggestion.as_deref(),
        Some("split 3×3 (layout.rows = 6, layout.cols = 9)")
    );
    assert_eq!(r.panels[0].suggestion, None);
    assert_eq!(
        r.summary.suggestion.as_deref(),
        Some("layout.rows = 8, layout.cols = 12 (each panel split 4×4)")
    );
    // JSON: snake_case causes; the text round-trips (a NaN in it: compare bytes).
    let text = to_json(&r);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["panels"][3]["cause"], "curvature_range");
    assert_eq!(v["panels"][1]["cause"], "too_large_for_mold");
    assert_eq!(
        to_json(&from_json(&text, Path::new("report.json")).unwrap()),
        text
    );
    // A passing panel has no cause key at all, nor does a passing summary.
    let ok = build(
        &[good("A", "F", MoldKind::Plane, 4, 1.0)],
        &molds(),
        &tol(),
        &metres(),
    );
    let mut ok2 = ok.clone();
    ok2.diagnose(&spans[..1], Some((1, 1)));
    assert_eq!(ok2, ok);
    let v: serde_json::Value = serde_json::from_str(&to_json(&ok)).unwrap();
    for k in [
        "cause",
        "cause_detail",
        "k_range",
        "k_tolerated",
        "split",
        "suggestion",
    ] {
        assert!(v["panels"][0].get(k).is_none(), "{k}");
    }
    assert!(v["summary"].get("suggestion").is_none());
    // CSV: the cause and suggestion columns (the text quoted: it has a
    // comma), then the mold's K, the (here absent) interval columns and
    // the jet kink.
    let csv = to_csv(&r);
    assert!(
        csv.contains(
            ",curvature_range,\"split 3×3 (layout.rows = 6, layout.cols = 9)\",0.0,,,,0.0\n"
        ) && csv.contains(",cut/R01C01.dxf,tolerance,,0.0,,,,0.0\n"),
        "{csv}"
    );
}

/// A design side held at its δ_panel bound while the panel still misses the
/// mold could not stay within the bound and fit: it fails on
/// `delta_panel_max` too. At the bound and fitting, it passes.
#[test]
fn design_side_at_its_bound_fails_when_the_fit_does() {
    let mut p = good("X", "F", MoldKind::Plane, 10, 1.0);
    p.delta_panel_max = 0.004_98; // 0.996 of the 5 mm bound
    let r = build(&[p.clone()], &molds(), &tol(), &metres());
    assert!(r.panels[0].pass, "{:?}", r.panels[0].failures);
    p.delta_mold_max = 0.002; // over its 0.5 mm bound
    let r = build(&[p.clone()], &molds(), &tol(), &metres());
    assert_eq!(r.panels[0].failures, ["delta_panel_max", "delta_mold_max"]);
    p.delta_panel_max = 0.004; // 0.8 of the bound: free to move further
    let r = build(&[p], &molds(), &tol(), &metres());
    assert_eq!(r.panels[0].failures, ["delta_mold_max"]);
}

/// Panels with `clustering.method = "fewest"` intervals (1/m², metres):
/// six sphere panels on S1 (K = 3e-4) and S2 (2e-3), four pseudosphere
/// panels on N1 (−5e-4) and N2 (−0.01), two flat ones; listed out of the
/// order of their intervals' high ends, so the chart must sort them. Panel
/// P misses its tolerances even at its K* (a single-point interval).
fn fewest_sample() -> Report {
    use MoldKind::{Plane, Pseudosphere, Sphere};
    // (id, mold, kind, [lo, hi], K*)
    let rows: [(&str, &str, MoldKind, [f64; 2], f64); 13] = [
        ("A", "S2", Sphere, [1e-3, 5e-3], 2.2e-3),
        ("B", "S1", Sphere, [1e-4, 4e-4], 2e-4),
        ("C", "F", Plane, [0.0; 2], 0.0),
        ("D", "S1", Sphere, [2e-4, 8e-4], 4e-4),
        ("E", "N2", Pseudosphere, [-0.02, -0.005], -0.01),
        ("G", "S2", Sphere, [1.2e-3, 2.5e-3], 1.8e-3),
        ("H", "N1", Pseudosphere, [-8e-4, -2e-4], -4e-4),
        ("I", "S1", Sphere, [1.5e-4, 3.5e-4], 2.5e-4),
        ("J", "N2", Pseudosphere, [-0.012, -0.009], -0.0105),
        ("K", "F", Plane, [0.0; 2], 0.0),
        ("L", "S2", Sphere, [6e-4, 3e-3], 1.1e-3),
        ("M", "N1", Pseudosphere, [-6e-4, -4e-4], -5e-4),
        ("P", "S2", Sphere, [2e-3, 2e-3], 2e-3),
    ];
    let mold_k = |id: &str| match id {
        "S1" => 3e-4,
        "S2" => 2e-3,
        "N1" => -5e-4,
        "N2" => -0.01,
        _ => 0.0,
    };
    let measures: Vec<PanelMeasure> = rows
        .iter()
        .map(|(id, mold, kind, _, _)| good(id, mold, *kind, 100, 2.0))
        .collect();
    let molds: Vec<MoldMeasure> = [
        ("F", Plane),
        ("S1", Sphere),
        ("S2", Sphere),
        ("N1", Pseudosphere),
        ("N2", Pseudosphere),
    ]
    .iter()
    .map(|&(id, kind)| MoldMeasure {
        id: id.into(),
        kind,
        curvature: mold_k(id),
        radius: (kind != Plane).then(|| 1.0 / mold_k(id).abs().sqrt()),
        stl: (kind != Plane).then(|| format!("molds/{id}.stl")),
        profile: None,
        angle_range: None,
    })
    .collect();
    let mut r = build(&measures, &molds, &tol(), &metres());
    for (p, (_, mold, kind, iv, ks)) in r.panels.iter_mut().zip(&rows) {
        p.mold_k = mold_k(mold);
        if *kind != Plane {
            p.k_interval = Some(*iv);
            p.k_star = Some(*ks);
        }
    }
    r.clustering = Some(ClusteringRow {
        method: "fewest".into(),
        curved_molds: 4,
        rounds: Some(1),
        kmeans_k: Some([Some(3), Some(2)]),
        kmeans_molds: Some(6),
    });
    r
}

/// The value of attribute `name` in the tag text `tag`.
fn attr<'a>(tag: &'a str, name: &str) -> &'a str {
    let key = format!(" {name}=\"");
    let at = tag
        .find(&key)
        .unwrap_or_else(|| panic!("no {name} in {tag}"))
        + key.len();
    &tag[at..at + tag[at..].find('"').unwrap()]
}

/// Every `<{element} class="{class}" …>` of `svg`: the tag text and what
/// follows it up to the next tag's end (its `<title>` for a bar).
fn tags<'a>(svg: &'a str, element: &str, class: &str) -> Vec<&'a str> {
    let open = format!("<{element} class=\"{class}\"");
    svg.match_indices(&open)
        .map(|(at, _)| {
            let rest = &svg[at..];
            &rest[..rest.find("</title>").unwrap_or(rest.len())]
        })
        .collect()
}

/// One chart's bars `(panel id, mold id, x0, x1, y)` and mold lines
/// `(mold id, x)`, as drawn.
struct Chart {
    bars: Vec<(String, String, f64, f64, f64)>,
    lines: Vec<(String, f64)>,
    labels: Vec<(String, f64)>,
}

fn chart_of(page: &str, kind: &str) -> Chart {
    let open = format!("<svg class=\"iv {kind}\"");
    assert_eq!(page.matches(&open).count(), 1, "one {kind} chart");
    let svg = &page[page.find(&open).unwrap()..];
    let svg = &svg[..svg.find("</svg>").unwrap()];
    let f = |t: &str, a: &str| attr(t, a).parse::<f64>().unwrap();
    let bars = tags(svg, "rect", "ivb")
        .iter()
        .map(|t| {
            let title = &t[t.find("<title>").unwrap() + 7..];
            let (id, rest) = title.split_once(" → ").unwrap();
            let mold = rest.split(':').next().unwrap();
            let x = f(t, "x");
            (id.into(), mold.into(), x, x + f(t, "width"), f(t, "y"))
        })
        .collect();
    let lines = tags(svg, "line", "ivm")
        .iter()
        .map(|t| {
            assert_eq!(attr(t, "x1"), attr(t, "x2"), "vertical: {t}");
            (attr(t, "data-mold").to_string(), f(t, "x1"))
        })
        .collect();
    let labels = svg
        .match_indices("<text class=\"ax ivl\"")
        .map(|(at, _)| {
            let t = &svg[at..];
            let t = &t[..t.find("</text>").unwrap()];
            (t[t.rfind('>').unwrap() + 1..].to_string(), f(t, "x"))
        })
        .collect();
    Chart {
        bars,
        lines,
        labels,
    }
}

#[test]
fn mold_curvature_chart_only_with_intervals() {
    // k-means (no intervals): no section, no summary line about it.
    let (_, plain) = sample();
    let page = html::render(&plain, &[]);
    assert!(!page.contains("Mold curvatures"));
    assert!(!page.contains("class=\"iv "));
    let mut kmeans = plain.clone();
    kmeans.clustering = Some(ClusteringRow {
        method: "kmeans".into(),
        curved_molds: 2,
        rounds: None,
        kmeans_k: None,
        kmeans_molds: None,
    });
    let page = html::render(&kmeans, &[]);
    assert!(!page.contains("Mold curvatures"));
    assert!(page.contains(
        "<td class=\"t\">mold choice (clustering.method)</td><td>kmeans: 2 curved molds</td>"
    ));
    // Fewest: the section, one chart per curved kind, the comparison.
    let r = fewest_sample();
    let page = html::render(&r, &[]);
    assert_eq!(page, html::render(&r, &[]), "deterministic");
    assert_eq!(page.matches("<h2>Mold curvatures</h2>").count(), 1);
    assert_eq!(page.matches("<svg class=\"iv ").count(), 2);
    assert!(page.contains("<td>fewest: 4 curved molds, 1 verification round</td>"));
    assert!(page.contains(
        "fewest: 4 curved molds (5 in all); smallest k-means that passes: 6 molds in all, k = 3 sphere / 2 pseudosphere."
    ));
    assert!(page.contains("on a log axis of |K| in 1/m²"));
    assert!(page.contains("×4 each way around K*"));
    // The section sits after the molds, before the distributions.
    let at = |s: &str| page.find(s).unwrap();
    assert!(at("<h2>Molds</h2>") < at("<h2>Mold curvatures</h2>"));
    assert!(at("<h2>Mold curvatures</h2>") < at("<h2>Distributions over panels</h2>"));
    // Without a comparison, no sentence about k-means; only sphere
    // intervals, only the sphere chart.
    let mut only = r.clone();
    only.clustering.as_mut().unwrap().kmeans_k = None;
    only.clustering.as_mut().unwrap().kmeans_molds = None;
    for p in &mut only.panels {
        if p.kind == MoldKind::Pseudosphere {
            p.k_interval = None;
        }
    }
    let page = html::render(&only, &[]);
    assert!(!page.contains("k-means"));
    assert_eq!(page.matches("<svg class=\"iv sphere\"").count(), 1);
    assert_eq!(page.matches("<svg class=\"iv pseudosphere\"").count(), 0);
}

#[test]
fn mold_curvature_chart_bars_sorted_by_hi_and_mold_lines_inside_members() {
    let r = fewest_sample();
    let page = html::render(&r, &[]);
    for (kind, mk) in [
        ("sphere", MoldKind::Sphere),
        ("pseudosphere", MoldKind::Pseudosphere),
    ] {
        let c = chart_of(&page, kind);
        let panels: Vec<&isopanel::report::PanelRow> =
            r.panels.iter().filter(|p| p.kind == mk).collect();
        // One bar per curved panel of the kind, top to bottom by |K| hi.
        assert_eq!(c.bars.len(), panels.len(), "{kind}");
        let abs_iv = |id: &str| {
            let p = panels.iter().find(|p| p.id == id).unwrap();
            let [lo, hi] = p.k_interval.unwrap();
            (lo.abs().min(hi.abs()), lo.abs().max(hi.abs()))
        };
        let mut want: Vec<&str> = panels.iter().map(|p| p.id.as_str()).collect();
        want.sort_by(|a, b| abs_iv(a).1.total_cmp(&abs_iv(b).1));
        let got: Vec<&str> = c.bars.iter().map(|b| b.0.as_str()).collect();
        assert_eq!(got, want, "{kind}: bars by |K| hi");
        assert!(c.bars.windows(2).all(|w| w[0].4 < w[1].4), "{kind}: rows");
        assert!(
            c.bars.windows(2).all(|w| w[0].3 <= w[1].3),
            "{kind}: right ends monotone"
        );
        // The axis is log |K|: px per decade the same from every bar's two ends.
        let per_decade: Vec<f64> = c
            .bars
            .iter()
            .filter(|b| b.0 != "P")
            .map(|b| {
                let (lo, hi) = abs_iv(&b.0);
                (b.3 - b.2) / (hi / lo).log10()
            })
            .collect();
        for d in &per_decade {
            assert!(
                (d - per_decade[0]).abs() < 0.05,
                "{kind}: not a log axis: {per_decade:?}"
            );
        }
        assert!(per_decade[0] > 100.0, "{kind}: {per_decade:?}");
        // Bars in their mold's colour: the same fill for a mold's members.
        for b in &c.bars {
            assert_eq!(&b.1, &r.panels.iter().find(|p| p.id == b.0).unwrap().mold);
        }
        // One vertical line per mold of the kind, labelled, inside every
        // bar of its members (coordinates are written to 0.01 px).
        let molds: Vec<&str> = r
            .molds
            .iter()
            .filter(|m| m.kind == mk)
            .map(|m| m.id.as_str())
            .collect();
        let mut lines: Vec<&str> = c.lines.iter().map(|l| l.0.as_str()).collect();
        lines.sort();
        assert_eq!(lines, molds, "{kind}: mold lines");
        for (id, x) in &c.lines {
            let label = c.labels.iter().find(|l| &l.0 == id).unwrap();
            assert!((label.1 - x).abs() < 1e-9, "{id}: label at its line");
            let members: Vec<_> = c.bars.iter().filter(|b| &b.1 == id).collect();
            assert!(!members.is_empty());
            for b in &members {
                assert!(
                    b.2 - 0.01 <= *x && *x <= b.3 + 0.01,
                    "{kind}: mold {id} at x = {x} outside bar {} [{}, {}]",
                    b.0,
                    b.2,
                    b.3
                );
            }
            // And outside the bars of the kind's other mold (the intervals
            // of the sample are built so).
            for b in c.bars.iter().filter(|b| &b.1 != id) {
                assert!(*x < b.2 || *x > b.3, "{id} inside {}", b.0);
            }
        }
    }
    // The sphere's S1 (3e-4) and S2 (2e-3) are log10(2e-3/3e-4) decades apart.
    let c = chart_of(&page, "sphere");
    let x = |id: &str| c.lines.iter().find(|l| l.0 == id).unwrap().1;
    let (lo, hi) = (1e-4f64, 4e-4f64);
    let b = c.bars.iter().find(|b| b.0 == "B").unwrap();
    let per_decade = (b.3 - b.2) / (hi / lo).log10();
    let want = per_decade * (2e-3f64 / 3e-4).log10();
    assert!(
        (x("S2") - x("S1") - want).abs() < 0.05,
        "{} vs {want}",
        x("S2") - x("S1")
    );
    // P's single point is a 6 px bar centred on its K (= S2's), and said so.
    let p = c.bars.iter().find(|b| b.0 == "P").unwrap();
    assert!((p.3 - p.2 - 6.0).abs() < 0.011, "{p:?}");
    assert!(((p.2 + p.3) / 2.0 - x("S2")).abs() < 0.011, "{p:?}");
    assert!(page
        .contains("P → S2: K ∈ [0.002, 0.002], K* 0.002 1/m² (misses its tolerances even at K*)"));
    assert!(page.contains(
        "1/m². 1 panel misses the tolerances even at K* (a single point, drawn 6 px wide).</figcaption>"
    ));
}

#[test]
fn csv_mold_k_and_interval_match_the_json() {
    let r = fewest_sample();
    let json: serde_json::Value = serde_json::from_str(&to_json(&r)).unwrap();
    let text = to_csv(&r);
    let mut rd = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    let panels = json["panels"].as_array().unwrap();
    assert_eq!(rows.len(), panels.len());
    let num = |s: &str| s.parse::<f64>().unwrap();
    let mut with_interval = 0;
    for (row, p) in rows.iter().zip(panels) {
        assert_eq!(&row[col("id")], p["id"].as_str().unwrap());
        assert_eq!(
            num(&row[col("mold_k_per_m2")]),
            p["mold_k"].as_f64().unwrap()
        );
        match p.get("k_interval") {
            Some(iv) => {
                with_interval += 1;
                assert_eq!(num(&row[col("k_lo_per_m2")]), iv[0].as_f64().unwrap());
                assert_eq!(num(&row[col("k_hi_per_m2")]), iv[1].as_f64().unwrap());
                assert_eq!(
                    num(&row[col("k_star_per_m2")]),
                    p["k_star"].as_f64().unwrap()
                );
                assert!(num(&row[col("k_lo_per_m2")]) <= num(&row[col("k_hi_per_m2")]));
            }
            None => {
                for c in ["k_lo_per_m2", "k_hi_per_m2", "k_star_per_m2"] {
                    assert_eq!(&row[col(c)], "", "{c} of {}", &row[0]);
                }
            }
        }
    }
    assert_eq!(with_interval, 11);
    let a = rows.iter().find(|r| &r[0] == "E").unwrap();
    assert_eq!(
        [
            &a[col("mold_k_per_m2")],
            &a[col("k_lo_per_m2")],
            &a[col("k_hi_per_m2")],
            &a[col("k_star_per_m2")]
        ],
        ["-0.01", "-0.02", "-0.005", "-0.01"]
    );
    // A model in mm: the same curvatures, per mm², come out per m².
    let mut r_mm = r.clone();
    r_mm.units = Units {
        model: "mm".into(),
        mm_per_unit: 1.0,
    };
    for p in &mut r_mm.panels {
        p.mold_k *= 1e-6;
        p.k_interval = p.k_interval.map(|[lo, hi]| [lo * 1e-6, hi * 1e-6]);
        p.k_star = p.k_star.map(|k| k * 1e-6);
    }
    let text_mm = to_csv(&r_mm);
    let mut rd = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_reader(text_mm.as_bytes());
    let e = rd
        .records()
        .map(|r| r.unwrap())
        .find(|r| &r[0] == "E")
        .unwrap();
    assert!((num(&e[col("k_lo_per_m2")]) + 0.02).abs() < 1e-15);
    assert!((num(&e[col("mold_k_per_m2")]) + 0.01).abs() < 1e-15);
}
