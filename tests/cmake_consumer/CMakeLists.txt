# A project that uses the mmp-astar C++ core, as scripts/test_cmake_package.sh
# builds it: against an installed package (-DCMAKE_PREFIX_PATH=<prefix>) or,
# with -DMMP_SOURCE_DIR=<repo>, through add_subdirectory of the source tree.
cmake_minimum_required(VERSION 3.18)
project(mmp_consumer LANGUAGES CXX)
if(MMP_SOURCE_DIR)
  add_subdirectory("${MMP_SOURCE_DIR}" mmp_astar)
else()
  find_package(mmp_astar CONFIG REQUIRED)
endif()
add_executable(app main.cpp)
target_link_libraries(app PRIVATE mmp::core)
