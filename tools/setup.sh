#!/usr/bin/env bash
# Idempotent set-up of the project: venv (the ROS 2 Jazzy prefix, from PyPI wheels) with the
# exact lock, then the colcon workspace. Sourced by ./fly and ./run_tests; every slow step is
# skipped when its inputs have not changed (stamps in .venv/.stamps).
#
# Environment: PYTHON (default python3.11), PAYLOAD_SETUP_QUIET=1 to silence progress.
set -euo pipefail
_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
_python=${PYTHON:-python3.11}
_venv=$_root/.venv
_stamps=$_venv/.stamps

_say() { [ "${PAYLOAD_SETUP_QUIET:-0}" = 1 ] || echo "[setup] $*" >&2; }
_die() { echo "[setup] ERROR: $*" >&2; exit 1; }
_hash() { sha256sum "$@" | sha256sum | cut -c1-16; }

# 1. Python 3.11 (the ROS wheels are cp311): checked only when the venv is (re)made below,
# not on every ./fly (a pyenv shim takes ~0.3 s to start an interpreter).
_check_python() {
  if ! command -v "$_python" >/dev/null 2>&1; then
    _die "$_python not found. The ROS 2 Jazzy wheels need CPython 3.11: install it (e.g. pyenv install 3.11) or set PYTHON=/path/to/python3.11."
  fi
  "$_python" -c 'import sys; assert sys.version_info[:2] == (3, 11)' 2>/dev/null \
    || _die "$_python is not CPython 3.11 ($("$_python" --version 2>&1)). Set PYTHON=/path/to/python3.11."
}

# 2. The venv with the exact lock.
# The install recipe version: bump it when the way the lock is installed changes.
_recipe=3  # 3: byte-compiled at install (PYTHONDONTWRITEBYTECODE=1 is common here); not
# `uv pip sync`: it would uninstall the egg-info records inside the ROS wheels with their files
_lock_hash=$(echo "$_recipe" | cat - "$_root/requirements.lock" | sha256sum | cut -c1-16)
if [ ! -x "$_venv/bin/python" ] || [ "$(cat "$_stamps/lock" 2>/dev/null)" != "$_lock_hash" ]; then
  _check_python
  _avail_kb=$(df -Pk "$_root" | awk 'NR==2 {print $4}')
  [ "${_avail_kb:-0}" -gt 1500000 ] || _die "less than 1.5 GB free on $(df -P "$_root" | awk 'NR==2 {print $6}'): free some disk space and run again."
  # A creation cut short (Ctrl-C, a killed job) leaves bin/python without pip or uv: start it
  # again instead of failing on the missing pip.
  if [ -x "$_venv/bin/python" ] && [ ! -x "$_venv/bin/uv" ] \
      && ! "$_venv/bin/python" -m pip --version >/dev/null 2>&1; then
    _say "the virtual environment .venv is incomplete (an interrupted set-up): creating it again"
    rm -rf "$_venv"
  fi
  if [ ! -x "$_venv/bin/python" ]; then
    _say "creating the virtual environment .venv ($($_python --version))"
    "$_python" -m venv "$_venv" || _die "python -m venv failed (on Debian: apt-get install python3.11-venv)."
  fi
  if [ ! -x "$_venv/bin/uv" ]; then
    _say "installing the installer (uv, pinned in requirements.lock)"
    _uv_pin=$(grep -E '^uv==' "$_root/requirements.lock")
    "$_venv/bin/python" -m pip install --quiet --disable-pip-version-check "$_uv_pin" \
      || _die "pip could not install $_uv_pin: is PyPI reachable (network, proxy, /etc/pip.conf)?"
  fi
  _say "installing requirements.lock ($(grep -vc '^#' "$_root/requirements.lock") exact pins, ROS 2 Jazzy wheels included)"
  # uv ignores /etc/pip.conf; pass its CA bundle when there is one.
  _cert=$(sed -n 's/^cert *= *//p' /etc/pip.conf 2>/dev/null | head -n 1)
  [ -n "$_cert" ] && export SSL_CERT_FILE=${SSL_CERT_FILE:-$_cert}
  "$_venv/bin/uv" pip install --quiet --compile-bytecode --python "$_venv/bin/python" -r "$_root/requirements.lock" \
    || _die "installing requirements.lock failed: is PyPI reachable? (uv's message is above)"
  mkdir -p "$_stamps"
  echo "$_lock_hash" > "$_stamps/lock"
  rm -f "$_stamps/build"
fi

# 3. The colcon workspace.
# shellcheck source=tools/env.sh
source "$_root/tools/env.sh"
_src_hash=$(cd "$_root" && find ros_ws/src tools/cmake -type f -not -path '*/__pycache__/*' \
  -not -name '*.pyc' -print0 | sort -z | xargs -0 sha256sum | sha256sum | cut -c1-16)
if [ "$(cat "$_stamps/build" 2>/dev/null)" != "$_src_hash" ] || [ ! -d "$_root/ros_ws/install" ]; then
  _say "building the colcon workspace ros_ws (log: ros_ws/log/latest_build)"
  (cd "$_root/ros_ws" && colcon build --merge-install --event-handlers console_cohesion- summary+ \
      --cmake-args -DBUILD_TESTING=OFF \
      "-DCMAKE_PROJECT_INCLUDE=$_root/tools/cmake/fix_wheel_include_dirs.cmake" \
      "-DPython3_EXECUTABLE=$_venv/bin/python" >&2) \
    || _die "colcon build failed: see the messages above and ros_ws/log/latest_build/*/stdout_stderr.log"
  # Byte-compile the workspace's Python once (nodes start faster; colcon does not).
  "$_venv/bin/python" -m compileall -q -j 2 "$_root/ros_ws/install/lib/python3.11/site-packages" \
    >/dev/null || _die "byte-compiling ros_ws/install failed"
  echo "$_src_hash" > "$_stamps/build"
fi
# 4-6. The numba kernels compiled ahead of time (numba.pycc, payload_common/aot.py) into
# extension modules of the install tree, so that no flight compiles nor imports numba: the
# simulator's (payload_sim/kernel_abi.py), the drone agent's and the payload controller's
# (control.backend: compiled); each only when its sources, aot.py or the lock changed.
_site=$_root/ros_ws/install/lib/python3.11/site-packages
# _aot_kernels STAMP PACKAGE BUILD_MODULE EXTENSION WHAT FILE...: build one extension.
_aot_kernels() {
  local stamp=$1 pkg=$2 build=$3 ext=$4 what=$5 hash
  shift 5
  hash=$( (cat "$_stamps/lock" "$_root/ros_ws/src/payload_common/payload_common/aot.py"; \
    cd "$_root/ros_ws/src/$pkg/$pkg" && cat "$@") | sha256sum | cut -c1-16)
  if [ "$(cat "$_stamps/$stamp" 2>/dev/null)" != "$hash" ] \
      || ! compgen -G "$_site/$ext.*.so" >/dev/null; then
    _say "compiling $what ahead of time ($pkg.$build, 20-40 s)"
    rm -f "$_site"/"$ext".*.so
    "$_venv/bin/python" -m "$pkg.$build" "$_site" >&2 \
      || _die "compiling $what failed (numba, a C compiler: see above)"
    echo "$hash" > "$_stamps/$stamp"
  fi
}
_aot_kernels kernels payload_sim build_kernels payload_sim_kernels "the simulator's kernels" \
  kernels.py kernel_abi.py build_kernels.py
_aot_kernels agent_kernels drone_agent build_agent_kernels drone_agent_kernels \
  "the drone agent's kernel" agent_kernels.py agent_kernel_abi.py build_agent_kernels.py
_aot_kernels control_kernels payload_controller build_control_kernels \
  payload_controller_kernels "the payload controller's kernel" control_kernels.py \
  control_kernel_abi.py build_control_kernels.py
unset -f _aot_kernels _check_python
unset _root _python _venv _stamps _recipe _lock_hash _src_hash _avail_kb _uv_pin _cert _site
