//! `[[pack]]`: non-overlapping disks placed at random in a region, the same
//! from the same seed on every machine (random sequential addition, largest
//! disks first).

use super::shapes::Shape;

/// How many disks a pack asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Amount {
    Count(usize),
    /// Of the region's area covered by disks.
    Fraction(f64),
}

/// Random positions tried for each disk before the pack gives up.
pub const ATTEMPTS: usize = 20_000;

/// Points on a disk's rim tested against the region and the bodies (the
/// chord between two misses a sliver 1.2e-4 R deep).
const RIM_POINTS: usize = 200;

/// Why a pack could not be placed: the disks it placed and the share of the
/// region they cover when the next one found no room.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jammed {
    pub placed: usize,
    pub covered: f64,
}

/// SplitMix64: small, fast and the same everywhere.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Disk centres and radii: inside `region`, clear of each other and of
/// `obstacles` (the scene's bodies), radii uniform in `radius` (min, max).
pub fn place(region: &Shape, radius: (f64, f64), amount: Amount, seed: u64, obstacles: &[Shape]) -> Result<Vec<([f64; 2], f64)>, Jammed> {
    let mut rng = Rng(seed);
    let area = region.area();
    let draw = |rng: &mut Rng| radius.0 + (radius.1 - radius.0) * rng.unit();
    // Radii first, largest placed first: small disks fill the gaps the large leave.
    let mut radii: Vec<f64> = match amount {
        Amount::Count(n) => (0..n).map(|_| draw(&mut rng)).collect(),
        Amount::Fraction(f) => {
            let mut out = Vec::new();
            let mut covered = 0.0;
            while covered < f * area {
                let r = draw(&mut rng);
                covered += std::f64::consts::PI * r * r;
                out.push(r);
            }
            out
        }
    };
    radii.sort_by(|a, b| b.total_cmp(a));
    let (lo, hi) = region.bounds();
    // Placed disks binned on a grid of cells twice the largest radius wide, so
    // a candidate is checked against its neighbours only.
    let bin = 2.0 * radius.1;
    let nbx = (((hi[0] - lo[0]) / bin).ceil() as usize).max(1);
    let nby = (((hi[1] - lo[1]) / bin).ceil() as usize).max(1);
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); nbx * nby];
    let bin_of = |x: [f64; 2]| {
        let i = (((x[0] - lo[0]) / bin).floor().max(0.0) as usize).min(nbx - 1);
        let j = (((x[1] - lo[1]) / bin).floor().max(0.0) as usize).min(nby - 1);
        (i, j)
    };
    let mut placed: Vec<([f64; 2], f64)> = Vec::with_capacity(radii.len());
    let mut covered = 0.0;
    for &r in &radii {
        let mut found = None;
        for _ in 0..ATTEMPTS {
            let c = [
                lo[0] + r + (hi[0] - lo[0] - 2.0 * r).max(0.0) * rng.unit(),
                lo[1] + r + (hi[1] - lo[1] - 2.0 * r).max(0.0) * rng.unit(),
            ];
            let (bi, bj) = bin_of(c);
            let clear_of_disks = (bi.saturating_sub(1)..=(bi + 1).min(nbx - 1)).all(|i| {
                (bj.saturating_sub(1)..=(bj + 1).min(nby - 1)).all(|j| {
                    bins[j * nbx + i].iter().all(|&k| {
                        let (o, ro) = placed[k];
                        (c[0] - o[0]).hypot(c[1] - o[1]) >= r + ro
                    })
                })
            });
            if clear_of_disks && inside(region, c, r) && obstacles.iter().all(|s| clear(s, c, r)) {
                found = Some(c);
                break;
            }
        }
        let Some(c) = found else {
            return Err(Jammed {
                placed: placed.len(),
                covered: covered / area,
            });
        };
        let (bi, bj) = bin_of(c);
        bins[bj * nbx + bi].push(placed.len());
        placed.push((c, r));
        covered += std::f64::consts::PI * r * r;
    }
    Ok(placed)
}

fn rim(c: [f64; 2], r: f64) -> impl Iterator<Item = [f64; 2]> {
    (0..RIM_POINTS).map(move |k| {
        let a = std::f64::consts::TAU * k as f64 / RIM_POINTS as f64;
        [c[0] + r * a.cos(), c[1] + r * a.sin()]
    })
}

/// The disk lies in the shape: its centre and rim do.
fn inside(s: &Shape, c: [f64; 2], r: f64) -> bool {
    s.contains(c) && rim(c, r).all(|p| s.contains(p))
}

/// The disk misses the shape: neither its centre nor its rim is in it, and
/// the shape does not sit inside the disk.
fn clear(s: &Shape, c: [f64; 2], r: f64) -> bool {
    let (lo, hi) = s.bounds();
    let far = c[0] + r < lo[0] || c[0] - r > hi[0] || c[1] + r < lo[1] || c[1] - r > hi[1];
    if far {
        return true;
    }
    let within = (lo[0] - c[0]).hypot(lo[1] - c[1]) < r
        && (hi[0] - c[0]).hypot(hi[1] - c[1]) < r
        && (lo[0] - c[0]).hypot(hi[1] - c[1]) < r
        && (hi[0] - c[0]).hypot(lo[1] - c[1]) < r;
    !within && !s.contains(c) && rim(c, r).all(|p| !s.contains(p))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Shape {
        Shape::Rect {
            center: [0.5, 0.5],
            half: [0.5, 0.5],
            angle: 0.0,
        }
    }

    #[test]
    fn same_seed_same_pack_and_no_overlap() {
        let a = place(&square(), (0.02, 0.04), Amount::Count(150), 7, &[]).unwrap();
        let b = place(&square(), (0.02, 0.04), Amount::Count(150), 7, &[]).unwrap();
        assert_eq!(a, b);
        let c = place(&square(), (0.02, 0.04), Amount::Count(150), 8, &[]).unwrap();
        assert_ne!(a, c);
        for (i, (x, r)) in a.iter().enumerate() {
            assert!(x[0] - r >= 0.0 && x[0] + r <= 1.0 && x[1] - r >= 0.0 && x[1] + r <= 1.0);
            for (y, s) in &a[..i] {
                assert!((x[0] - y[0]).hypot(x[1] - y[1]) >= r + s);
            }
        }
    }

    #[test]
    fn fraction_is_reached_and_jamming_is_reported() {
        let p = place(&square(), (0.03, 0.03), Amount::Fraction(0.3), 1, &[]).unwrap();
        let covered: f64 = p.iter().map(|(_, r)| std::f64::consts::PI * r * r).sum();
        assert!((0.3..0.3 + std::f64::consts::PI * 0.03 * 0.03).contains(&covered), "{covered}");
        // Equal disks jam near 55% of the area by random addition.
        let e = place(&square(), (0.05, 0.05), Amount::Fraction(0.8), 1, &[]).unwrap_err();
        assert!(e.covered > 0.4 && e.covered < 0.8 && e.placed > 50, "{e:?}");
    }

    #[test]
    fn obstacles_are_avoided() {
        let wall = Shape::Rect {
            center: [0.5, 0.5],
            half: [0.1, 0.5],
            angle: 0.0,
        };
        let p = place(&square(), (0.02, 0.05), Amount::Count(60), 3, std::slice::from_ref(&wall)).unwrap();
        for (x, r) in p {
            assert!(x[0] + r <= 0.4 || x[0] - r >= 0.6, "{x:?} {r}");
        }
    }
}
