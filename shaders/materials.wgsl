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
        let exx = h.x;
        let eyy = h.w;
        let exy = 0.5 * (h.y + h.z);
        let tr = exx + eyy;
        return vec4<f32>(m.lambda * tr + 2.0 * m.mu * exx, m.lambda * tr + 2.0 * m.mu * eyy, 2.0 * m.mu * exy, m.lambda * tr);
    }
    return vec4<f32>(0.0, 0.0, 0.0, 0.0);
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
