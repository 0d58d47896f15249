cmake_minimum_required(VERSION 3.18)

# scikit-build-core passes the name and version from pyproject.toml.
if(NOT DEFINED SKBUILD_PROJECT_VERSION)
  set(SKBUILD_PROJECT_VERSION 0.1.0)
endif()
project(mmp_astar VERSION ${SKBUILD_PROJECT_VERSION} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(SKBUILD)
  set(_mmp_python_default ON)
else()
  set(_mmp_python_default OFF)
endif()
option(MMP_BUILD_PYTHON "Build the pybind11 extension mmp_astar._core" ${_mmp_python_default})
option(MMP_BUILD_TESTS "Build the C++ unit tests (ctest)" ON)
option(MMP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MMP_TSAN "Build with ThreadSanitizer (search_batch threads, the pool cache)" OFF)
option(MMP_FUZZ "Build the libFuzzer harnesses in cpp/fuzz (clang only)" OFF)

if(SKBUILD)
  set(MMP_BUILD_TESTS OFF)
endif()

if(MMP_SANITIZE AND MMP_TSAN)
  message(FATAL_ERROR "MMP_SANITIZE and MMP_TSAN cannot be combined (ASan and TSan exclude each other)")
endif()
if(MMP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(MMP_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

if(MMP_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
endif()
include(third_party/dependencies.cmake)

# The core: one static library that the extension, mmp_plan and the tests link.
add_library(mmp_core STATIC
  cpp/src/grid.cpp
  cpp/src/obstacles.cpp
  cpp/src/search.cpp
  cpp/src/io.cpp
  cpp/src/result_json.cpp
  cpp/src/compat.cpp)
target_include_directories(mmp_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>)
target_link_libraries(mmp_core PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(mmp_core PRIVATE -Wall -Wextra -Wpedantic)
endif()
find_package(Threads REQUIRED)
target_link_libraries(mmp_core PUBLIC Threads::Threads)

add_executable(mmp_plan cpp/apps/mmp_plan.cpp)
target_link_libraries(mmp_plan PRIVATE mmp_core nlohmann_json::nlohmann_json)

if(MMP_BUILD_PYTHON)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core MODULE cpp/bindings/core_module.cpp)
  target_link_libraries(_core PRIVATE mmp_core)
  install(TARGETS _core DESTINATION mmp_astar)
  install(DIRECTORY prompts/ DESTINATION mmp_astar/prompts)
  install(DIRECTORY examples/ DESTINATION mmp_astar/examples)
  install(TARGETS mmp_plan DESTINATION "${SKBUILD_SCRIPTS_DIR}")
else()
  install(TARGETS mmp_plan DESTINATION bin)
endif()

if(MMP_BUILD_TESTS)
  mmp_find_doctest(MMP_HAVE_DOCTEST)
  if(MMP_HAVE_DOCTEST)
    enable_testing()
    add_subdirectory(cpp/tests)
  else()
    message(WARNING "doctest not found (apt-get install doctest-dev): C++ tests are not built")
  endif()
endif()

if(MMP_FUZZ)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    add_subdirectory(cpp/fuzz)
  else()
    message(WARNING "MMP_FUZZ needs clang (cmake -DCMAKE_CXX_COMPILER=clang++): fuzz targets are not built")
  endif()
endif()

# A sketch for a design decision (bench/bucket_queue_sketch.cpp), not part of the product.
option(MMP_BUILD_BENCH "Build bench/bucket_queue_sketch" OFF)
if(MMP_BUILD_BENCH)
  add_executable(bucket_queue_sketch bench/bucket_queue_sketch.cpp)
  target_link_libraries(bucket_queue_sketch PRIVATE mmp_core)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(bucket_queue_sketch PRIVATE -Wall -Wextra -Wpedantic)
  endif()
endif()
