//! Project config: defaults, path resolution, and located, actionable
//! errors for every kind of mistake.

use std::fs;
use std::path::{Path, PathBuf};

use isopanel::config::{Config, LayoutMode, SurfaceSource, Units};
use isopanel::Error;

const MINIMAL: &str =
    "[project]\nunits = \"m\"\n[surface]\nsample = \"dome\"\n[layout]\nrows = 4\ncols = 3\n";

fn dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Parse `text` as `<dir>/job.toml`; the error's (key, location, message).
fn config_err(dir: &Path, text: &str) -> (Option<String>, Option<String>, String) {
    let file = dir.join("job.toml");
    match Config::parse(text, &file) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(Error::Config {
            file: f,
            key,
            location,
            msg,
        }) => {
            assert_eq!(f, file, "error names the config file");
            (key, location, msg)
        }
        Err(e) => panic!("not a config error: {e}"),
    }
}

#[test]
fn minimal_config_gets_every_default() {
    let d = dir();
    let c = Config::parse(MINIMAL, &d.path().join("roof.toml")).unwrap();
    assert_eq!(c.project.name, "roof");
    assert_eq!(c.project.units, Units::M);
    assert_eq!(c.project.output, d.path().join("out/roof"));
    assert_eq!(c.surface.source(), SurfaceSource::Sample("dome"));
    assert_eq!(c.layout.mode, LayoutMode::Grid);
    assert_eq!((c.layout.rows, c.layout.cols), (Some(4), Some(3)));
    assert_eq!(c.layout.resolution, 32);
    assert_eq!(c.clustering.merge_tolerance, 0.01);
    assert_eq!(c.registration.iterations, 30);
    assert_eq!(c.registration.lambda_iso, 1.0);
    assert!(c.registration.move_panel);
    assert!(c.fabrication.panel_thickness_mm > 0.0);
    assert_eq!(c.mm_per_unit(), 1000.0);
}

#[test]
fn units_convert_to_millimetres() {
    let f = [
        (Units::M, 1000.0),
        (Units::Cm, 10.0),
        (Units::Mm, 1.0),
        (Units::In, 25.4),
        (Units::Ft, 304.8),
    ];
    for (u, mm) in f {
        assert_eq!(u.to_mm(), mm);
    }
}

#[test]
fn paths_are_relative_to_the_config_file() {
    let d = dir();
    fs::create_dir_all(d.path().join("configs")).unwrap();
    fs::create_dir_all(d.path().join("samples")).unwrap();
    fs::write(d.path().join("samples/roof.obj"), "v 0 0 0\n").unwrap();
    fs::write(d.path().join("samples/fine.stl"), "solid x\nendsolid x\n").unwrap();
    let text = "[project]\nname = \"r\"\nunits = \"mm\"\noutput = \"../out/r\"\n\
                [surface]\npath = \"../samples/roof.obj\"\nreference = \"../samples/fine.stl\"\n\
                [layout]\nrows = 2\ncols = 2\n";
    let c = Config::parse(text, &d.path().join("configs/r.toml")).unwrap();
    assert_eq!(c.project.output, d.path().join("out/r"));
    assert_eq!(
        c.surface.path.as_deref(),
        Some(d.path().join("samples/roof.obj").as_path())
    );
    assert_eq!(
        c.surface.reference.as_deref(),
        Some(d.path().join("samples/fine.stl").as_path())
    );
    assert!(c.project.output.is_absolute());
}

#[test]
fn resolved_toml_round_trips() {
    let d = dir();
    let file = d.path().join("job.toml");
    let c = Config::parse(MINIMAL, &file).unwrap();
    let printed = c.to_toml();
    // Every section is written out, defaults included.
    for section in [
        "[project]",
        "[surface]",
        "[layout]",
        "[clustering]",
        "[registration]",
        "[tolerance]",
        "[fabrication]",
        "resolution = 32",
    ] {
        assert!(printed.contains(section), "{section} missing in\n{printed}");
    }
    let again = Config::parse(&printed, &file).unwrap();
    assert_eq!(again, c);
}

#[test]
fn unknown_key_is_located() {
    let d = dir();
    let text = MINIMAL.replace("[layout]\n", "[layout]\ncolour = \"red\"\n");
    let (key, loc, msg) = config_err(d.path(), &text);
    assert_eq!(key.as_deref(), Some("layout.colour"));
    assert_eq!(loc.as_deref(), Some("line 6, column 1"));
    assert!(msg.contains("unknown field `colour`"), "{msg}");
    assert!(msg.contains("remove it"), "{msg}");
}

#[test]
fn mistyped_key_gets_a_suggestion() {
    let d = dir();
    let text = MINIMAL.replace("rows = 4", "rowz = 4");
    let (key, loc, msg) = config_err(d.path(), &text);
    assert_eq!(key.as_deref(), Some("layout.rowz"));
    assert_eq!(loc.as_deref(), Some("line 6, column 1"));
    assert!(msg.contains("did you mean `rows`?"), "{msg}");

    let text = MINIMAL.replace("[surface]", "[surfaces]");
    let (key, _, msg) = config_err(d.path(), &text);
    assert_eq!(key.as_deref(), Some("surfaces"));
    assert!(msg.contains("did you mean `surface`?"), "{msg}");
}

#[test]
fn wrong_type_is_located() {
    let d = dir();
    let text = MINIMAL.replace("cols = 3", "cols = \"three\"");
    let (key, loc, msg) = config_err(d.path(), &text);
    assert_eq!(key.as_deref(), Some("layout.cols"));
    assert_eq!(loc.as_deref(), Some("line 7, column 8"));
    assert!(msg.contains("invalid type"), "{msg}");

    let text = format!("{MINIMAL}[registration]\nmove_panel = 1\n");
    let (key, loc, _) = config_err(d.path(), &text);
    assert_eq!(key.as_deref(), Some("registration.move_panel"));
    assert_eq!(loc.as_deref(), Some("line 9, column 14"));
}

#[test]
fn syntax_error_is_located() {
    let d = dir();
    let (_, loc, msg) = config_err(d.path(), "[project\nunits = \"m\"\n");
    assert!(loc.is_some_and(|l| l.starts_with("line 1")), "{msg}");
}

#[test]
fn bad_values_are_refused_with_their_key() {
    let d = dir();
    let cases: Vec<(String, &str, Option<&str>, &str)> = vec![
        (
            MINIMAL.replace("rows = 4", "rows = 0"),
            "layout.rows",
            Some("line 6, column 1"),
            "[1, 1000]",
        ),
        (
            MINIMAL.replace("\"m\"", "\"km\""),
            "project.units",
            Some("line 2, column 9"),
            "`mm`",
        ),
        (
            MINIMAL.replace("sample = \"dome\"", "sample = \"dome\"\npath = \"x.obj\""),
            "surface.sample",
            Some("line 4, column 1"),
            "keep exactly one",
        ),
        (
            MINIMAL.replace("sample = \"dome\"", ""),
            "surface",
            Some("line 3, column 2"),
            "surface.sample",
        ),
        (
            MINIMAL.replace("\"dome\"", "\"teapot\""),
            "surface.sample",
            Some("line 4, column 1"),
            "wave-roof",
        ),
        (
            MINIMAL.replace("rows = 4\n", ""),
            "layout.rows",
            None,
            "grid mode needs",
        ),
        (
            format!("{MINIMAL}resolution = 2\n"),
            "layout.resolution",
            Some("line 8, column 1"),
            "[4, 256]",
        ),
        (
            format!("{MINIMAL}[clustering]\nflat_threshold = -1.0\n"),
            "clustering.flat_threshold",
            Some("line 9, column 1"),
            "[0, 10]",
        ),
        (
            format!("{MINIMAL}[clustering]\nmerge_tolerance = 5.0\n"),
            "clustering.merge_tolerance",
            Some("line 9, column 1"),
            "[0, 0.5]",
        ),
        (
            format!("{MINIMAL}[clustering]\npositive_molds = 1000\n"),
            "clustering.positive_molds",
            Some("line 9, column 1"),
            "[0, 100]",
        ),
        (
            format!("{MINIMAL}[registration]\niterations = 0\n"),
            "registration.iterations",
            Some("line 9, column 1"),
            "[1, 1000]",
        ),
        (
            format!("{MINIMAL}[registration]\niterations = 5000\n"),
            "registration.iterations",
            Some("line 9, column 1"),
            "[1, 1000]",
        ),
        (
            format!("{MINIMAL}[registration]\nlambda_fair = nan\n"),
            "registration.lambda_fair",
            Some("line 9, column 1"),
            "finite",
        ),
        (
            format!("{MINIMAL}[tolerance]\nl_err_max = 0.0\n"),
            "tolerance.l_err_max",
            Some("line 9, column 1"),
            "[1e-9, 1]",
        ),
        (
            format!("{MINIMAL}[fabrication]\npanel_thickness_mm = -3.0\n"),
            "fabrication.panel_thickness_mm",
            Some("line 9, column 1"),
            "[0.01, 500]",
        ),
        (
            MINIMAL.replace("[layout]\n", "[layout]\nmode = \"groups\"\n"),
            "layout.rows",
            Some("line 7, column 1"),
            "only used with mode = \"grid\"",
        ),
        (
            MINIMAL.replace("units = \"m\"\n", "units = \"m\"\noutput = \".\"\n"),
            "project.output",
            Some("line 3, column 1"),
            "subdirectory",
        ),
        (
            MINIMAL.replace("units = \"m\"\n", ""),
            "project.units",
            None,
            "\"mm\"",
        ),
    ];
    for (text, want_key, want_loc, want_msg) in cases {
        let (key, loc, msg) = config_err(d.path(), &text);
        assert_eq!(key.as_deref(), Some(want_key), "{text}\n→ {msg}");
        if want_loc.is_some() {
            assert_eq!(loc.as_deref(), want_loc, "{text}\n→ {msg}");
        }
        assert!(
            msg.contains(want_msg),
            "{text}\n→ {msg} (wanted `{want_msg}`)"
        );
    }
}

#[test]
fn missing_surface_file_names_the_file() {
    let d = dir();
    let text = MINIMAL.replace("sample = \"dome\"", "path = \"nowhere/roof.obj\"");
    let (key, loc, msg) = config_err(d.path(), &text);
    assert_eq!(key.as_deref(), Some("surface.path"));
    assert_eq!(loc.as_deref(), Some("line 4, column 1"));
    assert!(
        msg.contains(&d.path().join("nowhere/roof.obj").display().to_string()),
        "{msg}"
    );
}

#[test]
fn missing_config_file_is_a_config_error() {
    let d = dir();
    let missing: PathBuf = d.path().join("absent.toml");
    let err = Config::load(&missing).unwrap_err();
    assert_eq!(err.exit_code(), 2);
    assert!(err.to_string().contains("absent.toml"), "{err}");
}

#[test]
fn every_shipped_config_is_valid() {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let mut n = 0;
    for entry in fs::read_dir(&configs).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            // a bend spec (`isopanel bend`) lists handles instead of a project
            let text = fs::read_to_string(&path).unwrap();
            let table: toml::Table = text.parse().unwrap();
            if table.contains_key("handles") {
                isopanel::cli::bend::spec::BendSpec::load(&path).unwrap_or_else(|e| panic!("{e}"));
                continue;
            }
            let c = Config::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(c.project.name, path.file_stem().unwrap().to_string_lossy());
            assert!(c
                .project
                .output
                .ends_with(Path::new("out").join(&c.project.name)));
            n += 1;
        }
    }
    assert!(n >= 6, "only {n} configs shipped");
}

#[test]
fn registration_section_maps_to_the_registration_step() {
    use isopanel::registration::RegistrationParams;
    let d = dir();
    let file = d.path().join("job.toml");
    // Defaults are the registration step's own.
    let c = Config::parse(MINIMAL, &file).unwrap();
    let p = c.registration_params();
    assert_eq!(
        RegistrationParams {
            delta_panel_max: None,
            delta_mold_max: None,
            ..p.clone()
        },
        RegistrationParams::default()
    );
    // The merit's bounds are the tolerances too (0.5 mm in metres, 1e-3).
    assert_eq!(p.delta_mold_max, Some(0.0005));
    assert_eq!(p.l_err_max, 1e-3);
    // The design-side bound is the tolerance, converted to model units.
    assert_eq!(
        p.delta_panel_max,
        Some(c.tolerance.delta_panel_max_mm / 1000.0)
    );
    // Every key written reaches the parameters.
    let text = format!(
        "{}[registration]\nlambda_fair = 0.002\niterations = 14\nmove_panel = false\nfair_decay = 0.3\n\
         [tolerance]\ndelta_panel_max_mm = 6.0\n",
        MINIMAL.replace("\"m\"", "\"cm\"")
    );
    let p = Config::parse(&text, &file).unwrap().registration_params();
    assert_eq!(p.lambda_fair, 0.002);
    assert_eq!(p.iterations, 14);
    assert!(!p.move_panel);
    assert_eq!(p.fair_decay, 0.3);
    assert_eq!(p.delta_panel_max, Some(0.6));
}

#[test]
fn layout_param_and_corners() {
    let d = dir();
    let obj = d.path().join("s.obj");
    fs::write(&obj, "v 0 0 0\n").unwrap();
    let base =
        "[project]\nunits = \"m\"\n[surface]\npath = \"s.obj\"\n[layout]\nrows = 2\ncols = 2\n";
    let c = Config::parse(
        &format!("{base}param = \"harmonic\"\ncorners = [1, 5, 9, 13]\n"),
        &d.path().join("a.toml"),
    )
    .unwrap();
    assert_eq!(c.layout.param, Some(isopanel::config::ParamMode::Harmonic));
    assert_eq!(c.layout.corners, Some([1, 5, 9, 13]));
    let c = Config::parse(base, &d.path().join("b.toml")).unwrap();
    assert_eq!((c.layout.param, c.layout.corners), (None, None));

    for (extra, key, words) in [
        (
            "param = \"uv\"\ncorners = [1, 2, 3, 4]\n",
            "layout.corners",
            "harmonic",
        ),
        ("corners = [0, 2, 3, 4]\n", "layout.corners", "1-based"),
        ("corners = [1, 2, 2, 4]\n", "layout.corners", "different"),
        ("param = \"cubic\"\n", "layout.param", "harmonic"),
    ] {
        let (k, _, msg) = config_err(d.path(), &format!("{base}{extra}"));
        assert_eq!(k.as_deref(), Some(key), "{extra}: {msg}");
        assert!(msg.contains(words), "{extra}: {msg}");
    }
    let groups = "[project]\nunits = \"m\"\n[surface]\npath = \"s.obj\"\n[layout]\nmode = \"groups\"\nparam = \"uv\"\n";
    let (k, _, msg) = config_err(d.path(), groups);
    assert_eq!(k.as_deref(), Some("layout.param"), "{msg}");
}
