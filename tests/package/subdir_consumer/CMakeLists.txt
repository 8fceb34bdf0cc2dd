# A project that builds mmc as a subdirectory (the package.add_subdirectory test). mmc is not the top-level project
# here, so it must not add its tests, tools or benchmarks, nor install rules.
cmake_minimum_required(VERSION 3.16)
project(mmc_subdir_consumer LANGUAGES CXX)

if(NOT MMC_SOURCE_DIR)
  message(FATAL_ERROR "pass -DMMC_SOURCE_DIR=<the mmc source tree>")
endif()
add_subdirectory(${MMC_SOURCE_DIR} mmc)

foreach(option MMC_BUILD_TESTS MMC_BUILD_TOOLS MMC_BUILD_BENCHMARKS MMC_INSTALL)
  if(${option})
    message(FATAL_ERROR "${option} is ON although mmc is not the top-level project")
  endif()
endforeach()
foreach(target mmc_tests mmc_tool mmc_tool_commands)
  if(TARGET ${target})
    message(FATAL_ERROR "mmc added its target ${target} although it is not the top-level project")
  endif()
endforeach()
if(NOT TARGET mmc::mmc)
  message(FATAL_ERROR "add_subdirectory(mmc) did not define mmc::mmc")
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE mmc::mmc)
