//! `update_stress`: deformation gradient and stress from the grid velocity
//! gradient ∇v = Σ v_i ⊗ G_ip, over a fraction of the step.

use super::grid::node_velocity;
use super::CpuSolver;
use crate::model::{cell, particle_group, MaterialGpu, NodeSlots, Params, Particle, PlasticState, KIND_PLASTIC, KIND_RIGID};
use crate::physics::materials::{advance_disp_grad, mean_dilatation, mean_dilatation_stress, stress, update_plastic};
use crate::physics::shape::{with_stencil_size, GridFrame, StencilN};
use rayon::prelude::*;

/// L = Σ v_i ⊗ ∇N_i of the particle's field (of `group`), row major.
#[inline(always)]
pub(crate) fn velocity_gradient<const N: usize>(params: &Params, nodes: &[f32], slots: &NodeSlots, st: &StencilN<N>, field: u32, group: usize) -> [f32; 4] {
    let nf = params.n_slots as usize;
    let stride = params.node_stride as usize;
    let mut l = [0.0f32; 4];
    st.for_each_ij(params, |n, i, j, _w, gx, gy| {
        let Some(slot) = slots.slot(n, field, group) else {
            return;
        };
        let v = node_velocity(params, &nodes[(n * nf + slot) * stride..][..stride], i, j);
        l[0] += v[0] * gx;
        l[1] += v[0] * gy;
        l[2] += v[1] * gx;
        l[3] += v[1] * gy;
    });
    l
}

/// Offset of the (cell, group) sums of particle `p` (of `group`, one of
/// `ng`) in the cell buffer.
#[inline(always)]
pub(crate) fn cell_offset(frame: &GridFrame, p: &Particle, ng: usize, group: usize) -> usize {
    let [i, j] = frame.cell(p);
    ((j * frame.nx + i) * ng + group) * cell::STRIDE
}

/// The stress a particle spreads as internal force: its own, or for a plastic
/// particle (`plastic`: the scene has a plastic material) the one whose
/// in-plane mean is its cell's (`mean_dilatation_stress`, the `cell_stress`
/// sums). The WGSL twin is `force_stress` in p2g.wgsl.
#[inline(always)]
pub(crate) fn force_stress(plastic: bool, materials: &[MaterialGpu], frame: &GridFrame, cells: &[f32], p: &Particle, ng: usize, group: usize) -> [f32; 4] {
    if plastic && materials[p.material as usize].kind == KIND_PLASTIC {
        let c = &cells[cell_offset(frame, p, ng, group)..][..cell::STRIDE];
        mean_dilatation_stress(p.stress, cell_mean(c[cell::STRESS], c[cell::STRESS_VOL], 0.5 * (p.stress[0] + p.stress[1])))
    } else {
        p.stress
    }
}

/// The mean of a cell's sums (volume-weighted); `own` where the cell has none.
#[inline(always)]
pub(crate) fn cell_mean(sum: f32, vol: f32, own: f32) -> f32 {
    if vol > 0.0 {
        sum / vol
    } else {
        own
    }
}

impl CpuSolver {
    pub fn update_stress(&mut self, fraction: f32) {
        with_stencil_size!(self.model.config.shape, N => self.update_stress_n::<N>(fraction))
    }

    fn update_stress_n<const N: usize>(&mut self, fraction: f32) {
        let params = self.model.params;
        let frame = GridFrame::new(&params);
        let ng = params.n_groups as usize;
        let dt = self.step_params.dt * fraction;
        let nodes = &self.nodes;
        let cells = &self.cells;
        let materials = &self.model.materials;
        let slots = NodeSlots::new(&params, &self.tags);
        let update = |p: &mut Particle, plastic: Option<&mut PlasticState>| {
            let mat = &materials[p.material as usize];
            if mat.kind == KIND_RIGID {
                return;
            }
            let Some(st) = frame.stencil::<N>(p) else {
                return;
            };
            let group = particle_group(&params, materials, p);
            let l = velocity_gradient(&params, nodes, &slots, &st, p.field, group);
            match plastic {
                Some(state) if mat.kind == KIND_PLASTIC => {
                    let c = &cells[cell_offset(&frame, p, ng, group)..][..cell::STRIDE];
                    let l = mean_dilatation(l, cell_mean(c[cell::DIL], c[cell::DIL_VOL], l[0] + l[3]));
                    p.disp_grad = advance_disp_grad(p.disp_grad, l, dt);
                    let (s, sigma) = update_plastic(mat, *state, l, dt, p.disp_grad);
                    *state = s;
                    p.stress = sigma;
                }
                _ => {
                    p.disp_grad = advance_disp_grad(p.disp_grad, l, dt);
                    p.stress = stress(mat, p.disp_grad);
                }
            }
        };
        if self.plastic.is_empty() {
            self.particles.par_iter_mut().for_each(|p| update(p, None));
        } else {
            self.particles
                .par_iter_mut()
                .zip(self.plastic.par_iter_mut())
                .for_each(|(p, s)| update(p, Some(s)));
        }
    }
}
