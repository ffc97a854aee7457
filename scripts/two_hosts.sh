#!/usr/bin/env bash
# Run a closed-loop scenario split over two "hosts": two network namespaces joined by a
# veth pair (10.77.0.1/24 and 10.77.0.2/24), the plant in one, the sensor, controller and
# the `loop` runner (its monitor) in the other, discovery over the subnet and UDP only
# (no shared memory between them).  Needs root (ip netns); exit status is loop's
# (0 healthy), or 4 when the namespaces cannot be made here.
#
#   sudo -E scripts/two_hosts.sh [SCENARIO] [loop options...]     (default: tank)
#
# How the plant lands in the other namespace without changing the runner: loop finds
# its executables through the ament index, so the script puts a prefix first in
# AMENT_PREFIX_PATH whose <plant>_plant is a wrapper that execs the real one under
# `ip netns exec <plant namespace>`; the other executables and config/ are the real ones.
set -eo pipefail

scenario="${1:-tank}"
shift || true
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=/dev/null
source "$here/scripts/env.sh"
set -u

if [ "$(id -u)" != 0 ]; then
  echo "two_hosts.sh: needs root (ip netns); run it with sudo -E" >&2
  exit 4
fi
tag="dyn$$"
ns_plant="${tag}p"
ns_loop="${tag}l"
tmp=$(mktemp -d)

cleanup() {
  ip netns del "$ns_plant" 2>/dev/null || true
  ip netns del "$ns_loop" 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT

if ! ip netns add "$ns_plant" 2>"$tmp/err" || ! ip netns add "$ns_loop" 2>>"$tmp/err"; then
  echo "two_hosts.sh: cannot create network namespaces here: $(tr '\n' ' ' <"$tmp/err")" >&2
  exit 4
fi
ip link add "${tag}a" type veth peer name "${tag}b"
ip link set "${tag}a" netns "$ns_plant"
ip link set "${tag}b" netns "$ns_loop"
for side in "$ns_plant:${tag}a:10.77.0.1" "$ns_loop:${tag}b:10.77.0.2"; do
  IFS=: read -r ns dev addr <<<"$side"
  ip -n "$ns" link set lo up
  ip -n "$ns" addr add "$addr/24" dev "$dev"
  ip -n "$ns" link set "$dev" up multicast on
  ip -n "$ns" route add 224.0.0.0/4 dev "$dev"
done

prefix=$(python3 -c 'from ament_index_python.packages import get_package_prefix as p; print(p("dynsim_ros"))')
plant=$(python3 - "$scenario" <<'EOF'
import sys
from dynsim_ros.loop.scenario import load_scenario
print(load_scenario(sys.argv[1]).plant)
EOF
)
fake="$tmp/prefix"
mkdir -p "$fake/lib/dynsim_ros" "$fake/share/ament_index/resource_index/packages" \
  "$fake/share"
touch "$fake/share/ament_index/resource_index/packages/dynsim_ros"
ln -s "$prefix/share/dynsim_ros" "$fake/share/dynsim_ros"
for exe in "$prefix"/lib/dynsim_ros/*; do
  ln -s "$exe" "$fake/lib/dynsim_ros/$(basename "$exe")"
done
rm "$fake/lib/dynsim_ros/${plant}_plant"
cat >"$fake/lib/dynsim_ros/${plant}_plant" <<EOF
#!/usr/bin/env bash
exec ip netns exec "$ns_plant" "$prefix/lib/dynsim_ros/${plant}_plant" "\$@"
EOF
chmod +x "$fake/lib/dynsim_ros/${plant}_plant"

export AMENT_PREFIX_PATH="$fake:${AMENT_PREFIX_PATH:-}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
export FASTDDS_BUILTIN_TRANSPORTS=UDPv4
echo "two_hosts.sh: plant ${plant}_plant in namespace $ns_plant (10.77.0.1); sensor," \
  "controller and loop in $ns_loop (10.77.0.2)"
status=0
ip netns exec "$ns_loop" "$prefix/lib/dynsim_ros/loop" "$scenario" "$@" || status=$?
exit "$status"
