//! Fabrication files checked by real, independent clients (ezdxf, trimesh): every
//! DXF must open in ezdxf with no audit errors, in millimetres, with closed
//! outlines (and, for a developable panel, outline edge lengths equal to the
//! 3-D boundary's within the L-err); every STL must load in trimesh as a
//! watertight, consistently wound solid of positive volume with its base at
//! z = 0, and a sphere mold's top vertices must lie on one sphere of the
//! milled radius within 0.01 mm.
//!
//! The checks run `tests/external/check_{dxf,stl}.py` with `$ISOPANEL_PYTHON`
//! or `<repo>/.venv/bin/python`, a venv of `tests/external/requirements.txt`
//! that `.ci/run` builds (`docs/testing.md`); the tests install nothing, and
//! without it they fail with the command that makes it. Each check also runs on deliberately
//! broken files and must reject them, so a checker that accepts anything
//! cannot pass.

use std::path::Path;

use isopanel::fabricate::dxf::{write_part_dxf, write_setup_dxf, DrillHole, SetupSheet};
use isopanel::fabricate::flatten::{flatten, grid_outline_2d, offset_outline, FlattenOptions};
use isopanel::fabricate::mold_stl::{
    height_field_mold, pseudosphere_mold, sphere_mold, CapSize, Footprint, PanelSide, Solid,
};
use isopanel::fabricate::part::{Label, Part};
use isopanel::fabricate::pins::tabbed_outline;
use isopanel::mesh::Grid;
use isopanel::pipeline::cut_parts::{build_part, Blank};
use isopanel::Vec3;
use serde_json::json;

mod common;
use common::{check, oks};

fn p(dir: &Path, name: &str) -> String {
    dir.join(name).to_string_lossy().into_owned()
}

/// The boundary loop of a 3-D grid.
fn grid_outline_3d(g: &Grid) -> Vec<[f64; 3]> {
    g.boundary_loop()
        .iter()
        .map(|&k| [g.pts[k].x, g.pts[k].y, g.pts[k].z])
        .collect()
}

/// Boundary edge lengths of a 3-D grid in `boundary_loop` order, closing edge last.
fn boundary_edge_lengths(g: &Grid) -> Vec<f64> {
    let b = g.boundary_loop();
    (0..b.len())
        .map(|k| (g.pts[b[k]] - g.pts[b[(k + 1) % b.len()]]).norm())
        .collect()
}

/// A developable cone panel, 32×32, in mm (rulings along v = const).
fn cone_panel() -> Grid {
    Grid::from_fn(32, 32, (0.0, 1.0), (0.0, 1.0), |u, v| {
        let (s, th) = (1500.0 + 900.0 * u + 80.0 * u * v, 0.9 * v + 0.2 * v * v);
        let a = 30f64.to_radians();
        Vec3::new(s * a.sin() * th.cos(), s * a.sin() * th.sin(), s * a.cos())
    })
}

/// A developable wavy-cylinder panel in mm (rulings along y).
fn cylinder_panel() -> Grid {
    Grid::from_fn(20, 28, (0.0, 1.0), (0.0, 1.0), |u, v| {
        let x = 900.0 * v + 30.0 * (2.0 * v).sin();
        let y = 600.0 * u + 50.0 * v * v;
        Vec3::new(x, y, 120.0 * (x / 250.0).sin())
    })
}

/// A piece of a sphere of radius `r` mm about the origin, around +z.
fn sphere_panel(r: f64) -> Grid {
    Grid::from_fn(32, 32, (-0.12, 0.12), (-0.12, 0.12), |u, v| {
        Vec3::new(r * u.sin() * v.cos(), r * v.sin(), r * u.cos() * v.cos())
    })
}

#[test]
fn dxf_files_pass_ezdxf() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut entries = Vec::new();

    // Flat (developable) panels: the cut outline is the exact unrolling.
    for (id, g) in [("R01C01", cone_panel()), ("R01C02", cylinder_panel())] {
        let f = flatten(&g, &FlattenOptions::default()).unwrap();
        assert!(f.l_err < 1e-9, "{id}: flattening L-err {}", f.l_err);
        let name = format!("{id}.dxf");
        let outline = f.outline();
        let (part, _) = build_part(&Blank {
            panel_id: id,
            mold_id: "F",
            outline: outline.clone(),
            trim: None,
            drill: Vec::new(),
            boundary: outline,
            rows: g.rows,
            cols: g.cols,
            across: Vec::new(),
            mirrored: false,
            curved: false,
            material: None,
            thickness_mm: 4.0,
        })
        .unwrap();
        write_part_dxf(&d.join(&name), &part).unwrap();
        entries.push(json!({
            "path": p(d, &name), "cut": 1, "part": true, "marks": 2,
            "labels": [format!("{id} / F"), "4 mm", "THIS SIDE UP"],
            "edge_lengths": boundary_edge_lengths(&g), "l_err": f.l_err,
        }));
    }

    // A curved panel: blank = flattening offset by the margin, trim line on
    // the mold on its setup sheet below.
    let r = 2500.0;
    let g = sphere_panel(r);
    let mold = sphere_mold(r, CapSize::FootprintRadius(450.0), 2.0, true, 10.0).unwrap();
    let f = flatten(&g, &FlattenOptions::default()).unwrap();
    let blank = offset_outline(&f.outline(), 20.0).unwrap();
    let pins: Vec<DrillHole> = [0, blank.len() / 2]
        .iter()
        .map(|&k| DrillHole {
            at: blank[k],
            diameter: 8.0,
        })
        .collect();
    // Tabs of waste out to the holes, as the pipeline grows them.
    let centres: Vec<[f64; 2]> = pins.iter().map(|h| h.at).collect();
    let (blank, _) = tabbed_outline(&blank, &f.outline(), &centres, 8.0);
    let n = g.boundary_loop().len();
    let (part, _) = build_part(&Blank {
        panel_id: "R02C01",
        mold_id: "S1",
        outline: blank,
        trim: Some(f.outline()),
        drill: pins.clone(),
        boundary: f.outline(),
        rows: g.rows,
        cols: g.cols,
        // Neighbours across the first and the third side.
        across: (0..n)
            .map(|t| match t {
                t if t < g.cols - 1 => Some("R01C01".to_string()),
                t if t >= g.cols - 1 + g.rows - 1 && t < 2 * (g.cols - 1) + g.rows - 1 => {
                    Some("R03C01".to_string())
                }
                _ => None,
            })
            .collect(),
        mirrored: false,
        curved: true,
        material: Some("PETG"),
        thickness_mm: 2.0,
    })
    .unwrap();
    write_part_dxf(&d.join("R02C01.dxf"), &part).unwrap();
    entries.push(json!({
        "path": p(d, "R02C01.dxf"), "cut": 1, "part": true, "marks": 3, "drill": 2,
        "labels": ["R02C01 / S1", "PETG, 2 mm", "UP - MOLD SIDE DOWN", "R01C01", "R03C01"],
    }));

    // A setup sheet: one panel's trim outline seen from above on the mold,
    // the mold's footprint and two holes.
    let on_mold = sphere_panel(r).map(|q| (mold.placement * nalgebra::Point3::from(*q)).coords);
    let trim = grid_outline_2d(&on_mold);
    let footprint: Vec<[f64; 2]> = (0..64)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 64.0;
            [600.0 * a.cos(), 600.0 * a.sin()]
        })
        .collect();
    write_setup_dxf(
        &d.join("setup-R02C01.dxf"),
        &SetupSheet {
            panel_id: "R02C01".into(),
            mold_id: "S1".into(),
            trim,
            trim_3d: Some(grid_outline_3d(&on_mold)),
            mold_outline: footprint,
            holes: vec![
                (
                    "H1".into(),
                    DrillHole {
                        at: [-500.0, 0.0],
                        diameter: 8.0,
                    },
                ),
                (
                    "H2".into(),
                    DrillHole {
                        at: [500.0, 0.0],
                        diameter: 8.0,
                    },
                ),
            ],
        },
    )
    .unwrap();
    entries.push(json!({
        "path": p(d, "setup-R02C01.dxf"), "cut": 0, "trim": 1, "trim_3d": 1, "outline": 1,
        "drill": 2, "labels": ["R02C01 / S1", "H1", "H2"], "labels_apart": true,
    }));

    let (ok, out) = check("check_dxf.py", &json!({ "dxf": entries }), d, "dxf.json");
    assert!(ok, "ezdxf rejected our DXF files:\n{out}");
    assert_eq!(oks(&out), 4, "{out}");

    // Negative controls: an R12 drawing (the dxf crate's default, which drops
    // LWPOLYLINE), a drawing without units, and outline lengths that are off
    // by 0.1 %: the checker must reject all three.
    let mut r12 = ::dxf::Drawing::new();
    let mut lw = ::dxf::entities::LwPolyline::default();
    lw.set_is_closed(true);
    for (x, y) in [(0.0, 0.0), (10.0, 0.0), (10.0, 5.0)] {
        lw.vertices.push(::dxf::LwPolylineVertex {
            x,
            y,
            ..Default::default()
        });
    }
    let mut e = ::dxf::entities::Entity::new(::dxf::entities::EntityType::LwPolyline(lw));
    e.common.layer = "CUT".into();
    r12.add_entity(e.clone());
    r12.save_file(d.join("r12.dxf")).unwrap();
    let mut unitless = ::dxf::Drawing::new();
    unitless.header.version = ::dxf::enums::AcadVersion::R2000;
    unitless.add_entity(e.clone());
    unitless.save_file(d.join("unitless.dxf")).unwrap();
    // The crate's own R2000 mm output: readable, but its table heads have no
    // handles, which ezdxf repairs on load.
    let mut raw = ::dxf::Drawing::new();
    raw.header.version = ::dxf::enums::AcadVersion::R2000;
    raw.header.default_drawing_units = ::dxf::enums::Units::Millimeters;
    raw.add_entity(e);
    raw.save_file(d.join("raw.dxf")).unwrap();
    // A part breaking the cut-file rules: clockwise, a 1 µm segment, long
    // side along Y, a label over its hole and out of the outline.
    let broken = Part {
        panel_id: "R09C09".into(),
        mold_id: "S9".into(),
        outline: vec![
            [0.0, 0.0],
            [0.0, 500.0],
            [100.0, 500.0],
            [100.0, 0.001],
            [100.0, 0.0],
        ],
        drill: vec![DrillHole {
            at: [50.0, 250.0],
            diameter: 8.0,
        }],
        marks: Vec::new(),
        labels: vec![Label {
            at: [40.0, 245.0],
            height: 10.0,
            rotation_deg: 0.0,
            value: "R09C09 / S9".into(),
        }],
    };
    write_part_dxf(&d.join("broken.dxf"), &broken).unwrap();
    let g = cylinder_panel();
    let wrong: Vec<f64> = boundary_edge_lengths(&g)
        .iter()
        .map(|l| l * 1.001)
        .collect();
    let bad = json!({ "dxf": [
        { "path": p(d, "r12.dxf"), "cut": 1 },
        { "path": p(d, "unitless.dxf"), "cut": 1 },
        { "path": p(d, "R01C02.dxf"), "cut": 1, "edge_lengths": wrong, "l_err": 1e-6 },
        { "path": p(d, "raw.dxf"), "cut": 1 },
        { "path": p(d, "setup-R02C01.dxf"), "cut": 0, "trim": 1, "outline": 1, "drill": 3 },
        { "path": p(d, "broken.dxf"), "cut": 1, "part": true, "drill": 1 },
        { "path": p(d, "setup-R02C01.dxf"), "cut": 0, "trim": 1, "trim_3d": 1, "outline": 1,
          "drill": 2, "part": true },
    ]});
    let (ok, out) = check("check_dxf.py", &bad, d, "bad-dxf.json");
    assert!(!ok, "the DXF checker accepted broken files:\n{out}");
    assert_eq!(out.matches("FAIL").count(), 7, "{out}");
    let broken = out.lines().find(|l| l.contains("broken.dxf")).unwrap();
    for why in [
        "CUT runs clockwise",
        "shorter than 0.01 mm",
        "long side along Y",
        "not inside CUT",
        "over a DRILL hole",
    ] {
        assert!(broken.contains(why), "{why}: {broken}");
    }
    // A setup sheet is no cut file: layers of mold coordinates.
    let setup = out
        .lines()
        .find(|l| l.contains("setup-R02C01.dxf") && l.contains("declared"))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(
        setup.contains("layers ['OUTLINE', 'TRIM', 'TRIM_3D'] declared in a cut file"),
        "{setup}"
    );
    assert!(out.contains("audit fixes"), "{out}");
    assert!(out.contains("circles on DRILL"), "{out}");
    assert!(out.contains("$INSUNITS"), "{out}");
    assert!(out.contains("edge lengths differ"), "{out}");
}

fn write(s: &Solid, d: &Path, name: &str) -> String {
    s.write_stl(&d.join(name)).unwrap();
    p(d, name)
}

#[test]
fn stl_files_pass_trimesh() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (r, half_t) = (2500.0, 2.0);
    let mut entries = Vec::new();
    for convex in [true, false] {
        let m = sphere_mold(r, CapSize::FootprintRadius(450.0), half_t, convex, 10.0).unwrap();
        let milled = if convex { r - half_t } else { r + half_t };
        let name = format!("S-{}.stl", if convex { "convex" } else { "concave" });
        entries.push(json!({
            "path": write(&m.solid, d, &name), "sphere_radius": milled, "tol": 0.01,
        }));
    }
    for side in [PanelSide::Outside, PanelSide::Inside] {
        let m = pseudosphere_mold(1500.0, [0.7, 1.3], 0.3, half_t, side, 10.0).unwrap();
        entries.push(json!({ "path": write(&m.solid, d, &format!("N-{side:?}.stl")) }));
    }
    let hf = height_field_mold(
        &Footprint::Rect {
            x: (-200.0, 200.0),
            y: (-100.0, 150.0),
        },
        5.0,
        |x, y| 20.0 + 0.0004 * (x * x - y * y),
    )
    .unwrap();
    entries.push(json!({ "path": write(&hf, d, "hypar.stl") }));
    // Blocks of a cap and of a band on a small machine, with dowel holes.
    let dowel = isopanel::fabricate::blocks::DowelSpec {
        diameter_mm: 10.0,
        depth_mm: 40.0,
    };
    let mut n_blocks = 0;
    for (name, m) in [
        (
            "cap",
            sphere_mold(r, CapSize::FootprintRadius(700.0), half_t, true, 30.0).unwrap(),
        ),
        (
            "band",
            pseudosphere_mold(1500.0, [0.7, 1.3], 0.3, half_t, PanelSide::Outside, 30.0).unwrap(),
        ),
    ] {
        let sp =
            isopanel::fabricate::blocks::split(&m, [600.0, 400.0, 300.0], &dowel, &[]).unwrap();
        assert!(!sp.dowels.is_empty(), "{name}");
        for (k, b) in sp.blocks.iter().enumerate() {
            entries.push(json!({ "path": write(&b.solid, d, &format!("{name}-B{}.stl", k + 1)) }));
            n_blocks += 1;
        }
    }
    // A cap with two pin holes drilled into its top.
    let cap = sphere_mold(r, CapSize::FootprintRadius(450.0), half_t, true, 10.0).unwrap();
    let pins: Vec<_> = [[0.0, 0.0], [150.0, -80.0]]
        .iter()
        .map(|&[x, y]| isopanel::fabricate::blocks::PinHole {
            x,
            y,
            diameter: 8.0,
            depth: 20.0,
        })
        .collect();
    let drilled = isopanel::fabricate::drill::drill(&cap, &pins).unwrap();
    entries.push(json!({ "path": write(&drilled, d, "S-drilled.stl") }));
    let (ok, out) = check("check_stl.py", &json!({ "stl": entries }), d, "stl.json");
    assert!(ok, "trimesh rejected our STL files:\n{out}");
    assert_eq!(oks(&out), 6 + n_blocks, "{out}");

    // Negative controls: a hole, inward normals, and a wrong radius.
    let m = sphere_mold(r, CapSize::FootprintRadius(450.0), half_t, true, 10.0).unwrap();
    let mut holed = m.solid.clone();
    holed.triangles.remove(holed.triangles.len() / 2);
    let mut inverted = m.solid.clone();
    for t in &mut inverted.triangles {
        t.swap(1, 2);
    }
    let bad = json!({ "stl": [
        { "path": write(&holed, d, "holed.stl") },
        { "path": write(&inverted, d, "inverted.stl") },
        { "path": p(d, "S-convex.stl"), "sphere_radius": r - half_t + 0.05, "tol": 0.01 },
    ]});
    let (ok, out) = check("check_stl.py", &bad, d, "bad-stl.json");
    assert!(!ok, "the STL checker accepted broken files:\n{out}");
    assert_eq!(out.matches("FAIL").count(), 3, "{out}");
    assert!(out.contains("not watertight"), "{out}");
    assert!(
        out.contains("volume") && out.contains("not positive"),
        "{out}"
    );
    assert!(out.contains("deviate"), "{out}");
}
