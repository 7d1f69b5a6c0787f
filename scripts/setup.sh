#!/usr/bin/env bash
# Install what dewing needs on a Debian machine: the system libraries through apt-get (when this
# user may), then the Python packages through pip. Safe to run again: it only installs what is
# missing. Used by `make demo` and `make test`.
set -euo pipefail

DEBS="libeigen3-dev libsundials-dev libgtest-dev cmake g++ make clang-format"
PYTHON=${PYTHON:-python3}

missing=""
for p in $DEBS; do
  dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"
done
if [ -n "$missing" ]; then
  if [ "$(id -u)" = 0 ]; then
    echo "setup: installing Debian packages:$missing"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq $missing >/dev/null
  elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    echo "setup: installing Debian packages with sudo:$missing"
    sudo DEBIAN_FRONTEND=noninteractive apt-get update -qq
    sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >/dev/null
  else
    echo "setup: these Debian packages are missing:$missing" >&2
    echo "setup: install them with:  sudo apt-get install -y$missing" >&2
    exit 1
  fi
fi

# Python build and test requirements (pip skips what is already there).
"$PYTHON" -m pip install -q --disable-pip-version-check \
  "numpy>=1.24" "scipy>=1.10" "matplotlib>=3.7" "control>=0.10.1" "slycot>=0.6" "pytest>=7" \
  "scikit-build-core>=0.10" "pybind11>=2.12" "nbclient>=0.8" "nbformat>=5.9" "ipykernel>=6" \
  "meshio>=5.3" "tqdm>=4.60" "h5py>=3.8" "ruff>=0.4" "hypothesis>=6" "opinf>=0.5" "gmsh>=4.11" \
  "dask[distributed]>=2024.1"
