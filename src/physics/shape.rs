//! Shape functions and their gradients at a particle (linear and uGIMP), the
//! same arithmetic as `stencil` in shaders/common.wgsl.

use crate::model::{Params, Particle};
use crate::scene::ShapeFunction;

/// Nodes a particle touches: `n`×`n` nodes from grid index `base` (ghost layer
/// included, so index 0 is the node left of the origin), with 1D weights and
/// their derivatives per direction.
#[derive(Debug, Clone, Copy)]
pub struct Stencil {
    pub base: [i32; 2],
    pub n: usize,
    pub w: [[f32; 3]; 2],
    pub dw: [[f32; 3]; 2],
}

impl Stencil {
    /// Like `for_each`, also passing the node's grid indices (i, j), ghost
    /// layer at −1, so callers need no division to find a node's position.
    #[inline(always)]
    pub fn for_each_ij(&self, params: &Params, mut f: impl FnMut(usize, i64, i64, f32, f32, f32)) {
        let nx = params.nodes_x as usize;
        for b in 0..self.n {
            let jj = self.base[1] as usize + b;
            let row = jj * nx;
            for a in 0..self.n {
                let ii = self.base[0] as usize + a;
                let s = self.w[0][a] * self.w[1][b];
                f(
                    row + ii,
                    ii as i64 - 1,
                    jj as i64 - 1,
                    s,
                    self.dw[0][a] * self.w[1][b],
                    self.w[0][a] * self.dw[1][b],
                );
            }
        }
    }

    /// Linear node index and (S, ∂S/∂x, ∂S/∂y) for each touched node.
    #[inline(always)]
    pub fn for_each(&self, params: &Params, mut f: impl FnMut(usize, f32, f32, f32)) {
        let nx = params.nodes_x as usize;
        for b in 0..self.n {
            let row = (self.base[1] as usize + b) * nx;
            for a in 0..self.n {
                let node = row + self.base[0] as usize + a;
                let s = self.w[0][a] * self.w[1][b];
                f(node, s, self.dw[0][a] * self.w[1][b], self.w[0][a] * self.dw[1][b]);
            }
        }
    }
}

/// floor for the range stencils use (x ≥ −1): a cast and a fix-up instead of
/// libm's `floorf` call on CPUs without SSE4.1 rounding.
#[inline(always)]
fn floor(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// `None` when the particle is outside the region the ghost layer covers.
#[inline(always)]
pub fn stencil(shape: ShapeFunction, params: &Params, p: &Particle) -> Option<Stencil> {
    let origin = [params.origin_x, params.origin_y];
    let h = [params.cell_x, params.cell_y];
    let cells = [params.cells_x as f32, params.cells_y as f32];
    let mut st = Stencil {
        base: [0; 2],
        n: 0,
        w: [[0.0; 3]; 2],
        dw: [[0.0; 3]; 2],
    };
    let x = p.position();
    for k in 0..2 {
        let xi = (x[k] - origin[k]) / h[k];
        if !(xi >= -0.5 && xi < cells[k] + 0.5) {
            return None;
        }
        match shape {
            ShapeFunction::Linear => {
                let i = floor(xi);
                let fr = xi - i;
                st.n = 2;
                // +1: node index 0 is the ghost node left of the origin.
                st.base[k] = i as i32 + 1;
                st.w[k] = [1.0 - fr, fr, 0.0];
                st.dw[k] = [-1.0 / h[k], 1.0 / h[k], 0.0];
            }
            ShapeFunction::Ugimp => {
                let i = floor(xi + 0.5) - 1.0;
                st.n = 3;
                st.base[k] = i as i32 + 1;
                let lp = p.half[k];
                for a in 0..3 {
                    let r = (xi - (i + a as f32)) * h[k];
                    let (w, dw) = ugimp_1d(r, h[k], lp);
                    st.w[k][a] = w;
                    st.dw[k][a] = dw;
                }
            }
        }
    }
    Some(st)
}

/// uGIMP weight and derivative for particle-minus-node distance `r`, cell `h`,
/// particle half-width `lp` (lp ≤ h/2).
#[inline(always)]
pub fn ugimp_1d(r: f32, h: f32, lp: f32) -> (f32, f32) {
    let ar = r.abs();
    let sg = if r < 0.0 { -1.0 } else { 1.0 };
    if ar < lp {
        (1.0 - (r * r + lp * lp) / (2.0 * h * lp), -r / (h * lp))
    } else if ar <= h - lp {
        (1.0 - ar / h, -sg / h)
    } else if ar < h + lp {
        let d = h + lp - ar;
        (d * d / (4.0 * h * lp), -sg * d / (2.0 * h * lp))
    } else {
        (0.0, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ugimp_partition_of_unity_and_zero_gradient_sum() {
        let h = 0.1f32;
        for ppc in 1..=4 {
            let lp = h / (2.0 * ppc as f32);
            for k in 0..200 {
                let x = 0.05 + k as f32 * 0.00173;
                let xi = x / h;
                let i = (xi + 0.5).floor() - 1.0;
                let (mut s, mut ds) = (0.0f32, 0.0f32);
                for a in 0..3 {
                    let (w, dw) = ugimp_1d((xi - (i + a as f32)) * h, h, lp);
                    s += w;
                    ds += dw;
                }
                assert!((s - 1.0).abs() < 1e-5, "sum {s} at x={x} ppc={ppc}");
                assert!(ds.abs() < 1e-3, "grad sum {ds} at x={x} ppc={ppc}");
            }
        }
    }
}
