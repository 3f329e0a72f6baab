# The lockstep protocol between balancer-sim --lockstep and balancerd --sim-time: the SYNC frame,
# the only frame that carries time. Both sides use it; neither includes the other.
add_library(balancer_lockstep_protocol INTERFACE)
add_library(balancer::lockstep_protocol ALIAS balancer_lockstep_protocol)
target_include_directories(balancer_lockstep_protocol INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
