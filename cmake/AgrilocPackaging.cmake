# Install rules for the systemd integration and the Debian package (CPack DEB).
#
#   cmake -S . -B build-deb -DCMAKE_INSTALL_PREFIX=/usr -DAGRILOC_BUILD_TESTS=OFF -DAGRILOC_BUILD_BENCHMARKS=OFF
#   cmake --build build-deb -j2 && (cd build-deb && cpack -G DEB)
#   sudo apt install ./build-deb/agriloc_0.1.0_amd64.deb
#
# With the prefix /usr, GNUInstallDirs puts the configuration in /etc/agriloc
# (every file there a dpkg conffile); man pages come from --help; the unit, udev rule, sysusers.d and tmpfiles.d entries go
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

# --- Man pages, generated from --help at build time --------------------------
set(_agriloc_man ${CMAKE_BINARY_DIR}/man)
set(_agriloc_man_script ${PROJECT_SOURCE_DIR}/cmake/AgrilocManPage.cmake)
set(_agriloc_pages)
if(TARGET agriloc)
  add_custom_command(OUTPUT ${_agriloc_man}/agriloc.1.gz
    COMMAND ${CMAKE_COMMAND} -DBIN=$<TARGET_FILE:agriloc> -DNAME=agriloc -DSECTION=1
            "-DSUMMARY=agriloc tools: simulate, replay, evaluate, inspect sensors and DDS topics"
            -DVERSION=${PROJECT_VERSION} -DSUBCOMMANDS=ON -DOUT=${_agriloc_man}/agriloc.1.gz -P ${_agriloc_man_script}
    DEPENDS agriloc ${_agriloc_man_script} VERBATIM)
  list(APPEND _agriloc_pages ${_agriloc_man}/agriloc.1.gz)
  install(FILES ${_agriloc_man}/agriloc.1.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
endif()
if(TARGET agrilocd)
  add_custom_command(OUTPUT ${_agriloc_man}/agrilocd.8.gz
    COMMAND ${CMAKE_COMMAND} -DBIN=$<TARGET_FILE:agrilocd> -DNAME=agrilocd -DSECTION=8
            "-DSUMMARY=AMCL+NDT localisation daemon for agricultural robots"
            -DVERSION=${PROJECT_VERSION} -DOUT=${_agriloc_man}/agrilocd.8.gz -P ${_agriloc_man_script}
    DEPENDS agrilocd ${_agriloc_man_script} VERBATIM)
  list(APPEND _agriloc_pages ${_agriloc_man}/agrilocd.8.gz)
  install(FILES ${_agriloc_man}/agrilocd.8.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)
endif()
if(_agriloc_pages)
  add_custom_target(agriloc_man ALL DEPENDS ${_agriloc_pages})
endif()

# --- Debian metadata: copyright, changelog ------------------------------------
set(AGRILOC_DEB_MAINTAINER "agriloc maintainers <maintainers@agriloc.example>"
    CACHE STRING "Maintainer field of the Debian package (Name <address>): set your fleet's contact")
set(AGRILOC_DEB_VERSION ${PROJECT_VERSION})
# The changelog entry is dated by the last commit (reproducible), else by now.
execute_process(COMMAND git -C ${PROJECT_SOURCE_DIR} log -1 --format=%aD OUTPUT_VARIABLE AGRILOC_DEB_DATE
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE _agriloc_git_rc)
if(NOT _agriloc_git_rc EQUAL 0 OR AGRILOC_DEB_DATE STREQUAL "")
  string(TIMESTAMP AGRILOC_DEB_DATE "%a, %d %b %Y %H:%M:%S +0000" UTC)
endif()
set(_agriloc_doc ${CMAKE_BINARY_DIR}/debian-doc)
file(MAKE_DIRECTORY ${_agriloc_doc})
configure_file(${PROJECT_SOURCE_DIR}/cmake/debian/changelog.in ${_agriloc_doc}/changelog @ONLY)
execute_process(COMMAND gzip -9nf ${_agriloc_doc}/changelog RESULT_VARIABLE _agriloc_gz_rc)
if(NOT _agriloc_gz_rc EQUAL 0)
  message(FATAL_ERROR "agriloc packaging: gzip of the changelog failed")
endif()
install(FILES ${PROJECT_SOURCE_DIR}/cmake/debian/copyright ${_agriloc_doc}/changelog.gz
        DESTINATION ${CMAKE_INSTALL_DOCDIR})

set(CPACK_PACKAGE_NAME agriloc)
set(CPACK_PACKAGE_VENDOR "agriloc")
set(CPACK_PACKAGE_CONTACT "${AGRILOC_DEB_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${AGRILOC_DEB_MAINTAINER}")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "AMCL+NDT localisation daemon for agricultural robots")
# The synopsis is CPACK_PACKAGE_DESCRIPTION_SUMMARY; this is the extended description.
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION "agrilocd localises a ground robot (a Clearpath Husky with a Hokuyo
UTM-30LX in palm-oil plantations) on a known occupancy map: adaptive
Monte Carlo localisation refined by NDT scan matching, in bounded time.
.
It reads the laser over SCIP 2.0 (USB or Ethernet) and wheel odometry
from SocketCAN, and publishes the pose, tf and diagnostics over Cyclone
DDS, wire-compatible with ROS 2 (nav2's amcl topics). It runs as a
systemd service with a watchdog and keeps its last good pose across
restarts. The agriloc tool simulates runs, replays logs, evaluates
trajectories and inspects sensors and DDS topics.")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_GENERATOR DEB)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd, adduser")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)

# Maintainer scripts and the conffile list, generated into the build tree.
set(_agriloc_deb ${CMAKE_BINARY_DIR}/debian-control)
file(MAKE_DIRECTORY ${_agriloc_deb})
# Every file installed to /etc/agriloc is a conffile: an upgrade never resets
# a robot's configuration or its DDS profile.
file(WRITE ${_agriloc_deb}/conffiles "/etc/agriloc/agriloc.yaml\n/etc/agriloc/cyclonedds.xml\n"
                                     "/etc/agriloc/cyclonedds-lo.xml\n/etc/agriloc/cyclonedds-robot.xml\n")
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

# The package test: build the package in its own tree and run lintian on it
# (skipped, with a message, when lintian is not installed).
if(AGRILOC_BUILD_TESTS)
  add_test(NAME package_lintian
           COMMAND ${PROJECT_SOURCE_DIR}/tools/check-deb.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/deb-check)
  set_tests_properties(package_lintian PROPERTIES TIMEOUT 1800 LABELS package SKIP_RETURN_CODE 77)
endif()
