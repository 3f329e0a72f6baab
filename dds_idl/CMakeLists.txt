find_package(CycloneDDS REQUIRED)

# The C types and descriptors idlc generates from balancer.idl.
idlc_generate(TARGET balancer_dds_types FILES balancer.idl DEFAULT_EXTENSIBILITY final)

add_library(balancer_dds src/dds.cpp)
add_library(balancer::dds ALIAS balancer_dds)
target_include_directories(balancer_dds PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_dds PUBLIC balancer_dds_types CycloneDDS::ddsc PRIVATE balancer::warnings)
target_compile_definitions(balancer_dds PUBLIC
  BALANCER_DDS_LOOPBACK_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/cyclonedds-loopback.xml")
