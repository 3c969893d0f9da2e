#!/usr/bin/env bash
# jaw_lab's one entry point on a fresh machine: installs into ./.venv when needed, then runs.
#   ./run.sh experiments [options]   the paper's experiments through the ROS 2 graph, bags + report
#   ./run.sh test [pytest options]   the test suite
#   ./run.sh bench                   the benchmarks (tables)
#   ./run.sh <jaw-lab subcommand>    any other jaw-lab command (run, report, replay, ...)
# DDS stays in shared memory (no network) unless JAW_LAB_NETWORK_DISCOVERY=1 is set; without ROS_DOMAIN_ID
# each graph claims a ROS domain no other jaw_lab process holds.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
stamp="$venv/.jaw_lab_installed"
if [ ! -f "$stamp" ] || [ "$here/requirements-test.txt" -nt "$stamp" ] || [ "$here/requirements.txt" -nt "$stamp" ] \
    || [ "$here/setup.py" -nt "$stamp" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$here/requirements-test.txt"
    "$venv/bin/pip" install --quiet --disable-pip-version-check --no-deps -e "$here"
    touch "$stamp"
fi
export AMENT_PREFIX_PATH="$venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
if [ "${JAW_LAB_NETWORK_DISCOVERY:-0}" != "1" ]; then
    export FASTDDS_BUILTIN_TRANSPORTS=SHM
    unset ROS_AUTOMATIC_DISCOVERY_RANGE ROS_LOCALHOST_ONLY
fi
# ROS_DOMAIN_ID stays as the caller left it: unset, every graph claims a domain of its own (jaw_tasks/ros/domain.py).
export ROS_LOG_DIR="${ROS_LOG_DIR:-${TMPDIR:-/tmp}/ros_log}"
cmd="${1:-experiments}"
[ $# -gt 0 ] && shift
case "$cmd" in
    test) cd "$here" && exec "$venv/bin/python" -m pytest -q "$@" ;;
    bench) cd "$here" && failed=()
        for b in bench/bench_*.py; do echo "== $b"; "$venv/bin/python" "$b" || failed+=("$b"); done
        [ ${#failed[@]} -eq 0 ] || { echo "benchmarks that failed: ${failed[*]}" >&2; exit 1; } ;;
    *) exec "$venv/bin/jaw-lab" "$cmd" "$@" ;;
esac
