# DDS telemetry into an MCAP log (balancer-echo --mcap, balancerd --record-mcap): the samples as
# Cyclone took them off the wire, with the .msg files' schemas, through rt/recording's writer.
add_library(balancer_mcap_recorder src/mcap_recorder.cpp)
add_library(balancer::mcap_recorder ALIAS balancer_mcap_recorder)
target_include_directories(balancer_mcap_recorder PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_mcap_recorder PUBLIC balancer::recording balancer::dds
  PRIVATE balancer::warnings)

# The DDS side of telemetry, apart so that the loop itself never links DDS: the publisher thread
# (the loop's rings out to DDS, commands checked and in) and the MCAP recorder thread.
add_library(balancer_telemetry src/telemetry_publisher.cpp src/mcap_record_thread.cpp)
add_library(balancer::telemetry ALIAS balancer_telemetry)
target_include_directories(balancer_telemetry PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_telemetry PUBLIC balancer::rt_loop balancer::mcap_recorder
  balancer::dds PRIVATE spdlog::spdlog balancer::warnings)
