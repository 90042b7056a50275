# Install rules for the systemd integration and the Debian package (CPack DEB).
#
#   cmake -S . -B build-deb -DCMAKE_INSTALL_PREFIX=/usr -DAGRILOC_BUILD_TESTS=OFF -DAGRILOC_BUILD_BENCHMARKS=OFF
#   cmake --build build-deb -j2 && (cd build-deb && cpack -G DEB)
#   sudo apt install ./build-deb/agriloc_0.1.0_amd64.deb
#
# With the prefix /usr, GNUInstallDirs puts the configuration in /etc/agriloc
# (a dpkg conffile); the unit, udev rule, sysusers.d and tmpfiles.d entries go
# to /usr/lib/...; the maintainer scripts create the user, the state
# directory, reload udev and systemd (the unit is not enabled automatically:
# `systemctl enable --now agrilocd` once the map and configuration are in place).

if(NOT CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  message(STATUS "agriloc packaging: CMAKE_INSTALL_PREFIX is ${CMAKE_INSTALL_PREFIX}; "
                 "configure with -DCMAKE_INSTALL_PREFIX=/usr to build the Debian package")
endif()

set(_agriloc_sd ${PROJECT_SOURCE_DIR}/systemd)
install(FILES ${_agriloc_sd}/agrilocd.service DESTINATION lib/systemd/system)
install(FILES ${_agriloc_sd}/60-hokuyo.rules DESTINATION lib/udev/rules.d)
install(FILES ${_agriloc_sd}/agriloc-sysusers.conf DESTINATION lib/sysusers.d RENAME agriloc.conf)
install(FILES ${_agriloc_sd}/agriloc-tmpfiles.conf DESTINATION lib/tmpfiles.d RENAME agriloc.conf)
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

set(CPACK_PACKAGE_NAME agriloc)
set(CPACK_PACKAGE_VENDOR "agriloc")
set(CPACK_PACKAGE_CONTACT "agriloc maintainers <agriloc@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "AMCL+NDT localisation daemon for agricultural robots (agrilocd)")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_GENERATOR DEB)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd, adduser")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)

# Maintainer scripts and the conffile list, generated into the build tree.
set(_agriloc_deb ${CMAKE_BINARY_DIR}/debian-control)
file(MAKE_DIRECTORY ${_agriloc_deb})
file(WRITE ${_agriloc_deb}/conffiles "/etc/agriloc/agriloc.yaml\n")
file(WRITE ${_agriloc_deb}/postinst [=[#!/bin/sh
set -e
if [ "$1" = "configure" ]; then
  systemd-sysusers agriloc.conf || true
  systemd-tmpfiles --create agriloc.conf || true
  if command -v udevadm >/dev/null 2>&1; then udevadm control --reload-rules || true; udevadm trigger --subsystem-match=tty --attr-match=idVendor=15d1 || true; fi
  if [ -d /run/systemd/system ]; then systemctl daemon-reload || true; fi
fi
exit 0
]=])
file(WRITE ${_agriloc_deb}/prerm [=[#!/bin/sh
set -e
if [ -d /run/systemd/system ] && [ "$1" = "remove" ]; then systemctl stop agrilocd.service || true; fi
exit 0
]=])
file(WRITE ${_agriloc_deb}/postrm [=[#!/bin/sh
set -e
if [ -d /run/systemd/system ]; then systemctl daemon-reload || true; fi
exit 0
]=])
file(CHMOD ${_agriloc_deb}/postinst ${_agriloc_deb}/prerm ${_agriloc_deb}/postrm
     PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
file(CHMOD ${_agriloc_deb}/conffiles PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    "${_agriloc_deb}/conffiles;${_agriloc_deb}/postinst;${_agriloc_deb}/prerm;${_agriloc_deb}/postrm")

include(CPack)
