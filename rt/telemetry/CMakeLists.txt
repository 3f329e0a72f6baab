# The DDS side of telemetry, apart so that the loop itself never links DDS: the publisher thread
# (the loop's rings out to DDS, commands checked and in) and the MCAP recorder thread.
add_library(balancer_telemetry src/telemetry_publisher.cpp src/mcap_record_thread.cpp)
add_library(balancer::telemetry ALIAS balancer_telemetry)
target_include_directories(balancer_telemetry PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_telemetry PUBLIC balancer::rt_loop balancer::mcap_recorder
  balancer::dds PRIVATE spdlog::spdlog balancer::warnings)
