add_library(balancer_control
  src/controllers.cpp
  src/dare.cpp
  src/gap_dither.cpp
  src/lqr.cpp
  src/pid.cpp
  src/switching.cpp)
add_library(balancer::control ALIAS balancer_control)
target_include_directories(balancer_control PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_control PUBLIC balancer::model balancer::estimation Eigen3::Eigen PRIVATE balancer::warnings)
