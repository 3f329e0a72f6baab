add_library(balancer_sim
  src/robot_model.cpp
  src/sensors.cpp
  src/power_stage.cpp
  src/disturbance.cpp
  src/vesc_model.cpp
  src/fault_plan.cpp
  src/as5047p_server.cpp
  src/simulated_robot.cpp)
add_library(balancer::sim ALIAS balancer_sim)
target_include_directories(balancer_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_sim
  PUBLIC balancer::model balancer::estimation balancer::drivers Eigen3::Eigen
  PRIVATE balancer::warnings)

find_package(Threads REQUIRED)
target_link_libraries(balancer_sim PUBLIC Threads::Threads)

find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(balancer-sim src/balancer_sim_main.cpp)
target_link_libraries(balancer-sim PRIVATE balancer::sim balancer::sim_config balancer::lockstep_protocol spdlog::spdlog CLI11::CLI11
  nlohmann_json::nlohmann_json balancer::warnings)
