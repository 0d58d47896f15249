# libFuzzer harnesses (clang only; see scripts/fuzz.sh and docs/reliability.md).
# The core is compiled again here with coverage instrumentation and ASan +
# UBSan, and with the small fuzzing limits (MMP_FUZZ_LIMITS) so that one
# input cannot take seconds.
set(_mmp_fuzz_flags -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g -O1)
add_library(mmp_core_fuzz STATIC
  ${PROJECT_SOURCE_DIR}/cpp/src/grid.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/cell_costs.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/inflation.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/costmap_file.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/npy_costs.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/block_abstraction.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/coarse_route.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/corridor_search.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/obstacles.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/search.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/search_run.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/search_options.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/block_labels.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/pool_cache.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/dataset_json.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/movingai.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/map_files.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/query_points.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/result_json.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/compat.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/message_text.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/pgm.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/map_frame.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/ros_map_yaml.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/ros_map.cpp)
target_include_directories(mmp_core_fuzz PUBLIC ${PROJECT_SOURCE_DIR}/cpp/include ${MMP_INTERNAL_INCLUDE_DIR})
target_compile_definitions(mmp_core_fuzz PUBLIC MMP_FUZZ_LIMITS)
target_compile_options(mmp_core_fuzz PUBLIC ${_mmp_fuzz_flags})
# yaml-cpp is linked as found (not instrumented: libFuzzer steers by the
# coverage of the core's own code around it, ASan still checks every access
# the core makes to what it returns).
target_link_libraries(mmp_core_fuzz PUBLIC Eigen3::Eigen Threads::Threads yaml-cpp::yaml-cpp
  PRIVATE nlohmann_json::nlohmann_json)
mmp_warnings(mmp_core_fuzz)

foreach(_h query_json llm_astar_env movingai_map movingai_scen search ros_yaml pgm block_abstraction inflation
           npy_costs)
  add_executable(fuzz_${_h} fuzz_${_h}.cpp)
  target_link_libraries(fuzz_${_h} PRIVATE mmp_core_fuzz)
  target_link_options(fuzz_${_h} PRIVATE -fsanitize=fuzzer,address,undefined)
  mmp_warnings(fuzz_${_h})
endforeach()
