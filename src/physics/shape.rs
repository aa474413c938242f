//! Shape functions and their gradients at a particle (linear and uGIMP), the
//! same arithmetic as `stencil` in shaders/common.wgsl.

use crate::model::{Params, Particle};
use crate::scene::ShapeFunction;

/// The nodes a particle touches, `N` × `N` from grid index `base` (ghost layer
/// included, so index 0 is the node left of the origin), with 1D weights and
/// their derivatives per direction. `N` is the shape function: 2 linear, 3 uGIMP
/// (see [`stencil_n`]); a constant so that the hot loops unroll.
#[derive(Debug, Clone, Copy)]
pub struct StencilN<const N: usize> {
    pub base: [i32; 2],
    pub w: [[f32; N]; 2],
    pub dw: [[f32; N]; 2],
}

impl<const N: usize> StencilN<N> {
    /// Like `for_each`, also passing the node's grid indices (i, j), ghost
    /// layer at −1, so callers need no division to find a node's position.
    #[inline(always)]
    pub fn for_each_ij(&self, params: &Params, mut f: impl FnMut(usize, i64, i64, f32, f32, f32)) {
        let nx = params.nodes_x as usize;
        for b in 0..N {
            let jj = self.base[1] as usize + b;
            let row = jj * nx;
            for a in 0..N {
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
        for b in 0..N {
            let row = (self.base[1] as usize + b) * nx;
            for a in 0..N {
                let node = row + self.base[0] as usize + a;
                let s = self.w[0][a] * self.w[1][b];
                f(node, s, self.dw[0][a] * self.w[1][b], self.w[0][a] * self.dw[1][b]);
            }
        }
    }
}

/// A stencil of either shape, for the code off the hot path (outputs).
#[derive(Debug, Clone, Copy)]
pub struct Stencil {
    pub base: [i32; 2],
    pub n: usize,
    pub w: [[f32; 3]; 2],
    pub dw: [[f32; 3]; 2],
}

impl Stencil {
    /// Linear node index and (S, ∂S/∂x, ∂S/∂y) for each touched node.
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

impl<const N: usize> From<StencilN<N>> for Stencil {
    fn from(st: StencilN<N>) -> Stencil {
        let mut out = Stencil {
            base: st.base,
            n: N,
            w: [[0.0; 3]; 2],
            dw: [[0.0; 3]; 2],
        };
        for k in 0..2 {
            out.w[k][..N].copy_from_slice(&st.w[k]);
            out.dw[k][..N].copy_from_slice(&st.dw[k]);
        }
        out
    }
}

/// Run `$body` with the const `$n` set to the stencil size of `$shape`
/// (2 linear, 3 uGIMP): how a stage picks its unrolled loops once per pass.
macro_rules! with_stencil_size {
    ($shape:expr, $n:ident => $body:expr) => {
        match $shape {
            $crate::scene::ShapeFunction::Linear => {
                const $n: usize = 2;
                $body
            }
            $crate::scene::ShapeFunction::Ugimp => {
                const $n: usize = 3;
                $body
            }
        }
    };
}
pub(crate) use with_stencil_size;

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

/// The stencil of the shape `N` names (2 linear, 3 uGIMP) at a particle;
/// `None` when the particle is outside the region the ghost layer covers.
#[inline(always)]
pub fn stencil_n<const N: usize>(params: &Params, p: &Particle) -> Option<StencilN<N>> {
    let origin = [params.origin_x, params.origin_y];
    let h = [params.cell_x, params.cell_y];
    let cells = [params.cells_x as f32, params.cells_y as f32];
    let mut st = StencilN::<N> {
        base: [0; 2],
        w: [[0.0; N]; 2],
        dw: [[0.0; N]; 2],
    };
    let x = p.position();
    for k in 0..2 {
        let xi = (x[k] - origin[k]) / h[k];
        if !(xi >= -0.5 && xi < cells[k] + 0.5) {
            return None;
        }
        if N == 2 {
            let i = floor(xi);
            let fr = xi - i;
            // +1: node index 0 is the ghost node left of the origin.
            st.base[k] = i as i32 + 1;
            st.w[k][0] = 1.0 - fr;
            st.w[k][1] = fr;
            st.dw[k][0] = -1.0 / h[k];
            st.dw[k][1] = 1.0 / h[k];
        } else {
            let i = floor(xi + 0.5) - 1.0;
            st.base[k] = i as i32 + 1;
            let lam = p.half[k] / h[k];
            let inv_lam = h[k] / p.half[k];
            let inv_h = 1.0 / h[k];
            for a in 0..N {
                let (w, dw) = ugimp_1d(xi - (i + a as f32), lam, inv_lam, inv_h);
                st.w[k][a] = w;
                st.dw[k][a] = dw;
            }
        }
    }
    Some(st)
}

/// `stencil_n` for a shape chosen at run time.
pub fn stencil(shape: ShapeFunction, params: &Params, p: &Particle) -> Option<Stencil> {
    match shape {
        ShapeFunction::Linear => stencil_n::<2>(params, p).map(Stencil::from),
        ShapeFunction::Ugimp => stencil_n::<3>(params, p).map(Stencil::from),
    }
}

/// uGIMP weight and derivative of a node at `xi` cells from the particle
/// (particle minus node), for a particle half-width of `lam` cells (λ ≤ 1/2),
/// `inv_lam` = 1/λ and `inv_h` = 1/h. All three pieces are computed and one is
/// selected, so the stencil loop has no data-dependent branches.
#[inline(always)]
pub fn ugimp_1d(xi: f32, lam: f32, inv_lam: f32, inv_h: f32) -> (f32, f32) {
    let ar = xi.abs();
    let sg = if xi < 0.0 { -1.0 } else { 1.0 };
    let inner = (1.0 - (xi * xi + lam * lam) * (0.5 * inv_lam), -xi * inv_lam * inv_h);
    let mid = (1.0 - ar, -sg * inv_h);
    let d = 1.0 + lam - ar;
    let outer = (d * d * (0.25 * inv_lam), -sg * d * (0.5 * inv_lam) * inv_h);
    if ar < lam {
        inner
    } else if ar <= 1.0 - lam {
        mid
    } else if ar < 1.0 + lam {
        outer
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
                    let lam = lp / h;
                    let (w, dw) = ugimp_1d(xi - (i + a as f32), lam, 1.0 / lam, 1.0 / h);
                    s += w;
                    ds += dw;
                }
                assert!((s - 1.0).abs() < 1e-5, "sum {s} at x={x} ppc={ppc}");
                assert!(ds.abs() < 1e-3, "grad sum {ds} at x={x} ppc={ppc}");
            }
        }
    }
}
