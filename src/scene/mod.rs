//! Scene files: TOML text → validated [`Scene`]. Every error names the file, the
//! key and the fix; nothing past this module sees the raw text.

mod nairn;
pub mod pack;
pub mod raw;
mod shapes;

pub(crate) use shapes::polygon_area;
pub use shapes::Shape;

use raw::*;
use std::path::Path;

/// What can go wrong reading a scene. Each variant carries the file name so the
/// CLI can print it as is.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{file}: cannot read the scene: {message}")]
    Io { file: String, message: String },
    #[error("{file}:{line}:{column}: {message}\n  fix: {fix}")]
    Syntax {
        file: String,
        line: usize,
        column: usize,
        message: String,
        fix: String,
    },
    #[error("{file}: `{key}`: {problem}\n  fix: {fix}")]
    Invalid { file: String, key: String, problem: String, fix: String },
    /// A NairnMPM XML input: the element and line a problem comes from.
    #[error("{file}:{line}: <{element}>: {problem}\n  fix: {fix}")]
    Xml {
        file: String,
        line: usize,
        element: String,
        problem: String,
        fix: String,
    },
}

impl SceneError {
    /// The key an `Invalid` error names (tests check it).
    pub fn key(&self) -> Option<&str> {
        match self {
            SceneError::Invalid { key, .. } => Some(key),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    Usf,
    UslMinus,
    UslPlus,
    UsavgPlus,
}

impl Method {
    /// USL+ and USAVG+ re-extrapolate with the step's shape functions, so they
    /// keep each particle's start-of-step displacement (step::Stage::SwapPositions).
    pub fn keeps_positions(self) -> bool {
        matches!(self, Method::UslPlus | Method::UsavgPlus)
    }

    pub fn name(self) -> &'static str {
        match self {
            Method::Usf => "USF",
            Method::UslMinus => "USL-",
            Method::UslPlus => "USL+",
            Method::UsavgPlus => "USAVG+",
        }
    }
    pub const ALL: [Method; 4] = [Method::Usf, Method::UslMinus, Method::UslPlus, Method::UsavgPlus];
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeFunction {
    Linear,
    Ugimp,
}

impl ShapeFunction {
    pub fn name(self) -> &'static str {
        match self {
            ShapeFunction::Linear => "linear",
            ShapeFunction::Ugimp => "uGIMP",
        }
    }

    /// Nodes a particle's stencil spans along each axis.
    pub const fn stencil_width(self) -> usize {
        match self {
            ShapeFunction::Linear => 2,
            ShapeFunction::Ugimp => 3,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bc {
    Free,
    Slip,
    Fixed,
}

/// Time step choice: a Courant factor on the fastest wave, or a fixed step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeStep {
    Cfl(f64),
    Fixed(f64),
}

#[derive(Debug, Clone)]
pub struct RunSpec {
    pub end_time: f64,
    pub output_interval: f64,
    pub time_step: TimeStep,
    pub method: Method,
    pub shape: ShapeFunction,
    pub flip: f64,
    pub gravity: [f64; 2],
    /// Gravity rises as (1 − cos(π t/T))/2 over T; zero means applied at once.
    pub gravity_ramp: f64,
    /// Most time steps a run may take (`run.max_steps`, default [`DEFAULT_MAX_STEPS`]).
    pub max_steps: u64,
}

/// Most steps a run takes unless `run.max_steps` says more: at a microsecond a
/// step (a small scene) that is a quarter of an hour, and end_time/dt above it
/// is nearly always a unit slip or a far too fine grid.
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000_000;

/// Refuse a run of more than `run.max_steps` steps (end_time / dt), with the count.
pub fn check_step_count(scene: &Scene) -> Result<(), SceneError> {
    let dt = scene.dt();
    let steps = (scene.run.end_time / dt).ceil();
    if steps <= scene.run.max_steps as f64 {
        return Ok(());
    }
    let how = match scene.run.time_step {
        TimeStep::Cfl(c) => format!(
            "run.cfl = {c} × h/c with h = {:e} m, c = {:.4e} m/s",
            scene.grid.cell[0].min(scene.grid.cell[1]),
            scene.max_wave_speed()
        ),
        TimeStep::Fixed(_) => "run.dt".to_string(),
    };
    Err(SceneError::Invalid {
        file: scene.file.clone(),
        key: "run.end_time".into(),
        problem: format!(
            "end_time / dt = {:e} s / {dt:e} s is {steps:.4e} steps (dt from {how}), more than run.max_steps = {}",
            scene.run.end_time, scene.run.max_steps
        ),
        fix: format!(
            "check the units of end_time and the material constants, shorten end_time or coarsen grid.cell; if the run is meant to be that long, set run.max_steps = {:.0} (or more) in [run]",
            steps.min(9.2e18)
        ),
    })
}

/// Largest magnitude the solver's 32-bit floats hold.
const F32_MAX: f64 = f32::MAX as f64;

/// Whether `v` is a finite number the kernels' f32 can hold (|v| < 3.4e38).
fn fits_f32(v: f64) -> bool {
    v.is_finite() && v.abs() < F32_MAX
}

#[derive(Debug, Clone)]
pub struct GridSpec {
    pub origin: [f64; 2],
    pub cell: [f64; 2],
    pub cells: [u32; 2],
    pub thickness: f64,
    /// left, right, bottom, top
    pub bc: [Bc; 4],
}

impl GridSpec {
    pub fn max(&self) -> [f64; 2] {
        [
            self.origin[0] + self.cell[0] * self.cells[0] as f64,
            self.origin[1] + self.cell[1] * self.cells[1] as f64,
        ]
    }
}

/// A rigid material's velocity in time: constant, or piecewise linear and held
/// at the ends of the table.
#[derive(Debug, Clone, PartialEq)]
pub enum RigidVelocity {
    Constant([f64; 2]),
    Table(Vec<[f64; 3]>),
}

impl RigidVelocity {
    /// The displacement since time 0: the exact integral of `at` (piecewise
    /// linear, held at the table's ends).
    pub fn displacement(&self, t: f64) -> [f64; 2] {
        match self {
            RigidVelocity::Constant(v) => [v[0] * t, v[1] * t],
            RigidVelocity::Table(rows) => {
                // Breakpoints up to t, with the velocity held before the first.
                let mut knots: Vec<f64> = vec![0.0];
                knots.extend(rows.iter().map(|r| r[0]).filter(|&k| k > 0.0 && k < t));
                knots.push(t.max(0.0));
                let mut d = [0.0; 2];
                for w in knots.windows(2) {
                    let (a, b) = (self.at(w[0]), self.at(w[1]));
                    let h = w[1] - w[0];
                    d[0] += 0.5 * h * (a[0] + b[0]);
                    d[1] += 0.5 * h * (a[1] + b[1]);
                }
                d
            }
        }
    }

    pub fn at(&self, t: f64) -> [f64; 2] {
        match self {
            RigidVelocity::Constant(v) => *v,
            RigidVelocity::Table(rows) => {
                let first = rows[0];
                if t <= first[0] {
                    return [first[1], first[2]];
                }
                for w in rows.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    if t <= b[0] {
                        let s = (t - a[0]) / (b[0] - a[0]);
                        return [a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2])];
                    }
                }
                let last = rows[rows.len() - 1];
                [last[1], last[2]]
            }
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum MaterialKind {
    /// Compressible neo-Hookean, plane strain.
    Elastic {
        e: f64,
        nu: f64,
        rho: f64,
    },
    /// Isotropic elasticity linear in the Green–Lagrange strain (St
    /// Venant–Kirchhoff), plane strain: Hooke's law at small strain.
    LinearElastic {
        e: f64,
        nu: f64,
        rho: f64,
    },
    Rigid {
        velocity: RigidVelocity,
    },
    /// J2 (von Mises) plasticity at large strain on the neo-Hookean law, plane
    /// strain: yield stress σ_y(ε̄) = σ_y0 (1 + K ε̄)^n.
    Plastic {
        e: f64,
        nu: f64,
        rho: f64,
        yield_stress: f64,
        hardening: Hardening,
    },
}

/// Isotropic hardening of a plastic material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Hardening {
    /// σ_y = σ_y0 + H ε̄ (H = 0: perfectly plastic).
    Linear(f64),
    /// σ_y = σ_y0 (1 + K ε̄)^n.
    Power { k: f64, n: f64 },
}

impl Hardening {
    /// (K, n) of the common form σ_y0 (1 + K ε̄)^n.
    pub fn k_n(self, yield_stress: f64) -> (f64, f64) {
        match self {
            Hardening::Linear(h) => (h / yield_stress, 1.0),
            Hardening::Power { k, n } => (k, n),
        }
    }
}

#[derive(Debug, Clone)]
pub struct MaterialSpec {
    pub name: String,
    pub kind: MaterialKind,
    /// Name of the velocity field; by default each material has its own.
    pub field: String,
}

impl MaterialSpec {
    pub fn is_rigid(&self) -> bool {
        matches!(self.kind, MaterialKind::Rigid { .. })
    }
    pub fn is_plastic(&self) -> bool {
        matches!(self.kind, MaterialKind::Plastic { .. })
    }
    /// P-wave speed of the plane-strain material (zero for rigid ones).
    pub fn wave_speed(&self) -> f64 {
        match self.kind {
            MaterialKind::Elastic { e, nu, rho } | MaterialKind::LinearElastic { e, nu, rho } | MaterialKind::Plastic { e, nu, rho, .. } => {
                (e * (1.0 - nu) / (rho * (1.0 + nu) * (1.0 - 2.0 * nu))).sqrt()
            }
            MaterialKind::Rigid { .. } => 0.0,
        }
    }
    pub fn density(&self) -> Option<f64> {
        match self.kind {
            MaterialKind::Elastic { rho, .. } | MaterialKind::LinearElastic { rho, .. } | MaterialKind::Plastic { rho, .. } => Some(rho),
            MaterialKind::Rigid { .. } => None,
        }
    }
}

/// Initial velocity added to a body: `amplitude · sin(2π (d·x)/λ + phase)`.
#[derive(Debug, Clone, Copy)]
pub struct SineVelocity {
    pub amplitude: [f64; 2],
    pub direction: [f64; 2],
    pub wavelength: f64,
    pub phase_deg: f64,
}

/// Where a body's particles sit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lattice {
    /// On a lattice aligned with the grid cells (a rotated body gets a staircase edge).
    Grid,
    /// On a lattice aligned with the body's own axes (a rect fills exactly, so a
    /// rotated body keeps straight faces).
    Body,
    /// Disks only: on concentric rings one spacing apart, so the rim is round
    /// instead of a staircase with flats that resist rolling.
    Polar,
}

#[derive(Debug, Clone)]
pub struct BodySpec {
    pub material: usize,
    pub shape: Shape,
    pub velocity: [f64; 2],
    pub velocity_sine: Option<SineVelocity>,
    pub particles_per_cell: u32,
    pub lattice: Lattice,
    /// Name of the velocity field the body moves in: its material's field, or
    /// with `fields = "body"` its own (or the `field` it names).
    pub field: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Normals {
    MaxGrad,
    MaxVol,
    AvgGrad,
    OwnGrad,
    /// Every pair uses the fixed `normal` of its [[contact]] row.
    Specified,
    /// Logistic regression of the particles a node sees, with their gap
    /// (physics::regression); volume gradients where it has no fit.
    Logistic,
}

impl Normals {
    pub fn index(self) -> u32 {
        match self {
            Normals::MaxGrad => 0,
            Normals::MaxVol => 1,
            Normals::AvgGrad => 2,
            Normals::OwnGrad => 3,
            Normals::Specified => 4,
            Normals::Logistic => 5,
        }
    }
    pub fn name(self) -> &'static str {
        ["maxgrad", "maxvol", "avggrad", "owngrad", "specified", "logistic"][self.index() as usize]
    }
}

/// How contact against a rigid partner finds the surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RigidNormals {
    /// From the rigid bodies' exact shapes, moved with them (physics::geometry).
    Geometry,
    /// From the rigid particles' volume gradients with `rigid_bias` (NairnMPM's way).
    Particles,
}

/// Velocity-field slots per node with `fields = "body"` unless a scene says:
/// grains in a 2D packing meet at most three or four to a node.
pub const DEFAULT_SLOTS: u32 = 4;
/// The most slots a node may have: the kernels' per-node arrays
/// (model::MAX_FIELDS, which is asserted equal).
pub const MAX_SLOTS: u32 = 16;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultimaterialSpec {
    pub vmin: f64,
    pub dcheck: bool,
    pub normals: Normals,
    /// Where a rigid partner's normal (and position-check gap) comes from.
    pub rigid_normals: RigidNormals,
    /// Only with `RigidNormals::Particles`.
    pub rigid_bias: f64,
    /// `None`: gaps from displacements; `Some(r)`: from positions with cutoff r.
    pub contact_position: Option<f64>,
    /// What gets a velocity field of its own.
    pub fields: FieldMode,
    /// Velocity-field slots per node: `None` stores every field at every node
    /// (dense), `Some(k)` at most k fields a node, each slot tagged with its
    /// field (sparse, for many bodies).
    pub slots: Option<u32>,
}

/// `[multimaterial] fields`: a velocity field per material (NairnMPM's
/// multimaterial mode), or per body, so that bodies of one material (grains)
/// contact each other instead of moving as one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldMode {
    Material,
    Body,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactLaw {
    /// Always moves with the centre of mass, like one field.
    Single,
    /// Centre-of-mass velocity while in contact, free when separating.
    Stick,
    /// Only the normal approach is removed while in contact.
    Frictionless,
    /// Coulomb friction: stick while the tangential change is within
    /// `static_friction`·|normal change|, else slide with `friction`.
    Coulomb { friction: f64, static_friction: f64 },
    /// Imperfect interface (Nairn 2013): tractions D·[u] with stiffnesses in
    /// stress per length; −1 is perfect (stuck) in that direction, 0 is free.
    Interface { dt: f64, dn_tension: f64, dn_compression: f64 },
}

impl ContactLaw {
    pub fn name(self) -> &'static str {
        match self {
            ContactLaw::Single => "single",
            ContactLaw::Stick => "stick",
            ContactLaw::Frictionless => "frictionless",
            ContactLaw::Coulomb { .. } => "coulomb",
            ContactLaw::Interface { .. } => "interface",
        }
    }
}

#[derive(Debug, Clone)]
pub struct ContactRow {
    /// Material indices; `None` is the default row.
    pub materials: Option<[usize; 2]>,
    pub law: ContactLaw,
    /// A fixed normal from the first material into the second (`specified`).
    pub normal: Option<[f64; 2]>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SnapshotColor {
    Material,
    Speed,
    Stress,
    /// Equivalent plastic strain of plastic materials (others grey).
    PlasticStrain,
    /// A colour per velocity field: per body with `fields = "body"`.
    Body,
}

#[derive(Debug, Clone)]
pub struct OutputSpec {
    pub snapshots: bool,
    pub color: SnapshotColor,
    /// ParaView files (.vtp per output time, .pvd collections).
    pub vtk: bool,
    /// Seconds between snapshots (PNG and VTK); `None`: at every output.
    pub interval: Option<f64>,
    pub width: u32,
    /// body_history.csv: a row per velocity field (each body with
    /// `fields = "body"`) at every output time, besides history.csv's per material.
    pub body_history: bool,
}

/// A validated scene: every value checked, every default filled in.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The file it came from, for messages.
    pub file: String,
    pub run: RunSpec,
    pub grid: GridSpec,
    pub materials: Vec<MaterialSpec>,
    pub bodies: Vec<BodySpec>,
    pub multimaterial: Option<MultimaterialSpec>,
    pub contacts: Vec<ContactRow>,
    pub output: OutputSpec,
    /// What an import from another format could not carry over but does not
    /// change the physics (e.g. NairnMPM archive settings), one line each.
    pub notices: Vec<String>,
    /// For an imported file: which element and line each scene key came from.
    pub origins: Vec<(String, usize, String)>,
}

impl Scene {
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::Io {
            file: file.clone(),
            message: e.to_string(),
        })?;
        Scene::parse(&text, &file)
    }

    pub fn parse(text: &str, file: &str) -> Result<Scene, SceneError> {
        let xml_name = file.to_ascii_lowercase().ends_with(".xml");
        if text.trim_start_matches('\u{feff}').trim().is_empty() {
            return Err(SceneError::Io {
                file: file.to_string(),
                message: format!("the file is empty (a {} holds nothing)", if xml_name { "NairnMPM XML input" } else { "scene" }),
            });
        }
        if is_xml(text) || xml_name {
            return Scene::from_nairn_xml(text, file);
        }
        Scene::from_raw(RawScene::parse(text, file)?, file)
    }

    /// A scene written in code (a generated case, a study's variant of a
    /// bundled file), validated as the text of a file is.
    pub fn from_raw(raw: RawScene, file: &str) -> Result<Scene, SceneError> {
        Validator { file }.scene(raw)
    }

    /// A NairnMPM XML input, imported and validated like a TOML scene; errors
    /// name the XML element and line they come from.
    pub fn from_nairn_xml(text: &str, file: &str) -> Result<Scene, SceneError> {
        Ok(Scene::convert_nairn_xml(text, file)?.1)
    }

    /// The import as an mmpm TOML scene (for `mmpm convert`), and the scene it gives.
    pub fn convert_nairn_xml(text: &str, file: &str) -> Result<(String, Scene), SceneError> {
        let imported = nairn::import(text, file)?;
        let body = toml::to_string(&imported.raw).expect("raw scenes serialise to TOML");
        let mut head = format!("# Converted by `mmpm convert` from the NairnMPM input {file}\n# (legacy units mm, g, ms, MPa converted to SI).\n");
        if let Some(d) = imported.description.as_deref().filter(|d| !d.is_empty()) {
            head.push_str("#\n");
            for l in d.lines() {
                head.push_str(&format!("# {}\n", l.trim()).replace("# \n", "#\n"));
            }
        }
        for n in &imported.notices {
            head.push_str(&format!("# note: {n}\n"));
        }
        let raw: RawScene = toml::from_str(&body).expect("the TOML just written reads back");
        let mut scene = Validator { file }.scene(raw).map_err(|e| imported.locate(e))?;
        // Model-level checks (sizes, bodies in the grid) name XML lines too.
        scene.notices = imported.notices.clone();
        scene.origins = imported.origins;
        Ok((format!("{head}\n{body}"), scene))
    }

    /// An error about this scene (e.g. from `Model::build`) at the XML element
    /// and line its key came from, for an imported file; as it is otherwise.
    pub fn locate(&self, e: SceneError) -> SceneError {
        nairn::locate(&self.origins, e)
    }

    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.materials.iter().position(|m| m.name == name)
    }

    /// Largest P-wave speed over the deformable materials.
    /// Whether some material is plastic (then every particle carries a
    /// plastic state and the mean-dilatation stages run).
    pub fn has_plastic(&self) -> bool {
        self.materials.iter().any(MaterialSpec::is_plastic)
    }

    /// The velocity fields' names in the order the model numbers them: by
    /// first appearance over the materials, or over the bodies with
    /// `fields = "body"`. Without `[multimaterial]` there is one field.
    pub fn field_names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = Vec::new();
        let order: Vec<&str> = match self.multimaterial.map(|m| m.fields) {
            None => return vec!["all"],
            Some(FieldMode::Material) => self.materials.iter().map(|m| m.field.as_str()).collect(),
            Some(FieldMode::Body) => self.bodies.iter().map(|b| b.field.as_str()).collect(),
        };
        for n in order {
            if !names.contains(&n) {
                names.push(n);
            }
        }
        names
    }

    pub fn max_wave_speed(&self) -> f64 {
        self.materials.iter().map(|m| m.wave_speed()).fold(0.0, f64::max)
    }

    /// The largest stable time step (Courant number 1).
    pub fn stable_dt(&self) -> f64 {
        let h = self.grid.cell[0].min(self.grid.cell[1]);
        h / self.max_wave_speed()
    }

    pub fn dt(&self) -> f64 {
        match self.run.time_step {
            TimeStep::Cfl(c) => c * self.stable_dt(),
            TimeStep::Fixed(dt) => dt,
        }
    }
}

/// NairnMPM inputs are XML; mmpm's own scenes are TOML, which never starts with '<'.
fn is_xml(text: &str) -> bool {
    text.trim_start_matches('\u{feff}').trim_start().starts_with('<')
}

fn syntax_error(text: &str, file: &str, e: &toml::de::Error) -> SceneError {
    let (line, column) = match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            (line, column)
        }
        None => (0, 0),
    };
    let mut message = e.message().trim().to_string();
    // serde's untagged enums say only "did not match any variant of untagged enum X".
    for (ty, what) in [
        ("RawVelocity", "`velocity` must be [vx, vy] (m/s) or { table = [[t, vx, vy], ...] }"),
        ("ScalarOrPair", "`cell` must be a number or a pair [dx, dy] (m)"),
        ("NormalsValue", "`normals` must be a name (\"maxgrad\", ...) or a number 0–3"),
        (
            "RawHardening",
            "`hardening` must be a linear modulus H (Pa) or { K = .., n = .. } for yield_stress (1 + K ε̄)^n",
        ),
    ] {
        if message.contains(&format!("untagged enum {ty}")) {
            message = what.to_string();
        }
    }
    // A value's error names the key it belongs to, where the line shows it.
    if let (Some(span), false) = (e.span(), message.starts_with('`')) {
        let start = span.start.min(text.len());
        let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
        if let Some(k) = key_before(&text[line_start..start]) {
            message = format!("`{k}`: {message}");
        }
    }
    let fix = if message.contains("invalid length") || message.contains("expected exactly") {
        "give exactly the elements the message asks for: mmpm scenes are 2D, so a vector or point is [x, y]".to_string()
    } else if message.contains("unknown field") {
        "remove the key or correct its spelling; scenes/README.md lists every key".to_string()
    } else if message.contains("unknown variant") {
        "use one of the shapes listed in the message: { rect = {...} }, { disk = {...} }, { ellipse = {...} } or { polygon = [...] }".to_string()
    } else if message.contains("missing field") {
        "add the key named in the message".to_string()
    } else if message.contains("invalid type") || message.contains("did not match any variant") {
        "give the value the type scenes/README.md shows for this key".to_string()
    } else {
        "correct the TOML at that line (see scenes/README.md)".to_string()
    };
    SceneError::Syntax {
        file: file.to_string(),
        line,
        column,
        message,
        fix,
    }
}

/// The key whose value starts where `prefix` (the line up to the value) ends: `min` in
/// `shape = { rect = { min = `. `None` when the value does not follow `key =` there.
fn key_before(prefix: &str) -> Option<&str> {
    let p = prefix.trim_end().strip_suffix('=')?.trim_end();
    let k = p
        .rsplit(|c: char| !(c.is_alphanumeric() || c == '_' || c == '-' || c == '.' || c == '"'))
        .next()?;
    let k = k.trim_matches('"');
    (!k.is_empty()).then_some(k)
}

struct Validator<'a> {
    file: &'a str,
}

impl Validator<'_> {
    fn err(&self, key: impl Into<String>, problem: impl Into<String>, fix: impl Into<String>) -> SceneError {
        SceneError::Invalid {
            file: self.file.to_string(),
            key: key.into(),
            problem: problem.into(),
            fix: fix.into(),
        }
    }

    fn required<T>(&self, v: Option<T>, key: &str, fix: &str) -> Result<T, SceneError> {
        v.ok_or_else(|| self.err(key, "required key is missing", fix))
    }

    fn positive(&self, v: f64, key: &str, fix: &str) -> Result<f64, SceneError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be a positive number, got {v}"), fix))
        }
    }

    fn finite_pair(&self, v: [f64; 2], key: &str) -> Result<[f64; 2], SceneError> {
        if !v.iter().all(|x| x.is_finite()) {
            return Err(self.err(key, format!("must be finite numbers, got {v:?}"), "give two finite numbers"));
        }
        for x in v {
            self.f32_range(x, key)?;
        }
        Ok(v)
    }

    /// A value the kernels hold as f32: it must not overflow there (|x| < 3.4e38).
    fn f32_range(&self, v: f64, key: &str) -> Result<f64, SceneError> {
        if fits_f32(v) {
            Ok(v)
        } else {
            Err(self.err(
                key,
                format!("{v:e} does not fit the solver's 32-bit floats (|x| < {F32_MAX:.3e})"),
                "check the value and its units (SI: m, s, kg, Pa)",
            ))
        }
    }

    /// A positive quantity the kernels hold as f32: it must neither overflow
    /// nor round to zero there.
    fn f32_positive(&self, v: f64, key: &str) -> Result<f64, SceneError> {
        self.f32_range(v, key)?;
        if v > 0.0 && v as f32 == 0.0 {
            return Err(self.err(
                key,
                format!("{v:e} rounds to 0 in the solver's 32-bit floats (smallest {:.3e})", f32::from_bits(1)),
                "check the value and its units (SI: m, s, kg, Pa)",
            ));
        }
        Ok(v)
    }

    fn scene(&self, raw: RawScene) -> Result<Scene, SceneError> {
        let grid = self.grid(raw.grid)?;
        let run = self.run(raw.run)?;
        if raw.material.is_empty() {
            return Err(self.err(
                "material",
                "the scene defines no material",
                "add a [[material]] table with name, kind, E, nu and rho",
            ));
        }
        let materials = raw
            .material
            .into_iter()
            .enumerate()
            .map(|(i, m)| self.material(i, m))
            .collect::<Result<Vec<_>, _>>()?;
        for (i, m) in materials.iter().enumerate() {
            if materials[..i].iter().any(|o| o.name == m.name) {
                return Err(self.err(
                    format!("material[{i}].name"),
                    format!("material name '{}' is used twice", m.name),
                    "give every material its own name",
                ));
            }
        }
        let dcheck_written = raw.multimaterial.as_ref().is_some_and(|m| m.dcheck.is_some());
        let multimaterial = raw.multimaterial.map(|m| self.multimaterial(m)).transpose()?;
        if multimaterial.is_none() {
            if let Some(i) = materials.iter().position(|m| m.is_rigid()) {
                return Err(self.err(
                    format!("material[{i}].kind"),
                    "a rigid material needs its own velocity field, but the scene has no [multimaterial] table (one field for all materials)",
                    "add a [multimaterial] table so the rigid material can act as a contact partner",
                ));
            }
            if let Some(i) = materials.iter().position(|m| m.field != materials[0].field && m.field != m.name) {
                return Err(self.err(
                    format!("material[{i}].field"),
                    "`field` only has a meaning in multimaterial mode",
                    "add a [multimaterial] table or remove the key",
                ));
            }
        }
        // Several materials in one field move as one body; a rigid one cannot share.
        for (i, m) in materials.iter().enumerate() {
            let shared = materials.iter().filter(|o| o.field == m.field).count() > 1;
            if shared && m.is_rigid() {
                return Err(self.err(
                    format!("material[{i}].field"),
                    format!("rigid material '{}' shares field '{}' with another material", m.name, m.field),
                    "give the rigid material a field of its own",
                ));
            }
        }
        if raw.body.is_empty() && raw.pack.is_empty() {
            return Err(self.err("body", "the scene defines no body", "add a [[body]] table with material and shape"));
        }
        let mode = multimaterial.map(|m| m.fields);
        let mut bodies = raw
            .body
            .into_iter()
            .enumerate()
            .map(|(i, b)| self.body(i, b, &materials, &grid, mode))
            .collect::<Result<Vec<_>, _>>()?;
        for (k, p) in raw.pack.into_iter().enumerate() {
            self.pack(k, p, &materials, &grid, &mut bodies)?;
        }
        self.body_fields(&mut bodies, &materials, mode)?;
        for (mi, m) in materials.iter().enumerate() {
            if !bodies.iter().any(|b| b.material == mi) {
                return Err(self.err(
                    format!("material[{mi}]"),
                    format!("material '{}' is used by no body", m.name),
                    "remove the material or add a [[body]] that uses it",
                ));
            }
        }
        let contacts = self.contacts(raw.contact, &materials, &bodies, multimaterial)?;
        // The regression's gap is checked by default, but where every pair that
        // can meet has its normal written no regression runs, so nor does a check.
        let mut multimaterial = multimaterial;
        if let Some(m) = multimaterial.as_mut() {
            if !dcheck_written && m.contact_position.is_none() && all_normals_specified(&materials, &bodies, &contacts) {
                m.dcheck = false;
            }
        }
        let output = self.output(raw.output)?;
        if output.body_history && multimaterial.is_none() {
            return Err(self.err(
                "output.body_history",
                "rows per velocity field need multimaterial mode: without it every body moves in one field",
                "add [multimaterial] (with fields = \"body\" for a row per body), or remove the key",
            ));
        }
        if run.method == Method::UslMinus && materials.iter().any(MaterialSpec::is_plastic) {
            return Err(self.err(
                "run.method",
                "USL- with a plastic material is not implemented: its stress update shares the gather of G2P, where the mean dilatation of plastic particles has no cell sums",
                "use method = \"USAVG+\" (the default), \"USF\" or \"USL+\"",
            ));
        }
        if output.color == SnapshotColor::PlasticStrain && !materials.iter().any(MaterialSpec::is_plastic) {
            return Err(self.err(
                "output.color",
                "colours by equivalent plastic strain, but no material is plastic",
                "give some material kind = \"plastic\", or colour by material, speed or stress",
            ));
        }
        let scene = Scene {
            file: self.file.to_string(),
            run,
            grid,
            materials,
            bodies,
            multimaterial,
            contacts,
            output,
            notices: Vec::new(),
            origins: Vec::new(),
        };
        if scene.max_wave_speed() <= 0.0 {
            return Err(self.err(
                "material",
                "every material is rigid, so nothing deforms",
                "add a deformable (elastic or linear_elastic) material",
            ));
        }
        if let TimeStep::Fixed(dt) = scene.run.time_step {
            let limit = scene.stable_dt();
            if dt > limit {
                return Err(self.err(
                    "run.dt",
                    format!("dt = {dt:e} s is above the stable limit h/c = {limit:e} s (h = smallest cell size, c = fastest P-wave speed)"),
                    format!("use dt ≤ {:e} (0.5 × the limit is a safe choice), or set run.cfl instead", limit),
                ));
            }
        }
        if let Some(iv) = scene.output.interval {
            if !(iv.is_finite() && iv >= scene.run.output_interval) {
                return Err(self.err(
                    "output.interval",
                    format!("must be at least run.output_interval = {:e} s, got {iv}", scene.run.output_interval),
                    "give the time between snapshots in seconds (a multiple of run.output_interval), or remove the key to snapshot every output",
                ));
            }
        }
        let dt = scene.dt();
        if scene.run.output_interval < dt {
            let (oi, end) = (scene.run.output_interval, scene.run.end_time);
            let soft = match scene.run.time_step {
                TimeStep::Cfl(_) => format!(
                    " (the step follows the fastest wave speed, {:.4e} m/s: check E and rho of the materials)",
                    scene.max_wave_speed()
                ),
                TimeStep::Fixed(_) => String::new(),
            };
            let fix = if dt <= end {
                format!(
                    "make run.output_interval at least {dt:e} s (one step, and at most end_time = {end:e} s), or set a smaller fixed step, e.g. run.dt = {:e}",
                    oi / 10.0
                )
            } else {
                format!(
                    "the step is longer than the whole run (end_time = {end:e} s), so no output interval can fit: set a fixed step below the interval, e.g. run.dt = {:e} (remove run.cfl), or give the materials their real E and rho",
                    oi / 10.0
                )
            };
            return Err(self.err(
                "run.output_interval",
                format!("output_interval = {oi:e} s is shorter than the time step {dt:e} s{soft}"),
                fix,
            ));
        }
        if !(dt as f32 > 0.0) {
            return Err(self.err(
                if matches!(scene.run.time_step, TimeStep::Fixed(_)) {
                    "run.dt"
                } else {
                    "grid.cell"
                },
                format!("the time step {dt:e} s rounds to 0 in the solver's 32-bit floats"),
                "check the units of the cell size and the material constants",
            ));
        }
        // Each particle's volume and mass as the kernels hold them.
        for (i, b) in scene.bodies.iter().enumerate() {
            let n = b.particles_per_cell as f64;
            let vol = scene.grid.cell[0] * scene.grid.cell[1] * scene.grid.thickness / (n * n);
            let mass = vol * scene.materials[b.material].density().unwrap_or(1.0);
            for (what, v) in [("volume", vol), ("mass", mass)] {
                if !(fits_f32(v) && v as f32 > 0.0) {
                    return Err(self.err(
                        format!("body[{i}]"),
                        format!(
                            "a particle's {what} ({v:e}, from grid.cell, grid.thickness, particles_per_cell and rho) does not fit the solver's 32-bit floats"
                        ),
                        "check the units of grid.cell, grid.thickness and rho (SI: m, kg/m³)",
                    ));
                }
            }
        }
        check_step_count(&scene).map_err(|e| match e {
            SceneError::Invalid { key, problem, fix, .. } => self.err(key, problem, fix),
            e => e,
        })?;
        Ok(scene)
    }

    fn run(&self, r: RawRun) -> Result<RunSpec, SceneError> {
        let end_time = self.positive(
            self.required(r.end_time, "run.end_time", "add end_time = <seconds> to [run]")?,
            "run.end_time",
            "give the simulated time in seconds",
        )?;
        let output_interval = self.positive(
            self.required(r.output_interval, "run.output_interval", "add output_interval = <seconds> to [run]")?,
            "run.output_interval",
            "give the time between outputs in seconds",
        )?;
        if output_interval > end_time {
            return Err(self.err(
                "run.output_interval",
                "longer than end_time, so nothing would be written",
                "make output_interval ≤ end_time",
            ));
        }
        let time_step = match (r.cfl, r.dt) {
            (Some(_), Some(_)) => return Err(self.err("run.dt", "both cfl and dt are given", "keep one of run.cfl and run.dt")),
            (None, Some(dt)) => TimeStep::Fixed(self.positive(dt, "run.dt", "give the time step in seconds")?),
            (cfl, None) => {
                let c = cfl.unwrap_or(0.5);
                if !(c > 0.0 && c <= 1.0) {
                    return Err(self.err(
                        "run.cfl",
                        format!("must be in (0, 1], got {c}"),
                        "use 0.5 for single bodies, 0.2–0.25 for contact problems",
                    ));
                }
                TimeStep::Cfl(c)
            }
        };
        let method = match r.method.as_deref().unwrap_or("USAVG+") {
            "USF" => Method::Usf,
            "USL-" => Method::UslMinus,
            "USL+" => Method::UslPlus,
            "USAVG+" => Method::UsavgPlus,
            other => return Err(self.err("run.method", format!("unknown method '{other}'"), "use one of USF, USL-, USL+, USAVG+")),
        };
        let shape = match r.shape.as_deref().unwrap_or("uGIMP") {
            "linear" => ShapeFunction::Linear,
            "uGIMP" | "ugimp" => ShapeFunction::Ugimp,
            other => return Err(self.err("run.shape", format!("unknown shape function '{other}'"), "use linear or uGIMP")),
        };
        let flip = r.flip.unwrap_or(1.0);
        if !(0.0..=1.0).contains(&flip) {
            return Err(self.err(
                "run.flip",
                format!("must be in [0, 1], got {flip}"),
                "use 1 for FLIP, 0 for PIC, or a blend between",
            ));
        }
        let gravity = self.finite_pair(r.gravity.unwrap_or([0.0, 0.0]), "run.gravity")?;
        let gravity_ramp = r.gravity_ramp.unwrap_or(0.0);
        if !(gravity_ramp.is_finite() && gravity_ramp >= 0.0) {
            return Err(self.err(
                "run.gravity_ramp",
                format!("must be ≥ 0, got {gravity_ramp}"),
                "give the ramp time in seconds, or 0 for a sudden load",
            ));
        }
        let max_steps = match r.max_steps {
            None => DEFAULT_MAX_STEPS,
            Some(n) if n >= 1 => n as u64,
            Some(n) => {
                return Err(self.err(
                    "run.max_steps",
                    format!("must be at least 1, got {n}"),
                    format!("give the most steps the run may take, or remove the key for the default {DEFAULT_MAX_STEPS}"),
                ))
            }
        };
        Ok(RunSpec {
            end_time,
            output_interval,
            time_step,
            method,
            shape,
            flip,
            gravity,
            gravity_ramp,
            max_steps,
        })
    }

    fn grid(&self, g: RawGrid) -> Result<GridSpec, SceneError> {
        let origin = self.finite_pair(self.required(g.origin, "grid.origin", "add origin = [x, y] to [grid]")?, "grid.origin")?;
        let size = self.required(g.size, "grid.size", "add size = [width, height] to [grid]")?;
        for (k, v) in size.iter().enumerate() {
            self.positive(*v, &format!("grid.size[{k}]"), "give the grid's width and height")?;
            self.f32_positive(*v, &format!("grid.size[{k}]"))?;
            self.f32_range(origin[k] + v, &format!("grid.size[{k}]"))?;
        }
        let (cell, cells) = match (g.cell, g.cells) {
            (Some(_), Some(_)) => return Err(self.err("grid.cells", "both cell and cells are given", "keep one of grid.cell and grid.cells")),
            (None, None) => return Err(self.err("grid.cell", "required key is missing", "add cell = <size> (or cells = [nx, ny]) to [grid]")),
            (Some(c), None) => {
                let c = match c {
                    ScalarOrPair::Scalar(s) => [s, s],
                    ScalarOrPair::Pair(p) => p,
                };
                for v in c {
                    self.positive(v, "grid.cell", "give the cell size")?;
                    self.f32_positive(v, "grid.cell")?;
                }
                let n = [(size[0] / c[0]).round(), (size[1] / c[1]).round()];
                for k in 0..2 {
                    if ((n[k] * c[k]) - size[k]).abs() > 1e-6 * size[k] {
                        return Err(self.err(
                            "grid.cell",
                            format!("grid.size[{k}] = {} is not a whole number of cells of {}", size[k], c[k]),
                            "choose a cell size that divides the grid size",
                        ));
                    }
                }
                (c, [n[0] as i64, n[1] as i64])
            }
            (None, Some(n)) => {
                if n[0] < 1 || n[1] < 1 {
                    return Err(self.err("grid.cells", "must be at least 1 in each direction", "give the number of cells along x and y"));
                }
                let c = [size[0] / n[0] as f64, size[1] / n[1] as f64];
                for v in c {
                    self.f32_positive(v, "grid.cells")?;
                }
                (c, n)
            }
        };
        // Node indices must fit u32 with the ghost layer, and the grid must be usable.
        if cells[0] > 65536 || cells[1] > 65536 || (cells[0] + 3) * (cells[1] + 3) > 1 << 28 {
            return Err(self.err(
                "grid.cells",
                format!("{} × {} cells is more than mmpm allocates", cells[0], cells[1]),
                "use a coarser grid or a smaller domain",
            ));
        }
        let thickness = self.positive(g.thickness.unwrap_or(1.0), "grid.thickness", "give the plane-strain thickness (default 1)")?;
        self.f32_positive(thickness, "grid.thickness")?;
        let mut bc = [Bc::Free; 4];
        if let Some(b) = g.bc {
            for (k, (name, v)) in [("left", b.left), ("right", b.right), ("bottom", b.bottom), ("top", b.top)]
                .into_iter()
                .enumerate()
            {
                if let Some(v) = v {
                    bc[k] = match v.as_str() {
                        "free" => Bc::Free,
                        "slip" => Bc::Slip,
                        "fixed" => Bc::Fixed,
                        other => {
                            return Err(self.err(
                                format!("grid.bc.{name}"),
                                format!("unknown boundary condition '{other}'"),
                                "use free, slip or fixed",
                            ))
                        }
                    };
                }
            }
        }
        Ok(GridSpec {
            origin,
            cell,
            cells: [cells[0] as u32, cells[1] as u32],
            thickness,
            bc,
        })
    }

    fn material(&self, i: usize, m: RawMaterial) -> Result<MaterialSpec, SceneError> {
        let key = |k: &str| format!("material[{i}].{k}");
        let name = self.required(m.name, &key("name"), "add name = \"...\" to the [[material]]")?;
        if name.is_empty() {
            return Err(self.err(key("name"), "is empty", "give the material a name"));
        }
        let kind = self.required(m.kind, &key("kind"), "add kind = \"elastic\", \"linear_elastic\", \"plastic\" or \"rigid\"")?;
        if kind != "plastic" {
            for (k, given) in [("yield_stress", m.yield_stress.is_some()), ("hardening", m.hardening.is_some())] {
                if given {
                    return Err(self.err(
                        key(k),
                        format!("only plastic materials yield; this one is {kind}"),
                        format!("remove {k}, or write kind = \"plastic\""),
                    ));
                }
            }
        }
        let (raw_yield, raw_hardening) = (m.yield_stress, m.hardening.clone());
        let kind = match kind.as_str() {
            "elastic" | "linear_elastic" | "plastic" => {
                if m.velocity.is_some() {
                    return Err(self.err(
                        key("velocity"),
                        "only rigid materials have a prescribed velocity",
                        "give the initial velocity on the [[body]] instead",
                    ));
                }
                let e = self.required(m.e, &key("E"), "add E = <Young's modulus in Pa>")?;
                if !(e.is_finite() && e > 0.0) {
                    return Err(self.err(key("E"), format!("Young's modulus must be positive, got {e}"), "give E > 0 in Pa"));
                }
                let nu = self.required(m.nu, &key("nu"), "add nu = <Poisson's ratio>")?;
                if !(nu.is_finite() && nu > -1.0 && nu < 0.5) {
                    return Err(self.err(
                        key("nu"),
                        format!("Poisson's ratio must satisfy -1 < nu < 0.5, got {nu}"),
                        "use a value such as 0.3; nu = 0.5 (incompressible) is not supported",
                    ));
                }
                let rho = self.required(m.rho, &key("rho"), "add rho = <density in kg/m³>")?;
                if !(rho.is_finite() && rho > 0.0) {
                    return Err(self.err(key("rho"), format!("density must be positive, got {rho}"), "give rho > 0 in kg/m³"));
                }
                self.f32_positive(e, &key("E"))?;
                self.f32_positive(rho, &key("rho"))?;
                // The kernels hold λ and μ; the stress scales with the P-wave modulus λ + 2μ.
                let m = e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu));
                if !fits_f32(m) {
                    return Err(self.err(
                        key("nu"),
                        format!(
                            "with E = {e:e} Pa and nu = {nu}, the P-wave modulus E(1 − ν)/((1 + ν)(1 − 2ν)) = {m:e} Pa does not fit the solver's 32-bit floats"
                        ),
                        "lower E, or take nu further from 0.5",
                    ));
                }
                match kind.as_str() {
                    "elastic" => MaterialKind::Elastic { e, nu, rho },
                    "linear_elastic" => MaterialKind::LinearElastic { e, nu, rho },
                    _ => {
                        let (yield_stress, hardening) = self.plasticity(raw_yield, raw_hardening, e, &key)?;
                        MaterialKind::Plastic {
                            e,
                            nu,
                            rho,
                            yield_stress,
                            hardening,
                        }
                    }
                }
            }
            "rigid" => {
                for (k, v) in [("E", m.e), ("nu", m.nu), ("rho", m.rho)] {
                    if v.is_some() {
                        return Err(self.err(key(k), "a rigid material takes no elastic constants or density", format!("remove {k}")));
                    }
                }
                let velocity = match m.velocity {
                    None => RigidVelocity::Constant([0.0, 0.0]),
                    Some(RawVelocity::Constant(v)) => {
                        let Ok(v) = <[f64; 2]>::try_from(v.as_slice()) else {
                            return Err(self.err(
                                key("velocity"),
                                format!("has {} numbers, not 2", v.len()),
                                "give velocity = [vx, vy] (m/s), or velocity = { table = [[t, vx, vy], ...] }",
                            ));
                        };
                        RigidVelocity::Constant(self.finite_pair(v, &key("velocity"))?)
                    }
                    Some(RawVelocity::Table { table }) => {
                        if table.is_empty() {
                            return Err(self.err(key("velocity.table"), "is empty", "give rows [t, vx, vy] with increasing t"));
                        }
                        let mut rows = Vec::with_capacity(table.len());
                        for (k, row) in table.iter().enumerate() {
                            let Ok(r) = <[f64; 3]>::try_from(row.as_slice()) else {
                                return Err(self.err(
                                    format!("{}[{k}]", key("velocity.table")),
                                    format!("row {k} has {} numbers, not 3", row.len()),
                                    "give every row as [t, vx, vy] (s, m/s)",
                                ));
                            };
                            for x in &r[1..] {
                                self.f32_range(*x, &format!("{}[{k}]", key("velocity.table")))?;
                            }
                            rows.push(r);
                        }
                        let table = rows;
                        if table.iter().flatten().any(|x| !x.is_finite()) || table.windows(2).any(|w| w[1][0] <= w[0][0]) {
                            return Err(self.err(
                                key("velocity.table"),
                                "times must be finite and strictly increasing",
                                "give rows [t, vx, vy] with increasing t",
                            ));
                        }
                        RigidVelocity::Table(table)
                    }
                };
                MaterialKind::Rigid { velocity }
            }
            other => {
                return Err(self.err(
                    key("kind"),
                    format!("unknown material kind '{other}'"),
                    "use elastic, linear_elastic, plastic or rigid",
                ))
            }
        };
        let field = m.field.unwrap_or_else(|| name.clone());
        Ok(MaterialSpec { name, kind, field })
    }

    /// `yield_stress` and `hardening` of a plastic material.
    fn plasticity(
        &self,
        yield_stress: Option<f64>,
        hardening: Option<RawHardening>,
        e: f64,
        key: &dyn Fn(&str) -> String,
    ) -> Result<(f64, Hardening), SceneError> {
        let sy = self.required(yield_stress, &key("yield_stress"), "add yield_stress = <initial yield stress in Pa>")?;
        if !(sy.is_finite() && sy > 0.0 && sy < e) {
            return Err(self.err(
                key("yield_stress"),
                format!("must be positive and below E = {e:e} Pa, got {sy}"),
                "give the initial (tensile) yield stress in Pa",
            ));
        }
        self.f32_positive(sy, &key("yield_stress"))?;
        let hardening = match hardening {
            None => Hardening::Linear(0.0),
            Some(RawHardening::Linear(h)) => {
                if !(h.is_finite() && h >= 0.0 && h < e) {
                    return Err(self.err(
                        key("hardening"),
                        format!("a linear hardening modulus must be at least 0 and below E = {e:e} Pa, got {h}"),
                        "give hardening = H in Pa (σ_y = yield_stress + H ε̄), 0 for perfectly plastic",
                    ));
                }
                self.f32_range(h, &key("hardening"))?;
                Hardening::Linear(h)
            }
            Some(RawHardening::Power { k, n }) => {
                if !(k.is_finite() && k >= 0.0) {
                    return Err(self.err(
                        key("hardening.K"),
                        format!("must be at least 0, got {k}"),
                        "σ_y = yield_stress (1 + K ε̄)^n: give K ≥ 0",
                    ));
                }
                if !(n.is_finite() && n > 0.0 && n <= 1.0) {
                    return Err(self.err(
                        key("hardening.n"),
                        format!("must be in (0, 1], got {n}"),
                        "σ_y = yield_stress (1 + K ε̄)^n: give 0 < n ≤ 1 (n = 1 is linear hardening)",
                    ));
                }
                self.f32_range(k, &key("hardening.K"))?;
                Hardening::Power { k, n }
            }
        };
        Ok((sy, hardening))
    }

    /// The index of the `[[material]]` a body or pack names under `key`.
    fn material_named(&self, name: Option<String>, key: &str, materials: &[MaterialSpec]) -> Result<usize, SceneError> {
        let mname = self.required(name, key, "add material = \"<name of a [[material]]>\"")?;
        materials.iter().position(|m| m.name == mname).ok_or_else(|| {
            let names: Vec<_> = materials.iter().map(|m| m.name.as_str()).collect();
            self.err(key, format!("unknown material '{mname}'"), format!("use one of: {}", names.join(", ")))
        })
    }

    /// Particles per cell and direction of a body or pack: 1 to 8, default 2.
    fn particles_per_cell(&self, ppc: Option<i64>, key: &str) -> Result<u32, SceneError> {
        let ppc = ppc.unwrap_or(2);
        if !(1..=8).contains(&ppc) {
            return Err(self.err(
                key,
                format!("must be 1 to 8 per direction, got {ppc}"),
                "use 2 (4 particles per cell in 2D) for most problems",
            ));
        }
        Ok(ppc as u32)
    }

    /// Each body's velocity field. With `fields = "body"` a deformable body
    /// without a `field` gets its own, named after its material and its place
    /// among that material's bodies ("grain#3"); rigid bodies of one material
    /// share its field (they move alike and never contact each other).
    fn body_fields(&self, bodies: &mut [BodySpec], materials: &[MaterialSpec], mode: Option<FieldMode>) -> Result<(), SceneError> {
        if mode != Some(FieldMode::Body) {
            for b in bodies.iter_mut() {
                b.field = materials[b.material].field.clone();
            }
            return Ok(());
        }
        if let Some(i) = materials.iter().position(|m| m.field != m.name) {
            return Err(self.err(
                format!("material[{i}].field"),
                "with fields = \"body\" a field is set per body, not per material",
                "move `field` to the [[body]] tables that should share it, or use fields = \"material\"",
            ));
        }
        let mut auto = Vec::new();
        // Bodies of each material so far: the k of "grain#k".
        let mut seen = vec![0usize; materials.len()];
        for (i, b) in bodies.iter_mut().enumerate() {
            let m = &materials[b.material];
            seen[b.material] += 1;
            if m.is_rigid() {
                b.field = m.name.clone();
            } else if b.field.is_empty() {
                b.field = format!("{}#{}", m.name, seen[b.material]);
                auto.push(i);
            }
        }
        for (i, b) in bodies.iter().enumerate() {
            if auto.contains(&i) {
                continue;
            }
            if let Some(&j) = auto.iter().find(|&&j| bodies[j].field == b.field) {
                return Err(self.err(
                    format!("body[{i}].field"),
                    format!("'{}' is the field name mmpm gives body[{j}]", b.field),
                    "choose another name",
                ));
            }
            let rigid = |o: &BodySpec| materials[o.material].is_rigid();
            if let Some(j) = bodies.iter().position(|o| o.field == b.field && rigid(o) != rigid(b)) {
                let (r, d) = if rigid(b) { (i, j) } else { (j, i) };
                return Err(self.err(
                    format!("body[{d}].field"),
                    format!("field '{}' holds a rigid body (body[{r}]) and a deformable one", b.field),
                    "give the deformable body another field: a rigid material's bodies keep a field of their own",
                ));
            }
        }
        Ok(())
    }

    /// `[[pack]]` k: its disks, appended to `bodies` as disk bodies on the
    /// polar lattice, clear of the bodies already there.
    fn pack(&self, k: usize, p: RawPack, materials: &[MaterialSpec], grid: &GridSpec, bodies: &mut Vec<BodySpec>) -> Result<(), SceneError> {
        let key = |name: &str| format!("pack[{k}].{name}");
        let material = self.material_named(p.material, &key("material"), materials)?;
        if materials[material].is_rigid() {
            return Err(self.err(
                key("material"),
                format!("'{}' is rigid; packed disks are deformable grains", materials[material].name),
                "pack a deformable material, and draw rigid bodies with [[body]]",
            ));
        }
        let region = self.required(
            p.region,
            &key("region"),
            "add region = { rect = { min = [x, y], max = [x, y] } } or another shape",
        )?;
        let region = Shape::from_raw(region).map_err(|(kk, problem, fix)| self.err(key(&format!("region.{kk}")), problem, fix))?;
        let (lo, hi) = region.bounds();
        let gmax = grid.max();
        if lo[0] < grid.origin[0] || lo[1] < grid.origin[1] || hi[0] > gmax[0] || hi[1] > gmax[1] {
            return Err(self.err(
                key("region"),
                "reaches outside the grid",
                "draw the region inside the grid, or enlarge grid.size",
            ));
        }
        let cell = grid.cell[0].max(grid.cell[1]);
        let radius = match self.required(p.radius, &key("radius"), "add radius = r, or radius = [min, max], in metres")? {
            RawRadius::One(r) => (r, r),
            RawRadius::Range(v) if v.len() == 2 => (v[0], v[1]),
            RawRadius::Range(v) => {
                return Err(self.err(key("radius"), format!("has {} values", v.len()), "give radius = r, or radius = [min, max]"));
            }
        };
        if !(radius.0.is_finite() && radius.1.is_finite() && radius.0 > 0.0 && radius.0 <= radius.1) {
            return Err(self.err(
                key("radius"),
                format!("must be > 0, with min ≤ max, got {radius:?}"),
                "give radius = r, or radius = [min, max] with 0 < min ≤ max",
            ));
        }
        if radius.0 < cell {
            return Err(self.err(
                key("radius"),
                format!(
                    "{} is less than a cell ({cell}): a grain that small has no surface the contact can see",
                    radius.0
                ),
                "use radii of at least a cell (five or more for round grains), or a finer grid.cell",
            ));
        }
        let amount = match (p.count, p.fraction) {
            (Some(n), None) if (1..=1_000_000).contains(&n) => pack::Amount::Count(n as usize),
            (Some(n), None) => return Err(self.err(key("count"), format!("must be 1 to 1,000,000, got {n}"), "give how many disks to place")),
            (None, Some(f)) if f > 0.0 && f < 1.0 => pack::Amount::Fraction(f),
            (None, Some(f)) => {
                return Err(self.err(
                    key("fraction"),
                    format!("must be between 0 and 1, got {f}"),
                    "give the share of the region's area to fill, e.g. 0.4 (random placement of equal disks jams near 0.55)",
                ))
            }
            (Some(_), Some(_)) => return Err(self.err(key("fraction"), "count and fraction are both given", "keep one of them")),
            (None, None) => {
                return Err(self.err(
                    key("count"),
                    "no count or fraction",
                    "add count = n, or fraction = f (share of the region's area)",
                ))
            }
        };
        let seed = p.seed.unwrap_or(1);
        if seed < 0 {
            return Err(self.err(key("seed"), format!("must be ≥ 0, got {seed}"), "give a whole number ≥ 0"));
        }
        let velocity = self.finite_pair(p.velocity.unwrap_or([0.0, 0.0]), &key("velocity"))?;
        let ppc = self.particles_per_cell(p.particles_per_cell, &key("particles_per_cell"))?;
        let obstacles: Vec<Shape> = bodies.iter().map(|b| b.shape.clone()).collect();
        let disks = pack::place(&region, radius, amount, seed as u64, &obstacles).map_err(|j| {
            let (name, asked) = match amount {
                pack::Amount::Count(n) => ("count", format!("{n} disks")),
                pack::Amount::Fraction(f) => ("fraction", format!("{:.0}% of the region", 100.0 * f)),
            };
            self.err(
                key(name),
                format!(
                    "asks for {asked}, but after {} disks ({:.0}% of the region's area) the next found no room in {} tries (random placement of equal disks jams near 55%)",
                    j.placed,
                    100.0 * j.covered,
                    pack::ATTEMPTS
                ),
                "ask for fewer disks or a smaller fraction, use smaller or more varied radii, or a larger region",
            )
        })?;
        bodies.extend(disks.into_iter().map(|(center, radius)| BodySpec {
            material,
            shape: Shape::Disk { center, radius },
            velocity,
            velocity_sine: None,
            particles_per_cell: ppc,
            lattice: Lattice::Polar,
            field: String::new(),
        }));
        Ok(())
    }

    fn body(&self, i: usize, b: RawBody, materials: &[MaterialSpec], grid: &GridSpec, mode: Option<FieldMode>) -> Result<BodySpec, SceneError> {
        let key = |k: &str| format!("body[{i}].{k}");
        let material = self.material_named(b.material, &key("material"), materials)?;
        let shape = self.required(b.shape, &key("shape"), "add shape = { rect = { min = [x, y], max = [x, y] } } or another shape")?;
        let shape = Shape::from_raw(shape).map_err(|(k, problem, fix)| self.err(key(&format!("shape.{k}")), problem, fix))?;
        let (lo, hi) = shape.bounds();
        let gmax = grid.max();
        let tol = 1e-9 * (gmax[0] - grid.origin[0]).max(gmax[1] - grid.origin[1]);
        if lo[0] < grid.origin[0] - tol || lo[1] < grid.origin[1] - tol || hi[0] > gmax[0] + tol || hi[1] > gmax[1] + tol {
            return Err(self.err(
                key("shape"),
                format!(
                    "the body spans [{:.6}, {:.6}] × [{:.6}, {:.6}], outside the grid [{}, {}] × [{}, {}]",
                    lo[0], hi[0], lo[1], hi[1], grid.origin[0], gmax[0], grid.origin[1], gmax[1]
                ),
                "move the body inside the grid or enlarge grid.size",
            ));
        }
        let velocity = self.finite_pair(b.velocity.unwrap_or([0.0, 0.0]), &key("velocity"))?;
        if materials[material].is_rigid() && (b.velocity.is_some() || b.velocity_sine.is_some()) {
            return Err(self.err(
                key("velocity"),
                "a rigid body moves with its material's prescribed velocity",
                "set velocity on the rigid [[material]] instead",
            ));
        }
        let velocity_sine = match b.velocity_sine {
            None => None,
            Some(s) => {
                let d = self.finite_pair(s.direction, &key("velocity_sine.direction"))?;
                let n = (d[0] * d[0] + d[1] * d[1]).sqrt();
                if n == 0.0 {
                    return Err(self.err(key("velocity_sine.direction"), "is the zero vector", "give a direction such as [1, 0]"));
                }
                Some(SineVelocity {
                    amplitude: self.finite_pair(s.amplitude, &key("velocity_sine.amplitude"))?,
                    direction: [d[0] / n, d[1] / n],
                    wavelength: self.positive(s.wavelength, &key("velocity_sine.wavelength"), "give the wavelength in metres")?,
                    phase_deg: s.phase.unwrap_or(0.0),
                })
            }
        };
        let ppc = self.particles_per_cell(b.particles_per_cell, &key("particles_per_cell"))?;
        // Disks default to rings: a grid lattice's staircase rim rolls like a
        // polygon (docs/verification.md V9: ωR/v 0.26 against 0.47 slipping).
        // A face drawn at an angle gets a lattice along it: two staircase faces
        // interlock and stick (docs/verification.md V9, the elastic wedge).
        let default_lattice = if matches!(shape, Shape::Disk { .. }) {
            "polar"
        } else if shape.has_slanted_face() {
            "body"
        } else {
            "grid"
        };
        let lattice = match b.lattice.as_deref().unwrap_or(default_lattice) {
            "grid" => Lattice::Grid,
            "body" => Lattice::Body,
            "polar" => {
                if !matches!(shape, Shape::Disk { .. }) {
                    return Err(self.err(key("lattice"), "the polar lattice is for disks only", "use grid or body for this shape"));
                }
                Lattice::Polar
            }
            other => {
                return Err(self.err(
                    key("lattice"),
                    format!("unknown lattice '{other}'"),
                    "use grid (aligned with the cells), body (aligned with the body's axes) or polar (disks)",
                ))
            }
        };
        let field = match b.field {
            None => String::new(),
            Some(_) if mode != Some(FieldMode::Body) => {
                return Err(self.err(
                    key("field"),
                    "a body has a field of its own only with [multimaterial] fields = \"body\"; here a body moves in its material's field",
                    "set fields = \"body\" in [multimaterial], or put `field` on the [[material]]",
                ))
            }
            Some(_) if materials[material].is_rigid() => return Err(self.err(key("field"), "a rigid body moves in its material's field", "remove the key")),
            Some(f) if f.trim().is_empty() => return Err(self.err(key("field"), "is empty", "give the field a name, or remove the key")),
            Some(f) => f,
        };
        Ok(BodySpec {
            material,
            shape,
            velocity,
            velocity_sine,
            particles_per_cell: ppc,
            lattice,
            field,
        })
    }

    fn multimaterial(&self, m: RawMultimaterial) -> Result<MultimaterialSpec, SceneError> {
        let vmin = m.vmin.unwrap_or(0.0);
        if !(0.0..=1.0).contains(&vmin) {
            return Err(self.err(
                "multimaterial.vmin",
                format!("must be in [0, 1], got {vmin}"),
                "give a fraction of a full cell's volume, or 0 to skip the check",
            ));
        }
        let normals = match m.normals {
            None => Normals::Logistic,
            Some(NormalsValue::Name(n)) => match n.as_str() {
                "maxgrad" => Normals::MaxGrad,
                "maxvol" => Normals::MaxVol,
                "avggrad" => Normals::AvgGrad,
                "owngrad" => Normals::OwnGrad,
                "specified" => Normals::Specified,
                "logistic" => Normals::Logistic,
                other => {
                    return Err(self.err(
                        "multimaterial.normals",
                        format!("unknown normal method '{other}'"),
                        "use maxgrad, maxvol, avggrad, owngrad (or 0–3), logistic (or 6, NairnMPM's number) or specified",
                    ))
                }
            },
            Some(NormalsValue::Number(k)) => match k {
                0 => Normals::MaxGrad,
                1 => Normals::MaxVol,
                2 => Normals::AvgGrad,
                3 => Normals::OwnGrad,
                6 => Normals::Logistic,
                other => {
                    return Err(self.err(
                        "multimaterial.normals",
                        format!("unknown normal method {other}"),
                        "use 0 (maxgrad), 1 (maxvol), 2 (avggrad), 3 (owngrad) or 6 (logistic); specified and linear regression (4, 5) have no number here: write normals = \"specified\" for fixed normals",
                    ))
                }
            },
        };
        let rigid_normals = match m.rigid_normals.as_deref() {
            None | Some("geometry") => RigidNormals::Geometry,
            Some("particles") => RigidNormals::Particles,
            Some(other) => {
                return Err(self.err(
                    "multimaterial.rigid_normals",
                    format!("unknown rigid normal source '{other}'"),
                    "use \"geometry\" (the rigid bodies' exact shapes, the default) or \"particles\" (their particles' gradients, with rigid_bias)",
                ))
            }
        };
        if m.rigid_bias.is_some() && rigid_normals == RigidNormals::Geometry {
            return Err(self.err(
                "multimaterial.rigid_bias",
                "only applies when rigid normals come from the rigid particles, but rigid_normals is \"geometry\" (the default: a rigid partner's normal comes from its exact shape)",
                "remove rigid_bias, or set rigid_normals = \"particles\" to weigh particle normals with it",
            ));
        }
        let rigid_bias = m.rigid_bias.unwrap_or(1.0);
        if !(rigid_bias.is_finite() && rigid_bias >= 0.0) {
            return Err(self.err(
                "multimaterial.rigid_bias",
                format!("must be ≥ 0, got {rigid_bias}"),
                "use 1 (the default) or larger to prefer rigid normals",
            ));
        }
        let contact_position = match m.contact_position {
            None => None,
            Some(r) if r > 0.0 && r.is_finite() => Some(r),
            Some(r) => {
                return Err(self.err(
                    "multimaterial.contact_position",
                    format!("{r} is not supported: the cutoff must be > 0 (the power-law form for values < 0 is not implemented yet)"),
                    "use a cutoff such as 0.8 for 2×2 particles per cell, or remove the key to use displacements",
                ))
            }
        };
        // Regression normals come with their gap, so they check it unless told not to.
        let dcheck = m.dcheck.unwrap_or(normals == Normals::Logistic);
        if contact_position.is_some() && !dcheck {
            return Err(self.err(
                "multimaterial.contact_position",
                "a cutoff only matters when the gap check is on",
                "set dcheck = true, or remove contact_position",
            ));
        }
        let fields = match m.fields.as_deref() {
            None | Some("material") => FieldMode::Material,
            Some("body") => FieldMode::Body,
            Some(other) => {
                return Err(self.err(
                    "multimaterial.fields",
                    format!("unknown field mode '{other}'"),
                    "use \"material\" (a velocity field per material, the default) or \"body\" (one per body)",
                ))
            }
        };
        let slots = match m.slots {
            None if fields == FieldMode::Body => Some(DEFAULT_SLOTS),
            None => None,
            Some(NormalsValue::Name(n)) if n == "all" => None,
            Some(NormalsValue::Number(k)) if (2..=MAX_SLOTS as i64).contains(&k) => Some(k as u32),
            Some(v) => {
                let got = match v {
                    NormalsValue::Name(n) => format!("'{n}'"),
                    NormalsValue::Number(k) => k.to_string(),
                };
                return Err(self.err(
                    "multimaterial.slots",
                    format!("{got} is not a slot count"),
                    format!(
                        "give the most fields one node holds, 2 to {MAX_SLOTS} ({DEFAULT_SLOTS} is the default with fields = \"body\"), or \"all\" to store every field at every node"
                    ),
                ));
            }
        };
        Ok(MultimaterialSpec {
            vmin,
            dcheck,
            normals,
            rigid_normals,
            rigid_bias,
            contact_position,
            fields,
            slots,
        })
    }

    fn contacts(
        &self,
        rows: Vec<RawContact>,
        materials: &[MaterialSpec],
        bodies: &[BodySpec],
        multi: Option<MultimaterialSpec>,
    ) -> Result<Vec<ContactRow>, SceneError> {
        if multi.is_none() && !rows.is_empty() {
            return Err(self.err(
                "contact",
                "[[contact]] rows need a [multimaterial] table",
                "add [multimaterial], or remove the [[contact]] rows",
            ));
        }
        let mut out: Vec<ContactRow> = Vec::new();
        for (i, r) in rows.into_iter().enumerate() {
            let key = |k: &str| format!("contact[{i}].{k}");
            let law_name = self.required(r.law, &key("law"), "add law = \"frictionless\", \"coulomb\", \"stick\" or \"single\"")?;
            let law = match law_name.as_str() {
                "stick" => ContactLaw::Stick,
                "single" => ContactLaw::Single,
                "frictionless" => ContactLaw::Frictionless,
                "coulomb" => {
                    let friction = self.required(r.friction, &key("friction"), "add friction = <Coulomb coefficient μ ≥ 0>")?;
                    if !(friction.is_finite() && friction >= 0.0) {
                        return Err(self.err(
                            key("friction"),
                            format!("must be ≥ 0, got {friction}"),
                            "give the dynamic friction coefficient, e.g. 0.3",
                        ));
                    }
                    self.f32_range(friction, &key("friction"))?;
                    let static_friction = r.static_friction.unwrap_or(friction);
                    if !(static_friction.is_finite() && static_friction >= friction) {
                        return Err(self.err(
                            key("static_friction"),
                            format!("must be ≥ friction ({friction}), got {static_friction}"),
                            "give μ_s ≥ μ_d, or remove static_friction to use friction for both",
                        ));
                    }
                    self.f32_range(static_friction, &key("static_friction"))?;
                    ContactLaw::Coulomb { friction, static_friction }
                }
                "interface" => {
                    let mut d = [0.0; 3];
                    for (k, (name, v)) in [("dt", r.dt), ("dn_tension", r.dn_tension), ("dn_compression", r.dn_compression)]
                        .into_iter()
                        .enumerate()
                    {
                        let v = self.required(v, &key(name), &format!("add {name} = <stiffness in Pa/m>, or -1 for perfect, 0 for free"))?;
                        if !(v.is_finite() && (v >= 0.0 || v == -1.0)) {
                            return Err(self.err(
                                key(name),
                                format!("must be -1 (perfect) or ≥ 0 (Pa/m), got {v}"),
                                "use -1 for a bonded direction, 0 for a free one, or a stiffness D > 0",
                            ));
                        }
                        self.f32_positive(v.abs(), &key(name))?;
                        d[k] = v;
                    }
                    if multi.is_some_and(|m| m.contact_position.is_some()) {
                        return Err(self.err(
                            key("law"),
                            "an interface measures its opening from displacements, but [multimaterial] contact_position switches the contact vector to positions",
                            "remove contact_position (bodies joined by an interface start touching)",
                        ));
                    }
                    ContactLaw::Interface {
                        dt: d[0],
                        dn_tension: d[1],
                        dn_compression: d[2],
                    }
                }
                other => {
                    return Err(self.err(
                        key("law"),
                        format!("unknown contact law '{other}'"),
                        "use frictionless, coulomb, stick, single or interface",
                    ))
                }
            };
            if !matches!(law, ContactLaw::Interface { .. }) {
                for (k, v) in [("dt", r.dt), ("dn_tension", r.dn_tension), ("dn_compression", r.dn_compression)] {
                    if v.is_some() {
                        return Err(self.err(
                            key(k),
                            format!("the law '{law_name}' takes no {k}"),
                            format!("remove {k}, or use law = \"interface\""),
                        ));
                    }
                }
            }
            if !matches!(law, ContactLaw::Coulomb { .. }) {
                for (k, v) in [("friction", r.friction), ("static_friction", r.static_friction)] {
                    if v.is_some() {
                        return Err(self.err(
                            key(k),
                            format!("the law '{law_name}' takes no {k}"),
                            format!("remove {k}, or use law = \"coulomb\""),
                        ));
                    }
                }
            }
            let normal = match r.normal {
                None => None,
                Some(n) => {
                    let l = (n[0] * n[0] + n[1] * n[1]).sqrt();
                    if !(l.is_finite() && l > 0.0) {
                        return Err(self.err(
                            key("normal"),
                            format!("must be a non-zero direction, got {n:?}"),
                            "give the direction from the first material into the second, e.g. [0, 1]",
                        ));
                    }
                    if r.materials.is_none() {
                        return Err(self.err(
                            key("normal"),
                            "a specified normal needs a material pair",
                            "add materials = [\"a\", \"b\"]: the normal points from a into b",
                        ));
                    }
                    Some([n[0] / l, n[1] / l])
                }
            };
            let materials = match r.materials {
                None => None,
                Some([a, b]) => {
                    let find = |n: &str| {
                        materials.iter().position(|m| m.name == n).ok_or_else(|| {
                            let names: Vec<_> = materials.iter().map(|m| m.name.as_str()).collect();
                            self.err(key("materials"), format!("unknown material '{n}'"), format!("use two of: {}", names.join(", ")))
                        })
                    };
                    let (ia, ib) = (find(&a)?, find(&b)?);
                    if !can_meet(bodies, ia, ib) {
                        let fix = if ia == ib && multi.is_some_and(|m| m.fields == FieldMode::Material) {
                            "set fields = \"body\" in [multimaterial] so that each body of the material has its own field, or remove the row"
                        } else {
                            "give them separate fields or remove the row"
                        };
                        return Err(self.err(
                            key("materials"),
                            format!("'{a}' and '{b}' share one velocity field, so they cannot contact each other"),
                            fix,
                        ));
                    }
                    if ia == ib && normal.is_some() {
                        return Err(self.err(
                            key("normal"),
                            "a specified normal needs two different materials (it points from the first into the second)",
                            "remove the normal, so the normal method finds it",
                        ));
                    }
                    Some([ia, ib])
                }
            };
            let dup = out.iter().any(|o| match (o.materials, materials) {
                (None, None) => true,
                (Some([a, b]), Some([c, d])) => (a == c && b == d) || (a == d && b == c),
                _ => false,
            });
            if dup {
                return Err(self.err(
                    key("materials"),
                    "a row for this pair (or a second default row) is already given",
                    "keep one row per material pair and one default row",
                ));
            }
            out.push(ContactRow { materials, law, normal });
        }
        Ok(out)
    }

    fn output(&self, o: Option<RawOutput>) -> Result<OutputSpec, SceneError> {
        let o = o.unwrap_or(RawOutput {
            snapshots: None,
            color: None,
            width: None,
            vtk: None,
            interval: None,
            body_history: None,
        });
        let color = match o.color.as_deref().unwrap_or("material") {
            "material" => SnapshotColor::Material,
            "speed" => SnapshotColor::Speed,
            "stress" => SnapshotColor::Stress,
            "plastic_strain" => SnapshotColor::PlasticStrain,
            "body" => SnapshotColor::Body,
            other => {
                return Err(self.err(
                    "output.color",
                    format!("unknown colouring '{other}'"),
                    "use material, speed, stress, plastic_strain or body",
                ))
            }
        };
        let width = o.width.unwrap_or(800);
        if !(64..=8192).contains(&width) {
            return Err(self.err("output.width", format!("must be 64 to 8192 pixels, got {width}"), "use e.g. 800"));
        }
        Ok(OutputSpec {
            snapshots: o.snapshots.unwrap_or(true),
            color,
            width: width as u32,
            vtk: o.vtk.unwrap_or(false),
            interval: o.interval,
            body_history: o.body_history.unwrap_or(false),
        })
    }
}

/// Whether bodies of materials a and b (a may equal b) sit in different
/// velocity fields, so that the two can meet in contact.
fn can_meet(bodies: &[BodySpec], a: usize, b: usize) -> bool {
    bodies
        .iter()
        .filter(|x| x.material == a)
        .any(|x| bodies.iter().any(|y| y.material == b && y.field != x.field))
}

/// Whether there are pairs of materials that can meet and every one has a
/// contact row with a written `normal` (so no computed normal is ever used).
fn all_normals_specified(materials: &[MaterialSpec], bodies: &[BodySpec], contacts: &[ContactRow]) -> bool {
    let pairs: Vec<(usize, usize)> = (0..materials.len())
        .flat_map(|a| (a..materials.len()).map(move |b| (a, b)))
        .filter(|&(a, b)| can_meet(bodies, a, b))
        .collect();
    !pairs.is_empty()
        && pairs.iter().all(|&(a, b)| {
            contacts
                .iter()
                .any(|c| c.normal.is_some() && matches!(c.materials, Some([i, j]) if (i, j) == (a, b) || (i, j) == (b, a)))
        })
}
