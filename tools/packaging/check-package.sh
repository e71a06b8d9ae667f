#!/usr/bin/env bash
# Checks the cr10-teleop Debian package (as root, Debian 12):
#   1. contents and control data: files, conffiles, maintainer scripts, dependencies;
#   2. the systemd unit passes `systemd-analyze verify` against the unpacked package;
#   3. the package installs into a clean Debian root (debootstrap --variant=minbase bookworm,
#      cached as a tarball), postinst creates the service user, reinstall/remove/purge work, and
#      `cr10-teleop --check` runs there as the service user (sim ready; no gamepad and no
#      controller detected as failures);
#   4. an arm64 package (if given) unpacks and its cr10-teleop --check runs under qemu-aarch64.
#
#   tools/packaging/check-package.sh [--deb FILE]... [--no-chroot] [--keep]
#
# Without --deb it takes build/cr10-teleop_*_amd64.deb and build-arm64/cr10-teleop_*_arm64.deb
# where they exist. --no-chroot skips step 3 (no network to the Debian mirror). Exit 0 = all
# passed, 1 = a check failed, 2 = bad arguments.
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
src="$(cd "$here/../.." && pwd)"
debs=()
chroot_check=1
keep=0
while [ $# -gt 0 ]; do
  case "$1" in
    --deb) [ $# -ge 2 ] || { echo "check-package: --deb needs a file" >&2; exit 2; }
           debs+=("$2"); shift ;;
    --no-chroot) chroot_check=0 ;;
    --keep) keep=1 ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) echo "check-package: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
if [ "${#debs[@]}" -eq 0 ]; then
  for f in "$src"/build/cr10-teleop_*_amd64.deb "$src"/build-arm64/cr10-teleop_*_arm64.deb; do
    [ -f "$f" ] && debs+=("$f")
  done
fi
if [ "${#debs[@]}" -eq 0 ]; then
  echo "check-package: no package found (cmake --build build --target package)" >&2
  exit 2
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "check-package: run as root (chroot, mounts)" >&2
  exit 2
fi

failures=0
pass() { echo "  ok    $*"; }
fail() { echo "  FAIL  $*"; failures=$((failures + 1)); }
expect() {  # expect DESCRIPTION COMMAND...: the command must succeed
  local what="$1"; shift
  if "$@" >/tmp/cr10-check-out.$$ 2>&1; then pass "$what"; else
    fail "$what"; sed 's/^/        /' /tmp/cr10-check-out.$$ | tail -20; fi
}
expect_exit() {  # expect_exit CODE DESCRIPTION COMMAND...: the command must exit with CODE
  local code="$1" what="$2"; shift 2
  local rc=0
  "$@" >/tmp/cr10-check-out.$$ 2>&1 || rc=$?
  if [ "$rc" -eq "$code" ]; then pass "$what (exit $rc)"; else
    fail "$what (exit $rc, expected $code)"; sed 's/^/        /' /tmp/cr10-check-out.$$ | tail -20
  fi
}

work="$(mktemp -d /tmp/cr10-package-check.XXXXXX)"
root="$work/root"
mounted=()
cleanup() {
  for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do umount -l "${mounted[$i]}" 2>/dev/null || true; done
  rm -f /tmp/cr10-check-out.$$
  if [ "$keep" -eq 1 ]; then echo "check-package: kept $work"; else rm -rf "$work"; fi
}
trap cleanup EXIT

start_s=$SECONDS
for deb in "${debs[@]}"; do
  arch="$(dpkg-deb -f "$deb" Architecture)"
  echo "== $(basename "$deb") ($arch)"
  unpacked="$work/unpacked-$arch"
  mkdir -p "$unpacked"
  dpkg-deb -x "$deb" "$unpacked"
  dpkg-deb -e "$deb" "$unpacked/DEBIAN"

  # 1. Contents and control data.
  for f in usr/bin/cr10-teleop etc/cr10-teleop/cr10_teleop.yaml etc/cr10-teleop/cr10_model.yaml \
           etc/default/cr10-teleop lib/systemd/system/cr10-teleop.service \
           lib/udev/rules.d/60-cr10-teleop.rules usr/share/doc/cr10-teleop/LICENSE.cr10-urdf; do
    if [ -e "$unpacked/$f" ]; then pass "ships /$f"; else fail "ships /$f"; fi
  done
  echo "        programs: $(cd "$unpacked/usr/bin" && echo *)"
  for f in $(cat "$unpacked/DEBIAN/conffiles"); do
    if [ -f "$unpacked$f" ]; then pass "conffile $f"; else fail "conffile $f missing"; fi
  done
  for s in postinst prerm postrm; do
    expect "$s is executable and valid sh" sh -n "$unpacked/DEBIAN/$s"
  done
  expect "binary is $arch" sh -c "file -b '$unpacked/usr/bin/cr10-teleop' | grep -q \
    '$( [ "$arch" = arm64 ] && echo 'ARM aarch64' || echo 'x86-64')'"

  # 2. The unit against the unpacked tree (so ExecStart= resolves to the packaged binary).
  if command -v systemd-analyze >/dev/null; then
    # The unpacked package plus this machine's systemd units (targets the unit refers to).
    vroot="$work/verify-$arch"
    mkdir -p "$vroot/lib/systemd"
    cp -a /lib/systemd/system "$vroot/lib/systemd/"
    cp -a "$unpacked/." "$vroot/"
    expect "systemd-analyze verify cr10-teleop.service" \
      systemd-analyze verify --root="$vroot" /lib/systemd/system/cr10-teleop.service
  else
    fail "systemd-analyze not installed (tools/bootstrap.sh --package)"
  fi
  if command -v udevadm >/dev/null && udevadm verify --help >/dev/null 2>&1; then
    expect "udevadm verify 60-cr10-teleop.rules" \
      udevadm verify "$unpacked/lib/udev/rules.d/60-cr10-teleop.rules"
  fi

  # 4. arm64: unpacked, run under emulation with the multiarch libraries.
  if [ "$arch" = arm64 ]; then
    if command -v qemu-aarch64 >/dev/null; then
      expect_exit 0 "arm64 cr10-teleop --check (sim) under qemu-aarch64" \
        qemu-aarch64 "$unpacked/usr/bin/cr10-teleop" --check \
        --config "$unpacked/etc/cr10-teleop/cr10_teleop.yaml" --link sim --joystick pattern:ellipse
      sed 's/^/        /' /tmp/cr10-check-out.$$
    else
      fail "qemu-aarch64 missing (tools/bootstrap.sh --arm64)"
    fi
  fi
done

# 3. A clean Debian root.
amd64_deb=""
for deb in "${debs[@]}"; do
  [ "$(dpkg-deb -f "$deb" Architecture)" = "$(dpkg --print-architecture)" ] && amd64_deb="$deb"
done
if [ "$chroot_check" -eq 1 ] && [ -n "$amd64_deb" ]; then
  echo "== clean Debian root"
  cache=/var/cache/cr10-teleop
  base="$cache/bookworm-minbase.tar"
  mirror="$(sed -n 's/^URIs: *//p' /etc/apt/sources.list.d/debian.sources 2>/dev/null | head -1)"
  mirror="${mirror:-http://deb.debian.org/debian}"
  mkdir -p "$cache" "$root"
  if [ ! -f "$base" ]; then
    t0=$SECONDS
    if debootstrap --variant=minbase bookworm "$root" "$mirror" >"$work/debootstrap.log" 2>&1; then
      tar -C "$root" -cf "$base" .
      pass "debootstrap minbase bookworm ($((SECONDS - t0)) s, cached in $base)"
    else
      fail "debootstrap (see below; --no-chroot skips this step)"
      tail -20 "$work/debootstrap.log" | sed 's/^/        /'
      exit 1
    fi
  else
    tar -C "$root" -xf "$base"
    pass "clean root from $base"
  fi
  mount -t proc proc "$root/proc" && mounted+=("$root/proc")
  mount -t sysfs sysfs "$root/sys" && mounted+=("$root/sys")
  cp /etc/resolv.conf "$root/etc/resolv.conf" 2>/dev/null || true
  cp "$amd64_deb" "$root/tmp/cr10-teleop.deb"
  in_root() { chroot "$root" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin \
              DEBIAN_FRONTEND=noninteractive "$@"; }
  expect "apt-get update in the root" in_root apt-get update -qq
  expect "apt-get install ./cr10-teleop.deb (dependencies from the mirror)" \
    in_root apt-get install -y -qq --no-install-recommends /tmp/cr10-teleop.deb
  expect "service user cr10-teleop exists" in_root getent passwd cr10-teleop
  expect "service user is in group input" sh -c "chroot '$root' id -nG cr10-teleop | grep -qw input"
  expect "log directory owned by the service user" \
    sh -c "[ \"\$(chroot '$root' stat -c %U /var/log/cr10-teleop)\" = cr10-teleop ]"
  expect "conffiles registered with dpkg" \
    sh -c "chroot '$root' dpkg-query -W -f='\${Conffiles}' cr10-teleop | grep -q /etc/default/cr10-teleop"
  expect "reinstall (postinst is idempotent)" in_root dpkg -i /tmp/cr10-teleop.deb
  cfg=/etc/cr10-teleop/cr10_teleop.yaml
  run_as() { chroot --userspec=cr10-teleop:cr10-teleop "$root" /usr/bin/env -i \
             PATH=/usr/bin:/bin "$@"; }
  expect_exit 0 "cr10-teleop --check, sim link, as the service user" \
    run_as cr10-teleop --check --config "$cfg" --link sim --joystick pattern:ellipse
  sed 's/^/        /' /tmp/cr10-check-out.$$
  expect_exit 1 "cr10-teleop --check detects the missing gamepad" \
    run_as cr10-teleop --check --config "$cfg" --link sim --joystick auto
  expect_exit 1 "cr10-teleop --check detects the missing controller (loopback)" \
    run_as cr10-teleop --check --config "$cfg" --link tcp:127.0.0.1 --joystick pattern:ellipse
  expect_exit 2 "cr10-teleop rejects a bad argument" run_as cr10-teleop --no-such-option
  expect_exit 0 "cr10-teleop runs a short simulated session" \
    run_as cr10-teleop --config "$cfg" --link sim --joystick pattern:ellipse,duration=2
  expect "remove keeps the conffiles" sh -c "chroot '$root' env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin \
    dpkg -r cr10-teleop >/dev/null && [ -f '$root/etc/cr10-teleop/cr10_teleop.yaml' ]"
  expect "purge removes them" sh -c "chroot '$root' env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin \
    dpkg -P cr10-teleop >/dev/null && [ ! -e '$root/etc/cr10-teleop/cr10_teleop.yaml' ]"
  expect "install again after purge" in_root dpkg -i /tmp/cr10-teleop.deb
fi

echo "check-package: $((SECONDS - start_s)) s, $failures failure(s)"
[ "$failures" -eq 0 ]
