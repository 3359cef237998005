#!/usr/bin/env bash
# Main job: the live rig on the default configuration (config/rig.yaml), the recorder and the
# vibration node (the numbers the monitor and Foxglove show) in the background, the monitor
# dashboard in the foreground. Ctrl-C (or the end of --duration S) stops everything cleanly:
# the rig first, then the others by SIGINT so that the bag is finished, and prints where the
# recording is. --foxglove also starts foxglove_server (ws://127.0.0.1:8765, loopback only).
#
#   bash scripts/run.sh                 # until Ctrl-C
#   bash scripts/run.sh --duration 30   # scripted: 30 s, then stop
#   bash scripts/run.sh --foxglove      # + live view in the Foxglove app, docs/foxglove/
#   RECORDINGS_DIR=/data bash scripts/run.sh   # bags elsewhere than recordings/
#   source scripts/env.sh; .venv/bin/ramp --to-rpm 12000 --rate-rpm-per-s 100   # 2nd terminal
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"

duration=""
foxglove=""
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration="${2:?--duration needs seconds}"; shift 2 ;;
    --foxglove) foxglove=1; shift ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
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
vibration_pid=""
foxglove_pid=""

stop_all() {
  trap - EXIT INT TERM
  # Each background process gets exactly one SIGINT (they run in their own sessions, so the
  # terminal's Ctrl-C does not reach them twice and interrupt the bag's finish).
  for pid in $rig_pid $recorder_pid $vibration_pid $foxglove_pid; do
    kill -INT "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
  echo
  echo "recording: $out   (inspect: $VENV/bin/dualrotor bag info $out)"
  echo "logs:      $out.recorder.log, $out.rig.log, $out.vibration.log${foxglove:+, $out.foxglove.log}"
}
trap stop_all EXIT
trap 'exit 130' INT TERM

# The recorder first, so that it is subscribed when the rig's first blocks come out.
setsid "$VENV/bin/recorder" --ros-args -p output_dir:="$out" > "$out.recorder.log" 2>&1 &
recorder_pid=$!
setsid "$VENV/bin/vibration" > "$out.vibration.log" 2>&1 &
vibration_pid=$!
if [ -n "$foxglove" ]; then
  setsid "$VENV/bin/foxglove_server" > "$out.foxglove.log" 2>&1 &
  foxglove_pid=$!
  for _ in $(seq 100); do   # its first line is the URL, or it exits with the reason
    grep -q '^foxglove_server: ' "$out.foxglove.log" 2>/dev/null && break
    kill -0 "$foxglove_pid" 2>/dev/null || break
    sleep 0.1
  done
  grep '^foxglove_server: ' "$out.foxglove.log" || true
  echo "Foxglove app: Open connection -> Foxglove WebSocket -> that URL; layout:"
  echo "  docs/foxglove/dualrotor_layout.json (Layouts -> Import from file)"
fi
# wait_for_subscribers: the rig holds at t = 0 until the recorder is matched.
setsid "$VENV/bin/rig" --ros-args --params-file config/rig.yaml -p wait_for_subscribers:=true \
  > "$out.rig.log" 2>&1 &
rig_pid=$!

if [ -n "$duration" ]; then
  timeout --signal=INT "$duration" "$VENV/bin/monitor" --plain || true
else
  "$VENV/bin/monitor" || true
fi
