#!/usr/bin/env bash
# Mutation score of the ROS-free core, measured by mutmut (issue 21, doc/testing.md).
#   scripts/mutation.sh [--only PACKAGE[,PACKAGE...]] [--jobs N]
# PACKAGE: numerics runtime settings faults sensors control metrics loop (default: all,
# one after another).  Each package runs in a scratch copy under build/mutation/PACKAGE
# (the worktree is never edited) against the fast ROS-free tests: every test/test_*.py
# that starts no ROS (no rclpy, no installed executable, no subprocess) and is no linter,
# less its tests marked ros and those of FMUs (each run would compile the test FMUs).
# Prints a score line per package and writes build/mutation/PACKAGE/survivors.txt (the
# diff of every surviving mutant).  Runs under nice -n 19.  Not part of the tests or CI.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv="${DYNSIM_VENV:-$here/.venv}"
all=(numerics runtime settings faults sensors control metrics loop)
only=''
jobs=2
while [ $# -gt 0 ]; do
  case "$1" in
    --only) only="${2:-}"; shift 2 ;;
    --jobs) jobs="${2:-}"; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "mutation.sh: error: unknown argument '$1' (allowed: --only PACKAGE, --jobs N)" >&2
       exit 2 ;;
  esac
done
if ! [[ "$jobs" =~ ^[1-9][0-9]*$ ]]; then
  echo "mutation.sh: error: --jobs '$jobs' is not a positive integer" >&2
  exit 2
fi
packages=("${all[@]}")
if [ -n "$only" ]; then
  IFS=',' read -r -a packages <<< "$only"
  for p in "${packages[@]}"; do
    if ! printf '%s\n' "${all[@]}" | grep -qx -- "$p"; then
      echo "mutation.sh: error: --only '$p' is not a core package (allowed: ${all[*]})" >&2
      exit 2
    fi
  done
fi
if [ ! -x "$venv/bin/mutmut" ]; then
  echo "mutation.sh: error: $venv/bin/mutmut is missing: pip install mutmut (scripts/requirements-dev.txt)" >&2
  exit 2
fi

# The files mutated for each package.  loop: only its judging code, not the runners.
mutate_globs() {
  case "$1" in
    metrics) echo 'dynsim_ros/metrics.py' ;;
    loop) printf '%s\n' 'dynsim_ros/loop/judging/*' dynsim_ros/loop/scenario/fault_schedule.py ;;
    settings) printf '%s\n' 'dynsim_ros/settings/*' 'dynsim_ros/params/*' ;;
    *) echo "dynsim_ros/$1/*" ;;
  esac
}

# The fast ROS-free tests.
fast_tests() {
  (cd "$here" && grep -L -E 'rclpy|installed\(|subprocess|launch|_harness|ros_module|\(ros\)|[(,] *ros[,)]' \
     test/test_*.py | grep -v -E 'test_(flake8|pep257)\.py$')
}

export PATH="$venv/bin:$PATH" AMENT_PREFIX_PATH="$venv"
unset PYTHONPATH
for package in "${packages[@]}"; do
  work="$here/build/mutation/$package"
  rm -rf "$work"
  mkdir -p "$work/test"
  cp -r "$here/dynsim_ros" "$work/"
  find "$work" -name __pycache__ -prune -exec rm -rf {} +
  cp "$here/pytest.ini" "$work/"
  cp -r "$here/config" "$work/"                # the scenario files (loop.scenario.config_path)
  cp "$here"/test/*.py "$work/test/"
  [ -d "$here/test/fmus" ] && cp -r "$here/test/fmus" "$work/test/"
  {
    echo '[mutmut]'
    echo 'source_paths = dynsim_ros'
    echo 'also_copy = config'
    echo 'only_mutate ='
    mutate_globs "$package" | sed 's/^/    /'
    echo 'pytest_add_cli_args_test_selection ='
    fast_tests | sed 's/^/    /'
    printf 'pytest_add_cli_args =\n    -p\n    no:cacheprovider\n    -m\n    not ros\n    -k\n    not fmu\n'
    # A loaded machine (shared cores) slows a run down many times; 30x before a timeout.
    echo 'timeout_multiplier = 30.0'
  } > "$work/setup.cfg"
  echo "[mutation] $package: $(mutate_globs "$package" | tr '\n' ' ')against $(fast_tests | wc -l) test files"
  start=$(date +%s)
  (cd "$work" && nice -n 19 mutmut run --max-children "$jobs" > mutmut.log 2>&1) || {
    echo "[mutation] $package: mutmut failed, see $work/mutmut.log" >&2
    tail -20 "$work/mutmut.log" >&2
    exit 1
  }
  seconds=$(( $(date +%s) - start ))
  (cd "$work" && mutmut results --all true > results.txt 2>&1)
  # The diff of every survivor, in one process (``mutmut show`` starts one per mutant).
  (cd "$work" && awk -F': ' '$2 == "survived" {print $1}' results.txt | nice -n 19 python -c '
import sys
from mutmut.mutation.diff_apply import find_mutant, get_diff_for_mutant
for name in sys.stdin.read().split():
    print(f"# {name}")
    print(get_diff_for_mutant(name, path=find_mutant(name).path))
' > survivors.txt 2>&1)
  awk -F': ' -v pkg="$package" -v secs="$seconds" -v day="$(date -u +%F)" '
    NF >= 2 { n[$NF]++; total++ }
    END {
      killed = n["killed"] + n["timeout"]; counted = total - n["skipped"]
      printf "[mutation] %s %s: %d mutants, %d killed, %d timeout, %d survived, %d not covered " \
             "by a test, %d suspicious: score %.1f %% (%d s)\n", day, pkg, total, n["killed"],
             n["timeout"], n["survived"], n["no tests"], n["suspicious"],
             counted ? 100 * killed / counted : 0, secs
    }' "$work/results.txt" | tee "$work/score.txt"
done
