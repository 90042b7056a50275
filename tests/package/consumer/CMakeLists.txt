# A project outside the tree that uses an installed agriloc through find_package.
cmake_minimum_required(VERSION 3.25)
project(agriloc_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(agriloc 0.1 CONFIG REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE agriloc::estimator agriloc::drivers)
