# cmake -P script behind the package.* tests: (find_package mode) installs the mmc build tree MMC_BUILD_DIR into a
# fresh prefix, then configures, builds and runs the consumer project CONSUMER_SOURCE_DIR in WORK_DIR.
# Inputs: MODE (find_package | add_subdirectory), CONSUMER_SOURCE_DIR, WORK_DIR, GENERATOR, CXX_COMPILER,
# COMPILER_LAUNCHER (may be empty), MMC_BUILD_DIR (find_package) or MMC_SOURCE_DIR (add_subdirectory).
cmake_minimum_required(VERSION 3.16)

function(run_step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE result OUTPUT_VARIABLE output ERROR_VARIABLE output)
  if(NOT result EQUAL 0)
    message(FATAL_ERROR "${what} failed (${result}):\n${output}")
  endif()
  string(STRIP "${output}" output)
  if(what MATCHES "^run" AND output)
    message(STATUS "${what}: ok: ${output}")
  else()
    message(STATUS "${what}: ok")
  endif()
endfunction()

file(REMOVE_RECURSE "${WORK_DIR}")
set(build_dir "${WORK_DIR}/build")
set(configure_args -S "${CONSUMER_SOURCE_DIR}" -B "${build_dir}" -G "${GENERATOR}" -DCMAKE_BUILD_TYPE=Release
    "-DCMAKE_CXX_COMPILER=${CXX_COMPILER}")
if(COMPILER_LAUNCHER)
  list(APPEND configure_args "-DCMAKE_CXX_COMPILER_LAUNCHER=${COMPILER_LAUNCHER}")
endif()

if(MODE STREQUAL "find_package")
  set(prefix "${WORK_DIR}/prefix")
  run_step("install mmc into ${prefix}" "${CMAKE_COMMAND}" --install "${MMC_BUILD_DIR}" --prefix "${prefix}")
  # Only the fresh prefix may provide mmc: no package registry, and the consumer checks where mmc_DIR points.
  list(APPEND configure_args "-DCMAKE_PREFIX_PATH=${prefix}" "-DMMC_EXPECTED_PREFIX=${prefix}"
       -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
elseif(MODE STREQUAL "add_subdirectory")
  list(APPEND configure_args "-DMMC_SOURCE_DIR=${MMC_SOURCE_DIR}")
else()
  message(FATAL_ERROR "MODE must be find_package or add_subdirectory, got '${MODE}'")
endif()

run_step("configure the consumer" "${CMAKE_COMMAND}" ${configure_args})
run_step("build the consumer" "${CMAKE_COMMAND}" --build "${build_dir}")
run_step("run the consumer" "${build_dir}/consumer")
