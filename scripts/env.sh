# shellcheck shell=bash
# The one place that sets up the fwds environment. Sourced by ./fwds, ./fwds-env and the
# Makefile (through ./fwds-env); also usable by hand: `source scripts/env.sh`.
#   FWDS_SKIP_OVERLAY=1  only the venv, not install/ (the Makefile builds with this).

FWDS_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export FWDS_ROOT
_fwds_venv="$FWDS_ROOT/.venv"

if [[ ! -x "$_fwds_venv/bin/python" ]]; then
  echo "fwds: no virtualenv at $_fwds_venv; run 'make setup' first" >&2
  return 1
fi

export VIRTUAL_ENV="$_fwds_venv"
export PATH="$_fwds_venv/bin:$PATH"

# The ROS wheels' .pth re-executes Python once with LD_LIBRARY_PATH set, and marks that with
# _ROS_WHEELS_BOOTSTRAP_COMPLETE. A marker inherited from another environment (e.g. another
# venv) would skip that step and rclpy would not import, so do the bootstrapper's work here,
# for this venv, in a fixed order; children inherit both and need no re-exec either.
_fwds_ld="$_fwds_venv/lib"
for _fwds_d in "$_fwds_venv"/lib/python3*/site-packages/ros_*.libs; do
  if [[ -d "$_fwds_d" ]]; then _fwds_ld="$_fwds_ld:$(cd "$_fwds_d" && pwd -P)"; fi
done
export LD_LIBRARY_PATH="$_fwds_ld${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1

# rcutils logging needs HOME or ROS_LOG_DIR; keep ROS logs in the (ignored) log/ directory.
export ROS_LOG_DIR="${ROS_LOG_DIR:-$FWDS_ROOT/log/ros}"
if [[ -z "${HOME:-}" ]]; then
  export HOME="$FWDS_ROOT/.home"
  mkdir -p "$HOME"
fi

# DDS stays on this machine (docs/dds_stack.md, "This ROS 2"). Forced, not defaulted: LOCALHOST fails safe on its own.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp

if [[ "${FWDS_SKIP_OVERLAY:-0}" != 1 && -f "$FWDS_ROOT/install/setup.bash" ]]; then
  # colcon's scripts read unset variables; don't let a caller's `set -u` break them.
  case $- in *u*) _fwds_u=1; set +u ;; *) _fwds_u=0 ;; esac
  # shellcheck disable=SC1091
  source "$FWDS_ROOT/install/setup.bash"
  if [[ $_fwds_u == 1 ]]; then set -u; fi
  unset _fwds_u

  # A wrong profile path would silently fall back to Fast DDS defaults: check it exists.
  FASTRTPS_DEFAULT_PROFILES_FILE="$FWDS_ROOT/install/fwds_bringup/share/fwds_bringup/config/fastdds_loopback.xml"
  if [[ ! -f "$FASTRTPS_DEFAULT_PROFILES_FILE" ]]; then
    echo "fwds: missing $FASTRTPS_DEFAULT_PROFILES_FILE; run 'make setup'" >&2
    return 1
  fi
  export FASTRTPS_DEFAULT_PROFILES_FILE
fi

# ament_index_python must see the venv, where the ROS wheels put their share/ and
# resource index; colcon's setup.bash only adds install/<pkg>.
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$_fwds_venv:"*) ;;
  *) export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$_fwds_venv" ;;
esac

unset _fwds_venv _fwds_ld _fwds_d
