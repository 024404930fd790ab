#!/usr/bin/env bash
# Installs what the build, the main job and the tests need on a fresh Debian machine:
# libclang (fmi-sys generates its FMI 3.0 bindings with bindgen), a TrueType font (chart
# text), a Vulkan loader and Mesa's drivers (lavapipe: the software GPU the GPU tests run on
# where there is no real one), the Windows cross-build (the Rust target x86_64-pc-windows-gnu,
# Debian's mingw-w64) and wine64 to run the Windows DLL in the tests, binutils' strip for the
# FMU's Linux library, and the Python venv with
# the pinned packages of tests/python/requirements.txt. Whatever cannot be installed stops the
# set-up with a message saying which.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null 2>&1; then
  echo "cargo not found: install the Rust toolchain (rustup) first" >&2
  exit 1
fi

need=()
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] || need+=(fonts-dejavu-core)
for p in binutils libclang-dev libvulkan1 mesa-vulkan-drivers gcc-mingw-w64-x86-64 wine64; do
  dpkg -s "$p" >/dev/null 2>&1 || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
  if ! command -v apt-get >/dev/null 2>&1; then
    echo "missing ${need[*]} and no apt-get to install them" >&2
    exit 1
  fi
  SUDO=""
  if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq || true
  $SUDO apt-get install -y --no-install-recommends "${need[@]}" \
    || { echo "could not install ${need[*]} with apt-get" >&2; exit 1; }
fi

windows=x86_64-pc-windows-gnu
if ! rustup target list --installed 2>/dev/null | grep -qx "$windows"; then
  command -v rustup >/dev/null 2>&1 \
    || { echo "rustup not found: the Rust target $windows cannot be added" >&2; exit 1; }
  rustup target add "$windows" \
    || { echo "could not add the Rust target $windows (rustup target add $windows)" >&2; exit 1; }
fi

if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/pip install --quiet --disable-pip-version-check -r tests/python/requirements.txt
