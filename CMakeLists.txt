cmake_minimum_required(VERSION 3.18)

# scikit-build-core passes the version (python/mmp_astar/_version.py's, through
# pyproject.toml's regex provider); a plain CMake build reads the same file.
if(NOT DEFINED SKBUILD_PROJECT_VERSION)
  file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/python/mmp_astar/_version.py" _mmp_version_line
    REGEX "^__version__ = \"[0-9][^\"]*\"$")
  string(REGEX REPLACE "^__version__ = \"([^\"]*)\"$" "\\1" SKBUILD_PROJECT_VERSION "${_mmp_version_line}")
  if(NOT SKBUILD_PROJECT_VERSION MATCHES "^[0-9]+(\\.[0-9]+)*")
    message(FATAL_ERROR "python/mmp_astar/_version.py: no line __version__ = \"X.Y.Z\"")
  endif()
endif()
project(mmp_astar VERSION ${SKBUILD_PROJECT_VERSION} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# Built on its own, or inside another project (add_subdirectory, FetchContent)?
# As a subproject it leaves the build type alone and builds no tests and
# installs nothing unless asked (PROJECT_IS_TOP_LEVEL needs CMake 3.21).
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  set(_mmp_top_level ON)
else()
  set(_mmp_top_level OFF)
endif()
if(_mmp_top_level AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(SKBUILD)
  set(_mmp_python_default ON)
else()
  set(_mmp_python_default OFF)
endif()
option(MMP_BUILD_PYTHON "Build the pybind11 extension mmp_astar._core" ${_mmp_python_default})
option(MMP_BUILD_TESTS "Build the C++ unit tests (ctest)" ${_mmp_top_level})
option(MMP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MMP_TSAN "Build with ThreadSanitizer (search_batch threads, the pool cache)" OFF)
option(MMP_FUZZ "Build the libFuzzer harnesses in cpp/fuzz (clang only)" OFF)
option(MMP_WERROR "Fail the build on a compiler warning (scripts/test.sh turns it on)" OFF)
# The C++ package: headers, libmmp_core.a, mmp_plan and the CMake config that
# find_package(mmp_astar) reads. Off in the wheel (scikit-build-core installs
# the Python package only) and as a subproject.
if(_mmp_top_level AND NOT MMP_BUILD_PYTHON)
  set(_mmp_install_default ON)
else()
  set(_mmp_install_default OFF)
endif()
option(MMP_INSTALL "Install the C++ package (headers, static library, mmp_plan, CMake config)" ${_mmp_install_default})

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

# Every target of ours is built with GCC's and clang's -Wall -Wextra
# -Wpedantic; MMP_WERROR makes a warning fail the build (CI keeps the build
# free of them, a user's newer compiler with new warnings still builds).
# Third-party headers come in as SYSTEM includes, so only our code is judged.
set(MMP_WARNING_FLAGS "")
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(MMP_WARNING_FLAGS -Wall -Wextra -Wpedantic)
  if(MMP_WERROR)
    list(APPEND MMP_WARNING_FLAGS -Werror)
  endif()
endif()
function(mmp_warnings target)
  target_compile_options(${target} PRIVATE ${MMP_WARNING_FLAGS})
endfunction()

# The core: one static library that the extension, mmp_plan and the tests link.
add_library(mmp_core STATIC
  cpp/src/grid.cpp
  cpp/src/cell_costs.cpp
  cpp/src/inflation.cpp
  cpp/src/costmap_file.cpp
  cpp/src/npy_costs.cpp
  cpp/src/block_abstraction.cpp
  cpp/src/coarse_route.cpp
  cpp/src/corridor_search.cpp
  cpp/src/obstacles.cpp
  cpp/src/search.cpp
  cpp/src/search_run.cpp
  cpp/src/search_options.cpp
  cpp/src/block_labels.cpp
  cpp/src/pool_cache.cpp
  cpp/src/dataset_json.cpp
  cpp/src/movingai.cpp
  cpp/src/map_files.cpp
  cpp/src/query_points.cpp
  cpp/src/result_json.cpp
  cpp/src/compat.cpp
  cpp/src/message_text.cpp
  cpp/src/pgm.cpp
  cpp/src/map_frame.cpp
  cpp/src/ros_map_yaml.cpp
  cpp/src/ros_map.cpp)
add_library(mmp::core ALIAS mmp_core)
include(GNUInstallDirs)
target_include_directories(mmp_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Headers shared by the core's sources, mmp_plan, the binding, the tests and
# the fuzz harnesses that a program using the core does not need (the
# messages' value text, the PGM reader, the result JSON): kept
# in cpp/src/internal, spelt "mmp/....hpp" as the public ones, never installed.
set(MMP_INTERNAL_INCLUDE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/internal")
target_include_directories(mmp_core PRIVATE "${MMP_INTERNAL_INCLUDE_DIR}")
target_compile_features(mmp_core PUBLIC cxx_std_17)
set_target_properties(mmp_core PROPERTIES EXPORT_NAME core)
# Eigen is public (Cell is an Eigen vector in the headers). yaml-cpp is used
# by the sources only (no header names it), but it is a compiled library: the
# static core passes it on as $<LINK_ONLY:yaml-cpp::yaml-cpp>, so the package
# config finds it for its consumers. nlohmann-json is used by the sources
# only, and it is header-only, so it is a build-time dependency:
# BUILD_INTERFACE keeps it out of the exported link interface (a static
# library would otherwise pass it on as $<LINK_ONLY:...> and every consumer
# would have to find nlohmann_json too).
target_link_libraries(mmp_core PUBLIC Eigen3::Eigen
  PRIVATE yaml-cpp::yaml-cpp $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
mmp_warnings(mmp_core)
find_package(Threads REQUIRED)
target_link_libraries(mmp_core PUBLIC Threads::Threads)

# main() and the exit statuses in mmp_plan.cpp; the flags, the query's run,
# the robot costs and the JSON object beside it in cpp/apps/mmp_plan/.
add_executable(mmp_plan
  cpp/apps/mmp_plan.cpp
  cpp/apps/mmp_plan/plan_args.cpp
  cpp/apps/mmp_plan/plan_run.cpp
  cpp/apps/mmp_plan/plan_costs.cpp
  cpp/apps/mmp_plan/plan_json.cpp)
target_link_libraries(mmp_plan PRIVATE mmp_core nlohmann_json::nlohmann_json)
target_include_directories(mmp_plan PRIVATE "${MMP_INTERNAL_INCLUDE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/cpp/apps")
# --version prints the project version (pyproject.toml's, through scikit-build-core).
target_compile_definitions(mmp_plan PRIVATE MMP_VERSION="${PROJECT_VERSION}")
mmp_warnings(mmp_plan)

# The wheel links cmeel-yaml-cpp's shared library (the package ships no
# static one), a runtime dependency (pyproject.toml) that pip installs into
# the same site-packages: _core (site-packages/mmp_astar) finds it in
# ../cmeel.prefix/lib, and mmp_plan (the scripts folder) through the relative
# path from the scripts folder to site-packages of the build's Python
# (bin -> lib/pythonX.Y/site-packages in a venv and a --user install).
function(mmp_wheel_yaml_cpp_rpath)
  if(NOT SKBUILD OR NOT _mmp_cmeel_prefix OR NOT yaml-cpp_DIR)
    return()
  endif()
  file(REAL_PATH "${_mmp_cmeel_prefix}" _prefix)
  file(REAL_PATH "${yaml-cpp_DIR}" _found)
  string(FIND "${_found}" "${_prefix}" _at)
  if(NOT _at EQUAL 0)
    return()  # a system yaml-cpp: the wheel is for this machine only
  endif()
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
      "import os, sysconfig; print(os.path.relpath(sysconfig.get_path('platlib'), sysconfig.get_path('scripts')))"
    OUTPUT_VARIABLE _scripts_to_site OUTPUT_STRIP_TRAILING_WHITESPACE)
  set_target_properties(_core PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib")
  set_target_properties(mmp_plan PROPERTIES INSTALL_RPATH "$ORIGIN/${_scripts_to_site}/cmeel.prefix/lib")
endfunction()

if(MMP_BUILD_PYTHON)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core MODULE
    cpp/bindings/core_module.cpp cpp/bindings/convert.cpp cpp/bindings/bind_grid.cpp
    cpp/bindings/bind_search.cpp cpp/bindings/bind_corridor.cpp cpp/bindings/bind_io.cpp)
  target_link_libraries(_core PRIVATE mmp_core)
  target_include_directories(_core PRIVATE "${MMP_INTERNAL_INCLUDE_DIR}")
  mmp_wheel_yaml_cpp_rpath()
  install(TARGETS _core DESTINATION mmp_astar)
  install(DIRECTORY prompts/ DESTINATION mmp_astar/prompts)
  install(DIRECTORY examples/ DESTINATION mmp_astar/examples PATTERN cpp EXCLUDE)  # the C++ example is not data
  install(TARGETS mmp_plan DESTINATION "${SKBUILD_SCRIPTS_DIR}")
endif()

if(MMP_INSTALL)
  include(CMakePackageConfigHelpers)
  set(MMP_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/mmp_astar" CACHE STRING
      "Where the mmp_astar CMake package files are installed (relative to the prefix)")
  install(TARGETS mmp_core EXPORT mmp_astarTargets
    ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}")
  install(TARGETS mmp_plan RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
  install(DIRECTORY cpp/include/mmp DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")  # the public headers only
  install(EXPORT mmp_astarTargets NAMESPACE mmp:: DESTINATION "${MMP_INSTALL_CMAKEDIR}")
  configure_package_config_file(cmake/mmp_astarConfig.cmake.in
    "${CMAKE_CURRENT_BINARY_DIR}/mmp_astarConfig.cmake"
    INSTALL_DESTINATION "${MMP_INSTALL_CMAKEDIR}")
  # 0.x: a minor release may change the API, so only the same minor matches.
  write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/mmp_astarConfigVersion.cmake"
    COMPATIBILITY SameMinorVersion)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/mmp_astarConfig.cmake"
    "${CMAKE_CURRENT_BINARY_DIR}/mmp_astarConfigVersion.cmake"
    DESTINATION "${MMP_INSTALL_CMAKEDIR}")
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

# A sketch for a design decision (perf/bucket_queue_sketch.cpp), not part of the product.
option(MMP_BUILD_BENCH "Build perf/bucket_queue_sketch" OFF)
if(MMP_BUILD_BENCH)
  add_executable(bucket_queue_sketch perf/bucket_queue_sketch.cpp)
  target_link_libraries(bucket_queue_sketch PRIVATE mmp_core)
  mmp_warnings(bucket_queue_sketch)
endif()
