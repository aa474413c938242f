//! The TOML text as written, before validation. Every table denies unknown keys,
//! so a typo is an error with the file's line instead of a silently ignored option.

use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScene {
    pub run: RawRun,
    pub grid: RawGrid,
    #[serde(default)]
    pub material: Vec<RawMaterial>,
    #[serde(default)]
    pub body: Vec<RawBody>,
    pub multimaterial: Option<RawMultimaterial>,
    #[serde(default)]
    pub contact: Vec<RawContact>,
    pub output: Option<RawOutput>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRun {
    pub end_time: Option<f64>,
    pub output_interval: Option<f64>,
    pub cfl: Option<f64>,
    pub dt: Option<f64>,
    pub method: Option<String>,
    pub shape: Option<String>,
    pub flip: Option<f64>,
    pub gravity: Option<[f64; 2]>,
    pub gravity_ramp: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum ScalarOrPair {
    Scalar(f64),
    Pair([f64; 2]),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGrid {
    pub origin: Option<[f64; 2]>,
    pub size: Option<[f64; 2]>,
    pub cell: Option<ScalarOrPair>,
    pub cells: Option<[i64; 2]>,
    pub thickness: Option<f64>,
    pub bc: Option<RawBc>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBc {
    pub left: Option<String>,
    pub right: Option<String>,
    pub bottom: Option<String>,
    pub top: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum RawVelocity {
    Constant([f64; 2]),
    Table { table: Vec<[f64; 3]> },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMaterial {
    pub name: Option<String>,
    pub kind: Option<String>,
    #[serde(rename = "E")]
    pub e: Option<f64>,
    pub nu: Option<f64>,
    pub rho: Option<f64>,
    pub velocity: Option<RawVelocity>,
    pub field: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBody {
    pub material: Option<String>,
    pub shape: Option<RawShape>,
    pub velocity: Option<[f64; 2]>,
    pub velocity_sine: Option<RawSine>,
    pub particles_per_cell: Option<i64>,
    pub lattice: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSine {
    pub amplitude: [f64; 2],
    pub direction: [f64; 2],
    pub wavelength: f64,
    pub phase: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "lowercase")]
pub enum RawShape {
    Rect { min: [f64; 2], max: [f64; 2], angle: Option<f64> },
    Disk { center: [f64; 2], radius: f64 },
    Ellipse { center: [f64; 2], radii: [f64; 2], angle: Option<f64> },
    Polygon(Vec<[f64; 2]>),
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum NormalsValue {
    Name(String),
    Number(i64),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMultimaterial {
    pub vmin: Option<f64>,
    pub dcheck: Option<bool>,
    pub normals: Option<NormalsValue>,
    pub rigid_bias: Option<f64>,
    pub contact_position: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawContact {
    pub materials: Option<[String; 2]>,
    pub law: Option<String>,
    pub friction: Option<f64>,
    pub static_friction: Option<f64>,
    pub normal: Option<[f64; 2]>,
    pub dt: Option<f64>,
    pub dn_tension: Option<f64>,
    pub dn_compression: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    pub snapshots: Option<bool>,
    pub color: Option<String>,
    pub width: Option<i64>,
    pub vtk: Option<bool>,
}
