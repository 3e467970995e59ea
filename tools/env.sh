# Environment of the project's ROS 2 prefix. Sourced by tools/setup.sh, ./fly and ./run_tests.
# The venv (.venv) is the ROS 2 Jazzy prefix (PyPI wheels); ros_ws/install is the workspace
# overlay (colcon --merge-install). Nothing here reads a system ROS.
PAYLOAD_ROOT=${PAYLOAD_ROOT:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}
PAYLOAD_VENV=$PAYLOAD_ROOT/.venv
PAYLOAD_INSTALL=$PAYLOAD_ROOT/ros_ws/install
export PAYLOAD_ROOT PAYLOAD_VENV PAYLOAD_INSTALL
export VIRTUAL_ENV=$PAYLOAD_VENV
export PATH=$PAYLOAD_VENV/bin:$PATH
export AMENT_PREFIX_PATH=$PAYLOAD_INSTALL:$PAYLOAD_VENV
export CMAKE_PREFIX_PATH=$PAYLOAD_INSTALL:$PAYLOAD_VENV
export PYTHONPATH=$PAYLOAD_INSTALL/lib/python3.11/site-packages
export LD_LIBRARY_PATH=$PAYLOAD_INSTALL/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
# DDS stays on loopback, always.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export FASTRTPS_DEFAULT_PROFILES_FILE=$PAYLOAD_ROOT/tools/fastdds_localhost.xml
export ROS_LOG_DIR=${ROS_LOG_DIR:-$PAYLOAD_ROOT/log/ros}
export PYTHONUNBUFFERED=1
# numba's cache of just-in-time kernels (payload_sim.kernels where the ahead-of-time module
# does not match, e.g. a benchmark of a source tree), inside the install tree.
export NUMBA_CACHE_DIR=${NUMBA_CACHE_DIR:-$PAYLOAD_INSTALL/numba_cache}
export MPLBACKEND=Agg
