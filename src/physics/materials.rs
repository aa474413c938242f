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

/// Green–Lagrange strain E = ½(H + Hᵀ + HᵀH) as [xx, yy, xy], formed from H
/// so that small strains keep their digits.
#[inline(always)]
pub fn green_strain(h: [f32; 4]) -> [f32; 3] {
    [
        h[0] + 0.5 * (h[0] * h[0] + h[2] * h[2]),
        h[3] + 0.5 * (h[1] * h[1] + h[3] * h[3]),
        0.5 * (h[1] + h[2]) + 0.5 * (h[0] * h[1] + h[2] * h[3]),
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
            // S = λ tr(E) I + 2μ E, σ = F S Fᵀ / J with F = I + H.
            let [exx, eyy, exy] = green_strain(h);
            let tr = exx + eyy;
            let (sxx, syy, sxy) = (m.lambda * tr + 2.0 * m.mu * exx, m.lambda * tr + 2.0 * m.mu * eyy, 2.0 * m.mu * exy);
            let (fxx, fxy, fyx, fyy) = (1.0 + h[0], h[1], h[2], 1.0 + h[3]);
            let fs = [fxx * sxx + fxy * sxy, fxx * sxy + fxy * syy, fyx * sxx + fyy * sxy, fyx * sxy + fyy * syy];
            let j = jacobian(h);
            [
                (fs[0] * fxx + fs[1] * fxy) / j,
                (fs[2] * fyx + fs[3] * fyy) / j,
                (fs[0] * fyx + fs[1] * fyy) / j,
                m.lambda * tr / j,
            ]
        }
        _ => [0.0; 4],
    }
}

/// √(2/3): the von Mises factor between |dev τ| and the yield stress, and
/// between the return's Δγ and the equivalent plastic strain.
pub const SQRT_2_3: f32 = 0.816_496_6;

/// Yield stress at equivalent plastic strain `ep`: σ_y0 (1 + K ε̄)^n, linear
/// (σ_y0 + σ_y0 K ε̄) when n = 1, perfectly plastic when K = 0.
#[inline(always)]
pub fn yield_stress(m: &MaterialGpu, ep: f32) -> f32 {
    if m.hard_n == 1.0 {
        m.yield_stress * (1.0 + m.hard_k * ep)
    } else {
        m.yield_stress * (1.0 + m.hard_k * ep).powf(m.hard_n)
    }
}

/// dσ_y/dε̄ at `ep`.
#[inline(always)]
pub fn hardening_slope(m: &MaterialGpu, ep: f32) -> f32 {
    if m.hard_n == 1.0 {
        m.yield_stress * m.hard_k
    } else {
        m.yield_stress * m.hard_k * m.hard_n * (1.0 + m.hard_k * ep).powf(m.hard_n - 1.0)
    }
}

/// The out-of-plane b^e_zz − 1 that makes det b^e = J², i.e. plastic flow
/// exactly isochoric, from the in-plane e = b^e − I (xx, yy, xy) and J − 1:
/// written in the small terms so an elastic state keeps f32 precision.
#[inline(always)]
pub fn plastic_bzz_minus_one(e: [f32; 3], jm1: f32) -> f32 {
    let det2m1 = (e[0] + e[1]) + (e[0] * e[1] - e[2] * e[2]);
    let j2m1 = jm1 * (2.0 + jm1);
    (j2m1 - det2m1) / (1.0 + det2m1)
}

/// Cauchy stress [xx, yy, xy, zz] of the plastic law from its elastic left
/// Cauchy–Green tensor b^e = I + e and J − 1: the neo-Hookean law with b^e for B,
/// τ = μ (b^e − I) + λ ln J · I, σ = τ / J (plastic flow keeps J^e = J).
#[inline(always)]
pub fn plastic_stress(m: &MaterialGpu, e: [f32; 3], jm1: f32) -> [f32; 4] {
    let ezz = plastic_bzz_minus_one(e, jm1);
    let j = 1.0 + jm1;
    let a = m.mu / j;
    let p = m.lambda * ln_1p(jm1) / j;
    [a * e[0] + p, a * e[1] + p, a * e[2], a * ezz + p]
}

/// The velocity gradient with its in-plane dilatation tr L replaced by `div`,
/// the volume-weighted mean of tr L over the plastic particles of the cell:
/// mean dilatation (Nagtegaal et al. 1974) for plastic materials. Isochoric
/// plastic flow would otherwise lock the particles' pressures into a
/// checkerboard (measured in plane-strain compression: pressures of ±14 times
/// the flow stress).
#[inline(always)]
pub fn mean_dilatation(l: [f32; 4], div: f32) -> [f32; 4] {
    let d = 0.5 * (div - (l[0] + l[3]));
    [l[0] + d, l[1], l[2], l[3] + d]
}

/// The stress a plastic particle spreads as internal force: its in-plane
/// mean t = (σxx + σyy)/2 replaced by its cell's volume-weighted mean
/// `t_cell`. With `mean_dilatation` this is one projection on both sides of
/// the virtual work (the strain and the force operator are transposes), so
/// the scheme stays conservative and stable.
#[inline(always)]
pub fn mean_dilatation_stress(s: [f32; 4], t_cell: f32) -> [f32; 4] {
    let d = t_cell - 0.5 * (s[0] + s[1]);
    [s[0] + d, s[1] + d, s[2], s[3]]
}

/// `update_plastic`: one increment of J2 plasticity at large strain (Simo's
/// multiplicative return on b^e, plane strain). `state` is [b^e_xx − 1,
/// b^e_yy − 1, b^e_xy, ε̄]; `l` the velocity gradient, `h` the displacement
/// gradient already advanced over the same dt. Returns the new state and the
/// Cauchy stress.
#[inline(always)]
pub fn update_plastic(m: &MaterialGpu, state: [f32; 4], l: [f32; 4], dt: f32, h: [f32; 4]) -> ([f32; 4], [f32; 4]) {
    let a = [dt * l[0], dt * l[1], dt * l[2], dt * l[3]];
    let (exx, eyy, exy) = (state[0], state[1], state[2]);
    // Trial b^e = f b^e_n fᵀ with f = I + A, as I + M + Aᵀ + M Aᵀ where
    // I + M = f (I + e): the small terms stay separate from the identity.
    let m00 = a[0] + exx + (a[0] * exx + a[1] * exy);
    let m01 = a[1] + exy + (a[0] * exy + a[1] * eyy);
    let m10 = a[2] + exy + (a[2] * exx + a[3] * exy);
    let m11 = a[3] + eyy + (a[2] * exy + a[3] * eyy);
    let txx = m00 + a[0] + (m00 * a[0] + m01 * a[1]);
    let tyy = m11 + a[3] + (m10 * a[2] + m11 * a[3]);
    let txy = 0.5 * ((m01 + a[2] + (m00 * a[2] + m01 * a[3])) + (m10 + a[1] + (m10 * a[0] + m11 * a[1])));
    let jm1 = jacobian_minus_one(h);
    let tzz = plastic_bzz_minus_one([txx, tyy, txy], jm1);
    let third = (txx + tyy + tzz) / 3.0;
    let (dxx, dyy, dzz) = (txx - third, tyy - third, tzz - third);
    let norm = (dxx * dxx + dyy * dyy + dzz * dzz + 2.0 * txy * txy).sqrt();
    let q = m.mu * norm;
    let ep = state[3];
    let f_trial = q - SQRT_2_3 * yield_stress(m, ep);
    let mut e = [txx, tyy, txy];
    let mut ep_new = ep;
    if f_trial > 0.0 {
        // |s| − 2 μ̄ Δγ = √(2/3) σ_y(ε̄ + √(2/3) Δγ), μ̄ = μ tr(b^e)/3.
        let mu_bar = m.mu * (1.0 + third);
        let mut dg = f_trial / (2.0 * mu_bar + (2.0 / 3.0) * hardening_slope(m, ep));
        if m.hard_n != 1.0 {
            for _ in 0..RETURN_ITERATIONS {
                let e_try = ep + SQRT_2_3 * dg;
                let g = q - 2.0 * mu_bar * dg - SQRT_2_3 * yield_stress(m, e_try);
                let dgdg = 2.0 * mu_bar + (2.0 / 3.0) * hardening_slope(m, e_try);
                dg += g / dgdg;
            }
        }
        let c = 1.0 - 2.0 * mu_bar * dg / q;
        e = [c * dxx + third, c * dyy + third, c * txy];
        ep_new = ep + SQRT_2_3 * dg;
    }
    ([e[0], e[1], e[2], ep_new], plastic_stress(m, e, jm1))
}

/// Newton steps of the power-law return (quadratic convergence from the
/// tangent guess; 4 reach f32 precision for n ≥ 0.1).
pub const RETURN_ITERATIONS: u32 = 4;

/// Plastic work per unit initial volume at equivalent plastic strain `ep`:
/// ∫₀^ε̄ σ_y dε̄, in closed form.
pub fn plastic_work_density(m: &MaterialGpu, ep: f32) -> f64 {
    let (s0, k, n, ep) = (m.yield_stress as f64, m.hard_k as f64, m.hard_n as f64, ep as f64);
    if k == 0.0 {
        s0 * ep
    } else {
        s0 * ((1.0 + k * ep).powf(n + 1.0) - 1.0) / (k * (n + 1.0))
    }
}

/// Elastic strain energy of the plastic law per unit initial volume:
/// μ/2 (tr b^e − 3) − μ ln J + λ/2 (ln J)².
pub fn plastic_strain_energy_density(m: &MaterialGpu, state: [f32; 4], h: [f32; 4]) -> f64 {
    let jm1 = jacobian_minus_one(h);
    let ezz = plastic_bzz_minus_one([state[0], state[1], state[2]], jm1) as f64;
    let (lambda, mu) = (m.lambda as f64, m.mu as f64);
    let lnj = (jm1 as f64).ln_1p();
    0.5 * mu * (state[0] as f64 + state[1] as f64 + ezz) - mu * lnj + 0.5 * lambda * lnj * lnj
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
            let exx = h[0] + 0.5 * (h[0] * h[0] + h[2] * h[2]);
            let eyy = h[3] + 0.5 * (h[1] * h[1] + h[3] * h[3]);
            let exy = 0.5 * (h[1] + h[2]) + 0.5 * (h[0] * h[1] + h[2] * h[3]);
            let tr = exx + eyy;
            0.5 * lambda * tr * tr + mu * (exx * exx + eyy * eyy + 2.0 * exy * exy)
        }
        _ => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn material(kind: u32) -> MaterialGpu {
        let (e, nu) = (1.0e7f32, 0.3f32);
        MaterialGpu {
            lambda: e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
            mu: e / (2.0 * (1.0 + nu)),
            kind,
            field: 0,
            yield_stress: 0.0,
            hard_k: 0.0,
            hard_n: 0.0,
            _pad: 0.0,
        }
    }

    /// A rigid rotation by 40° leaves both elastic laws without stress or energy
    /// (the small-strain law on sym(H) gave σ_xx = −0.45 E here).
    #[test]
    fn rigid_rotation_is_stress_free() {
        let (s, c) = 40f32.to_radians().sin_cos();
        let h = [c - 1.0, -s, s, c - 1.0];
        for kind in [KIND_NEO_HOOKEAN, KIND_LINEAR] {
            let m = material(kind);
            let sig = stress(&m, h);
            assert!(sig.iter().all(|x| x.abs() < 1e-6 * 1.0e7), "kind {kind}: {sig:?}");
            assert!(strain_energy_density(&m, h).abs() < 1e-6, "kind {kind}");
        }
    }

    /// The stress power J σ : L equals the rate of the energy density along
    /// Ḟ = L F, at a finite strain with shear and rotation: the laws are
    /// hyperelastic, so the stress does no work that the energy does not count.
    #[test]
    fn stress_power_is_the_rate_of_the_strain_energy() {
        let h = [-0.12f32, 0.07, -0.21, 0.05];
        let l = [0.3f32, -0.8, 0.5, -0.2];
        for kind in [KIND_NEO_HOOKEAN, KIND_LINEAR] {
            let m = material(kind);
            let sig = stress(&m, h).map(|x| x as f64);
            let j = jacobian(h) as f64;
            let power = j * (sig[0] * l[0] as f64 + sig[1] * l[3] as f64 + sig[2] * (l[1] + l[2]) as f64);
            let dt = 1e-3;
            let (up, down) = (advance_disp_grad(h, l, dt), advance_disp_grad(h, l, -dt));
            let rate = (strain_energy_density(&m, up) - strain_energy_density(&m, down)) / (2.0 * dt as f64);
            assert!((rate / power - 1.0).abs() < 2e-3, "kind {kind}: power {power:e}, dW/dt {rate:e}");
        }
    }

    /// At small strain `linear_elastic` is Hooke's law on sym(H).
    #[test]
    fn linear_elastic_is_hookes_law_at_small_strain() {
        let m = material(KIND_LINEAR);
        let h = [2e-5f32, 3e-5, -1e-5, -4e-5];
        let (exx, eyy, exy) = (h[0], h[3], 0.5 * (h[1] + h[2]));
        let tr = exx + eyy;
        let hooke = [
            m.lambda * tr + 2.0 * m.mu * exx,
            m.lambda * tr + 2.0 * m.mu * eyy,
            2.0 * m.mu * exy,
            m.lambda * tr,
        ];
        let sig = stress(&m, h);
        for k in 0..4 {
            assert!(
                (sig[k] - hooke[k]).abs() < 1e-3 * hooke.iter().fold(0f32, |a, x| a.max(x.abs())),
                "{sig:?} against {hooke:?}"
            );
        }
    }
}
