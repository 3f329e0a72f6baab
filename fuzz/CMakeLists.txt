# libFuzzer targets (scripts/fuzz), one per decoder family. Built only with BALANCER_FUZZ, which
# compiles the whole program with -fsanitize=fuzzer-no-link,address,undefined (top-level
# CMakeLists.txt); here only the targets themselves link libFuzzer, which brings main().

set(BALANCER_FUZZERS vesc j1939 as5047p config command mcap)

foreach(target IN LISTS BALANCER_FUZZERS)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  # The fuzz code itself warning-free under clang whatever BALANCER_WERROR says (the product's
  # warnings are gated by the gcc build, whose set differs).
  target_link_libraries(fuzz_${target} PRIVATE balancer::warnings)
  target_compile_options(fuzz_${target} PRIVATE -Werror)
endforeach()

target_link_libraries(fuzz_vesc PRIVATE balancer::drivers)
target_link_libraries(fuzz_j1939 PRIVATE balancer::drivers)
target_link_libraries(fuzz_as5047p PRIVATE balancer::drivers)
target_link_libraries(fuzz_config PRIVATE balancer::config)
target_compile_definitions(fuzz_config PRIVATE BALANCER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# check_command lives beside the DDS publisher; linking it opens no participant.
target_link_libraries(fuzz_command PRIVATE balancer::telemetry)
target_link_libraries(fuzz_mcap PRIVATE balancer::recording)

# Writes fuzz/corpus/ from the project's encoders and config/ (scripts/fuzz seeds).
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE balancer::drivers balancer::telemetry
                      balancer::warnings)
target_compile_options(fuzz_make_seeds PRIVATE -Werror)
target_compile_definitions(fuzz_make_seeds PRIVATE BALANCER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# What scripts/fuzz builds: the fuzzers and the seed writer, not the rest of the tree.
add_custom_target(balancer_fuzzers)
foreach(target IN LISTS BALANCER_FUZZERS)
  add_dependencies(balancer_fuzzers fuzz_${target})
endforeach()
add_dependencies(balancer_fuzzers fuzz_make_seeds)
