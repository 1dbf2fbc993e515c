#!/usr/bin/env bash
# Checks the generated systemd units with `systemd-analyze verify`, pointing ExecStart at
# the binaries of this build tree. Any warning about our units fails the check.
# Usage: verify-units.sh BUILD_DIR        exit 0 ok, 1 problems, 77 skipped (no tool/binary)
set -uo pipefail
build="${1:?usage: verify-units.sh BUILD_DIR}"
command -v systemd-analyze >/dev/null || { echo "systemd-analyze not installed: skipped"; exit 77; }
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
status=0
for unit in kaboumd kaboum-exec; do
  src="$build/deploy/$unit.service"
  case $unit in kaboumd) bin="$build/server/kaboumd" ;; *) bin="$build/drivers/kaboum-exec" ;; esac
  [ -f "$src" ] || { echo "missing $src"; exit 1; }
  [ -x "$bin" ] || { echo "$bin not built: skipped"; exit 77; }
  sed -E "s|^ExecStart=[^ ]+|ExecStart=$bin|" "$src" > "$tmp/$unit.service"
  out="$(cd "$tmp" && SYSTEMD_LOG_LEVEL=warning systemd-analyze verify "./$unit.service" 2>&1)"
  rc=$?
  # Ignore complaints about units we do not ship (the host's own unit files).
  ours="$(grep -E "$unit\.service" <<<"$out" || true)"
  if [ $rc -ne 0 ] || [ -n "$ours" ]; then
    echo "$unit.service: systemd-analyze verify failed (rc=$rc):"; echo "$out"; status=1
  else
    echo "$unit.service: ok"
  fi
done
exit $status
