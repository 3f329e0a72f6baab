# The robot as the loop is made of it, in one place: both VESCs, the IMU and every controller,
# from the robot file; the bus and the encoder's SPI are each program's own.
add_library(balancer_rig src/rig.cpp)
add_library(balancer::rig ALIAS balancer_rig)
target_include_directories(balancer_rig PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_rig PUBLIC balancer::rt_loop balancer::drivers balancer::control
  PRIVATE balancer::warnings)
