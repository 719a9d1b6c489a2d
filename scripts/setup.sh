#!/usr/bin/env bash
# Installs every Debian package m2as needs that is not installed yet (idempotent: does nothing
# when all are present). See third_party_notes.md for what each package is for.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config
  libtorch-dev            # LibTorch 1.13 C++ frontend and TorchScript
  libopenblas0-openmp     # fast BLAS that follows LibTorch's thread setting (docs/design.md#numerics)
  libeigen3-dev           # geometry (poses, rays)
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev libopencv-videoio-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libfmt-dev libyaml-cpp-dev libcli11-dev
  zlib1g-dev              # reads the gzipped IDX files of fashion-MNIST
  libgloo-dev             # c10d Gloo backend for multi-process training
  clang-format            # the formatting check of the test command (scripts/format.sh)
  clang libclang-rt-14-dev  # the sanitizer and libFuzzer build (scripts/build_sanitize.sh, fuzz.sh)
  libssl-dev              # SHA-256 of the inputs a run folder records (trainers/run/provenance.h)
  nlohmann-json3-dev      # JSON summaries, reports and the digits files of mnist-fashion
  python3-torch           # the Python module's torch (libtorch_python); tests read our files; torchrun launches ranks
  python3-dev pybind11-dev  # the Python module m2as (python/, docs/python.md)
  python3-pytest          # the Python module's tests (tests/python)
  "$@"                    # extra packages a caller asks for (e.g. get_mnist_fashion.sh)
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} Debian packages are installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"
