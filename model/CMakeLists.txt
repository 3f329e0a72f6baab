# The robot's physics as the whole project sees it: its parameters (the robot file's robot
# section) and the linear model at the upright equilibrium. control/, estimation/ and sim/ use it.
add_library(balancer_model src/linear_model.cpp)
add_library(balancer::model ALIAS balancer_model)
target_include_directories(balancer_model PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_model PUBLIC Eigen3::Eigen PRIVATE balancer::warnings)
