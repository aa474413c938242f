//! Constitutive laws (plane strain), the same formulas as shaders/stress.wgsl.

use crate::model::{MaterialGpu, KIND_LINEAR, KIND_NEO_HOOKEAN};

/// Cauchy stress [xx, yy, xy, zz] from the deformation gradient [Fxx, Fxy, Fyx, Fyy].
#[inline(always)]
pub fn stress(m: &MaterialGpu, f: [f32; 4]) -> [f32; 4] {
    match m.kind {
        KIND_NEO_HOOKEAN => {
            let j = f[0] * f[3] - f[1] * f[2];
            let bxx = f[0] * f[0] + f[1] * f[1];
            let byy = f[2] * f[2] + f[3] * f[3];
            let bxy = f[0] * f[2] + f[1] * f[3];
            let lnj = j.ln();
            let a = m.mu / j;
            let p = m.lambda * lnj / j;
            [a * (bxx - 1.0) + p, a * (byy - 1.0) + p, a * bxy, p]
        }
        KIND_LINEAR => {
            let (exx, eyy, exy) = (f[0] - 1.0, f[3] - 1.0, 0.5 * (f[1] + f[2]));
            let tr = exx + eyy;
            [m.lambda * tr + 2.0 * m.mu * exx, m.lambda * tr + 2.0 * m.mu * eyy, 2.0 * m.mu * exy, m.lambda * tr]
        }
        _ => [0.0; 4],
    }
}

/// Strain energy per unit initial volume.
pub fn strain_energy_density(m: &MaterialGpu, f: [f32; 4]) -> f64 {
    let f = f.map(|x| x as f64);
    let (lambda, mu) = (m.lambda as f64, m.mu as f64);
    match m.kind {
        KIND_NEO_HOOKEAN => {
            let j = f[0] * f[3] - f[1] * f[2];
            let i1 = f.iter().map(|x| x * x).sum::<f64>() + 1.0;
            let lnj = j.ln();
            0.5 * mu * (i1 - 3.0) - mu * lnj + 0.5 * lambda * lnj * lnj
        }
        KIND_LINEAR => {
            let (exx, eyy, exy) = (f[0] - 1.0, f[3] - 1.0, 0.5 * (f[1] + f[2]));
            let tr = exx + eyy;
            0.5 * lambda * tr * tr + mu * (exx * exx + eyy * eyy + 2.0 * exy * exy)
        }
        _ => 0.0,
    }
}
