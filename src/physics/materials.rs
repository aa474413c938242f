//! Constitutive laws (plane strain), the same formulas as shaders/stress.wgsl.
//! Every law takes the displacement gradient H = F − I.

use crate::model::{MaterialGpu, KIND_LINEAR, KIND_NEO_HOOKEAN};

/// ln(1 + x), accurate for small x: with u = 1 + x rounded, ln(u)·x/(u − 1)
/// cancels the rounding of u (WGSL has no log1p, so both paths use this form).
#[inline(always)]
pub fn ln_1p(x: f32) -> f32 {
    let u = 1.0 + x;
    if u == 1.0 {
        x
    } else {
        u.ln() * x / (u - 1.0)
    }
}

/// J − 1 = det(I + H) − 1, exact in the small terms.
#[inline(always)]
pub fn jacobian_minus_one(h: [f32; 4]) -> f32 {
    (h[0] + h[3]) + (h[0] * h[3] - h[1] * h[2])
}

#[inline(always)]
pub fn jacobian(h: [f32; 4]) -> f32 {
    1.0 + jacobian_minus_one(h)
}

/// F ← (I + Δt L) F for the velocity gradient `l` (row major), written for
/// H = F − I: H ← H + A + A H with A = Δt L.
#[inline(always)]
pub fn advance_disp_grad(h: [f32; 4], l: [f32; 4], dt: f32) -> [f32; 4] {
    let a = [dt * l[0], dt * l[1], dt * l[2], dt * l[3]];
    [
        h[0] + a[0] + (a[0] * h[0] + a[1] * h[2]),
        h[1] + a[1] + (a[0] * h[1] + a[1] * h[3]),
        h[2] + a[2] + (a[2] * h[0] + a[3] * h[2]),
        h[3] + a[3] + (a[2] * h[1] + a[3] * h[3]),
    ]
}

/// Cauchy stress [xx, yy, xy, zz] from H = F − I, row major [Hxx, Hxy, Hyx, Hyy].
#[inline(always)]
pub fn stress(m: &MaterialGpu, h: [f32; 4]) -> [f32; 4] {
    match m.kind {
        KIND_NEO_HOOKEAN => {
            // σ = μ/J (B − I) + λ ln J / J · I, with B − I = H + Hᵀ + H Hᵀ.
            let jm1 = jacobian_minus_one(h);
            let j = 1.0 + jm1;
            let bxx = 2.0 * h[0] + (h[0] * h[0] + h[1] * h[1]);
            let byy = 2.0 * h[3] + (h[2] * h[2] + h[3] * h[3]);
            let bxy = h[1] + h[2] + (h[0] * h[2] + h[1] * h[3]);
            let a = m.mu / j;
            let p = m.lambda * ln_1p(jm1) / j;
            [a * bxx + p, a * byy + p, a * bxy, p]
        }
        KIND_LINEAR => {
            let (exx, eyy, exy) = (h[0], h[3], 0.5 * (h[1] + h[2]));
            let tr = exx + eyy;
            [
                m.lambda * tr + 2.0 * m.mu * exx,
                m.lambda * tr + 2.0 * m.mu * eyy,
                2.0 * m.mu * exy,
                m.lambda * tr,
            ]
        }
        _ => [0.0; 4],
    }
}

/// Strain energy per unit initial volume.
pub fn strain_energy_density(m: &MaterialGpu, h: [f32; 4]) -> f64 {
    let h = h.map(|x| x as f64);
    let (lambda, mu) = (m.lambda as f64, m.mu as f64);
    match m.kind {
        KIND_NEO_HOOKEAN => {
            let jm1 = (h[0] + h[3]) + (h[0] * h[3] - h[1] * h[2]);
            // I1 − 3 = tr(B) − 3 = 2 tr H + |H|², from H directly.
            let i1m3 = 2.0 * (h[0] + h[3]) + h.iter().map(|x| x * x).sum::<f64>();
            let lnj = jm1.ln_1p();
            0.5 * mu * i1m3 - mu * lnj + 0.5 * lambda * lnj * lnj
        }
        KIND_LINEAR => {
            let (exx, eyy, exy) = (h[0], h[3], 0.5 * (h[1] + h[2]));
            let tr = exx + eyy;
            0.5 * lambda * tr * tr + mu * (exx * exx + eyy * eyy + 2.0 * exy * exy)
        }
        _ => 0.0,
    }
}
