#!/usr/bin/env bash
# Installs the build and test dependencies from Debian's packages (Debian 12, as root).
# Idempotent: installs only what is missing, and runs apt-get update only when it must.
#
#   tools/bootstrap.sh            build, test and plotting dependencies
#   tools/bootstrap.sh --arm64    also the aarch64 cross toolchain, arm64 libraries, qemu-user
#   tools/bootstrap.sh --fuzz     also clang and libFuzzer for the fuzz harnesses
#   tools/bootstrap.sh --package  also what packaging checks need (dpkg-dev, systemd, debootstrap)
#   tools/bootstrap.sh --jitter   also rt-tests (cyclictest), to compare with cr10-jitter
set -euo pipefail

packages=(build-essential cmake pkg-config libeigen3-dev libevdev-dev catch2 libyaml-cpp-dev
          libcli11-dev libfixmath-dev python3 python3-matplotlib python3-numpy)
arm64=0
for arg in "$@"; do
  case "$arg" in
    # Eigen, CLI11 and Catch2 are header-only (Catch2's package is Multi-Arch: foreign), so the
    # native ones serve the cross build. libevdev-dev is Multi-Arch: same and installs as
    # :arm64 beside the native one. libyaml-cpp-dev is not co-installable across architectures
    # (no Multi-Arch field), so its arm64 package is unpacked into a private overlay instead (see
    # below) and only the runtime library libyaml-cpp0.7:arm64 is installed. libfixmath-dev (a
    # static library and headers, no pkg-config or CMake file) is Multi-Arch: same, so its :arm64
    # package installs beside the native one. The arm64 C and C++ run-time libraries are what
    # qemu-aarch64 runs the tests against.
    --arm64) arm64=1
             packages+=(g++-aarch64-linux-gnu qemu-user libevdev-dev:arm64 libyaml-cpp0.7:arm64
                        libfixmath-dev:arm64 libc6:arm64 libstdc++6:arm64) ;;
    --fuzz) packages+=(clang-14 libclang-rt-14-dev) ;;
    --package) packages+=(dpkg-dev file fakeroot systemd debootstrap) ;;
    --jitter) packages+=(rt-tests) ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) echo "bootstrap: unknown option '$arg' (see --help)" >&2; exit 2 ;;
  esac
done

if [ "$(id -u)" -ne 0 ]; then
  echo "bootstrap: run as root (it installs Debian packages with apt-get)" >&2
  exit 1
fi

export DEBIAN_FRONTEND=noninteractive
stamp=/var/lib/apt/periodic/cr10-updated
updated=0
apt_update() {
  if [ "$updated" -eq 0 ]; then
    apt-get update -qq
    touch "$stamp"
    updated=1
  fi
}

if [ "$arm64" -eq 1 ] && ! dpkg --print-foreign-architectures | grep -qx arm64; then
  echo "bootstrap: adding the arm64 architecture to dpkg"
  dpkg --add-architecture arm64
  rm -f "$stamp"
  apt_update
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "bootstrap: all ${#packages[@]} packages present"
else
  echo "bootstrap: installing ${missing[*]}"
  apt_update
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# The arm64 yaml-cpp development files (headers, CMake config, libyaml-cpp.so link) unpacked into
# an overlay that cmake/toolchain-aarch64-linux-gnu.cmake searches; the versions match the
# installed runtime library.
if [ "$arm64" -eq 1 ]; then
  overlay=/opt/cr10-cross/arm64
  want="$(dpkg-query -W -f='${Version}' libyaml-cpp0.7:arm64)"
  if [ "$(cat "$overlay/.yaml-cpp-version" 2>/dev/null)" != "$want" ]; then
    echo "bootstrap: unpacking libyaml-cpp-dev:arm64 $want into $overlay"
    tmp="$(mktemp -d)"
    chmod 755 "$tmp"  # apt downloads as _apt
    trap 'rm -rf "$tmp"' EXIT
    apt_update
    (cd "$tmp" && apt-get download -qq "libyaml-cpp-dev:arm64=$want" "libyaml-cpp0.7:arm64=$want")
    rm -rf "$overlay"
    mkdir -p "$overlay"
    for deb in "$tmp"/*.deb; do
      dpkg-deb -x "$deb" "$overlay"
    done
    echo "$want" >"$overlay/.yaml-cpp-version"
  fi
fi
echo "bootstrap: done"
