#!/usr/bin/env bash
# Soak test (not in CI): a tank plant at 1 kHz for SOAK_SECONDS (default 600) in real time
# with a held inflow, then the three scenarios in a row (`loop all`).  Reports the plant's
# slips, frames lost on the way to a subscriber (gaps in the state stamps), and the
# growth of its resident memory; exit status 0 when there were no slips, no lost frames
# and `loop all` was healthy.
#
#   scripts/soak.sh                 # 10 minutes, then loop all
#   SOAK_SECONDS=60 scripts/soak.sh
#   SOAK_CATCH_UP=100 scripts/soak.sh   # the plant's max_catch_up_frames (default 10 = 10 ms)
set -eo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=/dev/null
source "$here/scripts/env.sh"
seconds="${SOAK_SECONDS:-600}"
status=0
python3 - "$seconds" "${SOAK_CATCH_UP:-10}" <<'EOF' || status=$?
import os
import signal
import subprocess
import sys
import time

from ament_index_python.packages import get_package_prefix
from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

seconds, catch_up = float(sys.argv[1]), int(sys.argv[2])
exe = os.path.join(get_package_prefix('dynsim_ros'), 'lib', 'dynsim_ros', 'tank_plant')
plant = subprocess.Popen([exe, '--ros-args', '-r', '__ns:=/soak', '-p', 'step_size:=0.001',
                          '-p', 'area:=0.01', '-p', 'resistance:=400.0',
                          '-p', 'initial_level:=0.1', '-p', 'diagnostics_period:=1.0',
                          '-p', f'max_catch_up_frames:={catch_up}'],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def rss_kib(pid):
    """Return the resident set size of a process [KiB]."""
    with open(f'/proc/{pid}/status') as status:
        for line in status:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    return 0


rclpy.init()
node = rclpy.create_node('soak_probe')
stamps = {'count': 0, 'gaps': 0, 'lost': 0, 'last': None}
diag = {}


def on_state(msg):
    ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    last = stamps['last']
    if last is not None and ns - last != 1_000_000:
        stamps['gaps'] += 1
        stamps['lost'] += max(round((ns - last) / 1_000_000) - 1, 0)
    stamps['last'] = ns
    stamps['count'] += 1


def on_diag(msg):
    for s in msg.status:
        if s.name == '/soak/tank: plant':
            diag.update({kv.key: kv.value for kv in s.values})


node.create_subscription(JointState, '/soak/state', on_state, 1000)
node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
pub = node.create_publisher(Float64, '/soak/inflow', 10)
start = time.monotonic()
while not diag and time.monotonic() - start < 30:
    rclpy.spin_once(node, timeout_sec=0.1)
rss0, t0, next_pub = rss_kib(plant.pid), time.monotonic(), 0.0
slips0 = int(diag.get('slips', 0))
while time.monotonic() - t0 < seconds:
    if time.monotonic() >= next_pub:
        pub.publish(Float64(data=5e-4))
        next_pub = time.monotonic() + 0.1
    rclpy.spin_once(node, timeout_sec=0.01)
rss1 = rss_kib(plant.pid)
plant.send_signal(signal.SIGINT)
code = plant.wait(timeout=10)
slips = int(diag.get('slips', 0)) - slips0
print(f'soak: {seconds:g} s at 1 kHz: {stamps["count"]} frames received, '
      f'{stamps["lost"]} lost in {stamps["gaps"]} gaps, {slips} slips '
      f"({diag.get('slipped_frames', '?')} frames slipped since start), lateness max "
      f"{diag.get('lateness_max', '?')} s, resident memory {rss0} -> {rss1} KiB "
      f'({rss1 - rss0:+d} KiB), plant exit status {code}')
sys.exit(0 if slips == 0 and stamps['lost'] == 0 and code == 0 else 1)
EOF
echo "soak: loop all"
"$(python3 -c 'from ament_index_python.packages import get_package_prefix as p; print(p("dynsim_ros"))')/lib/dynsim_ros/loop" all || status=$?
exit "$status"
