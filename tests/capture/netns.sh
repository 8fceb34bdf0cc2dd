#!/bin/sh
# netns.sh COMMAND [ARGS...]: runs COMMAND inside a private network namespace whose only interface is its own
# loopback (up, with 127.0.0.1 to 127.0.0.4), so that fake GigE Vision cameras and the capture talk to each other
# and nothing leaves the machine (each fake binds GVCP port 3956 on its own address; a private namespace also keeps
# parallel runs from colliding on that port). Sets MMC_CAPTURE_NETNS=1 for the command.
# Exits 77 (ctest's skip code) when network namespaces are not allowed here (no CAP_SYS_ADMIN and no
# unprivileged user namespaces, as in many containers).
set -u
if [ "${MMC_CAPTURE_NETNS:-0}" != "1" ]; then
  if unshare --net true 2>/dev/null; then
    MMC_CAPTURE_NETNS=1 exec unshare --net -- "$0" "$@"
  elif unshare --net --map-root-user true 2>/dev/null; then
    MMC_CAPTURE_NETNS=1 exec unshare --net --map-root-user -- "$0" "$@"
  fi
  echo "netns.sh: network namespaces are not allowed here (unshare --net failed): skipping" >&2
  exit 77
fi
ip link set lo up || exit 77
for a in 2 3 4; do ip addr add 127.0.0.$a/8 dev lo 2>/dev/null; done
exec "$@"
