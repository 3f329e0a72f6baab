find_package(CycloneDDS REQUIRED)

# The C types and descriptors idlc generates from balancer.idl.
idlc_generate(TARGET balancer_dds_types FILES balancer.idl DEFAULT_EXTENSIBILITY final)

# The .msg files' text, for the ros2msg schemas of the MCAP logs (mcap_recorder.cpp).
foreach(msg State Diagnostics Event)
  file(READ msg/${msg}.msg BALANCER_MSG_${msg})
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS msg/${msg}.msg)
endforeach()
configure_file(msg_definitions.hpp.in
  ${CMAKE_CURRENT_BINARY_DIR}/include/balancer/dds/msg_definitions.hpp @ONLY)

add_library(balancer_dds src/dds.cpp)
add_library(balancer::dds ALIAS balancer_dds)
target_include_directories(balancer_dds PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>)
target_link_libraries(balancer_dds PUBLIC balancer_dds_types CycloneDDS::ddsc
  balancer::telemetry_fields PRIVATE balancer::warnings)
target_compile_definitions(balancer_dds PUBLIC
  BALANCER_DDS_LOOPBACK_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/cyclonedds-loopback.xml")
