# Recordings: balancerd --record's frames and companion (the recording bus and SPI, the file
# format, the writer thread) and the MCAP logs (a writer and a reader of the format). No DDS: what
# takes telemetry off DDS into MCAP is rt/telemetry's mcap_recorder.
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
