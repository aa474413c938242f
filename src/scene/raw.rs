//! The TOML text as written, before validation. Every table denies unknown keys,
//! so a typo is an error with the file's line instead of a silently ignored option.

use serde::{Deserialize, Serialize};

impl RawScene {
    /// The TOML text of a scene, read but not validated (see [`super::Scene::from_raw`]).
    pub fn parse(text: &str, file: &str) -> Result<RawScene, super::SceneError> {
        toml::from_str(text).map_err(|e| super::syntax_error(text, file, &e))
    }
}

/// Arrays of an exact length. serde's `[T; N]` takes the first N elements of
/// a longer TOML array and drops the rest, so `gravity = [0, -9.8, 1]` would
/// lose its third element without a word; these refuse any other length.
mod exact {
    use serde::{de::Error, Deserialize, Deserializer};
    use std::fmt;

    struct Len(usize);
    impl serde::de::Expected for Len {
        fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
            write!(f, "an array of exactly {} elements (mmpm scenes are 2D: a vector is [x, y])", self.0)
        }
    }

    pub fn array<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(d: D) -> Result<[T; N], D::Error> {
        let v: Vec<T> = Vec::deserialize(d)?;
        let n = v.len();
        v.try_into().map_err(|_| D::Error::invalid_length(n, &Len(N)))
    }

    pub fn option<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error> {
        array(d).map(Some)
    }

    /// Polygon vertices (the only list of points).
    pub fn rows<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(d: D) -> Result<Vec<[T; N]>, D::Error> {
        let v: Vec<Vec<T>> = Vec::deserialize(d)?;
        v.into_iter()
            .enumerate()
            .map(|(k, row)| {
                let n = row.len();
                row.try_into().map_err(|_| {
                    D::Error::custom(format!(
                        "polygon vertex {k} has {n} values, expected exactly {N} (mmpm scenes are 2D: a point is [x, y])"
                    ))
                })
            })
            .collect()
    }
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawScene {
    pub run: RawRun,
    pub grid: RawGrid,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub material: Vec<RawMaterial>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub body: Vec<RawBody>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pack: Vec<RawPack>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub multimaterial: Option<RawMultimaterial>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub contact: Vec<RawContact>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub output: Option<RawOutput>,
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawRun {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end_time: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub output_interval: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cfl: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shape: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flip: Option<f64>,
    #[serde(default, deserialize_with = "exact::option", skip_serializing_if = "Option::is_none")]
    pub gravity: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity_ramp: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<i64>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum ScalarOrPair {
    Scalar(f64),
    Pair([f64; 2]),
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawGrid {
    #[serde(default, deserialize_with = "exact::option", skip_serializing_if = "Option::is_none")]
    pub origin: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "exact::option", skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cell: Option<ScalarOrPair>,
    #[serde(default, deserialize_with = "exact::option", skip_serializing_if = "Option::is_none")]
    pub cells: Option<[i64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thickness: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bc: Option<RawBc>,
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawBc {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub left: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub right: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bottom: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub top: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum RawVelocity {
    /// Lengths are checked in validation, so a short row names its key.
    Constant(Vec<f64>),
    Table {
        table: Vec<Vec<f64>>,
    },
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawMaterial {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    #[serde(rename = "E")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub e: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nu: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rho: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity: Option<RawVelocity>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub yield_stress: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hardening: Option<RawHardening>,
}

/// `hardening = H` (linear modulus, Pa) or `hardening = { K = .., n = .. }`
/// (σ_y0 (1 + K ε̄)^n).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum RawHardening {
    Linear(f64),
    Power {
        #[serde(rename = "K")]
        k: f64,
        n: f64,
    },
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawBody {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shape: Option<RawShape>,
    #[serde(default, deserialize_with = "exact::option", skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_sine: Option<RawSine>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particles_per_cell: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lattice: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

/// `[[pack]]`: disks placed at random in a region.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawPack {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub region: Option<RawShape>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<RawRadius>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub count: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fraction: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<i64>,
    #[serde(default, deserialize_with = "exact::option", skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particles_per_cell: Option<i64>,
}

/// `radius = r` or `radius = [min, max]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum RawRadius {
    One(f64),
    Range(Vec<f64>),
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawSine {
    #[serde(deserialize_with = "exact::array")]
    pub amplitude: [f64; 2],
    #[serde(deserialize_with = "exact::array")]
    pub direction: [f64; 2],
    pub wavelength: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "lowercase")]
pub enum RawShape {
    Rect {
        #[serde(deserialize_with = "exact::array")]
        min: [f64; 2],
        #[serde(deserialize_with = "exact::array")]
        max: [f64; 2],
        angle: Option<f64>,
    },
    Disk {
        #[serde(deserialize_with = "exact::array")]
        center: [f64; 2],
        radius: f64,
    },
    Ellipse {
        #[serde(deserialize_with = "exact::array")]
        center: [f64; 2],
        #[serde(deserialize_with = "exact::array")]
        radii: [f64; 2],
        angle: Option<f64>,
    },
    Polygon(#[serde(deserialize_with = "exact::rows")] Vec<[f64; 2]>),
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum NormalsValue {
    Name(String),
    Number(i64),
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawMultimaterial {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vmin: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dcheck: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normals: Option<NormalsValue>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rigid_bias: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rigid_normals: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_position: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fields: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slots: Option<NormalsValue>,
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawContact {
    #[serde(default, deserialize_with = "exact::option", skip_serializing_if = "Option::is_none")]
    pub materials: Option<[String; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub law: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub static_friction: Option<f64>,
    #[serde(default, deserialize_with = "exact::option", skip_serializing_if = "Option::is_none")]
    pub normal: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dn_tension: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dn_compression: Option<f64>,
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub snapshots: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub color: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub width: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vtk: Option<bool>,
    /// Seconds between snapshots (PNG, VTK); default: every output.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interval: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub body_history: Option<bool>,
}
