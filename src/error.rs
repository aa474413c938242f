//! How a run fails: the errors both paths return, as types (the CLI formats them).

use crate::model::{Model, Particle};

#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    #[error("the run became unstable between steps {from} and {to}: particle {particle} (material '{material}') {what}\n  likely cause: {cause}")]
    Unstable {
        from: u64,
        to: u64,
        particle: u32,
        material: String,
        what: String,
        cause: String,
    },
    #[error("GPU error: {0}")]
    Gpu(#[from] GpuError),
}

impl SolverError {
    /// Name what went wrong with the first bad particle and the likely cause.
    pub fn fault(model: &Model, from: u64, to: u64, index: u32, p: &Particle) -> SolverError {
        let material = model.scene.materials.get(p.material as usize).map_or("?".into(), |m| m.name.clone());
        let j = crate::physics::materials::jacobian(p.disp_grad);
        let x = p.position();
        let finite = x.iter().chain(&p.v).chain(&p.stress).all(|v| v.is_finite());
        let (what, cause) = if !finite {
            (
                format!("has non-finite values (x = {:?}, v = {:?}, stress = {:?})", x, p.v, p.stress),
                "a time step too large for the material (lower run.cfl), or a stiff contact or interface".to_string(),
            )
        } else if !(j > 0.0) {
            (
                format!("is inverted (det F = {j:e})"),
                "an excessive deformation in one step: lower run.cfl or refine the grid".to_string(),
            )
        } else if let Some(k) = (0..2).find(|&k| (p.v[k] as f64 * model.dt).abs() > model.scene.grid.cell[k]) {
            (
                format!(
                    "moves {:.3e} m per step in {} (velocity ({}, {}), dt = {:.3e} s), more than a cell ({:.3e} m)",
                    (p.v[k] as f64 * model.dt).abs(),
                    ["x", "y"][k],
                    p.v[0],
                    p.v[1],
                    model.dt,
                    model.scene.grid.cell[k]
                ),
                "a body or an impact faster than the grid resolves (|v|·dt > h: particles skip nodes and contact goes unseen): \
                 lower the body's velocity, or lower run.cfl (or run.dt) until |v|·dt < h"
                    .to_string(),
            )
        } else {
            (
                format!("left the grid at ({}, {}) with velocity ({}, {})", x[0], x[1], p.v[0], p.v[1]),
                "the body moved out of [grid]: enlarge the grid, add a wall (grid.bc), or shorten end_time".to_string(),
            )
        };
        SolverError::Unstable {
            from,
            to,
            particle: index,
            material,
            what,
            cause,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no GPU adapter found: wanted {wanted}; available: {}", if available.is_empty() { "none (no Vulkan or GL driver answered; install a driver, or Mesa's lavapipe / llvmpipe for a software adapter)".to_string() } else { format!("\n  {}", available.join("\n  ")) })]
    NoAdapter { wanted: String, available: Vec<String> },
    #[error("adapter {adapter} lacks {feature}: {hint}")]
    MissingFeature { adapter: String, feature: String, hint: String },
    #[error("GPU device error: {0}")]
    Device(String),
    #[error("kernel {kernel} failed to build: {message}")]
    Shader { kernel: String, message: String },
    #[error("not supported on the GPU path: {0}")]
    Unsupported(String),
    #[error("bad GPU option: {0}")]
    Options(String),
}
