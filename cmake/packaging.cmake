# Installation and the Debian package (CPack DEB) of cr10-teleop, for amd64 and arm64:
#
#   cmake --build build --target package       -> build/cr10-teleop_<version>_<arch>.deb
#
# Layout: programs in /usr/bin, default configuration in /etc/cr10-teleop (conffiles), the
# service arguments in /etc/default/cr10-teleop, the systemd unit and the udev rule under /lib,
# documentation and data licences in /usr/share/doc/cr10-teleop. Maintainer scripts and the unit
# are in tools/packaging/.
include(GNUInstallDirs)

# Every program the package ships; those not (yet) defined by the build are skipped.
set(CR10_PACKAGE_PROGRAMS cr10-teleop cr10-sim cr10-joy cr10-jitter cr10-record cr10-replay
    cr10-analyze cr10-study cr10-kin cr10-shape)
set(CR10_PACKAGED_PROGRAMS "")
foreach(program IN LISTS CR10_PACKAGE_PROGRAMS)
  if(TARGET ${program})
    install(TARGETS ${program} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
    list(APPEND CR10_PACKAGED_PROGRAMS ${program})
  endif()
endforeach()

# Debian's fixed locations; absolute on purpose (a package's /etc and /lib are not below /usr).
set(pkg ${CMAKE_CURRENT_LIST_DIR}/../tools/packaging)
install(FILES ${CR10_SOURCE_DIR}/config/cr10_teleop.yaml ${CR10_SOURCE_DIR}/config/cr10_model.yaml
        DESTINATION /etc/cr10-teleop)
install(FILES ${pkg}/cr10-teleop.default DESTINATION /etc/default RENAME cr10-teleop)
install(FILES ${pkg}/cr10-teleop.service DESTINATION /lib/systemd/system)
install(FILES ${pkg}/60-cr10-teleop.rules DESTINATION /lib/udev/rules.d)
install(FILES ${CR10_SOURCE_DIR}/docs/deployment.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/cr10-teleop OPTIONAL)
# The CR10 model data comes from Dobot's URDF (MIT): its licence travels with the configuration.
install(FILES ${CR10_SOURCE_DIR}/data/cr10/LICENSE
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/cr10-teleop RENAME LICENSE.cr10-urdf)

if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(CR10_DEB_ARCH arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(CR10_DEB_ARCH amd64)
else()
  set(CR10_DEB_ARCH ${CMAKE_SYSTEM_PROCESSOR})
endif()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME cr10-teleop)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "CR10 Teleop Team <cr10-teleop@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "humanized joystick teleoperation controller for the Dobot CR10")
set(CPACK_PACKAGE_DESCRIPTION "A deterministic fixed-tick controller that makes joystick-driven \
end-effector motion of the Dobot CR10 follow the human two-thirds power law, with the cr10-teleop \
service, its preflight (cr10-teleop --check), the loopback controller simulator and the analysis \
tools.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${CR10_DEB_ARCH})
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
# Written out (not dpkg-shlibdeps) so the cross build needs no arm64 dpkg database entries for
# the toolchain's own libstdc++: the libraries the programs link, at Debian 12's versions.
set(CPACK_DEBIAN_PACKAGE_DEPENDS
    "libc6 (>= 2.34), libgcc-s1 (>= 3.0), libstdc++6 (>= 12), libevdev2 (>= 1.9.0), libyaml-cpp0.7 (>= 0.7.0), adduser")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "udev, systemd")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "rt-tests, linux-image-rt-${CR10_DEB_ARCH}")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${pkg}/conffiles ${pkg}/postinst ${pkg}/prerm ${pkg}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_SOURCE_GENERATOR "")
include(CPack)
