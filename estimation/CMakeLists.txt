add_library(balancer_estimation
  src/tilt_filters.cpp
  src/backlash_estimator.cpp
  src/load_observer.cpp
  src/gap_identifier.cpp
  src/state_estimator.cpp)
add_library(balancer::estimation ALIAS balancer_estimation)
target_include_directories(balancer_estimation PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_estimation PUBLIC balancer::model Eigen3::Eigen PRIVATE balancer::warnings)
