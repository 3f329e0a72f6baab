cmake_minimum_required(VERSION 3.25)
project(balancer VERSION 0.1.0 LANGUAGES C CXX)
# compile_commands.json: scripts/check-function-size runs clang-tidy over it.
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(BALANCER_WERROR "Treat warnings as errors (on in CI)" OFF)
option(BALANCER_BUILD_TESTS "Build the GoogleTest suite" ON)
option(BALANCER_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(BALANCER_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(BALANCER_SANITIZE)
  # Whole-program by necessity: every object must carry the instrumentation. UBSan leaves a
  # float-to-int conversion out of range (a NaN duty cast to int32) out unless asked.
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
  # GCC warns falsely of maybe-uninitialized std::function members inside std::regex under ASan
  # at -O1 (tests/rt/telemetry/test_telemetry_publisher.cpp); the sanitizers check uninitialized
  # use at run time.
  add_compile_options($<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
endif()
option(BALANCER_TSAN "Build with ThreadSanitizer (not with BALANCER_SANITIZE)" OFF)
if(BALANCER_TSAN)
  if(BALANCER_SANITIZE)
    message(FATAL_ERROR "BALANCER_TSAN and BALANCER_SANITIZE: ThreadSanitizer and AddressSanitizer "
                        "cannot share a build; use two build folders (scripts/test does)")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
  add_compile_options($<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)  # as with ASan, -O1
endif()
option(BALANCER_FUZZ "Build the libFuzzer targets of fuzz/ (clang; scripts/fuzz)" OFF)
if(BALANCER_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "BALANCER_FUZZ needs clang: CC=clang CXX=clang++ (scripts/fuzz does it)")
  endif()
  # Whole-program, as with BALANCER_SANITIZE: coverage feedback and the checks must reach the
  # product code. Only the fuzz targets themselves link libFuzzer's main (fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined,float-cast-overflow
                      -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=fuzzer-no-link,address,undefined,float-cast-overflow)
endif()

# Debian's hardening for what is shipped (lintian checks it): fortified libc calls, and every
# symbol bound at load (-z now), so that no lazy binding happens in the 1 kHz loop's first cycles.
# Not with the sanitizers, which bring their own interceptors.
if(NOT BALANCER_SANITIZE AND NOT BALANCER_TSAN AND NOT BALANCER_FUZZ)
  add_compile_definitions($<$<NOT:$<CONFIG:Debug>>:_FORTIFY_SOURCE=2>)
  add_link_options(-Wl,-z,relro,-z,now)
endif()

# Warnings are a per-target property, never a global flag.
add_library(balancer_warnings INTERFACE)
target_compile_options(balancer_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${BALANCER_WERROR}>:-Werror>)
add_library(balancer::warnings ALIAS balancer_warnings)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Data flow: model (the robot's physics), drivers (bytes <-> quantities), estimation, control;
# config (a robot file) -> rt; config + sim (a simulation file) -> lab
add_subdirectory(model)
add_subdirectory(drivers)
add_subdirectory(lockstep_protocol)
add_subdirectory(estimation)
add_subdirectory(control)
add_subdirectory(config)
add_subdirectory(sim)
add_subdirectory(lab)
add_subdirectory(dds_idl)
add_subdirectory(rt)
add_subdirectory(tools)
add_subdirectory(packaging)  # what the .deb packages hold (scripts/package)

if(BALANCER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BALANCER_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(BALANCER_FUZZ)
  add_subdirectory(fuzz)
endif()
