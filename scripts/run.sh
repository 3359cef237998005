#!/usr/bin/env bash
# Main job: the live rig on the default configuration (config/rig.yaml) and the recorder in the
# background, the monitor dashboard in the foreground. Ctrl-C (or the end of --duration S)
# stops everything cleanly: the rig first, then the recorder by SIGINT so that its bag is
# finished, and prints where the recording is.
#
#   bash scripts/run.sh                 # until Ctrl-C
#   bash scripts/run.sh --duration 30   # scripted: 30 s, then stop
#   RECORDINGS_DIR=/data bash scripts/run.sh   # bags elsewhere than recordings/
#   source scripts/env.sh; .venv/bin/ramp --to-rpm 12000 --rate-rpm-per-s 100   # 2nd terminal
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"

duration=""
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration="${2:?--duration needs seconds}"; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "run.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
done

bash "$REPO_ROOT/scripts/setup.sh"
cd "$REPO_ROOT"
recordings="${RECORDINGS_DIR:-recordings}"
mkdir -p "$recordings"
out="$recordings/dualrotor_$(date +%Y_%m_%d-%H_%M_%S)"
rig_pid=""
recorder_pid=""

stop_all() {
  trap - EXIT INT TERM
  # Each background process gets exactly one SIGINT (they run in their own sessions, so the
  # terminal's Ctrl-C does not reach them twice and interrupt the bag's finish).
  for pid in $rig_pid $recorder_pid; do
    kill -INT "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
  echo
  echo "recording: $out   (inspect: $VENV/bin/dualrotor bag info $out)"
  echo "logs:      $out.recorder.log, $out.rig.log"
}
trap stop_all EXIT
trap 'exit 130' INT TERM

# The recorder first, so that it is subscribed when the rig's first blocks come out.
setsid "$VENV/bin/recorder" --ros-args -p output_dir:="$out" > "$out.recorder.log" 2>&1 &
recorder_pid=$!
setsid "$VENV/bin/rig" --ros-args --params-file config/rig.yaml > "$out.rig.log" 2>&1 &
rig_pid=$!

if [ -n "$duration" ]; then
  timeout --signal=INT "$duration" "$VENV/bin/monitor" --plain || true
else
  "$VENV/bin/monitor" || true
fi
