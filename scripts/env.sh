# Source this file to enter the ur5_block_sorter environment:
#   source scripts/env.sh
# It activates .venv, sources the catkin devel space in build/, keeps ROS logs in
# .ros_home/ inside the repository and sets ROS_HOSTNAME / ROS_MASTER_URI unless set.
# Safe under `set -u` (catkin's setup.bash is not, so nounset is lifted around it).

_ur5bs_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"

if [ ! -x "${_ur5bs_root}/.venv/bin/python" ] || [ ! -f "${_ur5bs_root}/build/devel/setup.bash" ]; then
  echo "ur5_block_sorter: not set up yet; run ${_ur5bs_root}/scripts/setup first" >&2
else
  case "$-" in *u*) _ur5bs_nounset=1; set +u ;; *) _ur5bs_nounset=0 ;; esac
  # shellcheck disable=SC1091
  . "${_ur5bs_root}/.venv/bin/activate"
  # shellcheck disable=SC1091
  . "${_ur5bs_root}/build/devel/setup.bash"
  [ "${_ur5bs_nounset}" = 1 ] && set -u
  unset _ur5bs_nounset

  export UR5BS_ROOT="${_ur5bs_root}"
  export ROS_HOME="${ROS_HOME:-${_ur5bs_root}/.ros_home}"
  export ROS_HOSTNAME="${ROS_HOSTNAME:-localhost}"
  export ROS_MASTER_URI="${ROS_MASTER_URI:-http://localhost:11311}"
  mkdir -p "${ROS_HOME}"
fi
unset _ur5bs_root
