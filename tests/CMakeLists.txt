find_package(GTest REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
include(GoogleTest)

# tests/ mirrors the source folders (docs/layout.md): one test program per folder, and a second
# where a folder holds tests of both speeds. Each test has two labels: its speed, `unit` (fast; the
# sanitizer stages run these), `sim` (closed loops and command lines) or `vcan` (a CAN bus:
# scripts/with-vcan), and its folder's (`model`, `rt_loop`, `lab_servo`, `system`, ...; sim/'s is
# `plant`, since ctest's -L is a regular expression and `sim` would select it with the sim speed).
# The helpers the folders share are in tests/support/, included as "support/...".
include_directories(${CMAKE_CURRENT_SOURCE_DIR})

# Counts heap allocations (malloc and everything built on it) inside a scope.
add_library(balancer_alloc_counter STATIC support/alloc_counter.cpp)
target_link_libraries(balancer_alloc_counter PRIVATE balancer::warnings)

set(unit_programs "")
# balancer_test_program(TARGET SPEED FOLDER TIMEOUT SECONDS [RESOURCE_LOCK NAME] [PRE_TEST]
#                       SOURCES FILE... [LIBRARIES LIBRARY...]): one folder's tests of one speed,
# discovered with both labels; a hang ends at TIMEOUT with its name, not at CI's limit. The
# unit-speed programs are collected in unit_programs.
function(balancer_test_program target speed folder)
  cmake_parse_arguments(PARSE_ARGV 3 arg "PRE_TEST" "TIMEOUT;RESOURCE_LOCK" "SOURCES;LIBRARIES")
  add_executable(${target} ${arg_SOURCES})
  target_link_libraries(${target} PRIVATE ${arg_LIBRARIES} GTest::gtest_main balancer::warnings)
  target_compile_definitions(${target} PRIVATE
    BALANCER_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
    BALANCER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    BALANCER_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set(properties TIMEOUT ${arg_TIMEOUT})
  if(arg_RESOURCE_LOCK)
    list(APPEND properties RESOURCE_LOCK ${arg_RESOURCE_LOCK})
  endif()
  set(mode POST_BUILD)
  if(arg_PRE_TEST)
    set(mode PRE_TEST)
  endif()
  gtest_discover_tests(${target} PROPERTIES ${properties} DISCOVERY_MODE ${mode})
  # The two labels from a file ctest reads after the discovered tests: gtest_discover_tests's
  # PROPERTIES flattens a list (LABELS "unit;model" would set LABELS to unit and a property named
  # model). No list when the program was not built (the sanitizer trees build only unit's).
  set(labels "${CMAKE_CURRENT_BINARY_DIR}/${target}_labels.cmake")
  file(CONFIGURE OUTPUT "${labels}" CONTENT [[
if(@target@_TESTS)
  set_tests_properties(${@target@_TESTS} PROPERTIES LABELS "@speed@;@folder@")
endif()
]] @ONLY)
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${labels}")
  if(speed STREQUAL "unit")
    set(unit_programs ${unit_programs} ${target} PARENT_SCOPE)
  endif()
endfunction()

balancer_test_program(balancer_model_tests unit model TIMEOUT 600
  SOURCES model/test_linear_model.cpp
  LIBRARIES balancer::model balancer::sim balancer::config)

balancer_test_program(balancer_drivers_tests unit drivers TIMEOUT 600
  SOURCES drivers/test_drivers.cpp drivers/test_can_link_info.cpp drivers/test_in_memory_can_bus.cpp
  LIBRARIES balancer::drivers)

balancer_test_program(balancer_lockstep_protocol_tests unit lockstep_protocol TIMEOUT 600
  SOURCES lockstep_protocol/test_sync_frame.cpp
  LIBRARIES balancer::lockstep_protocol balancer::drivers)

balancer_test_program(balancer_estimation_tests unit estimation TIMEOUT 600
  SOURCES estimation/test_estimation.cpp estimation/test_gap_identifier.cpp
    estimation/test_load_observer.cpp estimation/test_no_allocation.cpp
  LIBRARIES balancer::estimation balancer::control balancer::sim_config balancer_alloc_counter)

balancer_test_program(balancer_control_tests unit control TIMEOUT 600
  SOURCES control/test_control_laws.cpp control/test_dare.cpp control/test_gap_dither.cpp
    control/test_no_allocation.cpp
  LIBRARIES balancer::control balancer::sim_config balancer_alloc_counter)

balancer_test_program(balancer_sim_tests unit plant TIMEOUT 600
  SOURCES sim/test_robot_model.cpp sim/test_sensors.cpp sim/test_fault_plan.cpp
    sim/test_real_time_pacer.cpp sim/test_no_allocation.cpp sim/test_vesc_model.cpp
    sim/test_simulated_robot.cpp sim/test_lockstep_gate.cpp
  LIBRARIES balancer::sim balancer::sim_config balancer_alloc_counter)

balancer_test_program(balancer_config_tests unit config TIMEOUT 600
  SOURCES config/test_config.cpp
  LIBRARIES balancer::config balancer::sim_config balancer::servo_config balancer::control yaml-cpp)

balancer_test_program(balancer_rt_realtime_tests unit rt_realtime TIMEOUT 600
  SOURCES rt/realtime/test_exit_latch.cpp rt/realtime/test_latest_ring.cpp
    rt/realtime/test_loop_thread.cpp rt/realtime/test_realtime_setup.cpp
  LIBRARIES balancer::rt_realtime)
# balancerd's loop after its real-time set-up, 100,000 cycles: no allocation, no page fault.
# Label "sim": not under the sanitizers, whose allocators and shadow memory are not balancerd's.
balancer_test_program(balancer_rt_realtime_sim_tests sim rt_realtime TIMEOUT 600
  SOURCES rt/realtime/test_realtime_soak.cpp
  LIBRARIES balancer::rt balancer::sim_config balancer::control balancer_alloc_counter)

balancer_test_program(balancer_rt_loop_tests unit rt_loop TIMEOUT 600
  SOURCES rt/loop/test_control_loop.cpp rt/loop/test_control_loop_devices.cpp
    rt/loop/test_control_loop_telemetry.cpp rt/loop/test_control_loop_allocation.cpp
    rt/loop/test_loop_state_machine.cpp rt/loop/test_receive_step.cpp rt/loop/test_device_health.cpp
    rt/loop/test_active_controller.cpp rt/loop/test_gap_routine.cpp rt/loop/test_motor_output.cpp
    rt/loop/test_telemetry_samples.cpp
  LIBRARIES balancer::rt balancer::config balancer::sim balancer_alloc_counter)

balancer_test_program(balancer_rt_rig_tests unit rt_rig TIMEOUT 600
  SOURCES rt/rig/test_rig.cpp
  LIBRARIES balancer::rig balancer::config balancer::sim)

balancer_test_program(balancer_rt_recording_tests unit rt_recording TIMEOUT 600
  SOURCES rt/recording/test_recording.cpp
  LIBRARIES balancer::recording)

balancer_test_program(balancer_rt_lockstep_tests unit rt_lockstep TIMEOUT 600
  SOURCES rt/lockstep/test_lockstep.cpp rt/lockstep/test_sim_time_bus.cpp
  LIBRARIES balancer::rt balancer::sim_config balancer::lockstep_protocol)

# DDS on loopback (the project's Cyclone config), one test at a time: a domain id from the
# process id may meet another test's.
balancer_test_program(balancer_rt_telemetry_tests unit rt_telemetry TIMEOUT 60 RESOURCE_LOCK dds
  SOURCES rt/telemetry/test_telemetry_publisher.cpp
  LIBRARIES balancer::telemetry balancer::dds_schema spdlog::spdlog)
# 300 s, here and in the other sim programs on DDS: the security tests wait for secure handshakes
# and then twice as long as one took.
balancer_test_program(balancer_rt_telemetry_sim_tests sim rt_telemetry TIMEOUT 300
  RESOURCE_LOCK dds
  SOURCES rt/telemetry/test_mcap.cpp
  LIBRARIES balancer::mcap_recorder balancer::dds nlohmann_json::nlohmann_json)
target_compile_definitions(balancer_rt_telemetry_sim_tests PRIVATE
  BALANCER_ECHO_EXE="$<TARGET_FILE:balancer-echo>" BALANCER_LAB_EXE="$<TARGET_FILE:balancer-lab>")
add_dependencies(balancer_rt_telemetry_sim_tests balancer-echo balancer-lab)

balancer_test_program(balancer_rt_balancerd_tests unit rt_balancerd TIMEOUT 600
  SOURCES rt/balancerd/test_service_notifier.cpp
  LIBRARIES balancer::service)
balancer_test_program(balancer_rt_balancerd_sim_tests sim rt_balancerd TIMEOUT 600
  SOURCES rt/balancerd/test_balancerd_cli.cpp)
target_compile_definitions(balancer_rt_balancerd_sim_tests PRIVATE
  BALANCERD_EXE="$<TARGET_FILE:balancerd>"
  BALANCER_ETC_DIR="${PROJECT_BINARY_DIR}/packaging/etc/balancer")
add_dependencies(balancer_rt_balancerd_sim_tests balancerd)

balancer_test_program(balancer_dds_idl_tests unit dds_idl TIMEOUT 60 RESOURCE_LOCK dds
  SOURCES dds_idl/test_dds_roundtrip.cpp dds_idl/test_dds_schema.cpp
  LIBRARIES balancer::dds balancer::dds_schema)
balancer_test_program(balancer_dds_idl_sim_tests sim dds_idl TIMEOUT 300 RESOURCE_LOCK dds
  SOURCES dds_idl/test_dds_security.cpp dds_idl/test_dds_contract.cpp
  LIBRARIES balancer::dds balancer::mcap_recorder nlohmann_json::nlohmann_json)
target_compile_definitions(balancer_dds_idl_sim_tests PRIVATE
  BALANCER_ECHO_EXE="$<TARGET_FILE:balancer-echo>")
add_dependencies(balancer_dds_idl_sim_tests balancer-echo)

balancer_test_program(balancer_tools_tests sim tools TIMEOUT 300 RESOURCE_LOCK dds
  SOURCES tools/test_echo_cli.cpp
  LIBRARIES balancer::dds nlohmann_json::nlohmann_json)
target_compile_definitions(balancer_tools_tests PRIVATE
  BALANCER_ECHO_EXE="$<TARGET_FILE:balancer-echo>")
add_dependencies(balancer_tools_tests balancer-echo)

balancer_test_program(balancer_lab_tests unit lab TIMEOUT 600
  SOURCES lab/test_replay.cpp
  LIBRARIES balancer::lab balancer::lockstep_protocol)
# Simulation-in-the-loop and balancer-lab's command line.
balancer_test_program(balancer_lab_sim_tests sim lab TIMEOUT 600
  SOURCES lab/test_closed_loop.cpp lab/test_lab_cli.cpp lab/test_results_doc.cpp
  LIBRARIES balancer::lab)
target_compile_definitions(balancer_lab_sim_tests PRIVATE
  BALANCER_LAB_EXE="$<TARGET_FILE:balancer-lab>")
add_dependencies(balancer_lab_sim_tests balancer-lab)

balancer_test_program(balancer_lab_servo_tests unit lab_servo TIMEOUT 600
  SOURCES lab/servo/test_ball_screw.cpp lab/servo/test_frequency_analysis.cpp
    lab/servo/test_tf_plant.cpp
  LIBRARIES balancer::servo balancer::servo_config)
balancer_test_program(balancer_lab_servo_sim_tests sim lab_servo TIMEOUT 600
  SOURCES lab/servo/test_servo.cpp
  LIBRARIES balancer::servo balancer::servo_config)

balancer_test_program(balancer_lab_signal_tests unit lab_signal TIMEOUT 600
  SOURCES lab/signal/test_spectrum.cpp
  LIBRARIES balancer::signal)

# The layout of the whole tree (docs/layout.md's arrows).
balancer_test_program(balancer_layout_tests unit layout TIMEOUT 600 SOURCES test_layout.cpp)

# tests/system/: the tests that need a CAN bus (vcan0), run by scripts/test through
# scripts/with-vcan; listed when ctest runs (PRE_TEST). One at a time on the bus, whatever -j says
# (a second closed loop on vcan0 would meet the first). Three programs, for their time limits.
balancer_test_program(balancer_vcan_tests vcan system TIMEOUT 120 RESOURCE_LOCK vcan0 PRE_TEST
  SOURCES system/test_socketcan_vcan.cpp
  LIBRARIES balancer::drivers)

balancer_test_program(balancer_e2e_tests vcan system TIMEOUT 1500 RESOURCE_LOCK vcan0 PRE_TEST
  SOURCES system/test_e2e_vcan.cpp system/test_security_vcan.cpp system/test_record_vcan.cpp
  LIBRARIES balancer::dds nlohmann_json::nlohmann_json)
target_compile_definitions(balancer_e2e_tests PRIVATE
  BALANCERD_EXE="$<TARGET_FILE:balancerd>"
  BALANCER_SIM_EXE="$<TARGET_FILE:balancer-sim>"
  BALANCER_ECHO_EXE="$<TARGET_FILE:balancer-echo>"
  BALANCER_LAB_EXE="$<TARGET_FILE:balancer-lab>")
add_dependencies(balancer_e2e_tests balancerd balancer-sim balancer-echo balancer-lab)

# The fault table on vcan0: each row injected and measured from the bus (docs/faults.md).
balancer_test_program(balancer_fault_tests vcan system TIMEOUT 600 RESOURCE_LOCK vcan0 PRE_TEST
  SOURCES system/test_faults_vcan.cpp
  LIBRARIES balancer::drivers balancer::dds nlohmann_json::nlohmann_json)
target_compile_definitions(balancer_fault_tests PRIVATE
  BALANCERD_EXE="$<TARGET_FILE:balancerd>"
  BALANCER_SIM_EXE="$<TARGET_FILE:balancer-sim>"
  BALANCER_ECHO_EXE="$<TARGET_FILE:balancer-echo>")
add_dependencies(balancer_fault_tests balancerd balancer-sim balancer-echo)

# What the sanitizer stages build (scripts/test's TSan tree, scripts/fuzz unit): the programs of
# the unit-labelled tests, and only those.
add_custom_target(balancer_unit_test_programs)
add_dependencies(balancer_unit_test_programs ${unit_programs})
