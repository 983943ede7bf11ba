//! The project config (TOML), one per job.
//!
//! In: a `.toml` file. Out: a validated [`Config`] with every default filled
//! in and every path made absolute (paths in the file are relative to the
//! file itself). Every mistake — unknown or mistyped key, wrong type, bad
//! value, missing file — becomes one [`Error::Config`] naming the file, the
//! key, its line and column, and what to change.
//!
//! Sections: `[project]`, `[surface]`, `[layout]`, `[clustering]` (paper
//! §5.1.1), `[registration]` (§4, Algorithm 1), `[tolerance]` (the report's
//! pass/fail limits), `[fabrication]` (mold and blank sizes, in mm),
//! `[machine]` (the milling envelope) and, optionally, `[stock]` (the
//! sheets blanks are nested onto).
//! `isopanel check CONFIG` prints [`Config::to_toml`].

use std::path::{Component, Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::cluster::ClusterParams;
use crate::mesh::fmt::round_sig;
use crate::registration::RegistrationParams;
use crate::{Error, Result, Vec3};

/// A whole project config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub project: Project,
    pub surface: Surface,
    #[serde(default)]
    pub layout: Layout,
    /// `[clustering]` (paper §5.1.1): the clustering step's own parameters.
    #[serde(default)]
    pub clustering: ClusterParams,
    #[serde(default)]
    /// `[registration]` (paper §4, Algorithm 1): the registration parameters
    /// themselves, weights for panels normalized to bounding-box diagonal 1.
    pub registration: RegistrationParams,
    #[serde(default)]
    pub tolerance: Tolerance,
    /// `[seams]` (paper §5.1.1, last step): the joint optimization of
    /// neighbouring panels against kinks at their seams.
    #[serde(default)]
    pub seams: SeamsConfig,
    /// `[molds]`: the family of molds — constant curvature (paper §5.1.1)
    /// or one surface of revolution (§5.1.2).
    #[serde(default)]
    pub molds: MoldsConfig,
    #[serde(default)]
    pub fabrication: Fabrication,
    /// `[machine]`: what the shop's milling machine can hold.
    #[serde(default)]
    pub machine: Machine,
    /// `[stock]`: the sheets blanks are cut from. Nesting and the
    /// `fits_sheet` check run only when a config has this section.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stock: Option<Stock>,
    /// The config file this was read from (absolute); not part of the TOML.
    #[serde(skip)]
    pub source: PathBuf,
}

/// `[project]`: what the job is called, the units of the input, where the
/// outputs go.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Project {
    /// Defaults to the config file's name without `.toml`.
    #[serde(default)]
    pub name: String,
    /// Required: a wrong guess would make every mold the wrong size.
    pub units: Units,
    /// Output directory; defaults to `out/<name>` next to the config file.
    #[serde(default)]
    pub output: PathBuf,
}

/// Length unit of the design surface (model units).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    M,
    Cm,
    Mm,
    In,
    Ft,
}

impl Units {
    /// The name as written in the config.
    pub fn name(self) -> &'static str {
        match self {
            Units::M => "m",
            Units::Cm => "cm",
            Units::Mm => "mm",
            Units::In => "in",
            Units::Ft => "ft",
        }
    }

    /// Every unit, in the order the config reference lists them.
    pub const ALL: [Units; 5] = [Units::M, Units::Cm, Units::Mm, Units::In, Units::Ft];

    /// The unit a surface `diagonal` model units across was most likely
    /// drawn in, if not `self`: of the units that make it a building's size
    /// ([`PLAUSIBLE_EXTENT_M`]), those of `self`'s system (metric or
    /// imperial) first — a slip of a factor 10 or 1000 is likelier than one
    /// of 0.3048 — and of those the one nearest (by ratio) to 30 m across.
    /// `None` when `self` is plausible or no unit is.
    pub fn likely_intended(self, diagonal: f64) -> Option<Units> {
        let plausible = |u: Units| {
            let m = diagonal * u.to_mm() / 1000.0;
            (PLAUSIBLE_EXTENT_M.0..=PLAUSIBLE_EXTENT_M.1).contains(&m)
        };
        if !diagonal.is_finite() || diagonal <= 0.0 || plausible(self) {
            return None;
        }
        let metric = |u: Units| matches!(u, Units::M | Units::Cm | Units::Mm);
        let off = |u: Units| (diagonal * u.to_mm() / 1000.0 / 30.0).ln().abs();
        let rank = |u: Units| (metric(u) != metric(self), off(u));
        Units::ALL
            .into_iter()
            .filter(|&u| plausible(u))
            .min_by(|&a, &b| {
                let (ra, rb) = (rank(a), rank(b));
                ra.0.cmp(&rb.0).then(ra.1.total_cmp(&rb.1))
            })
    }

    /// Millimetres per model unit (fabrication files are in mm).
    pub fn to_mm(self) -> f64 {
        match self {
            Units::M => 1000.0,
            Units::Cm => 10.0,
            Units::Mm => 1.0,
            Units::In => 25.4,
            Units::Ft => 304.8,
        }
    }
}

/// `[surface]`: the design surface, either an OBJ file or a built-in sample,
/// and optionally a finer reference mesh for distance-to-design queries.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Surface {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<PathBuf>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample: Option<String>,
    /// OBJ, STL or PLY of the same surface, finer than `path`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<PathBuf>,
}

/// The design surface a config names, once validated.
#[derive(Clone, Debug, PartialEq)]
pub enum SurfaceSource<'a> {
    Obj(&'a Path),
    Sample(&'a str),
}

impl Surface {
    /// Which design surface to read (validation guarantees exactly one).
    pub fn source(&self) -> SurfaceSource<'_> {
        match (&self.path, &self.sample) {
            (Some(p), _) => SurfaceSource::Obj(p),
            (None, Some(s)) => SurfaceSource::Sample(s),
            (None, None) => unreachable!("validated: surface.path or surface.sample is set"),
        }
    }
}

/// How the surface is cut into panels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LayoutMode {
    /// The surface is one structured quad grid, split into rows × cols panels.
    Grid,
    /// Each OBJ group/object is one panel, itself a quad grid.
    Groups,
}

/// `layout.param`: which parametrization of the design surface the grid
/// layout cuts into `rows × cols` cells (`docs/design.md`, "The pipeline").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ParamMode {
    /// The structured quad grid's own vertex indices.
    Grid,
    /// The mesh's texture coordinates (`vt` of an OBJ).
    Uv,
    /// A harmonic map of the disk onto the unit square, four boundary
    /// corners to the square's corners.
    Harmonic,
}

/// `[layout]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Layout {
    pub mode: LayoutMode,
    /// Grid mode: the parametrization; absent means `grid` for a structured
    /// quad grid, else `uv` when every vertex has texture coordinates, else
    /// `harmonic`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub param: Option<ParamMode>,
    /// Grid mode, harmonic map: the four boundary corners as 1-based vertex
    /// indices of the file, counter-clockwise seen from the side the normals
    /// point to; the first is the corner of panel R01C01, the second lies
    /// along its first row. Absent: the four sharpest turns of the boundary.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub corners: Option<[usize; 4]>,
    /// Panel rows and columns (grid mode only; required there).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cols: Option<usize>,
    /// Vertices per panel side after resampling (the paper uses 32).
    pub resolution: usize,
}

impl Default for Layout {
    fn default() -> Self {
        Layout {
            mode: LayoutMode::Grid,
            param: None,
            corners: None,
            rows: None,
            cols: None,
            resolution: 32,
        }
    }
}

/// `[tolerance]`: a panel passes when every figure is within these.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Tolerance {
    /// Largest distance of the design-side panel from the design surface.
    pub delta_panel_max_mm: f64,
    /// Largest distance of the bent panel from its mold.
    pub delta_mold_max_mm: f64,
    /// Relative edge-length error between flat/mold and design panel.
    pub l_err_max: f64,
    /// Largest kink angle across a seam.
    pub kink_max_deg: f64,
    /// Largest gap between neighbouring panel boundaries.
    pub gap_max_mm: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance {
            delta_panel_max_mm: 10.0,
            delta_mold_max_mm: 0.5,
            l_err_max: 1e-3,
            kink_max_deg: 2.0,
            gap_max_mm: 5.0,
        }
    }
}

/// `[seams]`: the joint step after registration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SeamsConfig {
    /// Optimize neighbouring panels together against seam kinks. Unset:
    /// on in grid mode, off in groups mode (which it cannot do yet) and
    /// for windows over [`MAX_WINDOW_VERTICES`]; a loaded config has it set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimize: Option<bool>,
    /// Block Gauss–Seidel sweeps over all windows.
    pub sweeps: usize,
    /// Panels per window side.
    pub window: usize,
}

impl Default for SeamsConfig {
    fn default() -> Self {
        SeamsConfig {
            optimize: None,
            sweeps: 2,
            window: 2,
        }
    }
}

/// `[molds]`: which molds the panels are bent onto.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MoldsConfig {
    pub family: MoldFamily,
    /// `family = "revolution"`: the free parameter ω of Ψ's family
    /// `r = ρ/ω` (paper §5.1.2). Unset: Ψ's parallels turn like the
    /// design's (`docs/rotational.md`). Larger ω, smaller and steeper Ψ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub omega: Option<f64>,
}

/// The mold families.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MoldFamily {
    /// Planes, spheres and pseudospheres, chosen by clustering (§5.1.1).
    #[default]
    ConstantCurvature,
    /// Pieces of one surface of revolution Ψ along its meridian, for a
    /// design with a near-Killing field (§5.1.2).
    Revolution,
}

/// `[fabrication]`: sizes of molds and blanks, in mm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Fabrication {
    /// Panel sheet thickness; the mold surface is offset by half of it.
    pub panel_thickness_mm: f64,
    /// Extra mold surface around every panel it carries.
    pub mold_margin_mm: f64,
    /// Extra material around the flattened blank of a curved panel.
    pub blank_margin_mm: f64,
    /// Thickness of the mold below its lowest surface point.
    pub base_thickness_mm: f64,
    /// Locating pins: hole diameter (blank and mold) and depth in the mold.
    pub pin_diameter_mm: f64,
    pub pin_depth_mm: f64,
    /// Dowels joining mold blocks: hole diameter and depth on each side.
    pub dowel_diameter_mm: f64,
    pub dowel_depth_mm: f64,
    /// Largest distance between a mold's faceted STL surface and the exact
    /// milled surface (chord sag); it sets the STL's triangle count.
    pub faceting_tolerance_mm: f64,
}

/// `[machine]`: the milling machine's travel and clearance, in mm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Machine {
    /// `[X, Y, Z]`: bed travel along X and Y, and the height a block may
    /// have (base included) under the spindle. A mold larger than this is
    /// split into blocks that fit.
    pub envelope_mm: [f64; 3],
}

/// `[stock]`: the stock sheets the blanks are nested onto, in mm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Stock {
    /// `[W, H]` of one sheet.
    pub sheet_mm: [f64; 2],
    /// What the sheets are, for the labels and the report ("" = not given).
    pub material: String,
    /// Width of the cut; parts are at least `spacing_mm + kerf_mm` apart.
    /// Outlines are not offset: the CAM program compensates the kerf.
    pub kerf_mm: f64,
    pub spacing_mm: f64,
    /// Unused border along every sheet edge.
    pub edge_margin_mm: f64,
    /// The rotations a part may be placed with.
    pub rotation: StockRotation,
    /// Whether a part may be placed mirrored (turned over).
    pub allow_mirror: bool,
    /// The nesting optimiser's budget, in iterations (not seconds, so the
    /// result is the same on every machine and run).
    pub effort: u32,
}

/// `stock.rotation`: `"90"` (multiples of 90°) or `"free"` (any angle).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StockRotation {
    #[serde(rename = "90")]
    Quarter,
    #[serde(rename = "free")]
    Free,
}

impl Default for Stock {
    fn default() -> Self {
        Stock {
            sheet_mm: [3000.0, 1500.0],
            material: String::new(),
            kerf_mm: 0.2,
            spacing_mm: 5.0,
            edge_margin_mm: 10.0,
            rotation: StockRotation::Quarter,
            allow_mirror: false,
            effort: 1000,
        }
    }
}

impl Default for Machine {
    fn default() -> Self {
        // A common 3000 × 1500 mm router with 500 mm of Z.
        Machine {
            envelope_mm: [3000.0, 1500.0, 500.0],
        }
    }
}

impl Default for Fabrication {
    fn default() -> Self {
        Fabrication {
            panel_thickness_mm: 4.0,
            mold_margin_mm: 50.0,
            blank_margin_mm: 20.0,
            base_thickness_mm: 30.0,
            pin_diameter_mm: 8.0,
            pin_depth_mm: 20.0,
            dowel_diameter_mm: 10.0,
            dowel_depth_mm: 40.0,
            faceting_tolerance_mm: crate::fabricate::mold_stl::DEFAULT_MAX_SAG_MM,
        }
    }
}

impl Config {
    /// Read, parse, validate and resolve a config file.
    pub fn load(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::Config {
            file: path.to_path_buf(),
            key: None,
            location: None,
            msg: format!("cannot read the config file ({e}); check the path"),
        })?;
        let source = absolute(path);
        Config::parse(&text, &source)
    }

    /// Parse and validate config text as if read from `file` (absolute or
    /// relative to the working directory); relative paths inside resolve
    /// against `file`'s directory.
    pub fn parse(text: &str, file: &Path) -> Result<Config> {
        let source = absolute(file);
        let mut cfg: Config = toml::from_str(text).map_err(|e| toml_error(text, &source, &e))?;
        cfg.source = source;
        // An empty value is a mistake, not a request for the default.
        for (key, empty) in [
            ("project.name", cfg.project.name.is_empty()),
            ("project.output", cfg.project.output.as_os_str().is_empty()),
        ] {
            if empty && key_span(text, key).is_some() {
                return Err(config_error(
                    text,
                    &cfg.source,
                    key,
                    "is empty; give a value or remove the line to get the default".into(),
                ));
            }
        }
        cfg.resolve();
        cfg.validate(text)?;
        // The resolved config says what will run.
        let on = cfg.optimize_seams();
        cfg.seams.optimize = Some(on);
        Ok(cfg)
    }

    /// An [`Error::Config`] for a bad value found after loading (e.g. more
    /// panel rows than the surface has quads), located at `key` in the file.
    pub fn value_error(&self, key: &str, msg: String) -> Error {
        let text = std::fs::read_to_string(&self.source).unwrap_or_default();
        config_error(&text, &self.source, key, msg)
    }

    /// Every numeric key with its value (`None` where an optional key is
    /// unset), in [`NUMERIC_RANGES`] order.
    fn numeric_values(&self) -> Vec<(&'static str, Option<f64>)> {
        let (l, c, r, t, f) = (
            &self.layout,
            &self.clustering,
            &self.registration,
            &self.tolerance,
            &self.fabrication,
        );
        let e = &self.machine.envelope_mm;
        let st = self.stock.as_ref();
        let n = |v: usize| Some(v as f64);
        vec![
            ("layout.rows", l.rows.map(|v| v as f64)),
            ("layout.cols", l.cols.map(|v| v as f64)),
            ("layout.resolution", n(l.resolution)),
            ("clustering.flat_threshold", Some(c.flat_threshold)),
            ("clustering.positive_molds", n(c.positive_molds)),
            ("clustering.negative_molds", n(c.negative_molds)),
            ("clustering.merge_tolerance", Some(c.merge_tolerance)),
            ("clustering.max_molds", c.max_molds.map(|v| v as f64)),
            ("registration.lambda_iso", Some(r.lambda_iso)),
            ("registration.lambda_fair", Some(r.lambda_fair)),
            (
                "registration.lambda_close_panel",
                Some(r.lambda_close_panel),
            ),
            ("registration.lambda_close_mold", Some(r.lambda_close_mold)),
            ("registration.lambda_orth", Some(r.lambda_orth)),
            ("registration.epsilon", Some(r.epsilon)),
            ("registration.iterations", n(r.iterations)),
            ("registration.energy_threshold", Some(r.energy_threshold)),
            ("registration.fair_decay", Some(r.fair_decay)),
            ("registration.fair_floor", Some(r.fair_floor)),
            ("registration.close_panel_decay", Some(r.close_panel_decay)),
            ("registration.close_panel_floor", Some(r.close_panel_floor)),
            ("registration.step_tolerance", Some(r.step_tolerance)),
            ("registration.panel_release", Some(r.panel_release)),
            ("tolerance.delta_panel_max_mm", Some(t.delta_panel_max_mm)),
            ("tolerance.delta_mold_max_mm", Some(t.delta_mold_max_mm)),
            ("tolerance.l_err_max", Some(t.l_err_max)),
            ("tolerance.kink_max_deg", Some(t.kink_max_deg)),
            ("tolerance.gap_max_mm", Some(t.gap_max_mm)),
            ("seams.sweeps", n(self.seams.sweeps)),
            ("seams.window", n(self.seams.window)),
            ("molds.omega", self.molds.omega),
            ("fabrication.panel_thickness_mm", Some(f.panel_thickness_mm)),
            ("fabrication.mold_margin_mm", Some(f.mold_margin_mm)),
            ("fabrication.blank_margin_mm", Some(f.blank_margin_mm)),
            ("fabrication.base_thickness_mm", Some(f.base_thickness_mm)),
            ("fabrication.pin_diameter_mm", Some(f.pin_diameter_mm)),
            ("fabrication.pin_depth_mm", Some(f.pin_depth_mm)),
            ("fabrication.dowel_diameter_mm", Some(f.dowel_diameter_mm)),
            ("fabrication.dowel_depth_mm", Some(f.dowel_depth_mm)),
            (
                "fabrication.faceting_tolerance_mm",
                Some(f.faceting_tolerance_mm),
            ),
            ("machine.envelope_mm[0]", Some(e[0])),
            ("machine.envelope_mm[1]", Some(e[1])),
            ("machine.envelope_mm[2]", Some(e[2])),
            ("stock.sheet_mm[0]", st.map(|s| s.sheet_mm[0])),
            ("stock.sheet_mm[1]", st.map(|s| s.sheet_mm[1])),
            ("stock.kerf_mm", st.map(|s| s.kerf_mm)),
            ("stock.spacing_mm", st.map(|s| s.spacing_mm)),
            ("stock.edge_margin_mm", st.map(|s| s.edge_margin_mm)),
            ("stock.effort", st.map(|s| s.effort as f64)),
        ]
    }

    /// Refuse a job of `panels` panels whose vertices (`panels ×
    /// resolution²`) exceed [`MAX_PANEL_VERTICES`], naming the keys.
    pub fn check_panel_count(&self, panels: usize) -> Result<()> {
        match self.panel_vertices_problem(panels) {
            Some(msg) => Err(self.value_error("layout.resolution", msg)),
            None => Ok(()),
        }
    }

    fn panel_vertices_problem(&self, panels: usize) -> Option<String> {
        let res = self.layout.resolution;
        let total = (panels as u128) * (res as u128) * (res as u128);
        if total <= MAX_PANEL_VERTICES as u128 {
            return None;
        }
        let what = match (self.layout.mode, self.layout.rows, self.layout.cols) {
            (LayoutMode::Grid, Some(r), Some(c)) => {
                format!("layout.rows × layout.cols × layout.resolution² = {r} × {c} × {res}²")
            }
            _ => format!("{panels} OBJ groups × layout.resolution² = {panels} × {res}²"),
        };
        Some(format!(
            "{what} = {total} panel vertices, more than the {MAX_PANEL_VERTICES} a job may have; \
             lower layout.resolution or use fewer panels"
        ))
    }

    /// Refuse a design surface whose coordinates (model units) are not a
    /// building's: a vertex farther than [`MAX_COORDINATE_MM`] from the
    /// origin, or an extent (bounding-box diagonal) beyond
    /// [`MAX_EXTENT_MM`] or below [`MIN_EXTENT_MM`]. Such values are a
    /// wrong `project.units` or a broken export, and would overflow later
    /// (squared lengths, mold sizes).
    pub fn check_surface_extent(&self, file: &Path, vertices: &[Vec3]) -> Result<()> {
        let mm = self.mm_per_unit();
        let units = self.project.units.name();
        let g = |x: f64| fmt_number(round_sig(x, 4));
        let point = |p: &Vec3| format!("({}, {}, {})", g(p.x), g(p.y), g(p.z));
        for (k, p) in vertices.iter().enumerate() {
            let r = p.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            if !(r * mm <= MAX_COORDINATE_MM) {
                return Err(Error::input(
                    file,
                    format!(
                        "vertex {} at {} {units} is farther than {} km from the origin; \
                         check project.units (\"{units}\") and the export, or move the model near the origin",
                        k + 1,
                        point(p),
                        MAX_COORDINATE_MM / 1e6
                    ),
                ));
            }
        }
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for p in vertices {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let extent = (hi - lo).norm() * mm;
        let hint = match self.project.units.likely_intended((hi - lo).norm()) {
            Some(u) => format!("; is it in {0}? then set project.units = \"{0}\"", u.name()),
            None => String::new(),
        };
        if !(extent <= MAX_EXTENT_MM) {
            let far = vertices
                .iter()
                .enumerate()
                .max_by(|a, b| (a.1 - lo).norm().total_cmp(&(b.1 - lo).norm()))
                .map(|(k, p)| format!("; vertex {} is at {} {units}", k + 1, point(p)))
                .unwrap_or_default();
            return Err(Error::input(
                file,
                format!(
                    "the surface is {} km across (bounding-box diagonal), more than the {} km a design surface may span{far}; \
                     check project.units (\"{units}\") and the export{hint}",
                    g(extent / 1e6),
                    MAX_EXTENT_MM / 1e6
                ),
            ));
        }
        if !(extent >= MIN_EXTENT_MM) {
            return Err(Error::input(
                file,
                format!(
                    "the surface is {} mm across (bounding-box diagonal), less than {MIN_EXTENT_MM} mm; \
                     check project.units (\"{units}\") and the export{hint}",
                    g(extent)
                ),
            ));
        }
        Ok(())
    }

    /// Directory of the config file; relative paths are relative to it.
    pub fn dir(&self) -> &Path {
        self.source.parent().unwrap_or(Path::new("/"))
    }

    /// The registration step's parameters: `[registration]`, with the
    /// design-side deviation bound taken from `tolerance.delta_panel_max_mm`
    /// (in model units).
    /// Whether the joint seam step runs: `[seams] optimize`, by default on
    /// in grid mode.
    pub fn optimize_seams(&self) -> bool {
        self.seams.optimize.unwrap_or(
            self.layout.mode == LayoutMode::Grid
                && self.molds.family == MoldFamily::ConstantCurvature
                && self.joint_window_vertices() <= MAX_WINDOW_VERTICES,
        )
    }

    /// Design vertices of one joint-seam window (`window² × resolution²`).
    fn joint_window_vertices(&self) -> u128 {
        let (w, r) = (self.seams.window as u128, self.layout.resolution as u128);
        w * w * r * r
    }

    pub fn registration_params(&self) -> RegistrationParams {
        RegistrationParams {
            delta_panel_max: Some(self.tolerance.delta_panel_max_mm / self.mm_per_unit()),
            delta_mold_max: Some(self.tolerance.delta_mold_max_mm / self.mm_per_unit()),
            l_err_max: self.tolerance.l_err_max,
            ..self.registration.clone()
        }
    }

    /// Millimetres per model unit.
    pub fn mm_per_unit(&self) -> f64 {
        self.project.units.to_mm()
    }

    /// The resolved config as TOML: every default filled, absolute paths.
    pub fn to_toml(&self) -> String {
        let text = toml::to_string(self).expect("config serializes to TOML");
        // Small floats read better as 1e-14 than as 0.00000000000001.
        let mut out = String::with_capacity(text.len());
        for line in text.lines() {
            let small = line.split_once(" = ").and_then(|(key, value)| {
                let v: f64 = value.parse().ok().filter(|_| value.contains('.'))?;
                (v != 0.0 && v.abs() < 1e-3).then(|| format!("{key} = {v:e}"))
            });
            out.push_str(small.as_deref().unwrap_or(line));
            out.push('\n');
        }
        out
    }

    /// Fill derived defaults and make paths absolute.
    fn resolve(&mut self) {
        let dir = self.dir().to_path_buf();
        if self.project.name.is_empty() {
            self.project.name = self
                .source
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "project".into());
        }
        if self.project.output.as_os_str().is_empty() {
            self.project.output = Path::new("out").join(&self.project.name);
        }
        self.project.output = normalize(&dir.join(&self.project.output));
        if let Some(p) = &mut self.surface.path {
            *p = normalize(&dir.join(&*p));
        }
        if let Some(p) = &mut self.surface.reference {
            *p = normalize(&dir.join(&*p));
        }
    }

    /// Check values (types are checked by serde). The first problem found
    /// becomes the error, located at its key in `text`.
    fn validate(&self, text: &str) -> Result<()> {
        let fail = |key: &str, msg: String| -> Result<()> {
            Err(config_error(text, &self.source, key, msg))
        };
        let p = &self.project;
        if p.name.trim().is_empty() || p.name.contains(['/', '\\']) {
            return fail(
                "project.name",
                format!(
                    "`{}` is not a usable name; give a short name without slashes",
                    p.name
                ),
            );
        }
        if p.output == self.dir() || self.source.starts_with(&p.output) {
            return fail(
                "project.output",
                "the output directory would contain the config file and be replaced on every run; \
                 choose a subdirectory such as \"out/NAME\""
                    .into(),
            );
        }

        let s = &self.surface;
        match (&s.path, &s.sample) {
            (Some(_), Some(_)) => {
                return fail(
                    "surface.sample",
                    "both `surface.path` and `surface.sample` are set; keep exactly one".into(),
                )
            }
            (None, None) => {
                return fail(
                    "surface",
                    "no design surface: set `surface.path = \"FILE.obj\"` or `surface.sample = \"NAME\"` \
                     (see `isopanel sample --list`)"
                        .into(),
                )
            }
            (Some(path), None) => {
                if !path.is_file() {
                    return fail(
                        "surface.path",
                        format!(
                            "{} does not exist or is not a file; the path is relative to the config file",
                            path.display()
                        ),
                    );
                }
                if !has_extension(path, &crate::mesh::io::SURFACE_EXTENSIONS) {
                    return fail(
                        "surface.path",
                        format!(
                            "{} is not an .obj, .stl or .ply file; export the design surface as OBJ, STL or PLY",
                            path.display()
                        ),
                    );
                }
                if self.layout.mode == LayoutMode::Groups && !has_extension(path, &["obj"]) {
                    return fail(
                        "layout.mode",
                        format!(
                            "groups mode takes one panel per OBJ group (`g` or `o`), and {} is not an OBJ file, so it has no groups; \
                             export the surface as OBJ with one group per panel, or use mode = \"grid\"",
                            path.display()
                        ),
                    );
                }
            }
            (None, Some(name)) => {
                let names = crate::mesh::samples::names();
                if !names.contains(&name.as_str()) {
                    return fail(
                        "surface.sample",
                        format!("unknown sample `{name}`; choose one of {}", names.join(", ")),
                    );
                }
            }
        }
        if let Some(r) = &s.reference {
            if !r.is_file() {
                return fail(
                    "surface.reference",
                    format!(
                        "{} does not exist or is not a file; the path is relative to the config file",
                        r.display()
                    ),
                );
            }
            if !has_extension(r, &crate::mesh::io::SURFACE_EXTENSIONS) {
                return fail(
                    "surface.reference",
                    format!("{} is not an .obj, .stl or .ply file", r.display()),
                );
            }
        }

        let l = &self.layout;
        match l.mode {
            LayoutMode::Grid => {
                if let Some(c) = l.corners {
                    if matches!(l.param, Some(ParamMode::Grid | ParamMode::Uv)) {
                        return fail(
                            "layout.corners",
                            "only used with param = \"harmonic\"; remove it or set layout.param = \"harmonic\""
                                .into(),
                        );
                    }
                    if c.contains(&0) {
                        return fail(
                            "layout.corners",
                            "vertex indices are 1-based, as in the OBJ file; 0 is not a vertex"
                                .into(),
                        );
                    }
                    if (0..4).any(|i| (i + 1..4).any(|j| c[i] == c[j])) {
                        return fail(
                            "layout.corners",
                            "the four corners must be four different boundary vertices".into(),
                        );
                    }
                    if s.sample.is_some() {
                        return fail(
                            "layout.corners",
                            "a sample has its own parametrization; remove layout.corners".into(),
                        );
                    }
                }
                for (key, v) in [("layout.rows", l.rows), ("layout.cols", l.cols)] {
                    if v.is_none() {
                        return fail(
                            key,
                            "missing: grid mode needs `rows` and `cols` (panels per direction)"
                                .into(),
                        );
                    }
                }
            }
            LayoutMode::Groups => {
                if l.param.is_some() || l.corners.is_some() {
                    let key = if l.param.is_some() {
                        "layout.param"
                    } else {
                        "layout.corners"
                    };
                    return fail(
                        key,
                        "only used with mode = \"grid\"; remove it (in groups mode every group is mapped onto its own square)"
                            .into(),
                    );
                }
                for (key, v) in [("layout.rows", l.rows), ("layout.cols", l.cols)] {
                    if v.is_some() {
                        return fail(
                            key,
                            "only used with mode = \"grid\"; remove it (in groups mode every OBJ group is one panel)"
                                .into(),
                        );
                    }
                }
                if s.sample.is_some() {
                    return fail(
                        "layout.mode",
                        "samples are single grids; use mode = \"grid\" with a sample".into(),
                    );
                }
                if self.seams.optimize == Some(true) {
                    return fail(
                        "seams.optimize",
                        "the joint seam optimization needs mode = \"grid\" (in groups mode neighbouring panels share no seam vertices); \
                         set `optimize = false` or remove it"
                            .into(),
                    );
                }
            }
        }

        for (key, value) in self.numeric_values() {
            let Some(v) = value else { continue };
            let range = numeric_range(key).expect("every numeric key has a range");
            if !range.contains(v) {
                return fail(key, range.refusal(v));
            }
        }
        if let (Some(rows), Some(cols)) = (l.rows, l.cols) {
            if let Some(msg) = self.panel_vertices_problem(rows * cols) {
                return fail("layout.resolution", msg);
            }
        }
        match self.molds.family {
            MoldFamily::Revolution => {
                if l.mode != LayoutMode::Grid {
                    return fail(
                        "molds.family",
                        "family = \"revolution\" cuts the field-aligned grid into layout.rows × layout.cols panels; \
                         use layout.mode = \"grid\""
                            .into(),
                    );
                }
                let q = (l.resolution as u128).saturating_sub(1);
                let side = |n: Option<usize>| (n.unwrap_or(1) as u128) * q + 1;
                let vertices = side(l.rows) * side(l.cols);
                if vertices > MAX_ROTATIONAL_VERTICES {
                    return fail(
                        "layout.resolution",
                        format!(
                            "with molds.family = \"revolution\" the strips of the whole field-aligned grid are made \
                             congruent in one solve: (layout.rows × (layout.resolution − 1) + 1) × (layout.cols × \
                             (layout.resolution − 1) + 1) = {vertices} vertices, more than the {MAX_ROTATIONAL_VERTICES} \
                             it solves at once; lower layout.resolution or layout.rows and layout.cols"
                        ),
                    );
                }
                if self.seams.optimize == Some(true) {
                    return fail(
                        "seams.optimize",
                        "the joint seam step works on constant-curvature molds only; with molds.family = \"revolution\" \
                         the panels of a strip are congruent already — set `optimize = false` or remove it"
                            .into(),
                    );
                }
            }
            MoldFamily::ConstantCurvature => {
                if self.molds.omega.is_some() {
                    return fail(
                        "molds.omega",
                        "only used with molds.family = \"revolution\"; remove it".into(),
                    );
                }
            }
        }
        if self.seams.optimize == Some(true) && self.joint_window_vertices() > MAX_WINDOW_VERTICES {
            return fail(
                "seams.window",
                format!(
                    "a window of seams.window² × layout.resolution² = {}² × {}² = {} vertices is more than the {MAX_WINDOW_VERTICES} the joint seam step solves at once; \
                     lower seams.window or layout.resolution, or set seams.optimize = false",
                    self.seams.window,
                    l.resolution,
                    self.joint_window_vertices()
                ),
            );
        }

        if let Some(st) = &self.stock {
            if st.material.chars().count() > 40 || st.material.chars().any(char::is_control) {
                return fail(
                    "stock.material",
                    "must be one line of at most 40 characters (it is engraved on every part)"
                        .into(),
                );
            }
            for (k, key) in ["stock.sheet_mm[0]", "stock.sheet_mm[1]"]
                .iter()
                .enumerate()
            {
                if st.sheet_mm[k] <= 2.0 * st.edge_margin_mm {
                    return fail(
                        key,
                        format!(
                            "the sheet ({} mm) leaves nothing inside twice stock.edge_margin_mm ({} mm); \
                             use a larger sheet or a smaller margin",
                            fmt_number(st.sheet_mm[k]),
                            fmt_number(st.edge_margin_mm)
                        ),
                    );
                }
            }
        }

        // The ranges above imply the registration step's own checks; this
        // keeps the two in step.
        if let Err((key, msg)) = self.registration_params().validate() {
            return fail(&format!("registration.{key}"), msg);
        }
        Ok(())
    }
}

/// The allowed values of one numeric key: `min ≤ v ≤ max`, finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NumericRange {
    pub key: &'static str,
    pub min: f64,
    pub max: f64,
    /// Whether the key takes whole numbers (TOML integers).
    pub integer: bool,
    /// What to do when out of range (appended to the message).
    pub hint: &'static str,
}

impl NumericRange {
    pub fn contains(&self, v: f64) -> bool {
        v >= self.min && v <= self.max
    }

    /// `[min, max]` as written in messages and in `docs/config.md`.
    pub fn interval(&self) -> String {
        format!("[{}, {}]", fmt_number(self.min), fmt_number(self.max))
    }

    fn refusal(&self, v: f64) -> String {
        let what = if self.integer {
            "a whole number"
        } else {
            "a finite number"
        };
        let mut msg = format!(
            "{} is out of range; use {what} in {}",
            fmt_number(v),
            self.interval()
        );
        if !self.hint.is_empty() {
            msg.push_str(" (");
            msg.push_str(self.hint);
            msg.push(')');
        }
        msg
    }
}

/// Every numeric key and its range. Wide enough for any real job, narrow
/// enough that no accepted value overflows, exhausts memory or poisons a
/// later stage with non-finite numbers (e.g. a 1e300 mm margin). The table
/// is the reference `docs/config.md` lists.
pub const NUMERIC_RANGES: &[NumericRange] = &[
    range_int("layout.rows", 1, 1000, "panel rows of the grid"),
    range_int("layout.cols", 1, 1000, "panel columns of the grid"),
    range_int(
        "layout.resolution",
        4,
        256,
        "vertices per panel side; 32 is typical",
    ),
    range(
        "clustering.flat_threshold",
        0.0,
        10.0,
        "|K_mean|·area below which a panel is flat; 1e-3 is typical",
    ),
    range_int(
        "clustering.positive_molds",
        0,
        100,
        "0 sends those panels to the flat mold",
    ),
    range_int(
        "clustering.negative_molds",
        0,
        100,
        "0 sends those panels to the flat mold",
    ),
    range(
        "clustering.merge_tolerance",
        0.0,
        0.5,
        "a relative tolerance, e.g. 0.01 for 1%",
    ),
    range_int(
        "clustering.max_molds",
        1,
        1000,
        "curved molds of both kinds together; leave it out for no cap",
    ),
    range(
        "registration.lambda_iso",
        1e-6,
        1e6,
        "a weight; 1 is typical",
    ),
    range(
        "registration.lambda_fair",
        0.0,
        1e6,
        "a weight; 0.01 is typical",
    ),
    range(
        "registration.lambda_close_panel",
        0.0,
        1e6,
        "a weight; 0.01 is typical",
    ),
    range(
        "registration.lambda_close_mold",
        1e-6,
        1e6,
        "a weight; 0.1 is typical",
    ),
    range(
        "registration.lambda_orth",
        0.0,
        1e6,
        "a weight; 0.1 is typical",
    ),
    range(
        "registration.epsilon",
        0.0,
        1.0,
        "the regularizer of the closeness term; 0 is typical",
    ),
    range_int(
        "registration.iterations",
        1,
        1000,
        "outer iterations; 10 is typical",
    ),
    range(
        "registration.energy_threshold",
        0.0,
        1.0,
        "1e-14 is typical",
    ),
    range(
        "registration.fair_decay",
        1e-6,
        1.0,
        "1 keeps the weight constant",
    ),
    range(
        "registration.fair_floor",
        0.0,
        1e6,
        "a weight; 1e-5 is typical",
    ),
    range(
        "registration.close_panel_decay",
        1e-6,
        1.0,
        "1 keeps the weight constant",
    ),
    range(
        "registration.close_panel_floor",
        0.0,
        1e6,
        "a weight; 1e-6 is typical",
    ),
    range(
        "registration.step_tolerance",
        0.0,
        1.0,
        "in units of the panel diagonal; 1e-6 is typical",
    ),
    range(
        "registration.panel_release",
        0.0,
        1.0,
        "in units of the panel diagonal; 1e-4 is typical",
    ),
    range("tolerance.delta_panel_max_mm", 1e-6, 1e4, "mm"),
    range("tolerance.delta_mold_max_mm", 1e-6, 1e4, "mm"),
    range(
        "tolerance.l_err_max",
        1e-9,
        1.0,
        "a relative edge-length error",
    ),
    range("tolerance.kink_max_deg", 1e-6, 180.0, "degrees"),
    range("tolerance.gap_max_mm", 1e-6, 1e4, "mm"),
    range_int(
        "seams.sweeps",
        1,
        10,
        "sweeps over all windows; 2 is typical",
    ),
    range_int("seams.window", 2, 8, "panels per window side; 2 is typical"),
    range(
        "molds.omega",
        0.01,
        100.0,
        "Ψ's family parameter; 1 keeps the design's own radii",
    ),
    range("fabrication.panel_thickness_mm", 0.01, 500.0, "mm"),
    range("fabrication.mold_margin_mm", 0.0, 1000.0, "mm"),
    range("fabrication.blank_margin_mm", 0.0, 1000.0, "mm"),
    range("fabrication.base_thickness_mm", 1.0, 1000.0, "mm"),
    range("fabrication.pin_diameter_mm", 1.0, 100.0, "mm"),
    range("fabrication.pin_depth_mm", 1.0, 500.0, "mm"),
    range("fabrication.dowel_diameter_mm", 1.0, 100.0, "mm"),
    range("fabrication.dowel_depth_mm", 1.0, 500.0, "mm"),
    range("fabrication.faceting_tolerance_mm", 1e-4, 10.0, "mm"),
    range("machine.envelope_mm[0]", 100.0, 1e5, "mm of X travel"),
    range("machine.envelope_mm[1]", 100.0, 1e5, "mm of Y travel"),
    range("machine.envelope_mm[2]", 10.0, 1e4, "mm of Z clearance"),
    range("stock.sheet_mm[0]", 100.0, 1e5, "mm of sheet width"),
    range("stock.sheet_mm[1]", 100.0, 1e5, "mm of sheet height"),
    range("stock.kerf_mm", 0.0, 50.0, "mm"),
    range("stock.spacing_mm", 0.0, 1000.0, "mm"),
    range("stock.edge_margin_mm", 0.0, 500.0, "mm"),
    range_int(
        "stock.effort",
        0,
        1_000_000,
        "optimiser iterations; 1000 is typical",
    ),
];

const fn range(key: &'static str, min: f64, max: f64, hint: &'static str) -> NumericRange {
    NumericRange {
        key,
        min,
        max,
        integer: false,
        hint,
    }
}

const fn range_int(key: &'static str, min: u32, max: u32, hint: &'static str) -> NumericRange {
    NumericRange {
        key,
        min: min as f64,
        max: max as f64,
        integer: true,
        hint,
    }
}

/// The range of a numeric key (dotted name), if it is one.
pub fn numeric_range(key: &str) -> Option<&'static NumericRange> {
    NUMERIC_RANGES.iter().find(|r| r.key == key)
}

/// Most vertices all panels together may have (`rows × cols ×
/// resolution²`). `run` holds about 380 bytes per panel vertex (243 MB
/// measured for 50 × 50 panels of 16², `analyze` 430 MB for 100 × 100), so
/// a job at the bound needs about 6 GB; room for the 120 × 120 panels of
/// 32² a large roof has, and far from the unbounded sizes that aborted on
/// allocation.
pub const MAX_PANEL_VERTICES: usize = 16_000_000;

/// Most design vertices one window of the joint seam step may have: its
/// sparse Cholesky factor grows like `n log n` (about 2 M entries at the
/// default 2 × 2 panels of 32², 4 096 vertices), so this bound keeps it
/// near 40 M entries (about 0.3 GB) per thread. Past it, the step is off
/// unless asked for, and refused when asked for.
pub const MAX_WINDOW_VERTICES: u128 = 65_536;

/// The largest field-aligned grid `molds.family = "revolution"` makes its
/// strips congruent on, in one least-squares solve over every vertex:
/// `(rows·(resolution−1)+1) × (cols·(resolution−1)+1)`. Measured on the
/// helicoid–catenoid sample: 97 000 vertices (10 × 10 panels of 32²) in
/// 54 s and 1 GB; 3.5 M vertices ran out of memory.
pub const MAX_ROTATIONAL_VERTICES: u128 = 100_000;

/// The bounding-box diagonals (m) a building's skin plausibly has: `check`
/// warns outside, with the unit the model was likely drawn in.
pub const PLAUSIBLE_EXTENT_M: (f64, f64) = (0.2, 2000.0);

/// Largest extent of a design surface (mm): 10 km.
pub const MAX_EXTENT_MM: f64 = 1e7;

/// Smallest extent of a design surface (mm).
pub const MIN_EXTENT_MM: f64 = 1.0;

/// Largest distance of any vertex from the origin (mm): 1000 km, so that
/// georeferenced models still load but squares of coordinates stay finite
/// and precise.
pub const MAX_COORDINATE_MM: f64 = 1e9;

/// A number as messages and `docs/config.md` write it: whole numbers
/// plainly, others in the shortest form (`1e-6`, `0.01`).
fn fmt_number(v: f64) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if v == v.trunc() && v.abs() < 1e5 {
        return format!("{v}");
    }
    let plain = format!("{v}");
    let sci = format!("{v:e}");
    if plain.len() <= sci.len() {
        plain
    } else {
        sci
    }
}

fn has_extension(p: &Path, exts: &[&str]) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| exts.iter().any(|x| e.eq_ignore_ascii_case(x)))
}

/// An absolute path without `.`/`..` components (the file need not exist).
fn absolute(p: &Path) -> PathBuf {
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    normalize(&abs)
}

/// Remove `.` and `..` lexically, so printed paths are clean.
fn normalize(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

/// "line L, column C" (1-based) of a byte offset.
fn line_col(text: &str, offset: usize) -> String {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("line {line}, column {col}")
}

/// Dotted path of the innermost key whose key or value contains `offset`.
fn key_at(text: &str, offset: usize) -> Option<String> {
    // Table values' spans cover only their headers, so descend into every
    // table and look at its entries.
    fn walk(t: &toml::de::DeTable<'_>, offset: usize, path: &mut Vec<String>) -> bool {
        for (k, v) in t.iter() {
            path.push(k.get_ref().to_string());
            if let Some(sub) = v.get_ref().as_table() {
                if walk(sub, offset, path) {
                    return true;
                }
            }
            if k.span().contains(&offset) || v.span().contains(&offset) {
                return true;
            }
            path.pop();
        }
        false
    }
    let doc = toml::de::DeTable::parse(text).ok()?;
    let mut path = Vec::new();
    walk(doc.get_ref(), offset, &mut path);
    (!path.is_empty()).then(|| path.join("."))
}

/// Byte span of a dotted key (the key itself) if the text has it.
fn key_span(text: &str, key: &str) -> Option<std::ops::Range<usize>> {
    let doc = toml::de::DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    // An array element (`machine.envelope_mm[2]`) is located at its array's key.
    let key = key.split('[').next().unwrap_or(key);
    let parts: Vec<&str> = key.split('.').collect();
    for (n, part) in parts.iter().enumerate() {
        let (k, v) = table.iter().find(|(k, _)| k.get_ref() == part)?;
        if n + 1 == parts.len() {
            return Some(k.span());
        }
        table = v.get_ref().as_table()?;
    }
    None
}

/// A value problem at `key`, located in `text` when the key is written there.
fn config_error(text: &str, file: &Path, key: &str, msg: String) -> Error {
    Error::Config {
        file: file.to_path_buf(),
        key: Some(key.to_string()),
        location: key_span(text, key).map(|s| line_col(text, s.start)),
        msg,
    }
}

/// A parse/type error from toml, with key, line and column from its span and
/// a hint for the common cases.
fn toml_error(text: &str, file: &Path, e: &toml::de::Error) -> Error {
    let span = e.span();
    let mut key = span.as_ref().and_then(|s| key_at(text, s.start));
    let message = e.message().trim().to_string();
    let mut msg = message.clone();
    if let Some((unknown, expected)) = parse_unknown_field(&message) {
        // The span sits on the unknown key; name it fully.
        if let Some(k) = &key {
            if !k.ends_with(&unknown) {
                key = Some(format!("{k}.{unknown}"));
            }
        }
        match closest(&unknown, &expected) {
            Some(best) => msg = format!("{message}; did you mean `{best}`?"),
            None => msg = format!("{message}; remove it or fix its spelling"),
        }
    } else if let Some(field) = message
        .strip_prefix("missing field `")
        .and_then(|r| r.split('`').next())
    {
        let hint = match field {
            "units" => {
                " (the length unit of the design surface: \"m\", \"cm\", \"mm\", \"in\" or \"ft\")"
            }
            "project" => " (add a [project] section with at least `units`)",
            "surface" => " (add a [surface] section with `path` or `sample`)",
            _ => "",
        };
        msg = format!("{message}{hint}");
        if let Some(k) = &key {
            key = Some(format!("{k}.{field}"));
        } else {
            key = Some(field.to_string());
        }
    } else if message.starts_with("invalid type") {
        msg = format!("{message}; check the value's type (quotes make a string, 4 is an integer, 4.0 a float)");
    }
    Error::Config {
        file: file.to_path_buf(),
        key,
        location: span.map(|s| line_col(text, s.start)),
        msg,
    }
}

/// `unknown field `x`, expected one of `a`, `b`` → ("x", ["a", "b"]).
fn parse_unknown_field(message: &str) -> Option<(String, Vec<String>)> {
    let rest = message.strip_prefix("unknown field `")?;
    let (unknown, tail) = rest.split_once('`')?;
    let expected = tail
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect();
    Some((unknown.to_string(), expected))
}

/// The expected name closest to a mistyped one, if it is close (edit
/// distance ≤ 2, or one is a prefix of the other).
fn closest(word: &str, candidates: &[String]) -> Option<String> {
    candidates
        .iter()
        .map(|c| (edit_distance(word, c), c))
        .filter(|(d, c)| *d <= 2 || c.starts_with(word) || word.starts_with(c.as_str()))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c.clone())
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_from_one() {
        let t = "a = 1\nbc = 2\n";
        assert_eq!(line_col(t, 0), "line 1, column 1");
        assert_eq!(line_col(t, 6), "line 2, column 1");
        assert_eq!(line_col(t, 11), "line 2, column 6");
    }

    #[test]
    fn edit_distance_small_cases() {
        assert_eq!(edit_distance("rows", "rows"), 0);
        assert_eq!(edit_distance("rowz", "rows"), 1);
        assert_eq!(edit_distance("row", "rows"), 1);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    #[test]
    fn normalize_removes_dots() {
        assert_eq!(
            normalize(Path::new("/a/b/../c/./d")),
            PathBuf::from("/a/c/d")
        );
    }

    #[test]
    fn key_lookup_in_sections() {
        let t = "[project]\nunits = \"m\"\n[layout]\nrows = 0\n";
        assert_eq!(
            key_span(t, "layout.rows")
                .map(|s| line_col(t, s.start))
                .as_deref(),
            Some("line 4, column 1")
        );
        assert_eq!(
            key_at(t, t.find("0").unwrap()).as_deref(),
            Some("layout.rows")
        );
    }
}
