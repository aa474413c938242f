//! The generated benchmark scenes, written as parsed scenes and validated
//! through [`Scene::from_raw`] and [`Model::build`] like any scene file:
//! - `single`: one neo-Hookean block (E = 1 MPa, ν = 0.3, ρ = 1000 kg/m³) resting
//!   on the grid's fixed bottom wall under gravity, single-field MPM, USL−,
//!   uGIMP, 2 × 2 particles per cell, 1 mm cells, CFL 0.5;
//! - `contact`: V1-like (`scenes/slide_flat.toml`): the same block on a rigid
//!   floor body three cells thick, gravity tilted 30°, multimaterial mode with
//!   Coulomb friction μ = 0.3 and the floor's normal specified, USL−, uGIMP,
//!   2 × 2 particles per cell, CFL 0.25. Two fields.
//! - `bodies`: the contact case with its block cut into 40 × 25 = 1,000
//!   tiles, each its own body and velocity field (`fields = "body"`, 4 tagged
//!   slots a node), Coulomb μ = 0.3 between the tiles with `avggrad` normals
//!   and against the floor as in `contact`. 1,001 fields.
//!
//! The block is sized so that the scene holds about the requested number of
//! particles (floor included); the grid is the block's box plus two cells on
//! the left, right and top, times `grid_scale` in each direction (the grid
//! sweep grows the empty grid around a fixed block).

use super::BenchError;
use mmpm::model::Model;
use mmpm::scene::raw::{NormalsValue, RawBc, RawBody, RawContact, RawGrid, RawMaterial, RawMultimaterial, RawOutput, RawRun, RawScene, RawShape};
use mmpm::scene::{Method, Scene};
use std::path::Path;

/// The generated benchmark scenes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Case {
    /// One elastic block on a fixed floor, single-field MPM.
    Single,
    /// An elastic block on a rigid floor, Coulomb contact (two fields).
    Contact,
    /// The contact case's block cut into `BODY_TILES` tiles, each its own body and
    /// velocity field (`fields = "body"`, `BODY_SLOTS` tagged slots a node),
    /// Coulomb contact between the tiles (`avggrad` normals)
    /// and against the floor.
    Bodies,
}

/// Tiles (columns × rows) of the bodies case.
pub const BODY_TILES: [usize; 2] = [40, 25];
/// Slots per node of the bodies case: a tile corner is shared by four tiles.
pub const BODY_SLOTS: i64 = 4;

impl Case {
    pub fn name(self) -> &'static str {
        match self {
            Case::Single => "single",
            Case::Contact => "contact",
            Case::Bodies => "bodies",
        }
    }
}

/// A generated scene: which case, about how many particles, how much grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseSpec {
    pub case: Case,
    /// Wanted particle count (the scene holds the nearest a block of whole
    /// cells gives).
    pub particles: usize,
    /// Grid extent over the tight box around the bodies, per direction (≥ 1).
    pub grid_scale: f64,
    pub method: Method,
}

impl CaseSpec {
    pub fn new(case: Case, particles: usize) -> CaseSpec {
        CaseSpec {
            case,
            particles,
            grid_scale: 1.0,
            method: Method::UslMinus,
        }
    }
}

/// Cell size of the generated cases, m.
const CELL: f64 = 0.001;
/// Particles per cell and direction of the generated cases.
const PPC: usize = 2;
/// Floor thickness of the contact case, cells.
const FLOOR_CELLS: usize = 3;
/// Empty cells beside and above the block in the tight grid.
const MARGIN: usize = 2;

/// Block size in cells (nx, ny) for about `particles` particles.
fn block_cells(spec: &CaseSpec) -> (usize, usize) {
    let per_cell = PPC * PPC;
    let cells = (spec.particles / per_cell).max(1) as f64;
    let nx = cells.sqrt().round().max(1.0) as usize;
    let floor = match spec.case {
        Case::Single => 0.0,
        Case::Contact | Case::Bodies => ((nx + 2 * MARGIN) * FLOOR_CELLS) as f64,
    };
    let ny = ((cells - floor) / nx as f64).round().max(1.0) as usize;
    (nx, ny)
}

/// A generated case as a parsed scene, its end time and output interval `end_time`.
pub fn case_scene(spec: &CaseSpec, end_time: f64) -> RawScene {
    let (nx, ny) = block_cells(spec);
    let floor = if spec.case == Case::Single { 0 } else { FLOOR_CELLS };
    let tight = [nx + 2 * MARGIN, floor + ny + MARGIN];
    let scale = if spec.grid_scale.is_finite() { spec.grid_scale.max(1.0) } else { 1.0 };
    let cells = tight.map(|c| (c as f64 * scale).ceil() as usize);
    let x0 = MARGIN as f64 * CELL;
    let (x1, y0, y1) = (x0 + nx as f64 * CELL, floor as f64 * CELL, (floor + ny) as f64 * CELL);
    let rect = |min, max| RawShape::Rect { min, max, angle: None };
    let body = |material: &str, shape| RawBody {
        material: Some(material.into()),
        shape: Some(shape),
        particles_per_cell: Some(PPC as i64),
        ..Default::default()
    };
    let material = |name: &str, kind: &str| RawMaterial {
        name: Some(name.into()),
        kind: Some(kind.into()),
        ..Default::default()
    };
    let block = RawMaterial {
        e: Some(1.0e6),
        nu: Some(0.3),
        rho: Some(1000.0),
        ..material("block", "elastic")
    };
    let mut scene = RawScene {
        run: RawRun {
            end_time: Some(end_time),
            output_interval: Some(end_time),
            cfl: Some(0.5),
            method: Some(spec.method.name().into()),
            shape: Some("uGIMP".into()),
            gravity: Some([0.0, -9.80665]),
            ..Default::default()
        },
        grid: RawGrid {
            origin: Some([0.0, 0.0]),
            size: Some(cells.map(|c| c as f64 * CELL)),
            cells: Some(cells.map(|c| c as i64)),
            bc: Some(RawBc {
                bottom: Some("fixed".into()),
                ..Default::default()
            }),
            ..Default::default()
        },
        material: vec![block],
        body: vec![body("block", rect([x0, y0], [x1, y1]))],
        output: Some(RawOutput {
            snapshots: Some(false),
            ..Default::default()
        }),
        ..Default::default()
    };
    // The contact case adds a rigid floor (spanning the tight box only, so the
    // grid sweep keeps the particles), tilted gravity and a Coulomb pair.
    if spec.case != Case::Single {
        scene.run.cfl = Some(0.25);
        scene.run.gravity = Some([4.903325, -8.492806]);
        scene.grid.bc = None;
        scene.material.push(material("floor", "rigid"));
        scene.body.insert(0, body("floor", rect([0.0, 0.0], [tight[0] as f64 * CELL, y0])));
        scene.multimaterial = Some(RawMultimaterial::default());
        scene.contact.push(RawContact {
            materials: Some(["block".into(), "floor".into()]),
            law: Some("coulomb".into()),
            friction: Some(0.3),
            normal: Some([0.0, -1.0]),
            ..Default::default()
        });
    }
    if spec.case == Case::Bodies {
        let [tx, ty] = BODY_TILES;
        let (w, h) = ((x1 - x0) / tx as f64, (y1 - y0) / ty as f64);
        scene.body.truncate(1);
        for j in 0..ty {
            for i in 0..tx {
                let (a, b) = (x0 + i as f64 * w, y0 + j as f64 * h);
                scene.body.push(body("block", rect([a, b], [a + w, b + h])));
            }
        }
        scene.multimaterial = Some(RawMultimaterial {
            fields: Some("body".into()),
            slots: Some(NormalsValue::Number(BODY_SLOTS)),
            normals: Some(NormalsValue::Name("avggrad".into())),
            ..Default::default()
        });
        scene.contact.push(RawContact {
            materials: Some(["block".into(), "block".into()]),
            law: Some("coulomb".into()),
            friction: Some(0.3),
            ..Default::default()
        });
    }
    scene
}

/// The model of a generated case, its end time set to `steps` time steps.
pub fn case_model(spec: &CaseSpec, steps: u64) -> Result<Model, BenchError> {
    let file = format!("bench-{}-{}.toml", spec.case.name(), spec.particles);
    let probe = Scene::from_raw(case_scene(spec, 1.0), &file)?;
    let end = probe.dt() * steps.max(1) as f64;
    let scene = Scene::from_raw(case_scene(spec, end), &file)?;
    Ok(Model::build(&scene)?)
}

/// A bundled scene file as a model.
pub fn scene_model(path: &Path) -> Result<Model, BenchError> {
    let scene = Scene::load(path)?;
    Ok(Model::build(&scene)?)
}

/// Parse a method name as scene files spell it (case-insensitive).
pub fn parse_method(s: &str) -> Result<Method, BenchError> {
    Method::ALL
        .into_iter()
        .find(|m| m.name().eq_ignore_ascii_case(s))
        .ok_or_else(|| BenchError::Options(format!("unknown method '{s}': use USF, USL-, USL+ or USAVG+")))
}
