# Short programs that use mmc the way a researcher would; built and run in CI as tests.
add_executable(custom_marker_fit custom_marker_fit.cpp)
target_link_libraries(custom_marker_fit PRIVATE mmc::mmc mmc::urdf mmc::toml mmc::ceres)
target_compile_definitions(custom_marker_fit PRIVATE MMC_EXAMPLE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(custom_marker_fit PRIVATE -Wall -Wextra -Wpedantic)
endif()
add_test(NAME example_custom_marker_fit COMMAND custom_marker_fit)
