# The servo study of seed 001 (balancer-lab zn, relay-tune, df, limit-cycle, step, nyquist,
# ball-screw): transfer functions and their frequency analysis, the servo plants with backlash
# (a transfer function's, the ball-screw table's), Ziegler-Nichols tuning, relay feedback and
# the describing function. A library of its own: balancer-lab links it, balancerd never does.
add_library(balancer_servo
  src/transfer_function.cpp
  src/frequency_analysis.cpp
  src/tf_plant.cpp
  src/ball_screw.cpp
  src/servo.cpp
  src/ball_screw_study.cpp)
add_library(balancer::servo ALIAS balancer_servo)
target_include_directories(balancer_servo PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_servo PUBLIC balancer::control balancer::signal Eigen3::Eigen
  PRIVATE balancer::warnings)
