find_package(CycloneDDS REQUIRED)

# The DDS types are written from the field tables (rt/loop/.../telemetry_fields.hpp) at build
# time, into this build folder: balancer.idl (compiled by idlc below), the ROS 2 .msg files of
# msg/ (installed for ROS 2, packaging/) and msg_definitions.hpp (their text, for the ros2msg
# schemas of the MCAP logs, mcap_recorder.cpp).
add_library(balancer_dds_schema STATIC src/dds_schema.cpp src/dds_topics.cpp)
add_library(balancer::dds_schema ALIAS balancer_dds_schema)
target_include_directories(balancer_dds_schema PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_dds_schema PUBLIC balancer::telemetry_fields
  PRIVATE balancer::warnings)
add_executable(balancer_write_dds_types src/write_dds_types.cpp)
target_link_libraries(balancer_write_dds_types PRIVATE balancer::dds_schema balancer::warnings)

set(msg_files "")
foreach(msg State Diagnostics Event Command)
  list(APPEND msg_files ${CMAKE_CURRENT_BINARY_DIR}/msg/${msg}.msg)
endforeach()
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/balancer.idl ${msg_files}
         ${CMAKE_CURRENT_BINARY_DIR}/include/balancer/dds/msg_definitions.hpp
  COMMAND balancer_write_dds_types ${CMAKE_CURRENT_BINARY_DIR}
  DEPENDS balancer_write_dds_types
  COMMENT "Writing balancer.idl, the .msg files and msg_definitions.hpp from the field tables")

# The C types and descriptors idlc generates from balancer.idl.
idlc_generate(TARGET balancer_dds_types FILES ${CMAKE_CURRENT_BINARY_DIR}/balancer.idl
  DEFAULT_EXTENSIBILITY final)

add_library(balancer_dds src/dds.cpp)
add_library(balancer::dds ALIAS balancer_dds)
target_include_directories(balancer_dds PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>)
target_link_libraries(balancer_dds PUBLIC balancer_dds_types CycloneDDS::ddsc
  balancer::telemetry_fields PRIVATE balancer::warnings)
target_compile_definitions(balancer_dds PUBLIC
  BALANCER_DDS_LOOPBACK_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/cyclonedds-loopback.xml")
