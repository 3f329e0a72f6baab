find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

# balancerd under systemd: sd_notify (READY, STATUS, the loop's watchdog) and the journal.
add_library(balancer_service src/service_notifier.cpp)
add_library(balancer::service ALIAS balancer_service)
target_include_directories(balancer_service PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_service PUBLIC balancer::rt_loop spdlog::spdlog Threads::Threads
  PRIVATE PkgConfig::SYSTEMD balancer::warnings)

add_executable(balancerd src/balancerd_main.cpp src/devices.cpp src/loop_side.cpp
  src/exit_summary.cpp)
target_link_libraries(balancerd PRIVATE balancer::config balancer::rt balancer::telemetry
  balancer::service balancer::lockstep_protocol spdlog::spdlog CLI11::CLI11
  nlohmann_json::nlohmann_json balancer::warnings)
set_target_properties(balancerd PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/rt)
