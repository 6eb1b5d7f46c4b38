# Sourced by the scripts that start rclpy: network safety first.
# DDS discovers peers on localhost only, in a domain of our own.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=${FUZZY_YAW_DOMAIN_ID:-${ROS_DOMAIN_ID:-77}}
# Run $@ in a network namespace with only loopback when we can (root and
# unshare available), so that nothing can reach another host whatever DDS does.
isolated() {
  if [ "$(id -u)" = 0 ] && command -v unshare >/dev/null && unshare --net true 2>/dev/null; then
    unshare --net bash -c 'ip link set lo up && exec "$@"' isolated "$@"
  else
    echo "note: no network namespace (needs root + unshare); relying on ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST" >&2
    "$@"
  fi
}
