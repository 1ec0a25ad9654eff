#!/usr/bin/env bash
# The device check: gpu-reflect on a real GPU beside lavapipe on the same machine, in under
# 4 minutes, on a machine with no network.
#
#   bash benches/device.sh prepare [--lavapipe]   # here, with the network: fills .device/
#   bash benches/device.sh run                    # there, in the repository's root
#
# `prepare` builds the release binary, strips it into .device/, downloads the Vulkan loader
# packages (libvulkan1 and the GL/EGL libraries the device notes name) into .device/*.deb, and
# with --lavapipe packs this machine's lavapipe driver and the libraries it needs beyond glibc
# into .device/lavapipe.tar.xz (41 MB; with the 13 MB stripped binary and the tree it fits a
# 64 MiB transfer). Checked here: the packed driver, unpacked elsewhere, opens llvmpipe.
#
# `run` unpacks the .debs, prints the adapter (`info`), then on the GPU and on lavapipe (when
# packed) `bench --kernels-only` (rays/s and photon paths/s, each beside the CPU reference on the
# same machine), the paper-scale `bench` and `demo --quick`'s phases, each step under its own
# time limit. Its output is the record: keep it with the commit (`gpu-reflect --version`).
set -uo pipefail
cd "$(dirname "$0")/.."
DEV=.device

prepare() {
    cargo build --release --locked || exit 1
    mkdir -p "$DEV"
    cp target/release/gpu-reflect "$DEV/" && strip "$DEV/gpu-reflect"
    mkdir -p .git/info && { grep -qx '/.device/' .git/info/exclude 2>/dev/null || echo '/.device/' >> .git/info/exclude; }
    local o='-oAPT::Architecture=amd64 -oAPT::Architectures=amd64 -oDir::State::Lists=/tmp/amd64'
    mkdir -p /tmp/amd64/partial
    # shellcheck disable=SC2086
    apt-get $o update -qq && (cd "$DEV" && apt-get $o download libvulkan1 libegl1 libglvnd0 libopengl0 libgl1 libglx0 libgles2)
    if [[ "${1:-}" == --lavapipe ]]; then
        local lvp=/usr/lib/x86_64-linux-gnu/libvulkan_lvp.so stage
        [[ -f $lvp ]] || { echo "no lavapipe here: apt-get install mesa-vulkan-drivers" >&2; exit 1; }
        stage=$(mktemp -d)
        mkdir -p "$stage/lavapipe/lib"
        cp -L "$lvp" "$stage/lavapipe/lib/"
        # Every library it needs but glibc and the C++ runtime, which the device has.
        ldd "$lvp" | awk '/=>/ {print $3}' | grep -Ev '/(libc|libm|libpthread|libdl|librt|libgcc_s|libstdc\+\+)\.so' |
            xargs -r -I{} cp -L {} "$stage/lavapipe/lib/"
        printf '{"file_format_version": "1.0.0", "ICD": {"library_path": "lib/libvulkan_lvp.so", "api_version": "1.1.230"}}\n' \
            > "$stage/lavapipe/lvp_icd.json"
        tar -C "$stage" -cJf "$DEV/lavapipe.tar.xz" lavapipe && rm -rf "$stage"
    fi
    du -sh "$DEV"/*
    echo "carry .device; there: bash benches/device.sh run"
}

# One step under a limit, its output as it comes; a step that fails or runs out is said and skipped.
step() {
    local limit=$1 name=$2
    shift 2
    echo "== $name"
    local t0=$SECONDS
    timeout "$limit" "$@"
    local rc=$?
    echo "-- $name: rc $rc, $((SECONDS - t0)) s"
}

suite() {
    local label=$1
    shift
    local bin=("$DEV/gpu-reflect" "$@")
    # Limits that keep both suites inside 4 minutes on a 16-core machine (on a 2-core one the
    # paper-scale bench runs out: its line says so).
    step 20 "$label: info" "${bin[@]}" info
    step 40 "$label: bench --kernels-only" "${bin[@]}" bench --kernels-only
    step 75 "$label: bench (the paper's workload, optimised)" "${bin[@]}" bench --spp 64
    step 60 "$label: demo --quick" "${bin[@]}" -q demo --quick --out "/tmp/device-demo-$label"
}

run() {
    [[ -x $DEV/gpu-reflect ]] || { echo "no $DEV/gpu-reflect: run 'bash benches/device.sh prepare' first and carry .device" >&2; exit 1; }
    for f in "$DEV"/*.deb; do [[ -f $f ]] && dpkg -x "$f" /; done
    ldconfig 2>/dev/null
    if [[ -z "${VK_DRIVER_FILES:-}" && -f /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json ]]; then
        export VK_DRIVER_FILES=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
        export __EGL_VENDOR_LIBRARY_FILENAMES=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
    fi
    "$DEV/gpu-reflect" --version
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv 2>/dev/null
    echo "cores: $(nproc)"
    suite gpu
    if [[ -f $DEV/lavapipe.tar.xz ]]; then
        local lvp
        lvp=$(mktemp -d)
        tar -C "$lvp" -xJf "$DEV/lavapipe.tar.xz"
        VK_DRIVER_FILES=$lvp/lavapipe/lvp_icd.json LD_LIBRARY_PATH=$lvp/lavapipe/lib suite lavapipe --adapter llvmpipe
    else
        echo "== lavapipe: not packed (prepare --lavapipe); the CPU reference figures above are the yardstick"
    fi
}

case "${1:-}" in
    prepare) shift; prepare "$@" ;;
    run) run ;;
    *) sed -n '2,17p' "$0"; exit 2 ;;
esac
