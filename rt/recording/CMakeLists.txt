# Recordings: balancerd --record's frames and companion (the recording bus and SPI, the file
# format, the writer thread) and the MCAP logs (a writer and a reader of the format, no DDS).
add_library(balancer_recording
  src/recording.cpp
  src/recording_file.cpp
  src/record_writer.cpp
  src/mcap_writer.cpp
  src/mcap_reader.cpp)
add_library(balancer::recording ALIAS balancer_recording)
target_include_directories(balancer_recording PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_recording PUBLIC balancer::rt_loop balancer::rt_realtime
  balancer::drivers Threads::Threads PRIVATE balancer::warnings)

# DDS telemetry into an MCAP log (balancer-echo --mcap, balancerd --record-mcap): the samples as
# Cyclone took them off the wire, with the .msg files' schemas.
add_library(balancer_mcap_recorder src/mcap_recorder.cpp)
add_library(balancer::mcap_recorder ALIAS balancer_mcap_recorder)
target_link_libraries(balancer_mcap_recorder PUBLIC balancer::recording balancer::dds
  PRIVATE balancer::warnings)
