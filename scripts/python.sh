#!/usr/bin/env bash
# The Python package's part of `make test` and `make bench`:
#   scripts/python.sh env     the virtual environment (created once, cached) and the wheel
#   scripts/python.sh test    env, then the pytest suite (Ray and Dask tests included)
#   scripts/python.sh bench   env, then `python -m vkxform.bench`
#   scripts/python.sh las-bench  env, then scripts/las_bench.py (vkxform apply against laspy)
#
# The environment lives outside the tree, in ${VKXFORM_PYENV:-~/.cache/vkxform/pyenv-PYVER}, and
# is rebuilt only when the requirements below change, so later runs skip the ~80 MB Ray install.
# VKXFORM_PY_EXTRAS=0 leaves out Ray and Dask (their tests then skip). The wheel is built with
# maturin into target/wheels from the same target/ as the Rust build, which it shares.
set -euo pipefail
cd "$(dirname "$0")/.."
what="${1:-test}"
shift || true

python="${PYTHON:-python3}"
if ! command -v "$python" >/dev/null 2>&1; then
  echo "python: $python not found; install Python 3.9 or newer (apt-get install python3 python3-venv)" >&2
  exit 1
fi
pyver=$("$python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
env_dir="${VKXFORM_PYENV:-${XDG_CACHE_HOME:-$HOME/.cache}/vkxform/pyenv-$pyver}"

# threadpoolctl: the benchmark also times numpy on one BLAS thread.
requirements=("maturin>=1.7,<2" "numpy" "scipy" "pytest" "threadpoolctl")
if [ "${VKXFORM_PY_EXTRAS:-1}" != "0" ]; then
  requirements+=("ray[data]>=2.9" "dask[array]" "psutil")
fi
stamp="${requirements[*]}"

start=$(date +%s)
if [ ! -x "$env_dir/bin/python" ] || [ "$(cat "$env_dir/.vkxform-requirements" 2>/dev/null)" != "$stamp" ]; then
  echo "python: creating $env_dir (${requirements[*]})"
  rm -rf "$env_dir"
  mkdir -p "$(dirname "$env_dir")"
  if ! "$python" -m venv "$env_dir" 2>/dev/null; then
    # Debian splits venv off; install it like scripts/setup.sh installs Vulkan.
    sudo=""
    [ "$(id -u)" -ne 0 ] && sudo="sudo"
    echo "python: installing python3-venv"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends python3-venv >/dev/null
    rm -rf "$env_dir"
    "$python" -m venv "$env_dir"
  fi
  "$env_dir/bin/python" -m pip install -q --upgrade pip
  "$env_dir/bin/python" -m pip install -q "${requirements[@]}"
  echo "$stamp" >"$env_dir/.vkxform-requirements"
  echo "python: environment ready in $(( $(date +%s) - start )) s"
else
  echo "python: using $env_dir"
fi

# laspy (with its lazrs LAZ backend): the independent reader of python/tests/test_las.py and
# the baseline of scripts/las_bench.py. Installed on top of the environment when missing, so
# that adding it rebuilds nothing.
las_requirements=("laspy==2.7.0" "lazrs>=0.6")
if ! "$env_dir/bin/python" -c "import laspy, lazrs" >/dev/null 2>&1; then
  echo "python: installing ${las_requirements[*]}"
  "$env_dir/bin/python" -m pip install -q "${las_requirements[@]}"
fi

# plyfile and pygltflib: the independent readers of python/tests/test_animate_outputs.py (the
# PLY frames and the .glb of `vkxform animate`), installed on top like laspy.
animate_requirements=("plyfile>=1.0" "pygltflib>=1.16")
if ! "$env_dir/bin/python" -c "import plyfile, pygltflib" >/dev/null 2>&1; then
  echo "python: installing ${animate_requirements[*]}"
  "$env_dir/bin/python" -m pip install -q "${animate_requirements[@]}"
fi

# The wheel, built as a newcomer's `pip install ./python` builds it (release, abi3).
rm -f target/wheels/vkxform-*.whl
VIRTUAL_ENV="$env_dir" "$env_dir/bin/maturin" build --release --quiet \
  --manifest-path python/Cargo.toml -i "$env_dir/bin/python" -o target/wheels
"$env_dir/bin/python" -m pip install -q --force-reinstall --no-deps target/wheels/vkxform-*.whl
echo "python: built and installed $(basename target/wheels/vkxform-*.whl) ($(( $(date +%s) - start )) s so far)"

case "$what" in
  env) ;;
  test)
    # The LAS tests run the command line on laspy's real files.
    ./scripts/testdata.sh
    ${CARGO:-cargo} build --release --quiet --bin vkxform
    # From the repository root, so that `import vkxform` is the installed wheel, not python/.
    "$env_dir/bin/python" -m pytest python/tests -p no:cacheprovider -q -ra "$@"
    ;;
  bench)
    # OpenBLAS kernel overrides, where this machine sets them, slow a current numpy: the
    # benchmark runs without them (tests keep them).
    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "$env_dir/bin/python" -m vkxform.bench "$@"
    ;;
  las-bench)
    ${CARGO:-cargo} build --release --quiet --bin vkxform
    ./scripts/testdata.sh
    "$env_dir/bin/python" scripts/las_bench.py "$@"
    ;;
  *)
    echo "usage: scripts/python.sh env|test|bench|las-bench [args]" >&2
    exit 2
    ;;
esac
