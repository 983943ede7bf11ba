//! The final joint optimization against seam kinks (paper §5.1.1 last
//! step; `docs/design.md`, "Joint seam optimization"): the library step on
//! small layouts, and the run's `[seams]` stage on the samples.
//!
//! Kinks are jet kinks (one-sided cubic jets, `report::seams`) unless
//! named face kinks.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use isopanel::curvature::jets::{jets_on_grid, JetOptions};
use isopanel::curvature::panel::panel_curvature;
use isopanel::mesh::trimesh::SurfaceIndex;
use isopanel::mesh::Grid;
use isopanel::molds::{Mold, MoldKind, PlacedMold};
use isopanel::registration::global::place;
use isopanel::registration::joint::{Joint, JointParams};
use isopanel::registration::{register_to, DesignSurface, PanelFit, RegistrationParams};
use isopanel::report::seams::{seams, SeamOptions, Seams};
use isopanel::Vec3;
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_isopanel");

fn height(x: f64, y: f64) -> f64 {
    0.3 * x * x + 0.45 * y * y + 0.35 * x * x * x / 3.0 + 0.15 * x * y * y
}

/// The design `z = 0.3x² + 0.45y² + 0.35x³/3 + 0.15xy²` cut into
/// `rows × cols` panels of `n × n` vertices over `[−1, 1] × [−½, ½]`
/// (x along columns), with the design surface as a fine mesh.
fn cubic_design(
    rows: usize,
    cols: usize,
    n: usize,
) -> (SurfaceIndex, Vec<Grid>, Vec<(usize, usize)>) {
    let f = |y: f64, x: f64| Vec3::new(x, y, height(x, y));
    let design = SurfaceIndex::from_grid(&Grid::from_fn(121, 241, (-0.6, 0.6), (-1.1, 1.1), f));
    let mut panels = Vec::new();
    let mut at = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let y = (
                -0.5 + r as f64 / rows as f64,
                -0.5 + (r + 1) as f64 / rows as f64,
            );
            let x = (
                -1.0 + 2.0 * c as f64 / cols as f64,
                -1.0 + 2.0 * (c + 1) as f64 / cols as f64,
            );
            panels.push(Grid::from_fn(n, n, y, x, f));
            at.push((r, c));
        }
    }
    (design, panels, at)
}

/// Each panel registered onto the sphere of its own mean K.
fn registered(
    design: &dyn DesignSurface,
    panels: &[Grid],
    p: &RegistrationParams,
) -> Vec<PanelFit> {
    panels
        .iter()
        .map(|g| {
            let pc = panel_curvature(g, &jets_on_grid(g, &JetOptions::default()));
            let mold = place(g, &pc, &Mold::with_curvature(MoldKind::Sphere, pc.k_mean));
            register_to(g, &mold, Some(design), p).unwrap()
        })
        .collect()
}

fn kinks(fits: &[PanelFit]) -> Seams {
    let d: Vec<Grid> = fits.iter().map(|f| f.design.clone()).collect();
    seams(&d, &SeamOptions::default())
}

fn largest(s: &Seams) -> f64 {
    s.kink_jet_max_deg.iter().copied().fold(0.0, f64::max)
}

fn joint(
    fits: &[PanelFit],
    bases: &[Grid],
    at: &[(usize, usize)],
    design: &dyn DesignSurface,
    p: &RegistrationParams,
    jp: JointParams,
) -> Vec<PanelFit> {
    let ok = vec![true; fits.len()];
    let d: Vec<&dyn DesignSurface> = vec![design; fits.len()];
    let mut j = Joint::new(fits, bases, at, &ok, &d, p, jp).unwrap();
    for _ in 0..jp.sweeps {
        j.sweep().unwrap();
    }
    j.finish(&d).0
}

fn print(name: &str, fits: &[PanelFit]) -> Seams {
    let s = kinks(fits);
    for (i, f) in fits.iter().enumerate() {
        eprintln!(
            "{name} panel {i}: L-err {:.3e}, δ_mold {:.3e}, δ_panel {:.3e}",
            f.metrics.l_err, f.metrics.delta_mold_max, f.metrics.delta_panel_max
        );
    }
    eprintln!(
        "{name}: jet kink mean {:.4}° max {:.4}°, face kink max {:.4}°",
        s.kink_jet_mean_deg(),
        largest(&s),
        s.kink_max_deg.iter().copied().fold(0.0, f64::max)
    );
    s
}

/// L-err, δ_mold and δ_panel of every panel no worse than before.
fn no_worse(before: &[PanelFit], after: &[PanelFit]) {
    for (b, a) in before.iter().zip(after) {
        let (b, a) = (&b.metrics, &a.metrics);
        assert!(a.l_err <= b.l_err, "L-err {} → {}", b.l_err, a.l_err);
        assert!(
            a.delta_mold_max <= b.delta_mold_max,
            "δ_mold {} → {}",
            b.delta_mold_max,
            a.delta_mold_max
        );
        assert!(
            a.delta_panel_max <= b.delta_panel_max,
            "δ_panel {} → {}",
            b.delta_panel_max,
            a.delta_panel_max
        );
    }
}

/// T5.1: a sphere design cut 2 × 2, every panel on the design's own sphere,
/// has nothing to gain: the joint step, made to solve every window, leaves
/// it as it was.
#[test]
fn sphere_design_on_one_mold_is_left_unchanged() {
    let r = 3.0;
    let sphere = PlacedMold {
        mold: Mold::Sphere { radius: r },
        placement: nalgebra::Isometry3::identity(),
    };
    let f = |u: f64, v: f64| Vec3::new(r * u.cos() * v.sin(), r * u.sin(), r * u.cos() * v.cos());
    let (mut panels, mut at) = (Vec::new(), Vec::new());
    for i in 0..2 {
        for j in 0..2 {
            let u = (-0.3 + 0.3 * i as f64, 0.3 * i as f64);
            let v = (-0.3 + 0.3 * j as f64, 0.3 * j as f64);
            panels.push(Grid::from_fn(17, 17, u, v, f));
            at.push((i, j));
        }
    }
    let p = RegistrationParams::default();
    let fits: Vec<PanelFit> = panels
        .iter()
        .map(|g| register_to(g, &sphere, Some(&sphere), &p).unwrap())
        .collect();
    let jp = JointParams {
        skip_below_deg: 0.0,
        ..JointParams::default()
    };
    let after = joint(&fits, &panels, &at, &sphere, &p, jp);
    for (b, a) in fits.iter().zip(&after) {
        assert!(a.metrics.l_err <= 1e-6, "L-err {}", a.metrics.l_err);
        for (x, y) in [
            (b.metrics.delta_mold_max, a.metrics.delta_mold_max),
            (b.metrics.delta_panel_max, a.metrics.delta_panel_max),
        ] {
            assert!((x - y).abs() <= 1e-9 * r, "δ {x} → {y}");
        }
        let moved = b
            .design
            .pts
            .iter()
            .zip(&a.design.pts)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).norm()));
        assert!(moved <= 1e-9 * r, "the design side moved {moved}");
    }
}

/// T5.2: two panels with one seam, each on the sphere of its own mean K,
/// 33 × 33 vertices (on 17 × 17 the design's own face kink, 2.15°, is
/// above the 2° tolerance, and the step may not raise it).
#[test]
fn two_panels_default_weights() {
    let (design, panels, at) = cubic_design(1, 2, 33);
    let p = RegistrationParams::default();
    let fits = registered(&design, &panels, &p);
    let before = print("local", &fits);
    let after = joint(&fits, &panels, &at, &design, &p, JointParams::default());
    let s = print("joint", &after);
    let gain = before.kink_jet_mean_deg() / s.kink_jet_mean_deg();
    eprintln!("mean jet kink gain {gain:.1}×");
    // Measured: 1.21° → 0.0024° (505×), max 1.62° → 0.0040°.
    assert!(
        before.kink_jet_mean_deg() > 1.0,
        "{}",
        before.kink_jet_mean_deg()
    );
    assert!(gain >= 300.0, "{gain}");
    assert!(largest(&s) <= 0.006, "{}", largest(&s));
    no_worse(&fits, &after);
}

/// The same pair at the paper's constant weights. Our local step keeps the
/// design side's boundary ring on the design (and at these weights hardly
/// moves it), so it leaves no kink to remove: 0.0009° mean, as for the
/// unmoved design (the paper's own local step: 1.19°). The joint step then
/// keeps what it has: nothing gets worse.
#[test]
fn two_panels_paper_weights() {
    let (design, panels, at) = cubic_design(1, 2, 33);
    let unmoved = seams(&panels, &SeamOptions::default());
    eprintln!(
        "design itself: jet kink mean {:.4}°",
        unmoved.kink_jet_mean_deg()
    );
    let p = RegistrationParams::paper();
    let fits = registered(&design, &panels, &p);
    let before = print("local, paper weights", &fits);
    let after = joint(&fits, &panels, &at, &design, &p, JointParams::default());
    let s = print("joint, paper weights", &after);
    assert!(before.kink_jet_mean_deg() < 2.0 * unmoved.kink_jet_mean_deg());
    assert!(s.kink_jet_mean_deg() <= before.kink_jet_mean_deg());
    assert!(largest(&s) <= largest(&before));
    no_worse(&fits, &after);
}

/// T5.4: the same bytes for 1, 2 and 8 threads, on a 2 × 3 layout (several
/// windows per colour class, run in parallel).
#[test]
fn identical_for_1_2_and_8_threads() {
    let (design, panels, at) = cubic_design(2, 3, 13);
    let p = RegistrationParams::default();
    let fits = registered(&design, &panels, &p);
    let bits = |fits: &[PanelFit]| -> Vec<u64> {
        fits.iter()
            .flat_map(|f| f.design.pts.iter().chain(&f.on_mold.pts))
            .flat_map(|q| q.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .collect()
    };
    let mut runs = Vec::new();
    for threads in [1, 2, 8] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let after =
            pool.install(|| joint(&fits, &panels, &at, &design, &p, JointParams::default()));
        runs.push(bits(&after));
    }
    assert_ne!(runs[0], bits(&fits), "the joint step changed nothing");
    assert_eq!(runs[0], runs[1]);
    assert_eq!(runs[0], runs[2]);
}

/// Neighbours that do not share their seam vertices are refused.
#[test]
fn panels_without_common_seam_vertices_are_refused() {
    let (design, mut panels, at) = cubic_design(1, 2, 9);
    let p = RegistrationParams::default();
    let fits = registered(&design, &panels, &p);
    panels[1] = panels[1].map(|q| q + Vec3::new(1e-3, 0.0, 0.0));
    let ok = vec![true; 2];
    let d: Vec<&dyn DesignSurface> = vec![&design; 2];
    let e = Joint::new(&fits, &panels, &at, &ok, &d, &p, JointParams::default())
        .err()
        .expect("refused");
    assert!(e.to_string().contains("seam vertices"), "{e}");
}

fn run(cfg: &Path, out: &Path, threads: Option<usize>) -> Value {
    let mut c = Command::new(BIN);
    c.args(["run", "--quiet"]).arg(cfg).arg("-o").arg(out);
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t.to_string());
    }
    let o = c.output().unwrap();
    assert!(
        matches!(o.status.code(), Some(0 | 1)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&fs::read(out.join("report.json")).unwrap()).unwrap()
}

/// A sample config with `[layout]` rows/cols replaced and `extra` TOML
/// added, written into `dir` (the surface path made absolute).
fn sample_config(dir: &Path, name: &str, grid: Option<(usize, usize)>, extra: &str) -> PathBuf {
    let dir = dir.join(format!("cfg-{}", fs::read_dir(dir).unwrap().count()));
    fs::create_dir(&dir).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = fs::read_to_string(root.join(format!("configs/{name}.toml"))).unwrap();
    let mut out = String::new();
    let mut skip = false;
    for line in text.lines() {
        if line.starts_with('[') {
            skip = line.starts_with("[stock]");
        }
        if skip || line.starts_with("output") {
            continue;
        }
        let line = match (line.split_once(" = "), grid) {
            (Some(("rows", _)), Some((r, _))) => format!("rows = {r}"),
            (Some(("cols", _)), Some((_, c))) => format!("cols = {c}"),
            (Some(("path", v)), _) => {
                let v = v.split('#').next().unwrap().trim().trim_matches('"');
                format!("path = {:?}", root.join("configs").join(v))
            }
            _ => line.to_string(),
        };
        out.push_str(&line);
        out.push('\n');
    }
    out.push_str(extra);
    let p = dir.join(format!("{name}.toml"));
    fs::write(&p, out).unwrap();
    p
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"))
}

/// T5.3: the wave roof cut 3 × 3 (large panels on few molds). Measured: jet
/// kink max 0.716° → 0.032°, mean 0.155° → 0.0069°; the face kink max
/// 1.151° → 1.157° (its discretization angle; within the 2° tolerance).
/// And the same bytes with 1 and 8 threads.
#[test]
fn wave_roof_3x3_largest_kink_does_not_rise() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = sample_config(dir.path(), "wave-roof", Some((3, 3)), "");
    let r = run(&cfg, &dir.path().join("one"), Some(8));
    let j = &r["joint_seams"];
    let s = &r["summary"];
    let (max0, max1) = (
        f(&j["before"], "kink_jet_max_deg"),
        f(s, "kink_jet_max_deg"),
    );
    let (mean0, mean1) = (
        f(&j["before"], "kink_jet_mean_deg"),
        f(s, "kink_jet_mean_deg"),
    );
    eprintln!(
        "wave roof 3×3: jet kink max {max0:.4}° → {max1:.4}°, mean {mean0:.4}° → {mean1:.4}°, face kink max {:.4}° → {:.4}°",
        f(&j["before"], "kink_max_deg"),
        f(s, "kink_max_deg")
    );
    assert!(max1 <= max0);
    assert!(max0 / max1 >= 15.0, "{max0} → {max1}");
    assert!(mean0 / mean1 >= 15.0, "{mean0} → {mean1}");
    assert!(f(s, "kink_max_deg") <= f(&r["tolerances"], "kink_max_deg"));
    // Per seam: before and after, and no seam kinks more than before did
    // at its worst.
    let seams = r["seams"].as_array().unwrap();
    assert!(!seams.is_empty());
    for e in seams {
        assert!(f(e, "kink_jet_max_deg") <= max0, "{e}");
        assert!(e["before"]["kink_jet_max_deg"].is_f64(), "{e}");
    }
    run(&cfg, &dir.path().join("two"), Some(1));
    for name in ["report.json", "report.csv"] {
        assert_eq!(
            fs::read(dir.path().join("one").join(name)).unwrap(),
            fs::read(dir.path().join("two").join(name)).unwrap(),
            "{name}"
        );
    }
}

/// Panels whose design side moves 5 mm or more: the dome on one sphere mold
/// (the fewest molds), δ_panel up to 6.5 mm without the joint step.
/// Measured: mean jet kink 0.150° → 0.0003°, max 0.81° → 0.011°.
#[test]
fn dome_on_one_mold_mean_kink_drops() {
    let dir = tempfile::tempdir().unwrap();
    let off = sample_config(dir.path(), "dome", None, "[seams]\noptimize = false\n");
    let without = run(&off, &dir.path().join("off"), None);
    let dp = f(&without["summary"], "delta_panel_max");
    assert!(dp >= 5.0, "δ_panel max {dp} mm");
    assert!(without.get("joint_seams").is_none());
    let on = sample_config(dir.path(), "dome", None, "");
    let with = run(&on, &dir.path().join("on"), None);
    let j = &with["joint_seams"];
    let s = &with["summary"];
    let before = f(&j["before"], "kink_jet_mean_deg");
    // The step starts from the fits the run without it ends with.
    assert_eq!(before, f(&without["summary"], "kink_jet_mean_deg"));
    let after = f(s, "kink_jet_mean_deg");
    eprintln!(
        "dome: δ_panel max {dp:.2} mm → {:.2} mm, mean jet kink {before:.4}° → {after:.5}°, max {:.3}° → {:.4}°",
        f(s, "delta_panel_max"),
        f(&j["before"], "kink_jet_max_deg"),
        f(s, "kink_jet_max_deg")
    );
    assert!(before / after >= 100.0, "{before} → {after}");
    assert_eq!(with["summary"]["pass"], true);
    assert!(f(s, "l_err") <= f(&without["summary"], "l_err"));
}

/// Groups mode cannot be optimized yet: asking for it is refused, naming
/// the key; left unset, the step is off.
#[test]
fn groups_mode_refuses_the_joint_step() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("two.obj");
    let mut s = String::new();
    for k in 0..2 {
        for i in 0..3 {
            for j in 0..3 {
                s += &format!("v {} {} 0\n", k * 2 + j, i);
            }
        }
    }
    for k in 0..2 {
        s += &format!("g P{k}\n");
        for i in 0..2 {
            for j in 0..2 {
                let v = |a: usize, b: usize| 9 * k + 3 * a + b + 1;
                s += &format!(
                    "f {} {} {} {}\n",
                    v(i, j),
                    v(i, j + 1),
                    v(i + 1, j + 1),
                    v(i + 1, j)
                );
            }
        }
    }
    fs::write(&obj, s).unwrap();
    let cfg = dir.path().join("g.toml");
    fs::write(
        &cfg,
        format!(
            "[project]\nname = \"g\"\nunits = \"m\"\n[surface]\npath = {obj:?}\n[layout]\nmode = \"groups\"\n[seams]\noptimize = true\n"
        ),
    )
    .unwrap();
    let o = Command::new(BIN).arg("check").arg(&cfg).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("seams.optimize") && err.contains("grid"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

/// A window too large to solve at once: asked for, refused naming the key;
/// left unset, the step is off (the resolved config says so).
#[test]
fn too_large_a_window_is_refused_or_off() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("big.toml");
    let base = "[project]\nname = \"big\"\nunits = \"m\"\n[surface]\nsample = \"dome\"\n[layout]\nrows = 2\ncols = 2\nresolution = 256\n";
    fs::write(&cfg, format!("{base}[seams]\noptimize = true\n")).unwrap();
    let o = Command::new(BIN).arg("check").arg(&cfg).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("seams.window") && err.contains("262144"),
        "{err}"
    );
    fs::write(&cfg, base).unwrap();
    let o = Command::new(BIN).arg("check").arg(&cfg).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("[seams]\noptimize = false\n"), "{out}");
}
