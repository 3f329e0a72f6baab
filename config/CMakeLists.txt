find_package(yaml-cpp REQUIRED)
add_library(balancer_config
  src/config.cpp
  src/controllers.cpp)
add_library(balancer::config ALIAS balancer_config)
target_include_directories(balancer_config PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_config
  PUBLIC balancer::control balancer::estimation balancer::sim
  PRIVATE yaml-cpp balancer::warnings)
