cmake_minimum_required(VERSION 3.25)
project(ltnav VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LTNAV_WERROR "Treat compiler warnings as errors" OFF)
option(LTNAV_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LTNAV_BUILD_TESTS "Build the test suites" ON)
# Precompiled headers: each target parses gtest, Eigen and nlohmann-json once
# instead of once per file (about a third less compile CPU for the tests).
# deploy/test.sh turns it on; off, the build also checks that every file
# includes what it uses.
option(LTNAV_PCH "Precompile the heavy third-party headers of each target" OFF)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow)
if(LTNAV_WERROR)
  add_compile_options(-Werror)
endif()
if(LTNAV_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc features2d imgcodecs videoio)
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLiteCpp REQUIRED)
# The command line's flag parser (header-only; Debian 12 ships 2.1.2).
find_package(CLI11 2.1 REQUIRED)
find_package(Threads REQUIRED)

include(cmake/ltnav.cmake)

# The source root is the include root: #include "engine/zinf/zinf_estimator.h".
add_subdirectory(engine)
add_subdirectory(drivers)
add_subdirectory(db)
add_subdirectory(server)
ltnav_check_link_edges()

if(LTNAV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# Installation and the Debian package: cmake --build build/ci --target package
include(GNUInstallDirs)
install(TARGETS ltnav RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY web/ DESTINATION ${CMAKE_INSTALL_DATADIR}/ltnav/web)
install(DIRECTORY proto/ DESTINATION ${CMAKE_INSTALL_DATADIR}/ltnav/proto)
install(DIRECTORY drivers/sim/worlds/ DESTINATION ${CMAKE_INSTALL_DATADIR}/ltnav/worlds)
install(FILES deploy/ltnav.service DESTINATION lib/systemd/system)
install(FILES deploy/config/ltnav.service.json DESTINATION /etc/ltnav
        RENAME ltnav.json)
install(FILES README.md CHANGELOG.md deploy/config/ltnav.example.json
              deploy/config/pioneer.example.json deploy/debian/copyright
        DESTINATION ${CMAKE_INSTALL_DOCDIR})

# The man page ltnav(1), generated from the built binary's --help texts, and
# the Debian changelog, both compressed as Debian wants them (gzip -9n).
string(TIMESTAMP LTNAV_BUILD_DATE "%Y-%m-%d" UTC)  # honours SOURCE_DATE_EPOCH
add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/ltnav.1.gz
  COMMAND ${PROJECT_SOURCE_DIR}/cmake/gen_manpage.sh $<TARGET_FILE:ltnav>
          ${PROJECT_VERSION} ${LTNAV_BUILD_DATE} ${PROJECT_BINARY_DIR}/ltnav.1.gz
  DEPENDS ltnav ${PROJECT_SOURCE_DIR}/cmake/gen_manpage.sh
  COMMENT "man page ltnav(1) from ltnav --help" VERBATIM)
add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/changelog.Debian.gz
  COMMAND sh -c "gzip -9n < \"$1\" > \"$2\"" sh
          ${PROJECT_SOURCE_DIR}/deploy/debian/changelog ${PROJECT_BINARY_DIR}/changelog.Debian.gz
  DEPENDS ${PROJECT_SOURCE_DIR}/deploy/debian/changelog VERBATIM)
add_custom_target(ltnav_docs ALL
  DEPENDS ${PROJECT_BINARY_DIR}/ltnav.1.gz ${PROJECT_BINARY_DIR}/changelog.Debian.gz)
install(FILES ${PROJECT_BINARY_DIR}/ltnav.1.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES ${PROJECT_BINARY_DIR}/changelog.Debian.gz DESTINATION ${CMAKE_INSTALL_DOCDIR})

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME ltnav)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "ltnav developers <ltnav@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "teach-and-repeat robot navigation with an omnidirectional camera")
set(CPACK_PACKAGE_DESCRIPTION
    "ltnav learns a route driven once with an omnidirectional camera, stores it as a
Landmark-Tree map of bearing-only landmarks and drives it again, estimating
motion with the Z-infinity algorithm. An on-robot server (systemd unit
ltnav.service) runs the robot loop, keeps a route library in SQLite and serves
a REST/WebSocket API and a browser dashboard.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS systemd)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/deploy/debian/conffiles
    ${PROJECT_SOURCE_DIR}/deploy/debian/postinst
    ${PROJECT_SOURCE_DIR}/deploy/debian/prerm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)  # Debian ships stripped binaries
include(CPack)
