#!/usr/bin/env bash
# Installs the build into a scratch root (DESTDIR) and checks what systemd will see there:
#   systemd-analyze verify    on gaitd.service and gaitd.socket (any output fails: it exits 0 on
#                             unknown keys; ExecStart must exist in the root)
#   systemd-analyze security  --offline=yes --threshold=20 (exposure ≤ 2.0)
#   systemd-sysusers, systemd-tmpfiles  apply our sysusers.d/tmpfiles.d files to the root.
# Usage: systemd_units.sh CMAKE BINARY_DIR. Exit 77 (skip) when systemd's tools are missing.
set -euo pipefail
cmake_bin=$1
build=$2
for tool in systemd-analyze systemd-sysusers systemd-tmpfiles; do
  command -v "$tool" >/dev/null || { echo "SKIP: $tool is not installed"; exit 77; }
done
[ -d /usr/lib/systemd/system ] || { echo "SKIP: no /usr/lib/systemd/system to verify against"; exit 77; }

root=$(mktemp -d)
trap 'rm -rf "$root"' EXIT
DESTDIR=$root "$cmake_bin" --install "$build" >/dev/null
service=$(find "$root" -path '*/systemd/system/gaitd.service' | head -1)
socket=$(find "$root" -path '*/systemd/system/gaitd.socket' | head -1)
[ -n "$service" ] && [ -n "$socket" ] || { echo "FAIL: cmake --install did not install the units"; exit 1; }
sysusers=$(find "$root" -path '*/sysusers.d/gaitd.conf' | head -1)
tmpfiles=$(find "$root" -path '*/tmpfiles.d/gaitd.conf' | head -1)
[ -n "$(find "$root" -name 70-gaitd.rules)" ] || { echo "FAIL: udev rules not installed"; exit 1; }
grep -Eq '@[A-Z_]+@' "$service" && { echo "FAIL: unsubstituted @VAR@ in $service"; exit 1; }

# --root resolves units and ExecStart inside the root, so the distribution's own units
# (sysinit.target, sockets.target, …) must be there too.
mkdir -p "$root/usr/lib/systemd" "$root/etc"
cp -a /usr/lib/systemd/system "$root/usr/lib/systemd/"

status=0
out=$(systemd-analyze verify --root="$root" "$service" "$socket" 2>&1) || status=$?
if [ "$status" -ne 0 ] || [ -n "$out" ]; then
  echo "FAIL: systemd-analyze verify (exit $status):"
  echo "$out"
  exit 1
fi
echo "ok: systemd-analyze verify is silent"

if ! out=$(systemd-analyze security --offline=yes --threshold=20 --root="$root" "$service" 2>&1); then
  echo "$out"
  echo "FAIL: exposure above 2.0"
  exit 1
fi
echo "ok: $(echo "$out" | grep 'Overall exposure')"

out=$(systemd-sysusers --root="$root" "$sysusers" 2>&1) || { echo "FAIL: systemd-sysusers: $out"; exit 1; }
grep -q '^gaitd:' "$root/etc/passwd" || { echo "FAIL: sysusers did not create user gaitd"; exit 1; }
out=$(systemd-tmpfiles --create --root="$root" "$tmpfiles" 2>&1) || { echo "FAIL: systemd-tmpfiles: $out"; exit 1; }
[ -d "$root/var/lib/gaitd/captures" ] || { echo "FAIL: tmpfiles did not create the capture directory"; exit 1; }
echo "ok: sysusers.d and tmpfiles.d apply cleanly"
