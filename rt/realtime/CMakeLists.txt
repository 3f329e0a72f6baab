# The real-time machinery under the loop: the audited set-up (memory, priority, CPU, wake-up
# latency), the cyclic wait on absolute deadlines, the loop thread, the emergency stop on a
# signal or a crash, the exit latch, the lock-free rings and the latency histograms; and the rt
# and telemetry sections of the robot file (rt_config.hpp).
# The rt and telemetry sections' structs alone (rt_config.hpp), for the loader and the loop.
add_library(balancer_rt_config INTERFACE)
add_library(balancer::rt_config ALIAS balancer_rt_config)
target_include_directories(balancer_rt_config INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)

add_library(balancer_rt_realtime
  src/realtime_setup.cpp
  src/loop_thread.cpp
  src/emergency_stop.cpp
  src/exit_latch.cpp)
add_library(balancer::rt_realtime ALIAS balancer_rt_realtime)
target_include_directories(balancer_rt_realtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_rt_realtime PUBLIC balancer::drivers Threads::Threads
  PRIVATE balancer::warnings)
