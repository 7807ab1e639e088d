#!/usr/bin/env bash
# Everything a fresh machine needs before yana builds: a Rust toolchain (expected on PATH)
# and the system packages the build and the tests use. Idempotent; safe to rerun.
set -euo pipefail
command -v cargo >/dev/null || { echo "setup: cargo not found; install Rust (rustup) first" >&2; exit 1; }
need=()
command -v cc >/dev/null || need+=(gcc)
# iceoryx2's POSIX layer generates its bindings with bindgen, which loads libclang.
ldconfig -p 2>/dev/null | grep -q 'libclang[-0-9.]*\.so' || need+=(libclang-dev)
# The multi-host tests put two hosts in network namespaces (ip netns, veth).
command -v ip >/dev/null || need+=(iproute2)
command -v unshare >/dev/null || need+=(util-linux)
# deploy/make-certs.sh (mutual TLS between hosts, and the multi-host tests) uses openssl.
command -v openssl >/dev/null || need+=(openssl)
# The tests read what yana writes with the tools its users use: TensorBoard's own reader.
command -v python3 >/dev/null || need+=(python3)
python3 -m pip --version >/dev/null 2>&1 || need+=(python3-pip)
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
  else
    echo "setup: please install: ${need[*]}" >&2; exit 1
  fi
fi
# Python packages of those tests (user site when not root).
# TensorBoard's reader (event files), safetensors with NumPy and onnxruntime (exported actors),
# the Rerun SDK and viewer (recordings; the same minor version as the `rerun` crate in
# Cargo.toml, 0.36: 0.41 needs rustc 1.98), Cyclone DDS (the robot of the ROS 2 tests: a DDS
# that is not yana's; its wheel bundles libddsc) and mcap with mcap-ros2-support (the drive
# node's recordings, read as ROS 2 bags).
if ! python3 -c "import tensorboard, safetensors, numpy, onnxruntime, rerun, cyclonedds, mcap, mcap_ros2" 2>/dev/null \
    || ! python3 -c "import rerun, sys; sys.exit(not rerun.__version__.startswith('0.36.'))" 2>/dev/null; then
  pkgs=("tensorboard>=2.17" "safetensors>=0.4" "numpy" "onnxruntime>=1.17" "rerun-sdk==0.36.*" "cyclonedds==11.*" "mcap>=1.2" "mcap-ros2-support>=0.5")
  python3 -m pip install -q "${pkgs[@]}" || python3 -m pip install -q --user --break-system-packages "${pkgs[@]}"
fi
