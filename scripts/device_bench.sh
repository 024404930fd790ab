#!/usr/bin/env bash
# The device benchmark, prepared for a GPU machine (BENCHMARKS.md records what it prints).
# The machine has no Rust toolchain and fetches nothing, so the binary and the Vulkan loader
# travel with the working tree:
#
#   on the build machine, once:
#                 cargo build --release
#                 bash scripts/device_bench.sh --prepare      # stripped binary into .devbin/,
#                                                             # loader packages into .gl/
#   then copy the repository with .devbin/ and .gl/ to the GPU machine and run there:
#                 bash scripts/device_bench.sh                # about 7 minutes at most
#
# On the device it prints the adapter, then per scene one JSON line (also written to $OUT, 5
# files): the engine step for one 2000-cell rock (the lavapipe figure's scene) and for 100 and
# 500 copies of it (2e5 and 1e6 cells, enough to fill a GPU), and the laboratory crusher for
# 0.6 s from empty on both backends. The whole run takes a few minutes; the CPU side of each
# bench runs on the machine's own cores.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ "${1:-}" = "--prepare" ]; then
    mkdir -p .devbin .gl
    grep -qx '/.devbin/' .git/info/exclude 2>/dev/null || echo '/.devbin/' >>.git/info/exclude
    grep -qx '/.gl/' .git/info/exclude 2>/dev/null || echo '/.gl/' >>.git/info/exclude
    strip -o .devbin/conecrusher target/release/conecrusher
    lists=/tmp/amd64-lists
    mkdir -p "$lists/partial"
    o="-oAPT::Architecture=amd64 -oAPT::Architectures=amd64 -oDir::State::Lists=$lists"
    # shellcheck disable=SC2086
    apt-get $o update -qq
    # shellcheck disable=SC2086
    (cd .gl && apt-get $o download libvulkan1 libegl1 libglvnd0 libopengl0 libgl1 libglx0 libgles2)
    ls -la .devbin .gl
    exit 0
fi

bin=.devbin/conecrusher
if [ ! -x "$bin" ]; then
    echo "no $bin: run 'bash scripts/device_bench.sh --prepare' here first" >&2
    exit 2
fi
out=${OUT:-out/device}
mkdir -p "$out"
# The loader only where the machine has none (unpacked over / it would replace one).
if ! ldconfig -p | grep -q libvulkan.so.1 && ls .gl/*.deb >/dev/null 2>&1; then
    for f in .gl/*.deb; do dpkg -x "$f" /; done
    ldconfig
fi
icd=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
if [ -f "$icd" ]; then
    export VK_DRIVER_FILES=$icd
    export __EGL_VENDOR_LIBRARY_FILENAMES=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
fi
nvidia-smi -L 2>/dev/null || echo "(no nvidia-smi)"
nproc

step() {
    local name=$1
    shift
    echo "== $name: $*"
    "$bin" bench gpu-step --json "$@" | tee "$out/$name.json"
}
# ROCKS and STEPS shrink it for a dry run on lavapipe: ROCKS="1 2" STEPS=5.
for rocks in ${ROCKS:-1 100 500}; do
    step "rocks_$rocks" --cells 2000 --rocks "$rocks" --steps "${STEPS:-100}"
done

for backend in gpu cpu; do
    echo "== lab crusher, ${LAB_S:-0.6} s, --backend $backend"
    "$bin" run resources/lab-crusher.json --time "${LAB_S:-0.6}" --backend "$backend" --json \
        --out "/tmp/lab_$backend" >"$out/lab_$backend.json"
    python3 - "$out/lab_$backend.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
keys = ("backend", "adapter", "wall_s", "cell_steps_per_s", "cells_max", "power_kw")
print({k: d.get(k) for k in keys})
PY
done
