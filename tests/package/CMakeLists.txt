# Packaging tests (as nlohmann/json does): a tiny consumer project builds against mmc once through
# find_package() on an installed copy, once through add_subdirectory() on the source tree. Each test configures,
# builds and runs its consumer with the same generator and compiler as this build (run_consumer.cmake).
set(MMC_PACKAGE_TEST_ARGS
  -DGENERATOR=${CMAKE_GENERATOR}
  -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
  -DCOMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER})

add_test(NAME package.find_package
  COMMAND ${CMAKE_COMMAND} ${MMC_PACKAGE_TEST_ARGS}
    -DMODE=find_package
    -DMMC_BUILD_DIR=${PROJECT_BINARY_DIR}
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/find_package
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)

add_test(NAME package.add_subdirectory
  COMMAND ${CMAKE_COMMAND} ${MMC_PACKAGE_TEST_ARGS}
    -DMODE=add_subdirectory
    -DMMC_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/subdir_consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/add_subdirectory
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)

set_tests_properties(package.find_package package.add_subdirectory PROPERTIES TIMEOUT 300 LABELS package)
