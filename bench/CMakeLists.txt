find_package(benchmark REQUIRED)
find_package(spdlog REQUIRED)
add_executable(balancer_bench_cycle bench_cycle.cpp)
target_link_libraries(balancer_bench_cycle PRIVATE balancer::rt balancer::config balancer::sim
  benchmark::benchmark balancer::warnings)
target_compile_definitions(balancer_bench_cycle PRIVATE BALANCER_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")

add_executable(balancer_bench_loop bench_loop.cpp)
target_link_libraries(balancer_bench_loop PRIVATE balancer::rt balancer::sim balancer::config
  balancer::warnings)

add_executable(balancer_bench_telemetry bench_telemetry.cpp)
target_link_libraries(balancer_bench_telemetry PRIVATE balancer::telemetry balancer::config spdlog::spdlog
  balancer::warnings)

add_executable(balancer_bench_mcap bench_mcap.cpp)
target_link_libraries(balancer_bench_mcap PRIVATE balancer::recording benchmark::benchmark
  balancer::warnings)
