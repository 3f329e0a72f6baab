find_package(GTest REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)

# tests/ mirrors the source folders; the helpers they share are in tests/support/, included as
# "support/...".
include_directories(${CMAKE_CURRENT_SOURCE_DIR})

# Counts heap allocations (malloc and everything built on it) inside a scope.
add_library(balancer_alloc_counter STATIC support/alloc_counter.cpp)
target_link_libraries(balancer_alloc_counter PRIVATE balancer::warnings)

# Fast unit tests: one executable, label "unit".
add_executable(balancer_unit_tests
  control/test_dare.cpp
  model/test_linear_model.cpp
  control/test_control_laws.cpp
  estimation/test_estimation.cpp
  sim/test_robot_model.cpp
  sim/test_sensors.cpp
  lab/signal/test_spectrum.cpp
  config/test_config.cpp
  sim/test_no_allocation.cpp
  control/test_no_allocation.cpp
  estimation/test_no_allocation.cpp
  drivers/test_drivers.cpp
  rt/realtime/test_latest_ring.cpp
  lab/servo/test_frequency_analysis.cpp
  lab/servo/test_tf_plant.cpp
  lab/servo/test_ball_screw.cpp
  sim/test_real_time_pacer.cpp
  drivers/test_in_memory_can_bus.cpp
  lockstep_protocol/test_sync_frame.cpp
  rt/lockstep/test_sim_time_bus.cpp
  rt/loop/test_loop_state_machine.cpp
  rt/realtime/test_exit_latch.cpp
  rt/loop/test_control_loop.cpp
  rt/loop/test_receive_step.cpp
  rt/loop/test_device_health.cpp
  rt/loop/test_active_controller.cpp
  rt/loop/test_gap_routine.cpp
  rt/loop/test_motor_output.cpp
  rt/loop/test_telemetry_samples.cpp
  rt/rig/test_rig.cpp
  rt/lockstep/test_lockstep.cpp
  sim/test_vesc_model.cpp
  sim/test_simulated_robot.cpp
  sim/test_lockstep_gate.cpp
  lab/test_replay.cpp
  rt/recording/test_recording.cpp
  sim/test_fault_plan.cpp
  rt/balancerd/test_service_notifier.cpp
  drivers/test_can_link_info.cpp
  rt/realtime/test_loop_thread.cpp
  estimation/test_load_observer.cpp
  estimation/test_gap_identifier.cpp
  control/test_gap_dither.cpp
  rt/realtime/test_realtime_setup.cpp
  test_layout.cpp)
target_link_libraries(balancer_unit_tests PRIVATE
  balancer::rt balancer::service balancer::drivers balancer::lab balancer::config balancer::sim_config balancer::sim
  balancer::estimation balancer::control balancer::lockstep_protocol balancer_alloc_counter yaml-cpp
  GTest::gtest_main balancer::warnings)
target_compile_definitions(balancer_unit_tests PRIVATE
  BALANCER_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  BALANCER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Simulation-in-the-loop and command-line tests: label "sim".
add_executable(balancer_sim_tests
  lab/test_closed_loop.cpp
  lab/test_lab_cli.cpp
  lab/test_results_doc.cpp
  lab/servo/test_servo.cpp
  rt/balancerd/test_balancerd_cli.cpp)
target_link_libraries(balancer_sim_tests PRIVATE
  balancer::lab balancer::config GTest::gtest_main balancer::warnings)
target_compile_definitions(balancer_sim_tests PRIVATE
  BALANCER_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  BALANCER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BALANCER_LAB_EXE="$<TARGET_FILE:balancer-lab>"
  BALANCERD_EXE="$<TARGET_FILE:balancerd>"
  BALANCER_ETC_DIR="${PROJECT_BINARY_DIR}/packaging/etc/balancer")
add_dependencies(balancer_sim_tests balancer-lab balancerd)

# balancerd's loop after its real-time set-up, 100,000 cycles: no allocation, no page fault.
# Label "sim": not under the sanitizers, whose allocators and shadow memory are not balancerd's.
add_executable(balancer_realtime_tests rt/realtime/test_realtime_soak.cpp)
target_link_libraries(balancer_realtime_tests PRIVATE
  balancer::rt balancer::drivers balancer::config balancer::sim_config balancer::sim
  balancer::estimation balancer::control balancer_alloc_counter GTest::gtest_main balancer::warnings)
target_compile_definitions(balancer_realtime_tests PRIVATE
  BALANCER_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")

include(GoogleTest)
# A hang ends in 10 minutes with its name, not at CI's limit (the sanitizer builds run these too).
gtest_discover_tests(balancer_unit_tests PROPERTIES LABELS unit TIMEOUT 600)
gtest_discover_tests(balancer_sim_tests PROPERTIES LABELS sim TIMEOUT 600)
gtest_discover_tests(balancer_realtime_tests PROPERTIES LABELS sim TIMEOUT 600)

# Tests that need a CAN bus (vcan0): label "vcan", run by scripts/test through scripts/with-vcan.
add_executable(balancer_vcan_tests system/test_socketcan_vcan.cpp)
target_link_libraries(balancer_vcan_tests PRIVATE balancer::drivers GTest::gtest_main
  balancer::warnings)
# One at a time on the bus, whatever -j says (a second closed loop on vcan0 would meet the first).
gtest_discover_tests(balancer_vcan_tests PROPERTIES LABELS vcan TIMEOUT 120 RESOURCE_LOCK vcan0
  DISCOVERY_MODE PRE_TEST)

add_executable(balancer_e2e_tests system/test_e2e_vcan.cpp system/test_security_vcan.cpp
  system/test_record_vcan.cpp)
target_link_libraries(balancer_e2e_tests PRIVATE balancer::dds nlohmann_json::nlohmann_json
  GTest::gtest_main balancer::warnings)
target_compile_definitions(balancer_e2e_tests PRIVATE
  BALANCER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BALANCER_BINARY_DIR="${PROJECT_BINARY_DIR}"
  BALANCERD_EXE="$<TARGET_FILE:balancerd>"
  BALANCER_SIM_EXE="$<TARGET_FILE:balancer-sim>"
  BALANCER_ECHO_EXE="$<TARGET_FILE:balancer-echo>"
  BALANCER_LAB_EXE="$<TARGET_FILE:balancer-lab>")
add_dependencies(balancer_e2e_tests balancerd balancer-sim balancer-echo balancer-lab)
gtest_discover_tests(balancer_e2e_tests PROPERTIES LABELS vcan TIMEOUT 1500 RESOURCE_LOCK vcan0
  DISCOVERY_MODE PRE_TEST)

# The fault table on vcan0: each row injected and measured from the bus (docs/faults.md).
add_executable(balancer_fault_tests system/test_faults_vcan.cpp)
target_link_libraries(balancer_fault_tests PRIVATE balancer::drivers balancer::dds
  nlohmann_json::nlohmann_json GTest::gtest_main balancer::warnings)
target_compile_definitions(balancer_fault_tests PRIVATE
  BALANCER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BALANCER_BINARY_DIR="${PROJECT_BINARY_DIR}"
  BALANCERD_EXE="$<TARGET_FILE:balancerd>"
  BALANCER_SIM_EXE="$<TARGET_FILE:balancer-sim>"
  BALANCER_ECHO_EXE="$<TARGET_FILE:balancer-echo>")
add_dependencies(balancer_fault_tests balancerd balancer-sim balancer-echo)
gtest_discover_tests(balancer_fault_tests PROPERTIES LABELS vcan TIMEOUT 600 RESOURCE_LOCK vcan0
  DISCOVERY_MODE PRE_TEST)

# DDS on loopback (the project's Cyclone config), label "unit".
add_executable(balancer_dds_tests dds_idl/test_dds_roundtrip.cpp
  rt/telemetry/test_telemetry_publisher.cpp)
target_link_libraries(balancer_dds_tests PRIVATE balancer::telemetry spdlog::spdlog GTest::gtest_main
  balancer::warnings)
target_compile_definitions(balancer_dds_tests PRIVATE BALANCER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The DDS tests one at a time: a domain id from the process id may meet another test's.
gtest_discover_tests(balancer_dds_tests PROPERTIES LABELS unit TIMEOUT 60 RESOURCE_LOCK dds)
add_executable(balancer_echo_tests tools/test_echo_cli.cpp dds_idl/test_dds_security.cpp
  rt/telemetry/test_mcap.cpp)
target_link_libraries(balancer_echo_tests PRIVATE balancer::mcap_recorder balancer::dds nlohmann_json::nlohmann_json GTest::gtest_main
  balancer::warnings)
target_include_directories(balancer_echo_tests PRIVATE ${PROJECT_SOURCE_DIR}/tools/include)
target_compile_definitions(balancer_echo_tests PRIVATE BALANCER_BINARY_DIR="${PROJECT_BINARY_DIR}"
  BALANCER_SOURCE_DIR="${PROJECT_SOURCE_DIR}" BALANCER_ECHO_EXE="$<TARGET_FILE:balancer-echo>"
  BALANCER_LAB_EXE="$<TARGET_FILE:balancer-lab>")
add_dependencies(balancer_echo_tests balancer-echo balancer-lab)
# 300 s: the security tests wait for secure handshakes and then twice as long as one took.
gtest_discover_tests(balancer_echo_tests PROPERTIES LABELS sim TIMEOUT 300 RESOURCE_LOCK dds)
