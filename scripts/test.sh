#!/usr/bin/env bash
# Set up (venv, ROS 2 Jazzy, colcon build) if needed, then run every test:
# the core, the nodes over real DDS, the console scripts, and the linters.
# Extra arguments go to pytest, e.g. `scripts/test.sh -k tank -x`.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$here/scripts/setup.sh"
set +u
# shellcheck source=/dev/null
source "$here/scripts/env.sh"
set -u
# test/conftest.py gives the run a ROS domain of its own: the first of 30..232
# whose /tmp/dynsim_ros_domain_<id>.lock it can flock, held while pytest runs
# (DYNSIM_TEST_DOMAIN_ID pins one). pytest prints it in its header.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
cd "$here"
# examples/hil is the HIL example (a user's controller in the loop); CI runs it too.
exec python -m pytest -p no:cacheprovider test examples/hil "$@"
