#!/usr/bin/env bash
# Side by side: Taichi's MLS-MPM (benches/peer/taichi_mpm.py) against
# `mmpm bench --case single`, same problem and particle count, run
# interleaved (each round runs every backend, Taichi then mmpm), and mmpm's
# two-field contact case against its own single case. Prints a Markdown
# table with the conditions and writes it, and every measurement as CSV, to
# the output folder.
#
# Usage: benches/peer/side_by_side.sh [options]    (from anywhere)
#   --particles N   particles of both programs     (PEER_PARTICLES, 262144)
#   --steps N       timed steps per round          (PEER_STEPS, 20)
#   --warmup N      untimed steps first            (PEER_WARMUP, 5)
#   --rounds N      interleaved rounds; best kept  (PEER_ROUNDS, 3)
#   --backends L    comma list of cpu2, cpu1, vulkan (PEER_BACKENDS, cpu2,cpu1,vulkan)
#                   cpuN: the CPU with N threads (Taichi cpu_max_num_threads,
#                   mmpm RAYON_NUM_THREADS); vulkan: Taichi's vulkan arch and
#                   mmpm's GPU path on Vulkan (lavapipe on a machine without a GPU)
#   --no-contact    leave out mmpm's contact case  (PEER_CONTACT=0)
#   --venv DIR      Python venv with taichi==1.7.4; made (python3 -m venv,
#                   pip install) if it has no taichi (MMPM_PEER_VENV, target/peer-venv)
#   --mmpm FILE     the mmpm binary; default: cargo build --release, then
#                   target/release/mmpm (MMPM_BIN)
#   --out DIR       where side_by_side.md and side_by_side.csv go
#                   (PEER_OUT, target/peer-bench)
# Environment: PEER_ADAPTER (mmpm --adapter filter on the vulkan backend).
set -euo pipefail

die() {
    echo "side_by_side.sh: $*" >&2
    exit 1
}

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
PARTICLES=${PEER_PARTICLES:-262144}
STEPS=${PEER_STEPS:-20}
WARMUP=${PEER_WARMUP:-5}
ROUNDS=${PEER_ROUNDS:-3}
BACKENDS=${PEER_BACKENDS:-cpu2,cpu1,vulkan}
CONTACT=${PEER_CONTACT:-1}
VENV=${MMPM_PEER_VENV:-$ROOT/target/peer-venv}
MMPM=${MMPM_BIN:-}
OUTDIR=${PEER_OUT:-$ROOT/target/peer-bench}
TAICHI_VERSION=1.7.4

while [ $# -gt 0 ]; do
    case "$1" in
        --particles) PARTICLES=${2:?--particles needs a value}; shift 2 ;;
        --steps) STEPS=${2:?--steps needs a value}; shift 2 ;;
        --warmup) WARMUP=${2:?--warmup needs a value}; shift 2 ;;
        --rounds) ROUNDS=${2:?--rounds needs a value}; shift 2 ;;
        --backends) BACKENDS=${2:?--backends needs a value}; shift 2 ;;
        --no-contact) CONTACT=0; shift ;;
        --venv) VENV=${2:?--venv needs a value}; shift 2 ;;
        --mmpm) MMPM=${2:?--mmpm needs a value}; shift 2 ;;
        --out) OUTDIR=${2:?--out needs a value}; shift 2 ;;
        -h | --help) sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
        *) die "unknown option '$1' (see --help)" ;;
    esac
done
for v in PARTICLES STEPS ROUNDS; do
    [[ ${!v} =~ ^[1-9][0-9]*$ ]] || die "${v,,} must be a positive integer, got '${!v}'"
done
[[ $WARMUP =~ ^[0-9]+$ ]] || die "warmup must be a non-negative integer, got '$WARMUP'"
IFS=, read -r -a BACKEND_LIST <<<"$BACKENDS"
for b in "${BACKEND_LIST[@]}"; do
    [[ $b =~ ^cpu[1-9][0-9]*$ || $b == vulkan ]] || die "unknown backend '$b': use cpu<threads> (cpu2, cpu1) or vulkan"
done

command -v python3 >/dev/null || die "python3 not found: install Python 3.8 to 3.12 (Taichi $TAICHI_VERSION has wheels for those), or point --venv at a venv that has taichi==$TAICHI_VERSION"
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}
mkdir -p "$XDG_RUNTIME_DIR" "$OUTDIR"

# --- the Taichi venv ---------------------------------------------------------
PY=$VENV/bin/python
have_taichi() { [ -x "$PY" ] && "$PY" -c "import taichi, sys; sys.exit('.'.join(map(str, taichi.__version__)) != '$TAICHI_VERSION')" >/dev/null 2>&1; }
if ! have_taichi; then
    if [ ! -x "$PY" ]; then
        echo "side_by_side.sh: making a venv at $VENV" >&2
        python3 -m venv "$VENV" || die "python3 -m venv $VENV failed: on Debian/Ubuntu install python3-venv, or give --venv a venv that has taichi==$TAICHI_VERSION"
    fi
    echo "side_by_side.sh: pip install taichi==$TAICHI_VERSION into $VENV" >&2
    "$PY" -m pip install --quiet --disable-pip-version-check "taichi==$TAICHI_VERSION" ||
        die "pip install taichi==$TAICHI_VERSION into $VENV failed (no network, or no wheel for $("$PY" -V 2>&1)?): give --venv a venv that has it"
    have_taichi || die "$VENV has no importable taichi $TAICHI_VERSION after pip install"
fi

# --- mmpm --------------------------------------------------------------------
if [ -z "$MMPM" ]; then
    command -v cargo >/dev/null || die "cargo not found: install Rust (rustup.rs) or give --mmpm a built mmpm binary"
    echo "side_by_side.sh: cargo build --release" >&2
    (cd "$ROOT" && cargo build --release --quiet) || die "cargo build --release failed"
    MMPM=$ROOT/target/release/mmpm
fi
[ -x "$MMPM" ] || die "mmpm binary '$MMPM' not found or not executable"
"$MMPM" bench --help | grep -- '--csv' >/dev/null || die "$MMPM has no 'bench --csv' (built before it was added): rebuild it"

# --- one measurement each ----------------------------------------------------
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
RAW=$OUTDIR/side_by_side.csv
echo "round,backend,program,case,particles,steps,seconds,particle_steps_per_s" >"$RAW"

# taichi BACKEND ROUND: one Taichi round; appends to RAW.
taichi_round() {
    local b=$1 r=$2 args line
    case $b in
        cpu*) args=(--arch cpu --threads "${b#cpu}") ;;
        vulkan) args=(--arch vulkan) ;;
    esac
    if ! line=$("$PY" "$ROOT/benches/peer/taichi_mpm.py" "${args[@]}" --particles "$PARTICLES" --steps "$STEPS" \
        --warmup "$WARMUP" --repeat 1 2>"$TMP/taichi.err" | grep '^taichi '); then
        cat "$TMP/taichi.err" >&2
        die "the Taichi run on $b failed (above)"
    fi
    local n s rate
    n=$(sed -n 's/.* particles=\([0-9]*\).*/\1/p' <<<"$line")
    s=$(sed -n 's/.* seconds=\([^ ]*\).*/\1/p' <<<"$line")
    rate=$(sed -n 's/.* particle_steps_per_s=\([^ ]*\).*/\1/p' <<<"$line")
    [ -n "$rate" ] || die "cannot read the Taichi line: $line"
    echo "$r,$b,taichi,single,$n,$STEPS,$s,$rate" >>"$RAW"
    echo "  round $r $b taichi single: $line" >&2
}

# mmpm BACKEND ROUND CASE: one mmpm round; appends to RAW.
mmpm_round() {
    local b=$1 r=$2 c=$3 args=() env=()
    case $b in
        cpu*) args=(--backend cpu); env=("RAYON_NUM_THREADS=${b#cpu}") ;;
        vulkan) args=(--backend gpu --gpu-api vulkan ${PEER_ADAPTER:+--adapter "$PEER_ADAPTER"}) ;;
    esac
    rm -f "$TMP/mmpm.csv"
    if ! env "${env[@]}" "$MMPM" bench --case "$c" "${args[@]}" --particles "$PARTICLES" --steps "$STEPS" \
        --warmup "$WARMUP" --repeat 1 --csv "$TMP/mmpm.csv" >"$TMP/mmpm.out" 2>"$TMP/mmpm.err"; then
        cat "$TMP/mmpm.err" >&2
        die "mmpm bench --case $c on $b failed (above)"
    fi
    # backend,adapter may hold commas (quoted): read the CSV with Python's csv module.
    local row label
    row=$(python3 - "$TMP/mmpm.csv" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
if len(rows) != 1:
    sys.exit(f"expected one result row, got {len(rows)}")
r = rows[0]
print(f"{r['particles']},{r['steps']},{r['wall_seconds']},{r['particle_steps_per_second']}\t{r['adapter'] or r['backend']}")
EOF
    ) || die "cannot read mmpm's CSV $TMP/mmpm.csv"
    IFS=$'\t' read -r row label <<<"$row"
    echo "$r,$b,mmpm,$c,$row" >>"$RAW"
    echo "  round $r $b mmpm $c: $label: $(cut -d, -f4 <<<"$row") particle-steps/s" >&2
    if [ "$b" = vulkan ]; then echo "$label" >"$TMP/adapter"; fi
    return 0
}

LOAD_BEFORE=$(cut -d' ' -f1-3 /proc/loadavg)
START=$(date -u +%Y-%m-%dT%H:%M:%SZ)
echo "side_by_side.sh: $ROUNDS round(s) of ${BACKEND_LIST[*]}, $PARTICLES particles, $STEPS steps after $WARMUP warm-up" >&2
for r in $(seq 1 "$ROUNDS"); do
    for b in "${BACKEND_LIST[@]}"; do
        taichi_round "$b" "$r"
        mmpm_round "$b" "$r" single
        if [ "$CONTACT" = 1 ]; then mmpm_round "$b" "$r" contact; fi
    done
done
LOAD_AFTER=$(cut -d' ' -f1-3 /proc/loadavg)

# --- the table ---------------------------------------------------------------
COMMIT=$(cd "$ROOT" && git rev-parse --short HEAD 2>/dev/null || echo unknown)
if [ "$COMMIT" != unknown ] && [ -n "$(cd "$ROOT" && git status --porcelain --untracked-files=no 2>/dev/null)" ]; then
    COMMIT="$COMMIT (with uncommitted changes)"
fi
CPU=$(lscpu 2>/dev/null | sed -n 's/^Model name: *//p' | head -1)
ADAPTERS=$("$MMPM" adapters 2>/dev/null | sed 's/^/    /' || true)
TAICHI=$("$PY" -c 'import taichi, sys; print("taichi %d.%d.%d, Python %s" % (*taichi.__version__, sys.version.split()[0]))' 2>/dev/null | tail -1)
MD=$OUTDIR/side_by_side.md
python3 - "$RAW" "$CONTACT" >"$TMP/table.md" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
contact = sys.argv[2] == "1"
backends = list(dict.fromkeys(r["backend"] for r in rows))
def best(b, prog, case):
    rs = [float(r["particle_steps_per_s"]) for r in rows if r["backend"] == b and r["program"] == prog and r["case"] == case]
    return max(rs) if rs else None
def parts(b, prog, case):
    return sorted({r["particles"] for r in rows if r["backend"] == b and r["program"] == prog and r["case"] == case})
name = {"vulkan": "Vulkan"}
head = "| backend | particles | Taichi best M p-steps/s | mmpm best M p-steps/s | mmpm / Taichi |"
rule = "|---|--:|--:|--:|--:|"
if contact:
    head += " mmpm contact best M p-steps/s | contact / single (mmpm) |"
    rule += "--:|--:|"
print(head)
print(rule)
for b in backends:
    label = f"CPU, {b[3:]} thread{'s' if b[3:] != '1' else ''}" if b.startswith("cpu") else name.get(b, b)
    t, m = best(b, "taichi", "single"), best(b, "mmpm", "single")
    n = "/".join(sorted(set(parts(b, "taichi", "single")) | set(parts(b, "mmpm", "single"))))
    line = f"| {label} | {n} | {t / 1e6:.3f} | {m / 1e6:.3f} | {m / t:.2f} |"
    if contact:
        c = best(b, "mmpm", "contact")
        line += f" {c / 1e6:.3f} | {c / m:.2f} |"
    print(line)
mismatch = [b for b in backends if parts(b, "taichi", "single") != parts(b, "mmpm", "single")]
if mismatch:
    print(f"\nwarning: Taichi and mmpm ran different particle counts on {', '.join(mismatch)}")
EOF
{
    echo "Side by side with Taichi ($ROUNDS interleaved round(s); best round of each; particle-steps per second of the whole step)"
    echo
    cat "$TMP/table.md"
    echo
    echo "Conditions:"
    echo "- started $START, ended $(date -u +%Y-%m-%dT%H:%M:%SZ) (${SECONDS} s with the set-up); host $(hostname), $(nproc) CPU(s): ${CPU:-unknown CPU}"
    echo "- load average (1, 5, 15 min) before: $LOAD_BEFORE; after: $LOAD_AFTER"
    echo "- mmpm commit $COMMIT, $("$MMPM" --version 2>/dev/null || echo mmpm); $TAICHI"
    echo "- $PARTICLES particles asked, $STEPS timed steps per round after $WARMUP warm-up steps, $ROUNDS round(s) of: ${BACKEND_LIST[*]}"
    if [ "$CONTACT" = 1 ]; then CASES="single and contact (USL-, uGIMP, CFL 0.5; contact: two fields, CFL 0.25)"; else CASES="single (USL-, uGIMP, CFL 0.5)"; fi
    echo "- mmpm: bench --case $CASES; Taichi: benches/peer/taichi_mpm.py (MLS-MPM, quadratic B-splines, CFL 0.5)"
    if [ -s "$TMP/adapter" ]; then
        echo "- mmpm's Vulkan adapter: $(cat "$TMP/adapter")${LP_NUM_THREADS:+; LP_NUM_THREADS=$LP_NUM_THREADS}"
    fi
    echo "- adapters (mmpm adapters):"
    echo "$ADAPTERS"
    echo "- every measurement: $RAW"
} | tee "$MD"
echo "side_by_side.sh: wrote $MD and $RAW" >&2
