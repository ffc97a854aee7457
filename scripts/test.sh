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
# A domain of its own for this run, so concurrent runs never hear each other.
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
echo "[test] ROS_DOMAIN_ID=$ROS_DOMAIN_ID"
cd "$here"
# examples/hil is the HIL example (a user's controller in the loop); CI runs it too.
exec python -m pytest -p no:cacheprovider test examples/hil "$@"
