//! `update_stress`: deformation gradient and stress from the grid velocity
//! gradient ∇v = Σ v_i ⊗ G_ip, over a fraction of the step.

use super::grid::node_velocity;
use super::CpuSolver;
use crate::model::KIND_RIGID;
use crate::physics::materials::stress;
use crate::physics::shape::stencil;
use rayon::prelude::*;

impl CpuSolver {
    pub fn update_stress(&mut self, fraction: f32) {
        let params = self.model.params;
        let shape = self.model.config.shape;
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
            let Some(st) = stencil(shape, &params, p) else {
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
            // F ← (I + Δt L) F, written for H = F − I: H ← H + A + A H with A = Δt L.
            let h = p.disp_grad;
            let a = [dt * l[0], dt * l[1], dt * l[2], dt * l[3]];
            p.disp_grad = [
                h[0] + a[0] + (a[0] * h[0] + a[1] * h[2]),
                h[1] + a[1] + (a[0] * h[1] + a[1] * h[3]),
                h[2] + a[2] + (a[2] * h[0] + a[3] * h[2]),
                h[3] + a[3] + (a[2] * h[1] + a[3] * h[3]),
            ];
            p.stress = stress(mat, p.disp_grad);
        });
    }
}
