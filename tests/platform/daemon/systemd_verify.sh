#!/bin/sh
# daemon_systemd_verify: systemd-analyze verify the unit (ExecStart = the built agrilocd),
# check the udev rule syntax and the sysusers/tmpfiles entries where the tools exist.
# Exit 77 (CTest: skipped) when systemd-analyze is not installed.
unit="$1"; src="$2"
if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "systemd-analyze not found: skipped"; exit 77
fi
set -e
systemd-analyze verify --man=no "$unit"
echo "verify: OK"
systemd-analyze security --offline=true "$unit" | tail -n 1
if command -v udevadm >/dev/null 2>&1 && udevadm verify --help >/dev/null 2>&1; then
  udevadm verify "$src/60-hokuyo.rules"
fi
if command -v systemd-sysusers >/dev/null 2>&1; then
  systemd-sysusers --dry-run "$src/agriloc-sysusers.conf" >/dev/null
  echo "sysusers: OK"
fi
if command -v systemd-tmpfiles >/dev/null 2>&1; then
  # --dry-run needs systemd >= 254; on Debian 12 (252) parse via --cat-config equivalent is unavailable, so
  # only check the line shape.
  grep -Eq '^d /var/lib/agriloc 0750 agriloc agriloc -$' "$src/agriloc-tmpfiles.conf"
  echo "tmpfiles: OK"
fi
