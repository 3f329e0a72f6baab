find_package(CLI11 REQUIRED)
add_executable(balancer-echo balancer_echo.cpp)
target_link_libraries(balancer-echo PRIVATE balancer::mcap_recorder balancer::dds CLI11::CLI11 balancer::warnings)
