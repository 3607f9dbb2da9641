# ltnav_library(NAME <folder> SRCS ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...]
#               [PCH <header> ...])
# Defines the static library ltnav_<folder> with the alias ltnav::<folder>.
# With LTNAV_PCH the PCH headers (third-party ones most of its files parse)
# are compiled once for the library instead of once per file.
# The dependency lists are the allowed edges of the dependency direction (cmake/README.md): a module may only
# link what its folder is allowed to see (cmake/check_layering.sh checks the
# #include side of the same rule).
function(ltnav_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;PUBLIC_DEPS;PRIVATE_DEPS;PCH" ${ARGN})
  add_library(ltnav_${ARG_NAME} STATIC ${ARG_SRCS})
  if(LTNAV_PCH AND ARG_PCH)
    target_precompile_headers(ltnav_${ARG_NAME} PRIVATE ${ARG_PCH})
  endif()
  add_library(ltnav::${ARG_NAME} ALIAS ltnav_${ARG_NAME})
  target_include_directories(ltnav_${ARG_NAME} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(ltnav_${ARG_NAME} PUBLIC ${ARG_PUBLIC_DEPS}
                                          PRIVATE ${ARG_PRIVATE_DEPS})
endfunction()

# ltnav_test(NAME <binary> LABELS ... SRCS ... DEPS ... [PCH <header> ...])
# One gtest binary, its tests discovered into ctest with the given labels
# (with LTNAV_SANITIZE its suites, one ctest test each).
# With LTNAV_PCH the headers every test file parses (gtest, gmock, Eigen) and
# the PCH list are compiled once per binary instead of once per file.
function(ltnav_test)
  cmake_parse_arguments(ARG "" "NAME" "LABELS;SRCS;DEPS;PCH" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SRCS})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} ltnav_test_source_dir
    GTest::gmock_main)
  if(LTNAV_PCH)
    target_precompile_headers(${ARG_NAME} PRIVATE
      <gtest/gtest.h> <gmock/gmock.h> <Eigen/Core> <string> <vector> ${ARG_PCH})
  endif()
  # gtest_discover_tests splits a list-valued property into key/value pairs,
  # so only the first of several labels would survive. ctest -L matches labels
  # by regular-expression search, so one label joined with '/' ("unit/db")
  # answers both `ctest -L unit` and `ctest -L db`.
  string(REPLACE ";" "/" joined_labels "${ARG_LABELS}")
  if(LTNAV_SANITIZE)
    # Under the sanitizers one ctest test per gtest suite
    # (cmake/gtest_suites.cmake): a process start costs several times what
    # most tests take there. The other builds keep one ctest test per test.
    set(suites_file ${CMAKE_CURRENT_BINARY_DIR}/${ARG_NAME}_suites.cmake)
    file(GENERATE OUTPUT ${suites_file} CONTENT
"set(ltnav_suites_binary [==[$<TARGET_FILE:${ARG_NAME}>]==])
set(ltnav_suites_name [==[${ARG_NAME}]==])
set(ltnav_suites_labels [==[${joined_labels}]==])
include([==[${PROJECT_SOURCE_DIR}/cmake/gtest_suites.cmake]==])
")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${suites_file})
  else()
    gtest_discover_tests(${ARG_NAME}
      PROPERTIES LABELS "${joined_labels}"
      DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

# Fails the configure step when a module links a module it must not see
# (cmake/README.md): engine <- drivers <- server; db sees the engine only.
function(ltnav_check_link_edges)
  set(allowed_engine "")
  set(allowed_drivers "ltnav::engine")
  set(allowed_db "ltnav::engine")
  set(allowed_server "ltnav::engine;ltnav::drivers;ltnav::db")
  foreach(module engine drivers db server)
    get_target_property(links ltnav_${module} LINK_LIBRARIES)
    if(NOT links)
      set(links "")
    endif()
    foreach(lib IN LISTS links)
      if(lib MATCHES "^ltnav(::|_)")
        string(REPLACE "ltnav_" "ltnav::" lib_alias "${lib}")
        if(NOT lib_alias IN_LIST allowed_${module})
          message(FATAL_ERROR
            "ltnav_${module} links ${lib}: not allowed by the dependency direction in cmake/README.md "
            "(allowed: ${allowed_${module}})")
        endif()
      endif()
    endforeach()
  endforeach()
endfunction()
