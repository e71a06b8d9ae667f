#!/usr/bin/env bash
# Installs the build and test dependencies from Debian's packages (Debian 12, as root).
# Idempotent: installs only what is missing, and runs apt-get update only when it must.
#
#   tools/bootstrap.sh            build, test and plotting dependencies
#   tools/bootstrap.sh --arm64    also the aarch64 cross toolchain, arm64 -dev packages, qemu-user
#   tools/bootstrap.sh --fuzz     also clang and libFuzzer for the fuzz harnesses
#   tools/bootstrap.sh --package  also what packaging checks need (dpkg-dev, systemd, debootstrap)
set -euo pipefail

packages=(build-essential cmake pkg-config libeigen3-dev libevdev-dev catch2 libyaml-cpp-dev
          libcli11-dev python3 python3-matplotlib python3-numpy)
arm64=0
for arg in "$@"; do
  case "$arg" in
    --arm64) arm64=1
             packages+=(g++-aarch64-linux-gnu qemu-user libeigen3-dev libevdev-dev:arm64
                        libyaml-cpp-dev:arm64 libstdc++-12-dev:arm64) ;;
    --fuzz) packages+=(clang-14 libclang-rt-14-dev) ;;
    --package) packages+=(dpkg-dev file systemd debootstrap) ;;
    --jitter) packages+=(rt-tests) ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) echo "bootstrap: unknown option '$arg' (see --help)" >&2; exit 2 ;;
  esac
done

if [ "$(id -u)" -ne 0 ]; then
  echo "bootstrap: run as root (it installs Debian packages with apt-get)" >&2
  exit 1
fi

if [ "$arm64" -eq 1 ] && ! dpkg --print-foreign-architectures | grep -qx arm64; then
  dpkg --add-architecture arm64
  rm -f /var/lib/apt/periodic/cr10-updated
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "bootstrap: all ${#packages[@]} packages present"
  exit 0
fi

echo "bootstrap: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "bootstrap: done"
