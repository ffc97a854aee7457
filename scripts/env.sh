# Source this file to use the built dynsim_ros: `source scripts/env.sh`.
# It activates the venv, points the ament index at the right prefix and
# sources the colcon install space (when it exists).
_dynsim_here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
_dynsim_venv="${DYNSIM_VENV:-$_dynsim_here/.venv}"
mkdir -p "$_dynsim_here/log"
# shellcheck source=/dev/null
source "$_dynsim_venv/bin/activate"
if [ "${ROS_DISTRO:-}" != "jazzy" ]; then
  # The ROS wheels keep their ament index in the venv prefix.
  export AMENT_PREFIX_PATH="$_dynsim_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
if [ -f "$_dynsim_here/install/setup.bash" ]; then
  # shellcheck source=/dev/null
  source "$_dynsim_here/install/setup.bash"
fi
unset _dynsim_here _dynsim_venv
