//! Grid → particle gather: velocities (FLIP/PIC blend) and positions.

use super::CpuSolver;
use crate::model::{node, KIND_RIGID};
use crate::physics::shape::stencil;
use rayon::prelude::*;

impl CpuSolver {
    pub fn g2p(&mut self) {
        let params = self.model.params;
        let shape = self.model.config.shape;
        let nf = params.n_fields as usize;
        let stride = params.node_stride as usize;
        let dt = self.step_params.dt;
        let flip = params.flip;
        let fv = self.step_params.field_velocity;
        let nodes = &self.nodes;
        let materials = &self.model.materials;
        let lo = [params.origin_x, params.origin_y];
        let hi = [lo[0] + params.cell_x * params.cells_x as f32, lo[1] + params.cell_y * params.cells_y as f32];
        let reach = [params.cell_x, params.cell_y];
        let outside = self
            .particles
            .par_iter_mut()
            .enumerate()
            .map(|(pi, p)| {
                if materials[p.material as usize].kind == KIND_RIGID {
                    let v = fv[p.field as usize];
                    p.v = [v[0], v[1]];
                    p.u[0] += dt * v[0];
                    p.u[1] += dt * v[1];
                } else if let Some(st) = stencil(shape, &params, p) {
                    let (mut a, mut vn) = ([0.0f32; 2], [0.0f32; 2]);
                    st.for_each(&params, |n, w, _, _| {
                        let q = &nodes[(n * nf + p.field as usize) * stride..][..stride];
                        let m = q[node::MASS];
                        if m > params.mass_floor {
                            let wm = w / m;
                            a[0] += wm * q[node::FX];
                            a[1] += wm * q[node::FY];
                            vn[0] += wm * q[node::PX];
                            vn[1] += wm * q[node::PY];
                        }
                    });
                    for k in 0..2 {
                        p.v[k] = flip * (p.v[k] + dt * a[k]) + (1.0 - flip) * vn[k];
                        p.u[k] += dt * vn[k];
                    }
                }
                if particle_ok(p, lo, hi, dt, reach) {
                    usize::MAX
                } else {
                    pi
                }
            })
            .min()
            .unwrap_or(usize::MAX);
        if outside != usize::MAX && self.fault.is_none() {
            self.fault = Some(outside as u32);
        }
    }
}

/// Inside the grid, finite, not inverted, and not moving more than a cell
/// (`reach`) per step of `dt` in either direction (faster, a body skips nodes
/// and its contact goes unseen: a fast impact); the first particle that fails
/// stops the run (the host names it and the likely cause).
#[inline(always)]
pub fn particle_ok(p: &crate::model::Particle, lo: [f32; 2], hi: [f32; 2], dt: f32, reach: [f32; 2]) -> bool {
    let j = crate::physics::materials::jacobian(p.disp_grad);
    let x = p.position();
    (0..2).all(|k| x[k] >= lo[k] && x[k] <= hi[k] && (p.v[k] * dt).abs() <= reach[k]) && p.v.iter().chain(&p.stress).all(|v| v.is_finite()) && j > 0.0
}
