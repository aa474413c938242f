//! `update_stress`: deformation gradient and stress from the grid velocity
//! gradient ∇v = Σ v_i ⊗ G_ip, over a fraction of the step.

use super::grid::node_velocity;
use super::CpuSolver;
use crate::model::KIND_RIGID;
use crate::physics::materials::{advance_disp_grad, stress};
use crate::physics::shape::{with_stencil_size, GridFrame};
use rayon::prelude::*;

impl CpuSolver {
    pub fn update_stress(&mut self, fraction: f32) {
        with_stencil_size!(self.model.config.shape, N => self.update_stress_n::<N>(fraction))
    }

    fn update_stress_n<const N: usize>(&mut self, fraction: f32) {
        let params = self.model.params;
        let frame = GridFrame::new(&params);
        let nf = params.n_fields as usize;
        let stride = params.node_stride as usize;
        let dt = self.step_params.dt * fraction;
        let nodes = &self.nodes;
        let materials = &self.model.materials;
        self.particles.par_iter_mut().for_each(|p| {
            let mat = &materials[p.material as usize];
            if mat.kind == KIND_RIGID {
                return;
            }
            let Some(st) = frame.stencil::<N>(p) else {
                return;
            };
            let mut l = [0.0f32; 4];
            st.for_each_ij(&params, |n, i, j, _w, gx, gy| {
                let v = node_velocity(&params, &nodes[(n * nf + p.field as usize) * stride..][..stride], i, j);
                l[0] += v[0] * gx;
                l[1] += v[0] * gy;
                l[2] += v[1] * gx;
                l[3] += v[1] * gy;
            });
            p.disp_grad = advance_disp_grad(p.disp_grad, l, dt);
            p.stress = stress(mat, p.disp_grad);
        });
    }
}
