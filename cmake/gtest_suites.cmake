# Included by ctest (a TEST_INCLUDE_FILES entry that ltnav_test writes for one
# gtest binary): lists the binary's tests and adds one ctest test per gtest
# suite, `<binary> --gtest_filter=<suite>.*`, labelled like the per-test
# entries. Set by the including file: ltnav_suites_binary (the executable),
# ltnav_suites_name (its target name) and ltnav_suites_labels.
# One process per suite instead of one per test: a sanitizer build's
# process start (loading some 140 shared libraries, registering the
# instrumented globals, the leak check at exit) costs 0.15-0.9 s of CPU per
# process, several times the run time of most tests.
cmake_policy(PUSH)
cmake_policy(SET CMP0057 NEW)  # if(IN_LIST)
if(NOT EXISTS "${ltnav_suites_binary}")
  add_test("${ltnav_suites_name}_NOT_BUILT" "${ltnav_suites_name}_NOT_BUILT")
  cmake_policy(POP)
  return()
endif()
execute_process(COMMAND "${ltnav_suites_binary}" --gtest_list_tests
  OUTPUT_VARIABLE ltnav_suites_listing RESULT_VARIABLE ltnav_suites_rc
  TIMEOUT 60)
if(NOT ltnav_suites_rc EQUAL 0)
  message(FATAL_ERROR
    "${ltnav_suites_binary} --gtest_list_tests failed (${ltnav_suites_rc}):\n"
    "${ltnav_suites_listing}")
endif()
string(REPLACE "\n" ";" ltnav_suites_lines "${ltnav_suites_listing}")
foreach(ltnav_suites_line IN LISTS ltnav_suites_lines)
  # Suite lines start in column 0 and end in '.' (a typed or parameterized
  # suite adds "  # TypeParam = ..."); test lines are indented.
  if(NOT ltnav_suites_line MATCHES "^([^ .#][^ ]*)\\.( |$)")
    continue()
  endif()
  set(ltnav_suites_suite "${CMAKE_MATCH_1}")
  if(ltnav_suites_suite MATCHES "^DISABLED_")
    continue()
  endif()
  set(ltnav_suites_test "${ltnav_suites_suite}")
  if(ltnav_suites_test IN_LIST ltnav_suites_added)
    set(ltnav_suites_test "${ltnav_suites_name}:${ltnav_suites_suite}")
  endif()
  list(APPEND ltnav_suites_added "${ltnav_suites_test}")
  add_test("${ltnav_suites_test}" "${ltnav_suites_binary}"
    "--gtest_filter=${ltnav_suites_suite}.*")
  set_tests_properties("${ltnav_suites_test}" PROPERTIES
    LABELS "${ltnav_suites_labels}")
endforeach()
cmake_policy(POP)
