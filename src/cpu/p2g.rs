//! Particle → grid scatters: `p2g` (mass, momentum, contact quantities, and the
//! internal force for USL methods) and `grid_forces` (internal force alone).

use super::grid::Region;
use super::CpuSolver;
use crate::model::{node, Particle, KIND_RIGID};
use crate::physics::materials::jacobian;
use crate::physics::shape::{stencil_n, with_stencil_size};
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
        with_stencil_size!(self.model.config.shape, N => self.p2g_n::<N>(forces))
    }

    fn p2g_n<const N: usize>(&mut self, forces: bool) {
        let params = self.model.params;
        let nx = params.nodes_x as usize;
        let nf = params.n_fields as usize;
        let stride = params.node_stride as usize;
        let contact = self.model.config.contact;
        let position_vector = contact.is_some_and(|c| c.contact_position.is_some());
        let sc = self.model.config.scatter;
        let extra = sc.volume || sc.gradient || sc.vector;
        let materials = self.model.materials.clone();
        let rigid_v = self.step_params.field_velocity;
        self.scatter(move |p, buf, region| {
            let Some(st) = stencil_n::<N>(&params, p) else {
                return;
            };
            region.add(st.base, N);
            let rigid = materials[p.material as usize].kind == KIND_RIGID;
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
            let forces = forces && !rigid;
            let field = p.field as usize;
            for b in 0..N {
                let row = (st.base[1] as usize + b) * nx + st.base[0] as usize;
                let (wy, dwy) = (st.w[1][b], st.dw[1][b]);
                for a in 0..N {
                    let (w, gx, gy) = (st.w[0][a] * wy, st.dw[0][a] * wy, st.w[0][a] * dwy);
                    let o = ((row + a) * nf + field) * stride;
                    let (q, rest) = buf[o..o + stride].split_at_mut(node::STRIDE_SINGLE);
                    let wm = w * m;
                    q[node::MASS] += wm;
                    q[node::PX] += wm * v[0];
                    q[node::PY] += wm * v[1];
                    if forces {
                        q[node::FX] -= vol * (s[0] * gx + s[2] * gy);
                        q[node::FY] -= vol * (s[2] * gx + s[1] * gy);
                    }
                    if extra {
                        let e = |k: usize| k - node::STRIDE_SINGLE;
                        if sc.volume {
                            rest[e(node::VOL)] += w * vol;
                        }
                        if sc.gradient {
                            rest[e(node::GX)] += gx * vol;
                            rest[e(node::GY)] += gy * vol;
                        }
                        if sc.vector {
                            rest[e(node::CX)] += wm * c[0];
                            rest[e(node::CY)] += wm * c[1];
                        }
                    }
                }
            }
        });
    }

    pub fn grid_forces(&mut self) {
        with_stencil_size!(self.model.config.shape, N => self.grid_forces_n::<N>())
    }

    fn grid_forces_n<const N: usize>(&mut self) {
        let params = self.model.params;
        let nf = params.n_fields as usize;
        let stride = params.node_stride as usize;
        let materials = self.model.materials.clone();
        // The scatter zeroes its buffers and adds into the grid: keep the grid.
        self.scatter(move |p, buf, region| {
            if materials[p.material as usize].kind == KIND_RIGID {
                return;
            }
            let Some(st) = stencil_n::<N>(&params, p) else {
                return;
            };
            region.add(st.base, N);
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
