"""A Taichi peer of `mmpm bench --case single`, for side-by-side throughput.

The problem is mmpm's `single` case (cli/src/bench/cases.rs):

- one neo-Hookean block, E = 1 MPa, nu = 0.3, rho = 1000 kg/m^3, plane
  strain, Kirchhoff stress tau = mu (F F^T - I) + lambda ln(J) I (mmpm's
  sigma = mu/J (B - I) + lambda ln J / J I, times J);
- 1 mm cells, 2 x 2 particles per cell at the quarter points, particle
  volume h^2 / 4, mass rho h^2 / 4;
- the block is nx x ny cells with nx = round(sqrt(N / 4)) and
  ny = round((N / 4) / nx) (mmpm's `block_cells`), so both hold the same
  particles for the same --particles;
- the grid is the block's box plus 2 cells on the left, right and top; the
  block rests on the bottom edge of the grid (y = 0), whose nodes are fixed
  (v = 0, mmpm's `bottom = "fixed"`); the other edges are free, as in mmpm;
- gravity (0, -9.80665) m/s^2;
- dt = CFL h / c with CFL = 0.5 and c = sqrt((lambda + 2 mu) / rho), the
  plane-strain P-wave speed (mmpm's `Scene::dt`).

The scheme is Taichi's own idiom, not mmpm's: explicit MLS-MPM (Hu et al.
2018, Taichi's mpm88/mpm99) with quadratic B-spline weights and APIC
transfer, one kernel per step of three parallel loops: clear the dense
grid and scatter particle momentum and the stress impulse with atomic adds
(P2G), update nodal velocities with gravity and apply the wall (grid
pass), gather velocities and the affine matrix C, update F <- (I + dt C) F
and move the particles (G2P). mmpm runs USL- with uGIMP weights, whose
support is about the same three nodes per direction, so the work per
particle and per node is comparable, though not identical: mmpm's step
also keeps stresses and more per-particle state, has separate stress,
force and boundary stages, and checks its state for faults. All fields are
f32 in dense SNodes.

The grid's nodes are the cell corners plus one ghost layer on each side,
as in mmpm (its `GridSpec` counts one ghost layer too, so both report the
same node count, 17,955 at 65,536 particles): quadratic weights reach node
floor(x / h - 0.5), which is -1 for the particles next to the bottom wall
at y = h / 4; the ghost row below the wall is held at rest like the wall.

Timing: --warmup steps (these include kernel compilation) then --repeat
rounds of --steps steps, each round between two ti.sync() calls. One line
per round on stdout:

  taichi arch=cpu threads=2 particles=262144 steps=40 seconds=... particle_steps_per_s=...

--check runs --steps steps and prints the largest particle speed, the
lowest particle and the top's sag, and exits non-zero if the block left
the grid, fell through the wall, went non-finite or moved faster than a
settling elastic block can (see `check`).
"""

import argparse
import math
import sys
import time

H = 1.0e-3  # cell size, m
PPC = 2  # particles per cell and direction
MARGIN = 2  # empty cells left, right and top
E, NU, RHO = 1.0e6, 0.3, 1000.0
GRAVITY = 9.80665
CFL = 0.5


def block_cells(particles):
    """mmpm's `block_cells` for the single case."""
    cells = max(particles // (PPC * PPC), 1)
    nx = max(int(round(math.sqrt(cells))), 1)
    ny = max(int(round(cells / nx)), 1)
    return nx, ny


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--arch", choices=["cpu", "vulkan", "cuda", "gpu"], default="cpu")
    p.add_argument("--threads", type=int, default=0, help="cpu_max_num_threads (0: Taichi's default, all cores)")
    p.add_argument("--particles", type=int, default=262144)
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--warmup", type=int, default=5)
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--check", action="store_true", help="check the physics instead of timing")
    a = p.parse_args(argv)
    if a.particles < 1 or a.steps < 1 or a.repeat < 1 or a.warmup < 0 or a.threads < 0:
        p.error("--particles, --steps and --repeat must be at least 1, --warmup and --threads at least 0")
    return a


def main(argv):
    a = parse_args(argv)
    try:
        import taichi as ti
    except ImportError as e:
        sys.exit(f"taichi_mpm.py: cannot import taichi ({e}); run benches/peer/side_by_side.sh, which makes a venv with taichi==1.7.4, or pip install taichi==1.7.4")

    arch = {"cpu": ti.cpu, "vulkan": ti.vulkan, "cuda": ti.cuda, "gpu": ti.gpu}[a.arch]
    init = dict(arch=arch, default_fp=ti.f32, default_ip=ti.i32, random_seed=0, log_level=ti.WARN, offline_cache=True)
    if a.arch == "cpu" and a.threads > 0:
        init["cpu_max_num_threads"] = a.threads
    ti.init(**init)
    actual = ti.lang.impl.current_cfg().arch
    if actual != arch:
        sys.exit(f"taichi_mpm.py: asked for arch {a.arch} but Taichi fell back to {actual} (no such device or driver here)")

    nx, ny = block_cells(a.particles)
    n_particles = nx * ny * PPC * PPC
    cells = (nx + 2 * MARGIN, ny + MARGIN)
    # Nodes 0..cells inclusive, plus one ghost node on each side (see the docstring).
    gx, gy = cells[0] + 3, cells[1] + 3
    inv_dx = 1.0 / H
    mu = E / (2.0 * (1.0 + NU))
    lam = E * NU / ((1.0 + NU) * (1.0 - 2.0 * NU))
    c = math.sqrt((lam + 2.0 * mu) / RHO)
    dt = CFL * H / c
    p_vol = (H / PPC) ** 2
    p_mass = RHO * p_vol

    x = ti.Vector.field(2, ti.f32, n_particles)
    v = ti.Vector.field(2, ti.f32, n_particles)
    C = ti.Matrix.field(2, 2, ti.f32, n_particles)
    F = ti.Matrix.field(2, 2, ti.f32, n_particles)
    grid_v = ti.Vector.field(2, ti.f32, (gx, gy))
    grid_m = ti.field(ti.f32, (gx, gy))

    @ti.kernel
    def init_block():
        for p in x:
            i = p // (ny * PPC)
            j = p % (ny * PPC)
            x[p] = ti.Vector([MARGIN * H + (i + 0.5) * H / PPC, (j + 0.5) * H / PPC])
            v[p] = ti.Vector([0.0, 0.0])
            C[p] = ti.Matrix.zero(ti.f32, 2, 2)
            F[p] = ti.Matrix.identity(ti.f32, 2)

    @ti.kernel
    def substep():
        for i, j in grid_m:
            grid_v[i, j] = ti.Vector([0.0, 0.0])
            grid_m[i, j] = 0.0
        for p in x:
            # Node index k is at x = (k - 1) h.
            Xp = x[p] * inv_dx + 1.0
            base = ti.cast(Xp - 0.5, ti.i32)
            fx = Xp - base
            w = [0.5 * (1.5 - fx) ** 2, 0.75 - (fx - 1.0) ** 2, 0.5 * (fx - 0.5) ** 2]
            Fp = F[p]
            J = Fp.determinant()
            tau = mu * (Fp @ Fp.transpose() - ti.Matrix.identity(ti.f32, 2)) + lam * ti.log(J) * ti.Matrix.identity(ti.f32, 2)
            stress = (-dt * p_vol * 4.0 * inv_dx * inv_dx) * tau
            affine = stress + p_mass * C[p]
            for i, j in ti.static(ti.ndrange(3, 3)):
                offset = ti.Vector([i, j])
                dpos = (offset - fx) * H
                weight = w[i][0] * w[j][1]
                grid_v[base + offset] += weight * (p_mass * v[p] + affine @ dpos)
                grid_m[base + offset] += weight * p_mass
        for i, j in grid_m:
            if grid_m[i, j] > 0.0:
                vel = grid_v[i, j] / grid_m[i, j] + dt * ti.Vector([0.0, -GRAVITY])
                if j <= 1:  # the fixed bottom wall (node row 1 is y = 0) and the ghost row below
                    vel = ti.Vector([0.0, 0.0])
                grid_v[i, j] = vel
        for p in x:
            Xp = x[p] * inv_dx + 1.0
            base = ti.cast(Xp - 0.5, ti.i32)
            fx = Xp - base
            w = [0.5 * (1.5 - fx) ** 2, 0.75 - (fx - 1.0) ** 2, 0.5 * (fx - 0.5) ** 2]
            new_v = ti.Vector.zero(ti.f32, 2)
            new_C = ti.Matrix.zero(ti.f32, 2, 2)
            for i, j in ti.static(ti.ndrange(3, 3)):
                offset = ti.Vector([i, j])
                dpos = (offset - fx) * H
                weight = w[i][0] * w[j][1]
                g_v = grid_v[base + offset]
                new_v += weight * g_v
                new_C += 4.0 * inv_dx * inv_dx * weight * g_v.outer_product(dpos)
            v[p] = new_v
            C[p] = new_C
            F[p] = (ti.Matrix.identity(ti.f32, 2) + dt * new_C) @ F[p]
            x[p] += dt * new_v

    @ti.kernel
    def stats() -> ti.types.vector(5, ti.f32):
        # max |v|, min y, max y, min x, max x; non-finite values poison the max/min.
        vmax = 0.0
        ymin, ymax, xmin, xmax = 1.0e30, -1.0e30, 1.0e30, -1.0e30
        for p in x:
            ti.atomic_max(vmax, v[p].norm())
            ti.atomic_min(ymin, x[p][1])
            ti.atomic_max(ymax, x[p][1])
            ti.atomic_min(xmin, x[p][0])
            ti.atomic_max(xmax, x[p][0])
        return ti.Vector([vmax, ymin, ymax, xmin, xmax])

    init_block()
    threads = a.threads if a.arch == "cpu" else 0
    label = f"taichi arch={a.arch} threads={threads} particles={n_particles}"

    if a.check:
        return check(a, substep, stats, label, nx, ny, cells, c, dt)

    for _ in range(a.warmup):
        substep()
    ti.sync()
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        for _ in range(a.steps):
            substep()
        ti.sync()
        seconds = time.perf_counter() - t0
        rate = n_particles * a.steps / seconds
        print(f"{label} steps={a.steps} seconds={seconds:.6f} particle_steps_per_s={rate:.6e}", flush=True)
    return 0


def check(a, substep, stats, label, nx, ny, cells, c, dt):
    """A block released stress-free on a fixed wall settles elastically: its
    top falls freely until the compression wave from the wall has crossed
    the block (height Hb, time Hb / c), reaching about g Hb / c, and then
    oscillates about the static sag rho g Hb^2 / (2 M), M = lambda + 2 mu.
    Particle speeds stay below a few g Hb / c plus g t; an unstable step
    grows them without bound, and a leaky wall lets particles through y = 0."""
    steps = a.warmup + a.steps * a.repeat
    for _ in range(steps):
        substep()
    vmax, ymin, ymax, xmin, xmax = (float(s) for s in stats())
    hb = ny * H
    t = steps * dt
    bound = 4.0 * GRAVITY * hb / c + GRAVITY * t
    modulus = RHO * c * c
    sag = RHO * GRAVITY * hb * hb / (2.0 * modulus)
    top0 = hb - H / (2 * PPC)
    print(
        f"{label} check steps={steps} time={t:.6e} dt={dt:.6e} block={nx}x{ny} cells grid={cells[0]}x{cells[1]} cells "
        f"max_speed={vmax:.6e} speed_bound={bound:.6e} min_y={ymin:.6e} top_sag={top0 - ymax:.6e} static_sag={sag:.6e} "
        f"x_range=[{xmin:.6e},{xmax:.6e}]",
        flush=True,
    )
    problems = []
    if not all(math.isfinite(s) for s in (vmax, ymin, ymax, xmin, xmax)):
        problems.append("non-finite particle state")
    if vmax > bound:
        problems.append(f"max speed {vmax:.3e} m/s above {bound:.3e}")
    if ymin < -0.25 * H:
        problems.append(f"a particle at y = {ymin:.3e} m went through the wall")
    if xmin < 0.0 or xmax > cells[0] * H or ymax > cells[1] * H:
        problems.append("a particle left the grid")
    if problems:
        print("check FAILED: " + "; ".join(problems), file=sys.stderr)
        return 1
    print("check ok", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
