#!/usr/bin/env bash
# Set up (venv, ROS 2 Jazzy, colcon build) if needed, then run the closed-loop
# scenarios in real time over ROS topics and print what was measured.
# Arguments go to `loop` (default: all scenarios), e.g. `scripts/demo.sh aircraft_pitch`.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$here/scripts/setup.sh"
set +u
# shellcheck source=/dev/null
source "$here/scripts/env.sh"
set -u
# A domain in 1..29 unless one is set: test runs take theirs from 30..232 (test/conftest.py).
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 29) + 1 ))}"
cd "$here"
if [ $# -eq 0 ]; then set -- all; fi
exec "$here/install/dynsim_ros/lib/dynsim_ros/loop" "$@"
