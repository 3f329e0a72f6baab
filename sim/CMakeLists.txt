add_library(balancer_sim
  src/robot_model.cpp
  src/sensors.cpp
  src/power_stage.cpp
  src/disturbance.cpp)
add_library(balancer::sim ALIAS balancer_sim)
target_include_directories(balancer_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_sim
  PUBLIC balancer::control balancer::estimation Eigen3::Eigen
  PRIVATE balancer::warnings)
