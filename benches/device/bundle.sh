#!/usr/bin/env bash
# Prepares what benches/device/run.sh needs on the GPU machine, which has no
# Rust toolchain and no network (see run.sh's header): builds here, then puts
# into target/device-bundle/ (ignored by git; name it in the device tool's
# `carry`):
#   bin.tar.gz    the release mmpm and the GPU test binaries, stripped
#   gl/*.deb      the Vulkan/EGL loaders (libvulkan1, libegl1, libglvnd0, ...)
#                 for a machine whose image lacks them (run.sh unpacks them
#                 only where `ldconfig -p` has no libvulkan.so.1)
#   manifest.txt  where and from which commit the binaries were built, and
#                 which test binary is which
# Usage: benches/device/bundle.sh   (from anywhere; x86-64 Linux, as the device)
# Environment: MMPM_BUNDLE (output folder, default target/device-bundle),
# MMPM_BUNDLE_NO_DEBS=1 (skip the loader download, e.g. offline).
set -euo pipefail

die() {
    echo "bundle.sh: $*" >&2
    exit 1
}

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
BUNDLE=${MMPM_BUNDLE:-$ROOT/target/device-bundle}
[ "$(uname -m)" = x86_64 ] || die "this machine is $(uname -m); the device machine is x86-64: build the bundle on an x86-64 Linux machine"
command -v cargo >/dev/null || die "cargo not found: install Rust (rustup.rs)"
command -v python3 >/dev/null || die "python3 not found (it reads cargo's JSON messages)"
command -v strip >/dev/null || die "strip not found: install binutils"

cd "$ROOT"
rm -rf "$BUNDLE"
mkdir -p "$BUNDLE/stage/tests" "$BUNDLE/gl"
echo "bundle.sh: cargo build --release" >&2
cargo build --release --quiet
cp target/release/mmpm "$BUNDLE/stage/mmpm"

# The GPU tests: the GPU path against the CPU reference, the verification
# scenes that run on both paths, and mmpm bench's GPU table.
TESTS=(mmpm:cpu_vs_gpu mmpm:verification mmpm-cli:bench)
for t in "${TESTS[@]}"; do
    pkg=${t%%:*} name=${t#*:}
    echo "bundle.sh: cargo test --release -p $pkg --test $name --no-run" >&2
    exe=$(cargo test --release --quiet -p "$pkg" --test "$name" --no-run --message-format=json |
        python3 -c '
import json, sys
name = sys.argv[1]
exes = [m["executable"] for m in map(json.loads, sys.stdin)
        if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == name and m["profile"]["test"]]
print(exes[-1] if exes else "")' "$name")
    [ -n "$exe" ] || die "cargo built no test binary for -p $pkg --test $name"
    cp "$exe" "$BUNDLE/stage/tests/$pkg-$name"
done
strip "$BUNDLE/stage/mmpm" "$BUNDLE"/stage/tests/*
COMMIT=$(git rev-parse HEAD)
DIRTY=$(git status --porcelain --untracked-files=no | head -1)
{
    echo "build_root=$ROOT"
    echo "commit=$COMMIT${DIRTY:+ (with uncommitted changes)}"
    echo "built=$(date -u +%Y-%m-%dT%H:%M:%SZ) on $(hostname), $(rustc --version 2>/dev/null || echo rustc)"
    echo "tests=${TESTS[*]}"
} >"$BUNDLE/manifest.txt"
tar -C "$BUNDLE/stage" -czf "$BUNDLE/bin.tar.gz" .
rm -rf "$BUNDLE/stage"

if [ "${MMPM_BUNDLE_NO_DEBS:-0}" != 1 ]; then
    command -v apt-get >/dev/null || die "apt-get not found: fetch libvulkan1 libegl1 libglvnd0 libopengl0 libgl1 libglx0 libgles2 (amd64 .deb) into $BUNDLE/gl yourself, or set MMPM_BUNDLE_NO_DEBS=1"
    lists=$(mktemp -d)
    o=(-oAPT::Architecture=amd64 -oAPT::Architectures=amd64 "-oDir::State::Lists=$lists")
    mkdir -p "$lists/partial"
    apt-get "${o[@]}" update -qq || die "apt-get update failed (network?): set MMPM_BUNDLE_NO_DEBS=1 to bundle without the loaders"
    (cd "$BUNDLE/gl" && apt-get "${o[@]}" download -qq libvulkan1 libegl1 libglvnd0 libopengl0 libgl1 libglx0 libgles2) ||
        die "apt-get download of the loaders failed"
    rm -rf "$lists"
fi
echo "bundle.sh: $(du -sh "$BUNDLE" | cut -f1) in $BUNDLE:" >&2
ls -l "$BUNDLE" "$BUNDLE/gl" >&2
cat "$BUNDLE/manifest.txt" >&2
