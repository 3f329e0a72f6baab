# balancerd in rooms, each a library of its own, the arrows pointing one way (docs/layout.md):
# realtime <- loop <- rig, recording, lockstep <- telemetry <- balancerd.
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(realtime)
add_subdirectory(loop)
add_subdirectory(rig)
add_subdirectory(recording)
add_subdirectory(lockstep)
add_subdirectory(telemetry)
# Built in build/rt/daemon/, so that the program itself stays build/rt/balancerd.
add_subdirectory(balancerd daemon)

# The loop and every room it is run with that does not speak DDS: what balancer-lab replay, the
# tests and the benchmarks build a loop from (on a rig).
add_library(balancer_rt INTERFACE)
add_library(balancer::rt ALIAS balancer_rt)
target_link_libraries(balancer_rt INTERFACE balancer::rt_loop balancer::rig balancer::rt_realtime
  balancer::recording balancer::rt_lockstep)
