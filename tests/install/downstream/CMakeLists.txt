# A project outside serdp that uses the installed package.
cmake_minimum_required(VERSION 3.25)
project(serdp_downstream LANGUAGES CXX)
find_package(serdp REQUIRED COMPONENTS bmsdi)
add_executable(downstream_autofocus main.cpp)
target_link_libraries(downstream_autofocus PRIVATE serdp::bmsdi)
