cmake_minimum_required(VERSION 3.16)
project(mmc VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only toolkit for markerless motion capture and biomechanical analysis")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(MMC_TOP_LEVEL ON)
else()
  set(MMC_TOP_LEVEL OFF)
endif()

option(MMC_BUILD_TESTS "Build the mmc tests" ${MMC_TOP_LEVEL})
option(MMC_BUILD_BENCHMARKS "Build the mmc benchmarks" ${MMC_TOP_LEVEL})
option(MMC_BUILD_TOOLS "Build the mmc command-line tool" ${MMC_TOP_LEVEL})
option(MMC_INSTALL "Generate the install target" ${MMC_TOP_LEVEL})
option(MMC_BUILD_EXAMPLES "Build the examples (run as tests)" ${MMC_TOP_LEVEL})
option(MMC_BUILD_FUZZERS "Build the libFuzzer targets of the readers (tests/fuzz, clang only)" OFF)
option(MMC_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer, no recovery" OFF)

if(MMC_TOP_LEVEL)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  find_program(MMC_CCACHE ccache)
  if(MMC_CCACHE)
    set(CMAKE_CXX_COMPILER_LAUNCHER ${MMC_CCACHE})
  endif()
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()

if(MMC_SANITIZE)
  # scripts/test-sanitizers.sh: the whole suite under ASan + UBSan; any report stops the test that made it.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()

# --- dependencies of the header targets -------------------------------------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(tomlplusplus QUIET)
find_package(nlohmann_json 3 CONFIG QUIET)
find_package(urdfdom QUIET)
find_package(tinyxml2 QUIET)
find_package(console_bridge QUIET)
find_package(Ceres QUIET)
find_package(OpenCV QUIET COMPONENTS core imgproc calib3d aruco imgcodecs videoio)
find_package(Threads)

# --- mmc::mmc: the math core (Eigen only) and the io that needs only toml++ --------------------------
add_library(mmc INTERFACE)
add_library(mmc::mmc ALIAS mmc)
target_compile_features(mmc INTERFACE cxx_std_17)
target_include_directories(mmc INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(mmc INTERFACE Eigen3::Eigen)
set(MMC_EXPORTED_TARGETS mmc)

# --- mmc::toml: marker-set and keypoint-set files (toml++) -------------------------------------------
if(TARGET tomlplusplus::tomlplusplus)
  add_library(mmc_toml INTERFACE)
  add_library(mmc::toml ALIAS mmc_toml)
  set_target_properties(mmc_toml PROPERTIES EXPORT_NAME toml)
  target_link_libraries(mmc_toml INTERFACE mmc tomlplusplus::tomlplusplus)
  list(APPEND MMC_EXPORTED_TARGETS mmc_toml)
endif()

# --- mmc::json: OpenPose JSON keypoint files (nlohmann/json) -----------------------------------------
if(TARGET nlohmann_json::nlohmann_json)
  add_library(mmc_json INTERFACE)
  add_library(mmc::json ALIAS mmc_json)
  set_target_properties(mmc_json PROPERTIES EXPORT_NAME json)
  target_link_libraries(mmc_json INTERFACE mmc nlohmann_json::nlohmann_json)
  list(APPEND MMC_EXPORTED_TARGETS mmc_json)
endif()

# --- mmc::urdf: the URDF loader (urdfdom) ------------------------------------------------------------
if(urdfdom_FOUND AND TARGET tinyxml2::tinyxml2)
  add_library(mmc_urdf INTERFACE)
  add_library(mmc::urdf ALIAS mmc_urdf)
  set_target_properties(mmc_urdf PROPERTIES EXPORT_NAME urdf)
  target_include_directories(mmc_urdf INTERFACE ${urdfdom_INCLUDE_DIRS})
  target_link_libraries(mmc_urdf INTERFACE mmc urdfdom::urdfdom_model tinyxml2::tinyxml2 console_bridge::console_bridge)
  list(APPEND MMC_EXPORTED_TARGETS mmc_urdf)
endif()

# --- mmc::ceres: cost functors and solvers -----------------------------------------------------------
if(Ceres_FOUND)
  add_library(mmc_ceres INTERFACE)
  add_library(mmc::ceres ALIAS mmc_ceres)
  set_target_properties(mmc_ceres PROPERTIES EXPORT_NAME ceres)
  target_link_libraries(mmc_ceres INTERFACE mmc Ceres::ceres)
  list(APPEND MMC_EXPORTED_TARGETS mmc_ceres)
endif()

# --- mmc::opencv: board detection, images and videos, intrinsic calibration (OpenCV) ---------------------
if(OpenCV_FOUND)
  add_library(mmc_opencv INTERFACE)
  add_library(mmc::opencv ALIAS mmc_opencv)
  set_target_properties(mmc_opencv PROPERTIES EXPORT_NAME opencv)
  target_link_libraries(mmc_opencv INTERFACE mmc ${OpenCV_LIBS})
  list(APPEND MMC_EXPORTED_TARGETS mmc_opencv)
endif()

# --- mmc::aravis: multi-camera capture from GigE Vision cameras (Aravis 0.8, optional) -----------------------
# Only when pkg-config finds aravis-0.8; everything else in mmc builds and tests without it.
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
find_package(Aravis QUIET)
if(Aravis_FOUND AND TARGET mmc_json)
  add_library(mmc_aravis INTERFACE)
  add_library(mmc::aravis ALIAS mmc_aravis)
  set_target_properties(mmc_aravis PROPERTIES EXPORT_NAME aravis)
  target_link_libraries(mmc_aravis INTERFACE mmc mmc_json Aravis::Aravis Threads::Threads)
  list(APPEND MMC_EXPORTED_TARGETS mmc_aravis)
  message(STATUS "mmc: Aravis ${Aravis_VERSION} found: building mmc::aravis, mmc capture and its tests")
else()
  message(STATUS "mmc: aravis-0.8 not found by pkg-config (or nlohmann_json missing): no capture")
endif()

include(cmake/mmcTesting.cmake)

if(MMC_BUILD_TESTS OR MMC_BUILD_FUZZERS)
  enable_testing()
endif()
if(MMC_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(MMC_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
if(MMC_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(MMC_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(MMC_BUILD_EXAMPLES AND MMC_BUILD_TESTS)
  add_subdirectory(examples)
endif()

# --- install and package config -----------------------------------------------------------------------
if(MMC_INSTALL)
  install(DIRECTORY include/mmc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mmc/models)
  install(TARGETS ${MMC_EXPORTED_TARGETS} EXPORT mmcTargets)
  install(EXPORT mmcTargets NAMESPACE mmc:: DESTINATION ${CMAKE_INSTALL_DATADIR}/mmc/cmake)
  set(MMC_HAVE_TOML ${tomlplusplus_FOUND})
  set(MMC_HAVE_JSON ${nlohmann_json_FOUND})
  set(MMC_HAVE_URDF ${urdfdom_FOUND})
  set(MMC_HAVE_CERES ${Ceres_FOUND})
  set(MMC_HAVE_OPENCV ${OpenCV_FOUND})
  if(TARGET mmc_aravis)
    set(MMC_HAVE_ARAVIS ON)
    install(FILES cmake/FindAravis.cmake DESTINATION ${CMAKE_INSTALL_DATADIR}/mmc/cmake)
  else()
    set(MMC_HAVE_ARAVIS OFF)
  endif()
  configure_package_config_file(cmake/mmcConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/mmcConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/mmc/cmake)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/mmcConfigVersion.cmake
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/mmcConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/mmcConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_DATADIR}/mmc/cmake)
endif()
