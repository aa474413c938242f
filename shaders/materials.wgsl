// materials.wgsl: the constitutive laws and the deformation update, the twins of
// src/physics/materials.rs (`stress`, `advance_disp_grad`, `ln_1p`), operation for
// operation in f32. Every module includes it after common.wgsl.

// Natural log accurate to about 2 ulp. The built-in log may be far looser on
// GPUs (Vulkan allows 2^-21 absolute error near 1, which is a 1e-3 relative
// error in a neo-Hookean pressure at 1e-3 strain); this keeps the GPU path as
// close to the CPU's libm `ln` as f32 allows.
fn ln_f32(x: f32) -> f32 {
    if !(x > 0.0) {
        if x == 0.0 {
            return bitcast<f32>(0xff800000u); // -inf
        }
        return bitcast<f32>(0x7fc00000u); // NaN
    }
    if !is_finite_f32(x) {
        return x;
    }
    var bits = bitcast<u32>(x);
    var e = i32(bits >> 23u) - 127;
    if (bits >> 23u) == 0u {
        // Subnormal: scale by 2^23 first.
        bits = bitcast<u32>(x * 8388608.0);
        e = i32(bits >> 23u) - 150;
    }
    // x = m 2^e with m in (sqrt(1/2), sqrt(2)].
    var m = bitcast<f32>((bits & 0x007fffffu) | 0x3f800000u);
    if m > 1.41421356 {
        m = m * 0.5;
        e = e + 1;
    }
    // ln m = 2 atanh(s), s = (m - 1)/(m + 1), |s| <= 0.172.
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let poly = 1.0 + s2 * (0.33333334 + s2 * (0.2 + s2 * (0.14285715 + s2 * (0.11111111 + s2 * (0.09090909 + s2 * 0.07692308)))));
    let ln_m = 2.0 * s * poly;
    let fe = f32(e);
    // ln 2 split so that fe * LN2_HI is exact.
    return fe * 0.693145751953125 + (fe * 1.4286068e-6 + ln_m);
}

// u - 1, exact for 1/2 <= u <= 2 (as the subtraction is, by Sterbenz), but
// from the bits of u: a driver free to simplify (1 + x) - 1 to x (lavapipe's
// LLVM does) would otherwise drop the rounding of u that ln_1p cancels, an
// error of up to 2^-24 in ln J, i.e. lambda 6e-8 in the pressure whatever the
// strain (0.02 Pa at lambda = 7e5 Pa, where strains of 1e-6 give 1 Pa).
fn minus_one_exact(u: f32) -> f32 {
    let bits = bitcast<u32>(u);
    let m = bits & 0x007fffffu;
    let e = bits >> 23u;
    if e == 127u {
        // u = (2^23 + m) 2^-23 in [1, 2).
        return f32(m) * 0x1p-23f;
    }
    if e == 126u {
        // u = (2^23 + m) 2^-24 in [1/2, 1): 1 - u = (2^23 - m) 2^-24.
        return -(f32(0x00800000u - m) * 0x1p-24f);
    }
    return u - 1.0;
}

// ln(1 + x), accurate for small x: with u = 1 + x rounded, ln(u) x / (u - 1)
// cancels the rounding of u (src/physics/materials.rs ln_1p; u - 1 == 0 is u == 1).
fn ln_1p(x: f32) -> f32 {
    let u = 1.0 + x;
    let um1 = minus_one_exact(u);
    if um1 == 0.0 {
        return x;
    }
    return ln_f32(u) * x / um1;
}

// Green-Lagrange strain E = (H + H^T + H^T H) / 2 as (xx, yy, xy), formed from H
// so that small strains keep their digits (materials.rs green_strain).
fn green_strain(h: vec4<f32>) -> vec3<f32> {
    return vec3<f32>(
        h.x + 0.5 * (h.x * h.x + h.z * h.z),
        h.w + 0.5 * (h.y * h.y + h.w * h.w),
        0.5 * (h.y + h.z) + 0.5 * (h.x * h.y + h.z * h.w),
    );
}

// Cauchy stress (xx, yy, xy, zz) from H = F - I = (Hxx, Hxy, Hyx, Hyy), plane strain.
fn stress(m: Material, h: vec4<f32>) -> vec4<f32> {
    if m.kind == KIND_NEO_HOOKEAN {
        // sigma = mu/J (B - I) + lambda ln J / J I, with B - I = H + H^T + H H^T.
        let jm1 = jacobian_minus_one(h);
        let j = 1.0 + jm1;
        let bxx = 2.0 * h.x + (h.x * h.x + h.y * h.y);
        let byy = 2.0 * h.w + (h.z * h.z + h.w * h.w);
        let bxy = h.y + h.z + (h.x * h.z + h.y * h.w);
        let a = m.mu / j;
        let p = m.lambda * ln_1p(jm1) / j;
        return vec4<f32>(a * bxx + p, a * byy + p, a * bxy, p);
    } else if m.kind == KIND_LINEAR {
        // S = lambda tr(E) I + 2 mu E, sigma = F S F^T / J with F = I + H.
        let e = green_strain(h);
        let tr = e.x + e.y;
        let sxx = m.lambda * tr + 2.0 * m.mu * e.x;
        let syy = m.lambda * tr + 2.0 * m.mu * e.y;
        let sxy = 2.0 * m.mu * e.z;
        let fxx = 1.0 + h.x;
        let fxy = h.y;
        let fyx = h.z;
        let fyy = 1.0 + h.w;
        let fs = vec4<f32>(fxx * sxx + fxy * sxy, fxx * sxy + fxy * syy, fyx * sxx + fyy * sxy, fyx * sxy + fyy * syy);
        let j = jacobian(h);
        return vec4<f32>(
            (fs.x * fxx + fs.y * fxy) / j,
            (fs.z * fyx + fs.w * fyy) / j,
            (fs.x * fyx + fs.y * fyy) / j,
            m.lambda * tr / j,
        );
    }
    return vec4<f32>(0.0, 0.0, 0.0, 0.0);
}

// Mean dilatation (materials.rs mean_dilatation): the in-plane tr L replaced by the cell's mean.
fn mean_dilatation(l: vec4<f32>, div: f32) -> vec4<f32> {
    let d = 0.5 * (div - (l.x + l.w));
    return vec4<f32>(l.x + d, l.y, l.z, l.w + d);
}

// The stress a plastic particle spreads as force: its in-plane mean replaced by the cell's
// (materials.rs mean_dilatation_stress).
fn mean_dilatation_stress(s: vec4<f32>, t_cell: f32) -> vec4<f32> {
    let d = t_cell - 0.5 * (s.x + s.y);
    return vec4<f32>(s.x + d, s.y + d, s.z, s.w);
}

// Yield stress sigma_y0 (1 + K ep)^n, linear when n = 1 (materials.rs yield_stress).
fn yield_stress(m: Material, ep: f32) -> f32 {
    if m.hard_n == 1.0 {
        return m.yield_stress * (1.0 + m.hard_k * ep);
    }
    return m.yield_stress * pow(1.0 + m.hard_k * ep, m.hard_n);
}

fn hardening_slope(m: Material, ep: f32) -> f32 {
    if m.hard_n == 1.0 {
        return m.yield_stress * m.hard_k;
    }
    return m.yield_stress * m.hard_k * m.hard_n * pow(1.0 + m.hard_k * ep, m.hard_n - 1.0);
}

// b^e_zz - 1 from det b^e = J^2, in the small terms (materials.rs plastic_bzz_minus_one).
fn plastic_bzz_minus_one(e: vec3<f32>, jm1: f32) -> f32 {
    let det2m1 = (e.x + e.y) + (e.x * e.y - e.z * e.z);
    let j2m1 = jm1 * (2.0 + jm1);
    return (j2m1 - det2m1) / (1.0 + det2m1);
}

// Cauchy stress of the plastic law from b^e = I + e (xx, yy, xy) and J - 1.
fn plastic_stress(m: Material, e: vec3<f32>, jm1: f32) -> vec4<f32> {
    let ezz = plastic_bzz_minus_one(e, jm1);
    let j = 1.0 + jm1;
    let a = m.mu / j;
    let p = m.lambda * ln_1p(jm1) / j;
    return vec4<f32>(a * e.x + p, a * e.y + p, a * e.z, a * ezz + p);
}

struct PlasticUpdate {
    state: vec4<f32>, // b^e_xx - 1, b^e_yy - 1, b^e_xy, ep
    stress: vec4<f32>,
}

// One increment of J2 plasticity at large strain: Simo's return on b^e
// (materials.rs update_plastic, operation for operation).
fn update_plastic(m: Material, state: vec4<f32>, l: vec4<f32>, dt: f32, h: vec4<f32>) -> PlasticUpdate {
    let a = dt * l;
    let exx = state.x;
    let eyy = state.y;
    let exy = state.z;
    let m00 = a.x + exx + (a.x * exx + a.y * exy);
    let m01 = a.y + exy + (a.x * exy + a.y * eyy);
    let m10 = a.z + exy + (a.z * exx + a.w * exy);
    let m11 = a.w + eyy + (a.z * exy + a.w * eyy);
    let txx = m00 + a.x + (m00 * a.x + m01 * a.y);
    let tyy = m11 + a.w + (m10 * a.z + m11 * a.w);
    let txy = 0.5 * ((m01 + a.z + (m00 * a.z + m01 * a.w)) + (m10 + a.y + (m10 * a.x + m11 * a.y)));
    let jm1 = jacobian_minus_one(h);
    let tzz = plastic_bzz_minus_one(vec3<f32>(txx, tyy, txy), jm1);
    let third = (txx + tyy + tzz) / 3.0;
    let dxx = txx - third;
    let dyy = tyy - third;
    let dzz = tzz - third;
    let norm = sqrt(dxx * dxx + dyy * dyy + dzz * dzz + 2.0 * txy * txy);
    let q = m.mu * norm;
    let ep = state.w;
    let f_trial = q - SQRT_2_3 * yield_stress(m, ep);
    var e = vec3<f32>(txx, tyy, txy);
    var ep_new = ep;
    if f_trial > 0.0 {
        let mu_bar = m.mu * (1.0 + third);
        var dg = f_trial / (2.0 * mu_bar + (2.0 / 3.0) * hardening_slope(m, ep));
        if m.hard_n != 1.0 {
            for (var k = 0u; k < RETURN_ITERATIONS; k++) {
                let e_try = ep + SQRT_2_3 * dg;
                let g = q - 2.0 * mu_bar * dg - SQRT_2_3 * yield_stress(m, e_try);
                let dgdg = 2.0 * mu_bar + (2.0 / 3.0) * hardening_slope(m, e_try);
                dg += g / dgdg;
            }
        }
        let c = 1.0 - 2.0 * mu_bar * dg / q;
        e = vec3<f32>(c * dxx + third, c * dyy + third, c * txy);
        ep_new = ep + SQRT_2_3 * dg;
    }
    return PlasticUpdate(vec4<f32>(e, ep_new), plastic_stress(m, e, jm1));
}

// F <- (I + dt L) F for the velocity gradient l = (Lxx, Lxy, Lyx, Lyy), written
// for H = F - I: H <- H + A + A H with A = dt L (materials.rs advance_disp_grad).
fn advance_disp_grad(h: vec4<f32>, l: vec4<f32>, dt: f32) -> vec4<f32> {
    let a = dt * l;
    return vec4<f32>(
        h.x + a.x + (a.x * h.x + a.y * h.z),
        h.y + a.y + (a.x * h.y + a.y * h.w),
        h.z + a.z + (a.z * h.x + a.w * h.z),
        h.w + a.w + (a.z * h.y + a.w * h.w),
    );
}
