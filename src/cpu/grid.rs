//! Node stages: `reset_grid`, `update_momenta`, `grid_bc`, and the velocity
//! boundary conditions that the stress update reads through.

use super::CpuSolver;
use crate::model::{node, Params, BC_FIXED, BC_FREE, BC_SLIP};
use rayon::prelude::*;

/// Which velocity components a node's boundary conditions hold at zero:
/// (x held, y held). Walls sit on the first and last real node rows; the ghost
/// layer beyond them is held the same way.
#[inline(always)]
pub fn bc_mask(params: &Params, node_index: usize) -> (bool, bool) {
    let nx = params.nodes_x as usize;
    bc_mask_ij(params, (node_index % nx) as i64 - 1, (node_index / nx) as i64 - 1)
}

/// `bc_mask` for a node given by its grid indices (ghost layer at −1).
#[inline(always)]
pub fn bc_mask_ij(params: &Params, i: i64, j: i64) -> (bool, bool) {
    if i > 0 && j > 0 && i < params.cells_x as i64 && j < params.cells_y as i64 {
        return (false, false);
    }
    let (mut hx, mut hy) = (false, false);
    let mut apply = |bc: u32, normal_is_x: bool| match bc {
        BC_FIXED => {
            hx = true;
            hy = true;
        }
        BC_SLIP => {
            if normal_is_x {
                hx = true
            } else {
                hy = true
            }
        }
        BC_FREE => {}
        _ => {}
    };
    if i <= 0 {
        apply(params.bc_left, true);
    }
    if i >= params.cells_x as i64 {
        apply(params.bc_right, true);
    }
    if j <= 0 {
        apply(params.bc_bottom, false);
    }
    if j >= params.cells_y as i64 {
        apply(params.bc_top, false);
    }
    (hx, hy)
}

/// Velocity of one (field, node) with the boundary conditions applied; zero on
/// nodes without mass.
#[inline(always)]
pub fn node_velocity(params: &Params, q: &[f32], i: i64, j: i64) -> [f32; 2] {
    let m = q[node::MASS];
    if !(m > params.mass_floor) {
        return [0.0, 0.0];
    }
    let (hx, hy) = bc_mask_ij(params, i, j);
    [if hx { 0.0 } else { q[node::PX] / m }, if hy { 0.0 } else { q[node::PY] / m }]
}

impl CpuSolver {
    pub fn reset_grid(&mut self) {
        self.nodes.par_iter_mut().for_each(|x| *x = 0.0);
    }

    pub fn update_momenta(&mut self) {
        let stride = self.model.params.node_stride as usize;
        let dt = self.step_params.dt;
        let g = [self.step_params.gravity_x, self.step_params.gravity_y];
        let fv = self.step_params.field_velocity;
        let nf = self.model.params.n_fields as usize;
        self.nodes.par_chunks_mut(stride * nf).for_each(|fields| {
            for (f, q) in fields.chunks_mut(stride).enumerate() {
                let m = q[node::MASS];
                if m == 0.0 {
                    continue;
                }
                if fv[f][2] != 0.0 {
                    // Rigid fields move as prescribed; their "mass" is volume.
                    q[node::PX] = m * fv[f][0];
                    q[node::PY] = m * fv[f][1];
                    q[node::FX] = 0.0;
                    q[node::FY] = 0.0;
                    continue;
                }
                q[node::FX] += m * g[0];
                q[node::FY] += m * g[1];
                q[node::PX] += q[node::FX] * dt;
                q[node::PY] += q[node::FY] * dt;
            }
        });
    }

    pub fn grid_bc(&mut self) {
        let params = self.model.params;
        let stride = params.node_stride as usize;
        let nf = params.n_fields as usize;
        let dt = self.step_params.dt;
        let fv = self.step_params.field_velocity;
        self.nodes.par_chunks_mut(stride * nf).enumerate().for_each(|(n, fields)| {
            let (hx, hy) = bc_mask(&params, n);
            if !(hx || hy) {
                return;
            }
            for (f, q) in fields.chunks_mut(stride).enumerate() {
                if fv[f][2] != 0.0 {
                    continue;
                }
                // Zero the held momentum and give the force that change, so the
                // FLIP update sees the same acceleration the grid did.
                if hx {
                    q[node::FX] -= q[node::PX] / dt;
                    q[node::PX] = 0.0;
                }
                if hy {
                    q[node::FY] -= q[node::PY] / dt;
                    q[node::PY] = 0.0;
                }
            }
        });
    }
}
