//! The verification problems as the study poses them: the bundled scene each
//! starts from, the study's edits of it (made on the parsed scene, then
//! validated as a file is), and the method variants compared.

use super::StudyError;
use mmpm::model::Model;
use mmpm::scene::raw::{NormalsValue, RawBody, RawMultimaterial, RawScene, RawShape, ScalarOrPair};
use mmpm::scene::Scene;
use std::fmt::Debug;

/// The bundled scene files, embedded at compile time.
macro_rules! bundled {
    ($file:literal) => {
        include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/", $file))
    };
}
const SLIDE_FLAT: &str = bundled!("slide_flat.toml");
const SLIDE_RAMP: &str = bundled!("slide_ramp.toml");
const ROLL_FLAT: &str = bundled!("roll_flat.toml");
const DISKS_CONTACT: &str = bundled!("disks_contact.toml");
const DISKS_SINGLE: &str = bundled!("disks_single_field.toml");
const INTERFACE_TENSION: &str = bundled!("interface_tension.toml");
const INTERFACE_SHEAR: &str = bundled!("interface_shear.toml");
const BLOCK_ON_RAMP: &str = bundled!("block_on_ramp.toml");

/// V4: interface normal stiffness, block lengths, height and the grip's travel (interface_tension.toml).
pub(crate) const V4_DN: f64 = 5.0e6;
pub(crate) const V4_L: f64 = 0.02;
pub(crate) const V4_ELONGATION: f64 = 2.0e-6;
/// V5: interface tangential stiffness, layer heights and the grip's travel (interface_shear.toml).
pub(crate) const V5_DT: f64 = 1.0e7;
pub(crate) const V5_H: f64 = 0.005;
pub(crate) const V5_U: f64 = 2.0e-6;

/// Standard gravity, m/s² (the scenes' |g|).
pub const G: f64 = 9.80665;
pub(crate) const THETA_DEG: f64 = 30.0;
/// V1 Coulomb friction.
pub const V1_MU: f64 = 0.3;
/// V1: the acceleration is fitted from this time on (after the 10 ms gravity ramp).
pub const V1_FIT_FROM: f64 = 0.015;
/// V2: fitted from this time on (after the 5 ms gravity ramp).
pub const V2_FIT_FROM: f64 = 0.01;
pub(crate) const V2_RADIUS: f64 = 0.01;
/// V9: Coulomb friction, the ramp's centre and size, the block's half side and
/// how far up the slope its centre sits (block_on_ramp.toml, drawn at 25°).
pub const V9_MU: f64 = 0.2;
pub(crate) const V9_RAMP_CENTRE: [f64; 2] = [0.04, 0.03];
pub(crate) const V9_RAMP: [f64; 2] = [0.06, 0.004];
pub(crate) const V9_HALF: f64 = 0.005;
pub(crate) const V9_UP: f64 = 0.008;
/// V9: fitted from this time on (after the 10 ms gravity ramp), to the end (40 ms).
pub const V9_FIT_FROM: f64 = 0.015;
/// V3: disk radius, initial speed of each disk along (1, 1)/√2 ·√2 = (0.1, 0.1).
pub(crate) const V3_RADIUS: f64 = 0.2;

/// One verification problem as the study poses it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Problem {
    /// V1, flat floor with gravity tilted 30°, μ = 0.3 (slide_flat.toml).
    V1Flat,
    /// V1, ramp drawn at 30° (slide_ramp.toml).
    V1Ramp,
    /// V2, disk rolling (μ = 0.5) on a floor with gravity tilted 30° (roll_flat.toml).
    V2Roll,
    /// V2, disk slipping (μ = 0.1).
    V2Slip,
    /// V3, two disks, multimaterial frictionless contact (disks_contact.toml).
    V3Contact,
    /// V3, two disks in one velocity field (disks_single_field.toml).
    V3Single,
    /// V4, two blocks in series joined by a soft normal interface, pulled
    /// quasi-statically (interface_tension.toml).
    V4Tension,
    /// V5, a bilayer in simple shear joined by a tangential interface (interface_shear.toml).
    V5Shear,
    /// V9, a block on a rigid ramp drawn at 15°, 25°, 35° or 45°, μ = 0.2,
    /// default settings (block_on_ramp.toml, turned).
    V9Ramp15,
    V9Ramp25,
    V9Ramp35,
    V9Ramp45,
}

impl Problem {
    pub fn id(self) -> &'static str {
        match self {
            Problem::V1Flat => "V1 flat",
            Problem::V1Ramp => "V1 ramp",
            Problem::V2Roll => "V2 roll",
            Problem::V2Slip => "V2 slip",
            Problem::V3Contact => "V3 contact",
            Problem::V3Single => "V3 single field",
            Problem::V4Tension => "V4 tension",
            Problem::V5Shear => "V5 shear",
            Problem::V9Ramp15 => "V9 ramp 15",
            Problem::V9Ramp25 => "V9 ramp 25",
            Problem::V9Ramp35 => "V9 ramp 35",
            Problem::V9Ramp45 => "V9 ramp 45",
        }
    }
    /// V9's four angles, in degrees.
    pub const V9: [Problem; 4] = [Problem::V9Ramp15, Problem::V9Ramp25, Problem::V9Ramp35, Problem::V9Ramp45];
    /// V9: the angle the ramp is drawn at, degrees (None for the others).
    pub fn ramp_deg(self) -> Option<f64> {
        match self {
            Problem::V9Ramp15 => Some(15.0),
            Problem::V9Ramp25 => Some(25.0),
            Problem::V9Ramp35 => Some(35.0),
            Problem::V9Ramp45 => Some(45.0),
            _ => None,
        }
    }
    pub fn file(self) -> &'static str {
        match self {
            Problem::V1Flat => "scenes/slide_flat.toml",
            Problem::V1Ramp => "scenes/slide_ramp.toml",
            Problem::V2Roll | Problem::V2Slip => "scenes/roll_flat.toml",
            Problem::V3Contact => "scenes/disks_contact.toml",
            Problem::V3Single => "scenes/disks_single_field.toml",
            Problem::V4Tension => "scenes/interface_tension.toml",
            Problem::V5Shear => "scenes/interface_shear.toml",
            Problem::V9Ramp15 | Problem::V9Ramp25 | Problem::V9Ramp35 | Problem::V9Ramp45 => "scenes/block_on_ramp.toml",
        }
    }
    /// What the study changes in the bundled scene besides the variant's options.
    pub fn describe(self) -> &'static str {
        match self {
            Problem::V1Flat => "grid 48 × 28 mm, floor 4 mm thick (0..48 × 0..4 mm), block 20 × 20 mm at (4, 4) mm, end_time 45 ms",
            Problem::V1Ramp => {
                "grid 60 × 52 mm, ramp 56 × 8 mm centred at (30, 18) mm, block 20 × 20 mm on it 12 mm up-slope of the ramp centre, end_time 45 ms"
            }
            Problem::V2Roll => "as bundled (μ = 0.5)",
            Problem::V2Slip => "friction 0.1",
            Problem::V3Contact | Problem::V3Single => "output every 0.4·h s, 0.11 cells of relative travel",
            Problem::V4Tension => "grid 48 × 4 mm instead of 50 × 4 mm, so that 4 mm cells fit",
            Problem::V5Shear => "grid 60 × 15 mm and grip 10–12.5 mm instead of 60 × 13 and 10–12 mm, so that 5 mm cells fit",
            Problem::V9Ramp25 => "as bundled",
            Problem::V9Ramp15 | Problem::V9Ramp35 | Problem::V9Ramp45 => {
                "ramp and block turned to the angle about the ramp's centre, the block 8 mm up the slope"
            }
        }
    }
    pub(crate) fn is_v3(self) -> bool {
        matches!(self, Problem::V3Contact | Problem::V3Single)
    }
    /// Cell sizes of the convergence study, coarse to fine (halving).
    pub fn levels(self) -> [f64; 3] {
        match self {
            Problem::V1Flat | Problem::V1Ramp => [0.004, 0.002, 0.001],
            Problem::V2Roll | Problem::V2Slip => [0.002, 0.001, 0.0005],
            Problem::V3Contact | Problem::V3Single => [1.0 / 20.0, 1.0 / 40.0, 1.0 / 80.0],
            Problem::V4Tension => [0.004, 0.002, 0.001],
            Problem::V5Shear => [0.005, 0.0025, 0.00125],
            Problem::V9Ramp15 | Problem::V9Ramp25 | Problem::V9Ramp35 | Problem::V9Ramp45 => [0.002, 0.001, 0.0005],
        }
    }
    /// The scene's characteristic length in cells at cell size h (block side,
    /// disk radius, V4 block length, V5 layer height).
    pub fn cells_across(self, h: f64) -> f64 {
        match self {
            Problem::V1Flat | Problem::V1Ramp => 0.02 / h,
            Problem::V2Roll | Problem::V2Slip => V2_RADIUS / h,
            Problem::V3Contact | Problem::V3Single => V3_RADIUS / h,
            Problem::V4Tension => V4_L / h,
            Problem::V5Shear => V5_H / h,
            Problem::V9Ramp15 | Problem::V9Ramp25 | Problem::V9Ramp35 | Problem::V9Ramp45 => 2.0 * V9_HALF / h,
        }
    }
}

/// Which surface normal the contact uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NormalChoice {
    /// As bundled: the pair's `normal` (V1, V2) or the default avggrad (V3).
    Bundled,
    /// A gradient method (`maxgrad`, `maxvol`, `avggrad`, `owngrad`) and rigid_bias;
    /// the pair's `normal` row key is removed.
    Method(&'static str, f64),
    /// A method for the deformable pairs with the rigid partner's normal from
    /// its exact shape (the default `rigid_normals`); the pair's `normal` row
    /// key is removed.
    Geometry(&'static str),
}

/// Contact detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Detection {
    /// As bundled (approach only for V1; position check for V2 and V3 contact).
    Bundled,
    /// Approach only (`dcheck = false`).
    Approach,
    /// Approach and the displacement check (`dcheck = true`, no contact_position).
    Displacement,
    /// Approach and the position check (`dcheck = true`, `contact_position = 0.8`).
    Position,
}

/// One method: the options that change between series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    pub normals: NormalChoice,
    /// `true`: linear shape functions instead of uGIMP.
    pub linear: bool,
    pub detection: Detection,
    /// Particles on the grid-aligned lattice instead of the bundled body/polar lattice.
    pub grid_lattice: bool,
}

impl Variant {
    pub const BUNDLED: Variant = Variant {
        normals: NormalChoice::Bundled,
        linear: false,
        detection: Detection::Bundled,
        grid_lattice: false,
    };

    pub fn normals(normals: &'static str, rigid_bias: f64) -> Variant {
        Variant {
            normals: NormalChoice::Method(normals, rigid_bias),
            ..Variant::BUNDLED
        }
    }
    pub fn geometry(normals: &'static str) -> Variant {
        Variant {
            normals: NormalChoice::Geometry(normals),
            ..Variant::BUNDLED
        }
    }
    pub fn linear(self) -> Variant {
        Variant { linear: true, ..self }
    }
    pub fn detection(self, detection: Detection) -> Variant {
        Variant { detection, ..self }
    }
    pub fn grid_lattice(self) -> Variant {
        Variant { grid_lattice: true, ..self }
    }

    /// A short name for legends and tables, e.g. "avggrad rb2, linear" (uGIMP
    /// shape functions unless it says linear).
    pub fn label(&self, problem: Problem) -> String {
        let mut s = match self.normals {
            NormalChoice::Bundled if problem == Problem::V3Single => "single field".to_string(),
            NormalChoice::Bundled if problem.is_v3() => "avggrad".to_string(),
            NormalChoice::Bundled if matches!(problem, Problem::V4Tension | Problem::V5Shear) => "interface".to_string(),
            NormalChoice::Bundled if problem.ramp_deg().is_some() => "defaults".to_string(),
            NormalChoice::Geometry(m) => format!("{m}, exact ramp"),
            NormalChoice::Bundled => "specified".to_string(),
            NormalChoice::Method(m, rb) if problem.is_v3() => {
                let _ = rb;
                m.to_string()
            }
            NormalChoice::Method(m, rb) => format!("{m} rb{rb}"),
        };
        if self.grid_lattice {
            s += ", grid lattice";
        }
        match self.detection {
            Detection::Bundled => {}
            Detection::Approach => s += ", approach",
            Detection::Displacement => s += ", displacement",
            Detection::Position => s += ", position",
        }
        if self.linear {
            s += ", linear";
        }
        s
    }
}

/// The study's edits of one problem's bundled scene, for one variant.
struct Edits<'a> {
    problem: Problem,
    variant: &'a Variant,
    scene: RawScene,
}

impl Edits<'_> {
    fn fail(&self, message: impl Into<String>) -> StudyError {
        StudyError::Scene {
            problem: self.problem.id().into(),
            variant: self.variant.label(self.problem),
            message: message.into(),
        }
    }

    /// Check a value the study's geometry or measures assume of the bundled scene.
    fn expect<T: PartialEq + Debug>(&self, what: &str, found: T, bundled: T) -> Result<(), StudyError> {
        if found == bundled {
            return Ok(());
        }
        Err(self.fail(format!(
            "{} has {what} = {found:?}, not {bundled:?} (the bundled scene changed; update cli/src/study/problems.rs)",
            self.problem.file()
        )))
    }

    fn grid_size(&mut self, bundled: [f64; 2], size: [f64; 2]) -> Result<(), StudyError> {
        self.expect("grid.size", self.scene.grid.size, Some(bundled))?;
        self.scene.grid.size = Some(size);
        Ok(())
    }

    fn cell(&mut self, bundled: f64, h: f64) -> Result<(), StudyError> {
        self.expect("grid.cell", &self.scene.grid.cell, &Some(ScalarOrPair::Scalar(bundled)))?;
        self.scene.grid.cell = Some(ScalarOrPair::Scalar(h));
        Ok(())
    }

    fn end_time(&mut self, bundled: f64, end_time: f64) -> Result<(), StudyError> {
        self.expect("run.end_time", self.scene.run.end_time, Some(bundled))?;
        self.scene.run.end_time = Some(end_time);
        Ok(())
    }

    /// Move the corners of `material`'s rectangle (its angle stays).
    fn rect(&mut self, material: &str, bundled: [[f64; 2]; 2], corners: [[f64; 2]; 2]) -> Result<(), StudyError> {
        let found = self.body(material)?.shape.clone();
        let Some(RawShape::Rect { min, max, angle }) = found else {
            return Err(self.fail(format!("{}: the {material} body is not a rect", self.problem.file())));
        };
        self.expect(&format!("the {material} rect"), [min, max], bundled)?;
        self.body(material)?.shape = Some(RawShape::Rect {
            min: corners[0],
            max: corners[1],
            angle,
        });
        Ok(())
    }

    /// Give `material`'s rect, drawn at `bundled_deg` with corners `bundled`,
    /// the corners `corners` and the angle `deg`.
    fn turned_rect(&mut self, material: &str, bundled: [[f64; 2]; 2], bundled_deg: f64, corners: [[f64; 2]; 2], deg: f64) -> Result<(), StudyError> {
        let found = self.body(material)?.shape.clone();
        let Some(RawShape::Rect { min, max, angle }) = found else {
            return Err(self.fail(format!("{}: the {material} body is not a rect", self.problem.file())));
        };
        let near = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9;
        if !(near(min, bundled[0]) && near(max, bundled[1])) || angle != Some(bundled_deg) {
            self.expect(&format!("the {material} rect"), (min, max, angle), (bundled[0], bundled[1], Some(bundled_deg)))?;
        }
        self.body(material)?.shape = Some(RawShape::Rect {
            min: corners[0],
            max: corners[1],
            angle: Some(deg),
        });
        Ok(())
    }

    fn body(&mut self, material: &str) -> Result<&mut RawBody, StudyError> {
        let file = self.problem.file();
        let found = self.scene.body.iter().position(|b| b.material.as_deref() == Some(material));
        match found {
            Some(i) => Ok(&mut self.scene.body[i]),
            None => Err(self.fail(format!("{file} has no {material} body"))),
        }
    }

    /// Every body on lattice `from` goes on `to`.
    fn lattice(&mut self, from: &str, to: &str) -> Result<(), StudyError> {
        if !self.scene.body.iter().any(|b| b.lattice.as_deref() == Some(from)) {
            return Err(self.fail(format!("{} has no body on lattice = \"{from}\"", self.problem.file())));
        }
        for b in self.scene.body.iter_mut().filter(|b| b.lattice.as_deref() == Some(from)) {
            b.lattice = Some(to.into());
        }
        Ok(())
    }

    /// The [multimaterial] table, for options of a contact pass.
    fn multimaterial(&mut self, what: &str) -> Result<&mut RawMultimaterial, StudyError> {
        if self.problem == Problem::V3Single {
            return Err(self.fail(format!("a single field has no contact {what}")));
        }
        if self.scene.multimaterial.is_none() {
            return Err(self.fail(format!("{} has no [multimaterial]", self.problem.file())));
        }
        Ok(self.scene.multimaterial.as_mut().expect("checked just above"))
    }
}

/// The scene of one run: the bundled file with the study's edits, parsed but
/// not yet validated.
pub fn raw_scene(problem: Problem, variant: &Variant, h: f64) -> Result<RawScene, StudyError> {
    let text = match problem {
        Problem::V1Flat => SLIDE_FLAT,
        Problem::V1Ramp => SLIDE_RAMP,
        Problem::V2Roll | Problem::V2Slip => ROLL_FLAT,
        Problem::V3Contact => DISKS_CONTACT,
        Problem::V3Single => DISKS_SINGLE,
        Problem::V4Tension => INTERFACE_TENSION,
        Problem::V5Shear => INTERFACE_SHEAR,
        Problem::V9Ramp15 | Problem::V9Ramp25 | Problem::V9Ramp35 | Problem::V9Ramp45 => BLOCK_ON_RAMP,
    };
    let mut e = Edits {
        problem,
        variant,
        scene: RawScene::default(),
    };
    e.scene = RawScene::parse(text, problem.file()).map_err(|err| e.fail(err.to_string()))?;
    match problem {
        Problem::V1Flat => {
            e.grid_size([0.05, 0.026], [0.048, 0.028])?;
            e.cell(0.001, h)?;
            e.rect("floor", [[0.0, 0.0], [0.05, 0.003]], [[0.0, 0.0], [0.048, 0.004]])?;
            e.rect("block", [[0.005, 0.003], [0.025, 0.023]], [[0.004, 0.004], [0.024, 0.024]])?;
            e.end_time(0.06, 0.045)?;
        }
        Problem::V1Ramp => {
            e.grid_size([0.06, 0.05], [0.06, 0.052])?;
            e.cell(0.001, h)?;
            e.rect("ramp", [[0.0, 0.0155], [0.06, 0.0185]], [[0.002, 0.014], [0.058, 0.022]])?;
            e.rect(
                "block",
                [[0.024642304845, 0.022959292144], [0.044642304845, 0.042959292144]],
                [[0.023392304845, 0.026124355653], [0.043392304845, 0.046124355653]],
            )?;
            e.end_time(0.06, 0.045)?;
        }
        Problem::V2Roll | Problem::V2Slip => {
            e.cell(0.0005, h)?;
            let mu = e.scene.contact.first().and_then(|c| c.friction);
            e.expect("contact[0].friction", mu, Some(0.5))?;
            if problem == Problem::V2Slip {
                e.scene.contact[0].friction = Some(0.1);
            }
        }
        Problem::V3Contact | Problem::V3Single => {
            let n = (1.0 / h).round() as i64;
            e.expect("grid.cells", e.scene.grid.cells, Some([20, 20]))?;
            e.scene.grid.cells = Some([n, n]);
            e.scene.run.output_interval = Some(0.4 * h);
        }
        Problem::V4Tension => {
            e.grid_size([0.05, 0.004], [0.048, 0.004])?;
            e.cell(0.001, h)?;
            // The interface stiffness the measures use.
            let dn = e.scene.contact.first().map(|c| (c.dn_tension, c.dn_compression));
            e.expect("contact[0] (dn_tension, dn_compression)", dn, Some((Some(V4_DN), Some(V4_DN))))?;
        }
        Problem::V5Shear => {
            e.grid_size([0.06, 0.013], [0.06, 0.015])?;
            e.cell(0.001, h)?;
            e.rect("grip", [[0.0, 0.01], [0.06, 0.012]], [[0.0, 0.01], [0.06, 0.0125]])?;
            let dt = e.scene.contact.first().and_then(|c| c.dt);
            e.expect("contact[0].dt", dt, Some(V5_DT))?;
        }
        Problem::V9Ramp15 | Problem::V9Ramp25 | Problem::V9Ramp35 | Problem::V9Ramp45 => {
            e.cell(0.001, h)?;
            let mu = e.scene.contact.first().and_then(|c| c.friction);
            e.expect("contact[0].friction", mu, Some(V9_MU))?;
            let deg = problem.ramp_deg().expect("a V9 problem");
            let (bundled, turned) = (v9_pose(25.0), v9_pose(deg));
            e.turned_rect("ramp", bundled.0, 25.0, turned.0, deg)?;
            e.turned_rect("block", bundled.1, 25.0, turned.1, deg)?;
        }
    }
    if let NormalChoice::Method(m, rb) = variant.normals {
        let mm = e.multimaterial("normals")?;
        mm.normals = Some(NormalsValue::Name(m.into()));
        // These series measure the particle-gradient normals, the rigid
        // partner's included (weighed by rigid_bias), not its exact shape.
        mm.rigid_normals = Some("particles".into());
        mm.rigid_bias = Some(rb);
        // A gradient method instead of the pair's specified normal.
        e.scene.contact.iter_mut().for_each(|c| c.normal = None);
    }
    if let NormalChoice::Geometry(m) = variant.normals {
        let mm = e.multimaterial("normals")?;
        mm.normals = Some(NormalsValue::Name(m.into()));
        e.scene.contact.iter_mut().for_each(|c| c.normal = None);
    }
    if variant.linear {
        e.scene.run.shape = Some("linear".into());
    }
    if variant.detection != Detection::Bundled {
        let mm = e.multimaterial("detection")?;
        (mm.dcheck, mm.contact_position) = match variant.detection {
            Detection::Approach | Detection::Bundled => (None, None),
            Detection::Displacement => (Some(true), None),
            Detection::Position => (Some(true), Some(0.8)),
        };
    }
    if variant.grid_lattice {
        match problem {
            Problem::V1Ramp => e.lattice("body", "grid")?,
            Problem::V2Roll | Problem::V2Slip => e.lattice("polar", "grid")?,
            // Default lattices: a body drawn at an angle gets its own.
            p if p.ramp_deg().is_some() => e.scene.body.iter_mut().for_each(|b| b.lattice = Some("grid".into())),
            _ => {} // already on the grid lattice
        }
    }
    Ok(e.scene)
}

/// The model of one run at the bundled time-step factor.
pub fn build_model(problem: Problem, variant: &Variant, h: f64) -> Result<Model, StudyError> {
    let raw = raw_scene(problem, variant, h)?;
    let err = |e: &dyn std::fmt::Display| StudyError::Scene {
        problem: problem.id().into(),
        variant: variant.label(problem),
        message: e.to_string(),
    };
    let file = format!("{} (study: h = {h:.4e} m, {})", problem.file(), variant.label(problem));
    let scene = Scene::from_raw(raw, &file).map_err(|e| err(&e))?;
    Model::build(&scene).map_err(|e| err(&e))
}

/// The model with Δt = factor · h/c (the stable limit of the scene validation),
/// also past it: the study's way beyond validation. The number of steps follows
/// so that the end time stays.
pub fn with_time_step_factor(model: &Model, factor: f64) -> Model {
    let mut m = model.clone();
    m.dt = factor * m.scene.stable_dt();
    m.n_steps = (m.scene.run.end_time / m.dt).ceil() as u64;
    m
}

/// The time-step factor a model runs at.
pub fn time_step_factor(model: &Model) -> f64 {
    model.dt / model.scene.stable_dt()
}

/// V9 at `deg`: the corners (unturned, about the centre) of the ramp's and the
/// block's rects, both drawn at `deg`: the ramp centred at `V9_RAMP_CENTRE`,
/// the block on its top face `V9_UP` up the slope from the middle.
fn v9_pose(deg: f64) -> ([[f64; 2]; 2], [[f64; 2]; 2]) {
    let (s, c) = deg.to_radians().sin_cos();
    let (rc, [len, thick]) = (V9_RAMP_CENTRE, V9_RAMP);
    let top = [rc[0] - s * thick / 2.0, rc[1] + c * thick / 2.0];
    let bc = [top[0] - s * V9_HALF + c * V9_UP, top[1] + c * V9_HALF + s * V9_UP];
    (
        [[rc[0] - len / 2.0, rc[1] - thick / 2.0], [rc[0] + len / 2.0, rc[1] + thick / 2.0]],
        [[bc[0] - V9_HALF, bc[1] - V9_HALF], [bc[0] + V9_HALF, bc[1] + V9_HALF]],
    )
}
