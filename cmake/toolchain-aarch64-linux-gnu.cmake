# Cross build for 64-bit ARM Linux boards (Raspberry Pi 4/5 and similar) with Debian's
# g++-aarch64-linux-gnu and multiarch arm64 libraries (`tools/bootstrap.sh --arm64`).
#
#   cmake --preset arm64 && cmake --build --preset arm64 && ctest --preset arm64
#
# Tests run under qemu-user (CMAKE_CROSSCOMPILING_EMULATOR, also used by catch_discover_tests).
# Timing figures measured under emulation say nothing about a board.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
# -ffp-contract=off: GCC fuses a*b+c into one FMA instruction on aarch64 (always available
# there, never used by the default x86-64 target), which changes rounding. Without fusing, the
# board rounds the project's own arithmetic as the amd64 build does (libm may still differ in
# the last bits), so the tolerances and limiter margins validated on amd64 hold on the board.
# (Fused, the joint limiter's free-space test exceeded its jerk bound on arrival at the target.)
# -Wno-psabi: GCC notes an ABI change of pair<double,double> passing (GCC 10.1) in Catch2 on
# aarch64; all code here is built with one compiler, so the note is noise.
set(CMAKE_CXX_FLAGS_INIT "-ffp-contract=off -Wno-psabi")

# Libraries: the cross toolchain's own (/usr/aarch64-linux-gnu), Debian multiarch (/usr with
# lib/aarch64-linux-gnu) and the overlay holding the arm64 yaml-cpp development files, which
# Debian cannot co-install beside the native ones.
set(CR10_ARM64_OVERLAY "/opt/cr10-cross/arm64" CACHE PATH "Unpacked arm64 -dev packages")
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu "${CR10_ARM64_OVERLAY}" /)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
list(APPEND CMAKE_PREFIX_PATH "${CR10_ARM64_OVERLAY}/usr")

# pkg-config must see only arm64 .pc files (libevdev).
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "")

# Binaries and tests run on this machine through qemu-user, against Debian's multiarch arm64
# run-time libraries (libc6:arm64, libstdc++6:arm64, ... as the package depends on them). Not with
# `-L /usr/aarch64-linux-gnu`: that takes the loader of the cross toolchain's C library while the
# loader then finds the multiarch libc.so.6 (a different Debian revision) through ld.so.cache,
# and with that mix every pthread_create() hangs. -L is only the fallback without libc6:arm64.
find_program(CR10_QEMU_AARCH64 qemu-aarch64)
if(CR10_QEMU_AARCH64)
  if(EXISTS /lib/ld-linux-aarch64.so.1)
    set(CMAKE_CROSSCOMPILING_EMULATOR "${CR10_QEMU_AARCH64}"
        CACHE STRING "Runs aarch64 binaries on the build machine")
  else()
    set(CMAKE_CROSSCOMPILING_EMULATOR "${CR10_QEMU_AARCH64};-L;/usr/aarch64-linux-gnu"
        CACHE STRING "Runs aarch64 binaries on the build machine")
  endif()
endif()
