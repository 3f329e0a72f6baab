# Amplitude spectra of sampled signals (the paper's FFT plots; the 30-40 Hz band of the lab's
# metrics; the servo study's limit cycles).
add_library(balancer_signal src/spectrum.cpp)
add_library(balancer::signal ALIAS balancer_signal)
target_include_directories(balancer_signal PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(balancer_signal PRIVATE balancer::warnings)
