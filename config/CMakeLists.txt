find_package(yaml-cpp REQUIRED)

# A robot's file: what balancerd reads. It fills the parameter structs of control/, estimation/,
# drivers/ and rt/, and includes no sim/ header (ConfigLayers in tests/config/test_config.cpp
# checks it).
add_library(balancer_config
  src/yaml_section.cpp
  src/config.cpp)
add_library(balancer::config ALIAS balancer_config)
target_include_directories(balancer_config PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_config
  PUBLIC balancer::rt_params yaml-cpp
  PRIVATE balancer::warnings)

# A simulation file: what balancer-sim and balancer-lab add to a robot's file.
add_library(balancer_sim_config src/simulation_file.cpp)
add_library(balancer::sim_config ALIAS balancer_sim_config)
target_link_libraries(balancer_sim_config
  PUBLIC balancer::config balancer::sim
  PRIVATE yaml-cpp balancer::warnings)

# The servo study's ball-screw file (config/ball-screw.yaml): what balancer-lab ball-screw reads.
add_library(balancer_servo_config src/ball_screw_file.cpp)
add_library(balancer::servo_config ALIAS balancer_servo_config)
target_link_libraries(balancer_servo_config
  PUBLIC balancer::config balancer::servo
  PRIVATE yaml-cpp balancer::warnings)
