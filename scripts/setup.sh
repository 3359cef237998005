#!/usr/bin/env bash
# Create (or refresh) the project venv from the pinned lock file and install the package, which
# builds the model's C kernel (dualrotor_ros/model/csrc, a few seconds).
# Idempotent: a second run only reinstalls when requirements.lock, setup.py or the kernel's
# sources changed.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$REPO_ROOT"

pick_python() {
  for cand in ${PYTHON:-} python3.12 python3.11 python3; do
    if command -v "$cand" >/dev/null 2>&1 &&
       "$cand" -c 'import sys; sys.exit(0 if sys.version_info[:2] in ((3, 11), (3, 12)) else 1)' 2>/dev/null; then
      echo "$cand"; return 0
    fi
  done
  echo "need Python 3.11 or 3.12 (the ROS 2 Jazzy wheels are cp311/cp312)" >&2
  return 1
}

stamp="$VENV/.dualrotor-installed"
want="$(cat requirements.lock setup.py dualrotor_ros/model/kernel_build.py \
        dualrotor_ros/model/csrc/* | sha256sum | cut -d' ' -f1)"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  exit 0
fi
PY="$(pick_python)"
if [ ! -x "$VENV/bin/python" ]; then
  "$PY" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --upgrade pip==25.3
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements.lock
echo "installing dualrotor_ros and building its model kernel (C, a few seconds)"
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps -e .
echo "$want" > "$stamp"
echo "venv ready: $VENV"
