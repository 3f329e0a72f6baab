find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(signal)
add_subdirectory(servo)

add_library(balancer_lab
  src/closed_loop.cpp
  src/metrics.cpp
  src/report.cpp
  src/results.cpp
  src/sweep.cpp
  src/identify_gap.cpp
  src/parallel.cpp
  src/servo_commands.cpp
  src/servo_report.cpp
  src/servo_results.cpp
  src/data_file.cpp
  src/replay.cpp
  src/replay_command.cpp
  src/plot_command.cpp)
add_library(balancer::lab ALIAS balancer_lab)
target_include_directories(balancer_lab PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_compile_definitions(balancer_lab PRIVATE BALANCER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(balancer_lab
  PUBLIC balancer::rt balancer::sim_config balancer::servo_config balancer::servo balancer::signal
  balancer::sim balancer::estimation balancer::control nlohmann_json::nlohmann_json
  CLI11::CLI11 Threads::Threads
  PRIVATE balancer::warnings)

add_executable(balancer-lab src/main.cpp)
target_link_libraries(balancer-lab PRIVATE balancer::lab CLI11::CLI11 balancer::warnings)
