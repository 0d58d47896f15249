add_executable(mmp_core_tests
  test_main.cpp
  test_grid.cpp
  test_inflation.cpp
  test_block_abstraction.cpp
  test_coarse_route.cpp
  test_corridor_search.cpp
  test_obstacles.cpp
  test_search.cpp
  test_costs.cpp
  test_costmap_file.cpp
  test_io.cpp
  test_limits.cpp
  test_compat.cpp
  test_ros_map.cpp)
target_link_libraries(mmp_core_tests PRIVATE mmp_core doctest::doctest)
mmp_warnings(mmp_core_tests)
target_include_directories(mmp_core_tests PRIVATE "${MMP_INTERNAL_INCLUDE_DIR}")  # the readers' own tests
target_compile_definitions(mmp_core_tests PRIVATE
  MMP_DATASET_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../datasets"
  MMP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
add_test(NAME mmp_core_tests COMMAND mmp_core_tests)

# mmp_plan's contract: JSON on stdout, exit 2 with one line for bad input.
# The LLM-A* file ships with the repo (datasets/llm_astar/README.md).
set(MMP_DATASET_FILE ${CMAKE_CURRENT_SOURCE_DIR}/../../datasets/llm_astar/environment_50_30.json)
add_test(NAME mmp_plan_dataset_query COMMAND mmp_plan --map ${MMP_DATASET_FILE} --query-index 13 --waypoints "20,10" --alpha 0.7)
set_tests_properties(mmp_plan_dataset_query PROPERTIES PASS_REGULAR_EXPRESSION "\"found\":true")
# A saved costmap plans without Python (docs/design.md section 14.3).
add_test(NAME mmp_plan_saved_costmap COMMAND mmp_plan --map ${CMAKE_CURRENT_SOURCE_DIR}/../../examples/rooms.yaml
         --start 5,50 --goal 70,15 --costs ${CMAKE_CURRENT_SOURCE_DIR}/../../examples/rooms_costmap.pgm)
set_tests_properties(mmp_plan_saved_costmap PROPERTIES PASS_REGULAR_EXPRESSION "\"found\":true.*\"clearance\":0.1")
add_test(NAME mmp_plan_demo_scene COMMAND mmp_plan --map ${CMAKE_CURRENT_SOURCE_DIR}/../../examples/demo_scene.json)
set_tests_properties(mmp_plan_demo_scene PROPERTIES PASS_REGULAR_EXPRESSION "\"found\":true")
# Exit 2 and the one line naming the file (expect_exit.cmake): a crash or any
# other failure does not pass.
add_test(NAME mmp_plan_rejects_missing_map COMMAND ${CMAKE_COMMAND} -DEXPECT_EXIT=2
  "-DEXPECT_STDERR=^mmp_plan: error: /nonexistent/map\\.json: cannot read file \\(No such file or directory\\)"
  -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake -- $<TARGET_FILE:mmp_plan> --map /nonexistent/map.json)
# --indent is bounded (limits::kMaxIndent): 23622 crashed nlohmann's dump and
# 2^31 wrapped to a negative int. The message, not just a failure, is checked.
add_test(NAME mmp_plan_rejects_large_indent COMMAND mmp_plan --map ${CMAKE_CURRENT_SOURCE_DIR}/../../examples/demo_scene.json --indent 23622)
set_tests_properties(mmp_plan_rejects_large_indent PROPERTIES PASS_REGULAR_EXPRESSION "--indent '23622' is out of range 0\\.\\.16")
add_test(NAME mmp_plan_rejects_wrapping_indent COMMAND mmp_plan --map ${CMAKE_CURRENT_SOURCE_DIR}/../../examples/demo_scene.json --indent 2147483648)
set_tests_properties(mmp_plan_rejects_wrapping_indent PROPERTIES PASS_REGULAR_EXPRESSION "--indent '2147483648' is out of range 0\\.\\.16")
add_test(NAME mmp_plan_largest_indent COMMAND mmp_plan --map ${CMAKE_CURRENT_SOURCE_DIR}/../../examples/demo_scene.json --indent 16)
set_tests_properties(mmp_plan_largest_indent PROPERTIES PASS_REGULAR_EXPRESSION "\n                \"found\": true")
