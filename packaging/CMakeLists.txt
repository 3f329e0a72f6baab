# What the two Debian packages hold, and how CPack makes them (scripts/package):
#   balancer        balancerd, its systemd unit, the can0 .network file, the spidev udev rule,
#                   /etc/balancer/robot.yaml (the paper robot, made for a robot: below), the DDS
#                   types (IDL and ROS 2 .msg), the example configurations and the docs
#   balancer-tools  balancer-sim, balancer-lab, balancer-echo, balancer-make-keystore and the
#                   DDS Security governance template it signs
# Paths are Debian 12's: binaries in /usr/bin, units in /lib/systemd (what pkg-config systemd
# says there: systemdsystemunitdir), configuration in /etc/balancer (conffiles).
include(GNUInstallDirs)

set(share share/balancer)
set(doc share/doc/balancer)

# /etc/balancer/robot.yaml: config/paper-robot.yaml with what a robot needs instead of a test:
# DDS on the robot's own loopback from a file beside it that the fleet edits, a service that
# comes up disarmed and takes the operator's arm, and the abnormal-exit latch in the service's
# StateDirectory, where a power cut does not clear it. Each change must apply, else the build
# stops; an edit of the paper robot configures again.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${PROJECT_SOURCE_DIR}/config/paper-robot.yaml)
file(READ ${PROJECT_SOURCE_DIR}/config/paper-robot.yaml robot)
foreach(change
    "  cyclone_config: ../dds_idl/cyclonedds-loopback.xml|  cyclone_config: cyclonedds.xml"
    "    enabled: false               # accept rt/balancer/command|    enabled: true                # accept rt/balancer/command"
    "    start_armed: true |    start_armed: false"
    "  latch_file: /run/balancer/abnormal-exit|  latch_file: /var/lib/balancer/abnormal-exit")
  string(REPLACE "|" ";" pair "${change}")
  list(GET pair 0 from)
  list(GET pair 1 to)
  string(FIND "${robot}" "${from}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "packaging: config/paper-robot.yaml no longer has '${from}'; update "
                        "packaging/CMakeLists.txt's changes for /etc/balancer/robot.yaml")
  endif()
  string(REPLACE "${from}" "${to}" robot "${robot}")
endforeach()
set(etc_dir ${CMAKE_CURRENT_BINARY_DIR}/etc/balancer)
file(WRITE ${etc_dir}/robot.yaml
  "# /etc/balancer/robot.yaml, read by balancerd.service: balancer ${PROJECT_VERSION}'s paper robot\n"
  "# (config/paper-robot.yaml) with four changes for a robot: DDS from cyclonedds.xml beside this\n"
  "# file (the robot's loopback until the fleet edits it), telemetry.commands.enabled: true,\n"
  "# start_armed: false (the service comes up disarmed; arm with balancer-echo --send arm) and\n"
  "# rt.latch_file in /var/lib/balancer (a power cut leaves it: the next boot is disarmed).\n"
  "# Every key is explained beside it; check an edit with balancerd --check-config THIS_FILE.\n"
  "# Paths to the papers (../shared/seeds) and scripts/ are the source tree's; installed, the\n"
  "# keystore script is balancer-make-keystore.\n"
  "${robot}")
configure_file(${PROJECT_SOURCE_DIR}/dds_idl/cyclonedds-loopback.xml ${etc_dir}/cyclonedds.xml
               COPYONLY)

# balancer
install(TARGETS balancerd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT balancer)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/balancerd.service DESTINATION /lib/systemd/system
        COMPONENT balancer)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/80-balancer-can0.network
        DESTINATION /lib/systemd/network COMPONENT balancer)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/60-balancer.rules DESTINATION /lib/udev/rules.d
        COMPONENT balancer)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/80-balancer.preset
        DESTINATION /lib/systemd/system-preset COMPONENT balancer)
install(FILES ${etc_dir}/robot.yaml ${etc_dir}/cyclonedds.xml DESTINATION /etc/balancer
        COMPONENT balancer)
# The IDL and the .msg files as the build wrote them from the field tables (dds_idl/).
install(FILES ${PROJECT_BINARY_DIR}/dds_idl/balancer.idl
              ${PROJECT_SOURCE_DIR}/dds_idl/cyclonedds-loopback.xml
        DESTINATION ${share}/dds_idl COMPONENT balancer)
install(DIRECTORY ${PROJECT_BINARY_DIR}/dds_idl/msg DESTINATION ${share}/dds_idl
        COMPONENT balancer FILES_MATCHING PATTERN "*.msg")
install(FILES ${PROJECT_SOURCE_DIR}/config/paper-robot.yaml ${PROJECT_SOURCE_DIR}/config/lockstep.yaml
              ${PROJECT_SOURCE_DIR}/config/simulation.yaml ${PROJECT_SOURCE_DIR}/config/ball-screw.yaml
        DESTINATION ${share}/config COMPONENT balancer)
# The README and the docs it links to, in the same layout, so that its links hold there too.
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${doc} COMPONENT balancer)
install(FILES ${PROJECT_SOURCE_DIR}/docs/deploy.md ${PROJECT_SOURCE_DIR}/docs/operation.md
              ${PROJECT_SOURCE_DIR}/docs/threads.md ${PROJECT_SOURCE_DIR}/docs/telemetry.md
              ${PROJECT_SOURCE_DIR}/docs/recording.md ${PROJECT_SOURCE_DIR}/docs/faults.md
              ${PROJECT_SOURCE_DIR}/docs/security.md ${PROJECT_SOURCE_DIR}/docs/bus-budget.md
              ${PROJECT_SOURCE_DIR}/docs/results.md ${PROJECT_SOURCE_DIR}/docs/servo-results.md
              ${PROJECT_SOURCE_DIR}/docs/performance.md ${PROJECT_SOURCE_DIR}/docs/lab.md
              ${PROJECT_SOURCE_DIR}/docs/layout.md ${PROJECT_SOURCE_DIR}/docs/vesc-fault-code.md
        DESTINATION ${doc}/docs COMPONENT balancer)

# balancer-tools
install(TARGETS balancer-sim balancer-lab balancer-echo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        COMPONENT tools)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/make-keystore DESTINATION ${CMAKE_INSTALL_BINDIR}
        RENAME balancer-make-keystore COMPONENT tools)
install(FILES ${PROJECT_SOURCE_DIR}/dds_idl/security/governance.xml
        DESTINATION ${share}/dds_idl/security COMPONENT tools)

# Each package's copyright and changelog, as Debian wants them.
foreach(component balancer tools)
  set(name balancer)
  if(component STREQUAL "tools")
    set(name balancer-tools)
  endif()
  install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/copyright DESTINATION share/doc/${name}
          COMPONENT ${component})
  set(changelog ${CMAKE_CURRENT_BINARY_DIR}/${name}/changelog.gz)
  add_custom_command(OUTPUT ${changelog}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/${name}
    COMMAND gzip -9n -c ${CMAKE_CURRENT_SOURCE_DIR}/changelog > ${changelog}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/changelog VERBATIM)
  add_custom_target(changelog-${name} ALL DEPENDS ${changelog})
  install(FILES ${changelog} DESTINATION share/doc/${name} COMPONENT ${component})
endforeach()

# CPack: one .deb per component, named <name>_<version>_<arch>.deb, dependencies from the
# binaries (dpkg-shlibdeps).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME balancer)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "balancer maintainers <balancer@example.org>")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL balancer tools)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://example.org/balancer")
set(CPACK_DEBIAN_BALANCER_PACKAGE_NAME balancer)
set(CPACK_DEBIAN_BALANCER_PACKAGE_DEPENDS "adduser")
set(CPACK_DEBIAN_BALANCER_PACKAGE_RECOMMENDS "can-utils")
string(CONCAT CPACK_COMPONENT_BALANCER_DESCRIPTION
  "real-time controller for two-wheeled balancing robots with gear backlash\n"
  "balancerd runs the 1 kHz balancing loop (SCHED_FIFO) against two VESC motor\n"
  "drivers and a J1939 IMU on SocketCAN and an AS5047P encoder on spidev, and\n"
  "publishes its state over Cyclone DDS in ROS 2 types. Installed as the systemd\n"
  "service balancerd (not enabled, never started by the package).")
set(CPACK_DEBIAN_BALANCER_PACKAGE_CONTROL_EXTRA
  ${CMAKE_CURRENT_SOURCE_DIR}/balancer/conffiles ${CMAKE_CURRENT_SOURCE_DIR}/balancer/postinst
  ${CMAKE_CURRENT_SOURCE_DIR}/balancer/prerm ${CMAKE_CURRENT_SOURCE_DIR}/balancer/postrm)
set(CPACK_DEBIAN_BALANCER_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME balancer-tools)
set(CPACK_DEBIAN_TOOLS_PACKAGE_DEPENDS "balancer (= ${PROJECT_VERSION}), openssl")
string(CONCAT CPACK_COMPONENT_TOOLS_DESCRIPTION
  "simulator, lab and telemetry tools for the balancer robot controller\n"
  "balancer-sim plays the robot's hardware on a CAN bus, balancer-lab runs the\n"
  "offline experiments on the same models and controllers, balancer-echo prints,\n"
  "records and sends the DDS telemetry and commands, and balancer-make-keystore\n"
  "makes a fleet's DDS Security keystore.")
include(CPack)
