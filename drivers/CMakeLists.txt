add_library(balancer_drivers
  src/vesc_protocol.cpp
  src/j1939_imu.cpp
  src/as5047p.cpp
  src/spi_device.cpp
  src/can_bus.cpp
  src/in_memory_can_bus.cpp
  src/socketcan_bus.cpp
  src/can_link_info.cpp
  src/vesc_motor.cpp
  src/j1939_imu_driver.cpp)
add_library(balancer::drivers ALIAS balancer_drivers)
target_include_directories(balancer_drivers PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_drivers PRIVATE balancer::warnings)
