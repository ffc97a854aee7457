#!/usr/bin/env bash
# Benchmarks of dynsim_ros against bare rclpy and scipy (issue 11): builds if needed,
# then runs scripts/bench.py, which prints one table of ratios and figures.
#   scripts/bench.sh [--quick] [--only offline,cpu,rate,latency,plants,clock]
# --quick takes under two minutes. Not part of the tests.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ ! -x "$here/install/dynsim_ros/lib/dynsim_ros/table_plant" ]; then
  bash "$here/scripts/setup.sh"
fi
set +u
# shellcheck source=/dev/null
source "$here/scripts/env.sh"
set -u
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}"
cd "$here"
exec python "$here/scripts/bench.py" "$@"
