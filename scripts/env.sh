# Sourced by the other scripts: one place for the environment every run needs.
# DDS discovery must stay on this machine (no multicast on the network interface).
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export RMW_IMPLEMENTATION=${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${DUALROTOR_VENV:-$REPO_ROOT/.venv}"
