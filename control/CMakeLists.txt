add_library(balancer_control
  src/controllers.cpp
  src/dare.cpp
  src/frequency_analysis.cpp
  src/gap_dither.cpp
  src/linear_model.cpp
  src/lqr.cpp
  src/pid.cpp
  src/switching.cpp
  src/transfer_function.cpp)
add_library(balancer::control ALIAS balancer_control)
target_include_directories(balancer_control PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_control PUBLIC Eigen3::Eigen PRIVATE balancer::warnings)
