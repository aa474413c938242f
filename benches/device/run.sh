#!/usr/bin/env bash
# The GPU machine's check of mmpm: adapter, GPU tests, throughput sweep.
#
# What the device machine has (from /work/.library/device/{README,KINDS}.md,
# 2026-11; no run of this script there yet): one NVIDIA H100 or H200, 16 CPU
# cores, x86-64, root, no network at all (no crates.io, no pip index), and an
# image with CUDA, PyTorch, JAX, CMake and Python 3.12, but NO Rust toolchain
# listed: so nothing is built there. It gets a copy of the working tree plus
# up to 64 MiB of carried ignored paths, and a Vulkan loader may be missing
# ("if `ldconfig -p | grep libvulkan` prints nothing there, bring the
# loaders"). Hence benches/device/bundle.sh, run here beforehand, puts into
# target/device-bundle/ the stripped release mmpm and GPU test binaries
# (x86-64 Linux) and the loader .debs; this script uses only those. Test
# binaries have their build folder compiled in (CARGO_MANIFEST_DIR,
# CARGO_BIN_EXE_mmpm), so where that folder is missing this script links it
# to the copy here. Taichi is not installed there (its wheel plus the
# binaries would not fit the 64 MiB), so the side-by-side runs stay on CPUs.
#
# Steps, each bounded by `timeout`, the whole well inside 10 minutes:
#   1. the loaders (if needed), nvidia-smi, `mmpm adapters`;
#   2. the GPU tests with MMPM_NO_SKIP=1 (a missing adapter fails, never skips);
#   3. `mmpm bench --backend gpu --gpu-api vulkan` for --case single and
#      contact over 65,536 to 16,777,216 particles (x4 a point), steps per
#      point from a particle-step budget, one process per point;
#   4. a summary table.
# Writes into $OUT (the device tool's folder; default target/device-out):
#   run.log (everything but the tables), env.txt (manifest, nvidia-smi,
#   adapters), sweep.csv (bench_scaling.csv's columns, one row per point),
#   bench.md (mmpm bench's tables, per-stage breakdowns), summary.md.
#
# Environment (defaults are the real run's):
#   MMPM_BUNDLE          the bundle folder (target/device-bundle)
#   MMPM_DEVICE_ADAPTER  adapter name filter (NVIDIA); "llvmpipe" for a dry run
#   MMPM_DEVICE_SIZES    comma list of particle counts (65536,...,16777216)
#   MMPM_DEVICE_CASES    comma list (single,contact)
#   MMPM_DEVICE_WORK     particle-steps per timed round (5e8)
#   MMPM_DEVICE_MAX_STEPS, MMPM_DEVICE_MIN_STEPS   clamp of steps per point (2000, 20)
#   MMPM_DEVICE_REPEAT   timed rounds per point, best kept (2)
#   MMPM_DEVICE_POINT_TIMEOUT  seconds per point (60)
#   MMPM_DEVICE_TESTS    0 skips the tests; MMPM_DEVICE_TEST_FILTER a test-name
#                        filter passed to every test binary (dry runs)
#   MMPM_DEVICE_TEST_TIMEOUT   seconds for all the tests together (180)
#   MMPM_DEVICE_BUDGET   seconds after which no new sweep point starts (420; so the whole run ends by about 480 s)
set -uo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cd "$ROOT"
OUT=${OUT:-$ROOT/target/device-out}
BUNDLE=${MMPM_BUNDLE:-$ROOT/target/device-bundle}
ADAPTER=${MMPM_DEVICE_ADAPTER:-NVIDIA}
SIZES=${MMPM_DEVICE_SIZES:-65536,262144,1048576,4194304,16777216}
CASES=${MMPM_DEVICE_CASES:-single,contact}
WORK=${MMPM_DEVICE_WORK:-5e8}
MAX_STEPS=${MMPM_DEVICE_MAX_STEPS:-2000}
MIN_STEPS=${MMPM_DEVICE_MIN_STEPS:-20}
REPEAT=${MMPM_DEVICE_REPEAT:-2}
POINT_TIMEOUT=${MMPM_DEVICE_POINT_TIMEOUT:-60}
TEST_TIMEOUT=${MMPM_DEVICE_TEST_TIMEOUT:-180}
BUDGET=${MMPM_DEVICE_BUDGET:-420}
mkdir -p "$OUT" || exit 1

die() {
    echo "run.sh: FAILED: $*"
    exit 1
}
step() { echo; echo "=== [$(date -u +%H:%M:%S), ${SECONDS}s] $*"; }

# Everything below runs in main, its output through tee into run.log.
main() {
step "bundle"
[ -f "$BUNDLE/bin.tar.gz" ] && [ -f "$BUNDLE/manifest.txt" ] ||
    die "no bundle at $BUNDLE: run benches/device/bundle.sh on an x86-64 machine first and name target/device-bundle in the device tool's carry"
BIN=$(mktemp -d)
tar -C "$BIN" -xzf "$BUNDLE/bin.tar.gz" || die "cannot unpack $BUNDLE/bin.tar.gz"
cat "$BUNDLE/manifest.txt"
BUILD_ROOT=$(sed -n 's/^build_root=//p' "$BUNDLE/manifest.txt")
MMPM=$BIN/mmpm
[ -x "$MMPM" ] || die "the bundle holds no mmpm"

# The test binaries read their build folder's files (scenes, tests/data) and
# run $BUILD_ROOT/target/release/mmpm: make that folder this copy.
if [ "$BUILD_ROOT" != "$ROOT" ]; then
    if [ ! -e "$BUILD_ROOT" ]; then
        mkdir -p "$(dirname "$BUILD_ROOT")" && ln -s "$ROOT" "$BUILD_ROOT" || die "cannot link $BUILD_ROOT to $ROOT (the test binaries look there)"
        echo "linked $BUILD_ROOT -> $ROOT"
    elif [ "$(cd "$BUILD_ROOT" && pwd -P)" != "$(pwd -P)" ]; then
        echo "warning: $BUILD_ROOT exists and is not this copy: the tests read its files"
    fi
fi
if [ ! -x "$ROOT/target/release/mmpm" ] || ! cmp -s "$ROOT/target/release/mmpm" "$MMPM"; then
    if [ "$BUILD_ROOT" = "$ROOT" ] && [ -x "$ROOT/target/release/mmpm" ]; then
        : # a dry run in the build folder: its own (unstripped) mmpm is the same build
    else
        mkdir -p "$ROOT/target/release" && cp "$MMPM" "$ROOT/target/release/mmpm" || die "cannot put mmpm at target/release/mmpm"
    fi
fi

step "loaders and adapters"
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}
mkdir -p "$XDG_RUNTIME_DIR"
if ! ldconfig -p 2>/dev/null | grep 'libvulkan\.so\.1' >/dev/null; then
    ls "$BUNDLE"/gl/*.deb >/dev/null 2>&1 || die "no libvulkan.so.1 here and no loader .debs in $BUNDLE/gl (bundle.sh fetches them unless MMPM_BUNDLE_NO_DEBS=1)"
    [ "$(id -u)" = 0 ] || die "no libvulkan.so.1 here, and unpacking the loaders into / needs root"
    for f in "$BUNDLE"/gl/*.deb; do dpkg -x "$f" / || die "dpkg -x $f / failed"; done
    ldconfig
    echo "unpacked the loaders: $(cd "$BUNDLE/gl" && ls)"
fi
if [ -z "${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-}" ] && ! ls /usr/share/vulkan/icd.d/*nvidia* /etc/vulkan/icd.d/*nvidia* >/dev/null 2>&1 &&
    [ -f /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json ]; then
    export VK_DRIVER_FILES=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
    [ -f /usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json ] &&
        export __EGL_VENDOR_LIBRARY_FILENAMES=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
    echo "VK_DRIVER_FILES=$VK_DRIVER_FILES"
fi
{
    echo "## manifest"
    cat "$BUNDLE/manifest.txt"
    echo "## host"
    echo "$(date -u +%Y-%m-%dT%H:%M:%SZ) $(hostname) $(uname -r), $(nproc) CPUs: $(lscpu 2>/dev/null | sed -n 's/^Model name: *//p' | head -1)"
    echo "## nvidia-smi"
    if command -v nvidia-smi >/dev/null; then timeout 30 nvidia-smi; else echo "nvidia-smi not found"; fi
    echo "## mmpm adapters"
    timeout 60 "$MMPM" adapters
} >"$OUT/env.txt" 2>&1
cat "$OUT/env.txt"
grep -A100 '^## mmpm adapters' "$OUT/env.txt" | grep -i -- "$ADAPTER" | grep '(Vulkan' >/dev/null ||
    die "mmpm sees no Vulkan adapter whose name contains '$ADAPTER' (see the adapters above): check the driver (nvidia-smi), the loaders (ldconfig -p | grep libvulkan) and VK_DRIVER_FILES, or set MMPM_DEVICE_ADAPTER"

FAILED=()
if [ "${MMPM_DEVICE_TESTS:-1}" != 0 ]; then
    step "GPU tests (MMPM_NO_SKIP=1, MMPM_ADAPTER=$ADAPTER, ${TEST_TIMEOUT}s for all)"
    deadline=$((SECONDS + TEST_TIMEOUT))
    for t in "$BIN"/tests/*; do
        left=$((deadline - SECONDS))
        if [ "$left" -le 5 ]; then
            echo "--- $(basename "$t"): not run, the tests' ${TEST_TIMEOUT}s are spent"
            FAILED+=("$(basename "$t") (not run: time)")
            continue
        fi
        echo "--- $(basename "$t") (at most ${left}s)"
        # Of the verification binary, the families that run on both paths
        # (bar: V7/V8, contact: V1-V3); MMPM_DEVICE_TEST_FILTER replaces them.
        filters=()
        [ "$(basename "$t")" = mmpm-verification ] && filters=(bar:: contact::)
        [ -n "${MMPM_DEVICE_TEST_FILTER:-}" ] && filters=("$MMPM_DEVICE_TEST_FILTER")
        if ! MMPM_NO_SKIP=1 MMPM_ADAPTER=$ADAPTER timeout "$left" "$t" --test-threads 4 ${filters[@]+"${filters[@]}"}; then
            FAILED+=("$(basename "$t")")
        fi
    done
    echo "tests failed: ${FAILED[*]:-none}"
fi

step "sweep: $CASES over $SIZES particles on '$ADAPTER' (Vulkan), ${WORK} particle-steps a round, ${REPEAT} rounds"
SWEEP=$OUT/sweep.csv
rm -f "$SWEEP"
: >"$OUT/bench.md"
IFS=, read -r -a size_list <<<"$SIZES"
IFS=, read -r -a case_list <<<"$CASES"
for c in "${case_list[@]}"; do
    for n in "${size_list[@]}"; do
        [[ $n =~ ^[1-9][0-9]*$ ]] || die "bad size '$n' in MMPM_DEVICE_SIZES"
        if [ "$SECONDS" -ge "$BUDGET" ]; then
            echo "--- $c $n: not run, past the ${BUDGET}s budget"
            FAILED+=("sweep $c $n (not run: time)")
            continue
        fi
        steps=$(python3 -c "import sys; w, n, lo, hi = map(float, sys.argv[1:]); print(int(min(max(round(w / n), lo), hi)))" "$WORK" "$n" "$MIN_STEPS" "$MAX_STEPS") ||
            die "python3 is needed to size the steps"
        echo "--- $c $n particles, $steps steps x $REPEAT rounds (at most ${POINT_TIMEOUT}s)"
        rm -f "$OUT/point.csv"
        if timeout "$POINT_TIMEOUT" "$MMPM" bench --backend gpu --gpu-api vulkan --adapter "$ADAPTER" --case "$c" \
            --particles "$n" --steps "$steps" --warmup 10 --repeat "$REPEAT" --csv "$OUT/point.csv" >>"$OUT/bench.md"; then
            if [ -f "$SWEEP" ]; then tail -n +2 "$OUT/point.csv" >>"$SWEEP"; else cp "$OUT/point.csv" "$SWEEP"; fi
        else
            echo "--- $c $n: FAILED or timed out (rc $?)"
            FAILED+=("sweep $c $n")
        fi
        rm -f "$OUT/point.csv"
    done
done

step "summary"
if [ -f "$SWEEP" ]; then
    python3 - "$SWEEP" >"$OUT/summary.md" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
adapters = sorted({r["adapter"] for r in rows})
print(f"mmpm GPU sweep on {', '.join(adapters)}; particle-steps per second, best of the rounds\n")
print("| case | particles | grid nodes | steps | wall s | M particle-steps/s | ms/step | contact / single |")
print("|---|--:|--:|--:|--:|--:|--:|--:|")
single = {}
for r in rows:
    # the contact case's count includes its floor: match by the asked size (nearest single row)
    rate = float(r["particle_steps_per_second"])
    if r["case"] == "single":
        single[int(r["particles"])] = rate
for r in rows:
    n, rate, steps, wall = int(r["particles"]), float(r["particle_steps_per_second"]), int(r["steps"]), float(r["wall_seconds"])
    ratio = ""
    if r["case"] == "contact" and single:
        near = min(single, key=lambda k: abs(k - n))
        if abs(near - n) < 0.05 * n:
            ratio = f"{rate / single[near]:.2f}"
    print(f"| {r['case']} | {n} | {r['grid_nodes']} | {steps} | {wall:.3f} | {rate / 1e6:.2f} | {wall / steps * 1e3:.3f} | {ratio} |")
EOF
    cat "$OUT/summary.md"
else
    echo "no sweep point ran"
fi
rm -rf "$BIN"
echo
if [ ${#FAILED[@]} -gt 0 ]; then
    echo "run.sh: done in ${SECONDS}s with failures: ${FAILED[*]}"
    exit 1
fi
echo "run.sh: done in ${SECONDS}s, all passed"
}

main 2>&1 | tee "$OUT/run.log"
exit "${PIPESTATUS[0]}"
