find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

# What balancerd is made from (Config: the robot file's sections, the rt and telemetry ones
# among them), for the robot file's loader (config/), which sits on top and reads into it.
add_library(balancer_rt_params INTERFACE)
add_library(balancer::rt_params ALIAS balancer_rt_params)
target_include_directories(balancer_rt_params INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_rt_params INTERFACE balancer::model balancer::drivers
  balancer::estimation balancer::control)

add_library(balancer_rt
  src/control_loop.cpp
  src/loop_state_machine.cpp
  src/sim_time_bus.cpp
  src/emergency_stop.cpp
  src/exit_latch.cpp
  src/events.cpp
  src/realtime_setup.cpp
  src/loop_thread.cpp
  src/recording.cpp
  src/recording_file.cpp
  src/record_writer.cpp)
add_library(balancer::rt ALIAS balancer_rt)
target_include_directories(balancer_rt PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_rt
  PUBLIC balancer::rt_params balancer::drivers balancer::estimation balancer::control Threads::Threads
  PRIVATE balancer::lockstep_protocol spdlog::spdlog balancer::warnings)

# The DDS side of telemetry, apart so that the loop itself never links DDS.
add_library(balancer_telemetry src/telemetry_publisher.cpp src/mcap_record_thread.cpp)
add_library(balancer::telemetry ALIAS balancer_telemetry)
target_link_libraries(balancer_telemetry PUBLIC balancer::rt balancer::dds PRIVATE spdlog::spdlog
  balancer::warnings)

# balancerd under systemd: sd_notify (READY, STATUS, the loop's watchdog) and the journal.
add_library(balancer_service src/service_notifier.cpp)
add_library(balancer::service ALIAS balancer_service)
target_link_libraries(balancer_service PUBLIC balancer::rt spdlog::spdlog Threads::Threads
  PRIVATE PkgConfig::SYSTEMD balancer::warnings)

add_executable(balancerd src/balancerd_main.cpp)
target_link_libraries(balancerd PRIVATE balancer::config balancer::telemetry balancer::service
  balancer::lockstep_protocol
  spdlog::spdlog CLI11::CLI11
  nlohmann_json::nlohmann_json balancer::warnings)
