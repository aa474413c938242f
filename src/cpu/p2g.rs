//! Particle → grid scatters: `p2g` (mass, momentum, contact quantities, and the
//! internal force for USL methods) and `grid_forces` (internal force alone).

use super::grid::Region;
use super::CpuSolver;
use crate::model::{node, Particle, KIND_RIGID};
use crate::physics::materials::jacobian;
use crate::physics::shape::stencil;
use rayon::prelude::*;

impl CpuSolver {
    /// Each thread scatters a fixed slice of particles into its own copy of the
    /// grid, then the copies are summed node by node in thread order, so the
    /// result is the same for a given thread count. Each copy is zero outside
    /// the box its last scatter touched, so only that box is cleared and summed.
    fn scatter(&mut self, add: impl Fn(&Particle, &mut [f32], &mut Region) + Sync) {
        let (nx, len) = (self.model.params.nodes_x as usize, self.node_len());
        let n_threads = self.scratch.len();
        let chunk = self.particles.len().div_ceil(n_threads).max(1);
        let particles = &self.particles;
        self.scratch
            .par_iter_mut()
            .zip(self.dirty.par_iter_mut())
            .enumerate()
            .for_each(|(t, (buf, dirty))| {
                dirty.zero(buf, nx, len);
                let mut region = Region::EMPTY;
                let lo = (t * chunk).min(particles.len());
                let hi = ((t + 1) * chunk).min(particles.len());
                for p in &particles[lo..hi] {
                    add(p, buf, &mut region);
                }
                *dirty = region;
            });
        let touched = self.dirty.iter().fold(Region::EMPTY, |a, &b| a.union(b));
        let scratch = &self.scratch;
        touched.rows(&mut self.nodes, nx, len).for_each(|(first, out)| {
            let base = first * len;
            for (k, o) in out.iter_mut().enumerate() {
                let mut s = *o;
                for buf in scratch {
                    s += buf[base + k];
                }
                *o = s;
            }
        });
        self.active = self.active.union(touched);
    }

    pub fn p2g(&mut self, forces: bool) {
        let params = self.model.params;
        let shape = self.model.config.shape;
        let nf = params.n_fields as usize;
        let stride = params.node_stride as usize;
        let contact = self.model.config.contact;
        let position_vector = contact.is_some_and(|c| c.contact_position.is_some());
        let sc = self.model.config.scatter;
        let materials = self.model.materials.clone();
        let rigid_v = self.step_params.field_velocity;
        self.scatter(move |p, buf, region| {
            let Some(st) = stencil(shape, &params, p) else {
                return;
            };
            region.add(&st);
            let mat = &materials[p.material as usize];
            let rigid = mat.kind == KIND_RIGID;
            let vol = jacobian(p.disp_grad) * p.vol0;
            // A rigid particle carries its volume as mass and moves at the field's velocity.
            let (m, v) = if rigid {
                let fv = rigid_v[p.field as usize];
                (p.vol0, [fv[0], fv[1]])
            } else {
                (p.mass, p.v)
            };
            let c = if position_vector { p.position() } else { p.u };
            let s = p.stress;
            st.for_each(&params, |n, w, gx, gy| {
                let o = (n * nf + p.field as usize) * stride;
                let q = &mut buf[o..o + stride];
                let wm = w * m;
                q[node::MASS] += wm;
                q[node::PX] += wm * v[0];
                q[node::PY] += wm * v[1];
                if forces && !rigid {
                    q[node::FX] -= vol * (s[0] * gx + s[2] * gy);
                    q[node::FY] -= vol * (s[2] * gx + s[1] * gy);
                }
                if sc.volume {
                    q[node::VOL] += w * vol;
                }
                if sc.gradient {
                    q[node::GX] += gx * vol;
                    q[node::GY] += gy * vol;
                }
                if sc.vector {
                    q[node::CX] += wm * c[0];
                    q[node::CY] += wm * c[1];
                }
            });
        });
    }

    pub fn grid_forces(&mut self) {
        let params = self.model.params;
        let shape = self.model.config.shape;
        let nf = params.n_fields as usize;
        let stride = params.node_stride as usize;
        let materials = self.model.materials.clone();
        // The scatter zeroes its buffers and adds into the grid: keep the grid.
        self.scatter(move |p, buf, region| {
            if materials[p.material as usize].kind == KIND_RIGID {
                return;
            }
            let Some(st) = stencil(shape, &params, p) else {
                return;
            };
            region.add(&st);
            let vol = jacobian(p.disp_grad) * p.vol0;
            let s = p.stress;
            st.for_each(&params, |n, _w, gx, gy| {
                let o = (n * nf + p.field as usize) * stride;
                buf[o + node::FX] -= vol * (s[0] * gx + s[2] * gy);
                buf[o + node::FY] -= vol * (s[2] * gx + s[1] * gy);
            });
        });
    }
}
