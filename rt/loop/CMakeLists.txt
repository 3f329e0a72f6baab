# The field tables of the telemetry topics (telemetry_fields.hpp), header only: the loop's samples
# are declared from them, and dds_idl/ writes the DDS types from them.
add_library(balancer_telemetry_fields INTERFACE)
add_library(balancer::telemetry_fields ALIAS balancer_telemetry_fields)
target_include_directories(balancer_telemetry_fields INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)

# What balancerd is made from (Config: the robot file's sections), for the robot file's loader
# (config/), which sits on top and reads into it.
add_library(balancer_rt_params INTERFACE)
add_library(balancer::rt_params ALIAS balancer_rt_params)
target_include_directories(balancer_rt_params INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_rt_params INTERFACE balancer::rt_config balancer::model balancer::drivers
  balancer::estimation balancer::control)

# One 1 kHz cycle: ControlLoop, its states in one pure state machine, its events, and what it
# hands the telemetry and the recorder (samples, commands, entries in lock-free rings).
add_library(balancer_rt_loop
  src/control_loop.cpp
  src/receive.cpp
  src/device_health.cpp
  src/gap_routine.cpp
  src/active_controller.cpp
  src/motor_output.cpp
  src/telemetry_samples.cpp
  src/loop_state_machine.cpp
  src/events.cpp)
add_library(balancer::rt_loop ALIAS balancer_rt_loop)
target_include_directories(balancer_rt_loop PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_rt_loop
  PUBLIC balancer::rt_params balancer::telemetry_fields balancer::rt_realtime balancer::drivers
         balancer::estimation balancer::control Threads::Threads
  PRIVATE spdlog::spdlog balancer::warnings)
