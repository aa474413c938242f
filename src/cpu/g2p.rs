//! Grid → particle gathers: `g2p` (velocities by the FLIP/PIC blend, and
//! positions) and `stress_g2p` (USL−: the stress update and G2P from one
//! gather, before the particles move).

use super::grid::{slot_weight, stencil_record, NodeBoxRef, RATES};
use super::CpuSolver;
use crate::model::{particle_group, Particle, KIND_RIGID};
use crate::physics::materials::{advance_disp_grad, stress};
use crate::physics::shape::{with_stencil_size, GridFrame};
use glam::{Vec4, Vec4Swizzles};
use rayon::prelude::*;

impl CpuSolver {
    pub fn g2p(&mut self) {
        let sparse = self.model.config.sparse;
        with_stencil_size!(self.model.config.shape, N => if sparse { self.gather::<N, false, true>() } else { self.gather::<N, false, false>() })
    }

    pub fn stress_g2p(&mut self) {
        let sparse = self.model.config.sparse;
        with_stencil_size!(self.model.config.shape, N => if sparse { self.gather::<N, true, true>() } else { self.gather::<N, true, false>() })
    }

    /// G2P, preceded by the stress update over the whole step from the same
    /// node reads when `STRESS` (the nodes hold the updated momenta with the
    /// boundary conditions applied, so p/m is the velocity `update_stress` reads).
    /// Both read the packed node rates (`node_rates`), by tagged slot when
    /// `SPARSE`.
    // The stencil loops index several arrays (weights, gradients, slots) by node.
    #[allow(clippy::needless_range_loop)]
    fn gather<const N: usize, const STRESS: bool, const SPARSE: bool>(&mut self) {
        self.node_rates();
        let params = self.model.params;
        let frame = GridFrame::new(&params);
        let nf = params.n_slots as usize;
        assert!(!SPARSE || self.slots_found, "a gather without the slots of this step's P2G");
        let found = &self.particle_slots;
        let dt = self.step_params.dt;
        let flip = params.flip;
        let fv = self.step_params.field_velocity;
        let materials = &self.model.materials;
        let lo = [params.origin_x, params.origin_y];
        let hi = [lo[0] + params.cell_x * params.cells_x as f32, lo[1] + params.cell_y * params.cells_y as f32];
        let reach = [params.cell_x, params.cell_y];
        let rates = &self.scratch[0];
        let advance = |pi: usize, p: &mut Particle, record: Option<&mut [u32; 2]>| {
            let mat = &materials[p.material as usize];
            let group = particle_group(&params, materials, p);
            if mat.kind == KIND_RIGID {
                let v = fv[group];
                p.v = [v[0], v[1]];
                p.u[0] += dt * v[0];
                p.u[1] += dt * v[1];
            } else if let Some(st) = frame.stencil::<N>(p) {
                let field = p.field as usize;
                // (vn_x, vn_y, a_x, a_y): the node velocities and
                // accelerations weighted by S, in four lanes.
                let (mut va, mut l) = (Vec4::ZERO, Vec4::ZERO);
                let stencil_nodes = if SPARSE {
                    NodeBoxRef::<N, RATES>::slots(rates, st.base, frame.nx, nf)
                } else {
                    NodeBoxRef::<N, RATES>::new(rates, st.base, frame.nx, nf, field)
                };
                // P2G found the slots at these positions.
                let at: &[u8] = if SPARSE { &found[pi * N * N..][..N * N] } else { &[] };
                for b in 0..N {
                    let (wy, dwy) = (st.w[1][b], st.dw[1][b]);
                    for i in 0..N {
                        let r = if SPARSE {
                            // Zero where the node overflowed without the field.
                            let (slot, keep) = slot_weight(at[b * N + i]);
                            Vec4::from_array(*stencil_nodes.get_slot(i, b, slot)) * keep
                        } else {
                            Vec4::from_array(*stencil_nodes.get(i, b))
                        };
                        va += r * (st.w[0][i] * wy);
                        if STRESS {
                            // ∇v: (vx gx, vx gy, vy gx, vy gy).
                            let (gx, gy) = (st.dw[0][i] * wy, st.w[0][i] * dwy);
                            l += r.xxyy() * Vec4::new(gx, gy, gx, gy);
                        }
                    }
                }
                let (va, l) = (va.to_array(), l.to_array());
                let (vn, a) = ([va[0], va[1]], [va[2], va[3]]);
                if STRESS {
                    p.disp_grad = advance_disp_grad(p.disp_grad, l, dt);
                    p.stress = stress(mat, p.disp_grad);
                }
                for k in 0..2 {
                    p.v[k] = flip * (p.v[k] + dt * a[k]) + (1.0 - flip) * vn[k];
                    p.u[k] += dt * vn[k];
                }
            }
            // In the sparse layout the particle's new stencil for the next
            // claim_slots, recorded while the particle is at hand.
            if let Some(r) = record {
                *r = stencil_record::<N>(&frame, p, group);
            }
            if particle_ok(p, lo, hi, dt, reach) {
                usize::MAX
            } else {
                pi
            }
        };
        let outside = if SPARSE {
            let moved = self.particles.par_iter_mut().zip(self.particle_stencils.par_iter_mut()).enumerate();
            moved.map(|(pi, (p, r))| advance(pi, p, Some(r))).min()
        } else {
            self.particles.par_iter_mut().enumerate().map(|(pi, p)| advance(pi, p, None)).min()
        }
        .unwrap_or(usize::MAX);
        self.stencils_recorded = SPARSE;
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
pub fn particle_ok(p: &Particle, lo: [f32; 2], hi: [f32; 2], dt: f32, reach: [f32; 2]) -> bool {
    let j = crate::physics::materials::jacobian(p.disp_grad);
    let x = p.position();
    (0..2).all(|k| x[k] >= lo[k] && x[k] <= hi[k] && (p.v[k] * dt).abs() <= reach[k]) && p.v.iter().chain(&p.stress).all(|v| v.is_finite()) && j > 0.0
}

impl CpuSolver {
    pub fn keep_positions(&mut self) {
        for (k, p) in self.kept_positions.iter_mut().zip(&self.particles) {
            *k = p.u;
        }
    }

    pub fn swap_positions(&mut self) {
        for (k, p) in self.kept_positions.iter_mut().zip(self.particles.iter_mut()) {
            std::mem::swap(k, &mut p.u);
        }
        // The gathers recorded the stencils at the other positions.
        self.stencils_recorded = false;
    }
}
