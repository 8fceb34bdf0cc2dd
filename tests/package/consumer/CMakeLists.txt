# A project that uses an installed mmc through find_package (the package.find_package test).
cmake_minimum_required(VERSION 3.16)
project(mmc_consumer LANGUAGES CXX)

find_package(mmc CONFIG REQUIRED)
if(MMC_EXPECTED_PREFIX AND NOT mmc_DIR MATCHES "^${MMC_EXPECTED_PREFIX}/")
  message(FATAL_ERROR "found mmc at ${mmc_DIR}, expected the test prefix ${MMC_EXPECTED_PREFIX}")
endif()
foreach(target mmc::mmc mmc::urdf)
  if(NOT TARGET ${target})
    message(FATAL_ERROR "the installed mmc package does not provide ${target}")
  endif()
endforeach()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE mmc::mmc mmc::urdf)
target_compile_definitions(consumer PRIVATE MMC_MODELS_DIR="${mmc_MODELS_DIR}")
