# balancerd --sim-time: the loop's clock and bus when balancer-sim --lockstep steps the world
# (one cycle per SYNC frame, lockstep_protocol/).
add_library(balancer_rt_lockstep src/sim_time_bus.cpp)
add_library(balancer::rt_lockstep ALIAS balancer_rt_lockstep)
target_include_directories(balancer_rt_lockstep PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_rt_lockstep PUBLIC balancer::drivers balancer::rt_realtime
  PRIVATE balancer::lockstep_protocol balancer::warnings)
