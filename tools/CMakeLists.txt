# The `mmc` command-line tool (build/tools/mmc). Its subcommands are a static library, mmc_tool_commands, that the
# tool and the tests both link; main.cpp only calls the dispatcher.
find_package(CLI11 CONFIG REQUIRED)

add_library(mmc_tool_commands STATIC
  calibrate.cpp
  demo.cpp
  model_info.cpp
  triangulate.cpp
  reconstruct.cpp
  fit.cpp
  synth.cpp
  eval.cpp
  convert.cpp
)
target_include_directories(mmc_tool_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mmc_tool_commands PUBLIC mmc::mmc mmc::urdf mmc::toml mmc::json mmc::opencv mmc::ceres PRIVATE CLI11::CLI11)
# Where the tools look for the models after $MMC_MODELS_DIR and ./models.
# The source tree's models/ is the last place looked, so that a tool run from the build tree finds them from any
# folder.
target_compile_definitions(mmc_tool_commands PRIVATE
  MMC_INSTALL_MODELS_DIR="${CMAKE_INSTALL_FULL_DATADIR}/mmc/models"
  MMC_SOURCE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")

# `mmc capture` records only where Aravis was found (mmc::aravis); elsewhere it says how to get it. The definition
# and the Aravis include paths are private to capture.cpp, so the other commands and the tests build as before.
target_sources(mmc_tool_commands PRIVATE capture.cpp)
if(TARGET mmc::aravis AND TARGET mmc::opencv)
  set_source_files_properties(capture.cpp PROPERTIES COMPILE_DEFINITIONS MMC_HAVE_ARAVIS=1)
  target_link_libraries(mmc_tool_commands PRIVATE mmc::aravis)
endif()

# The target is mmc_tool because mmc is the header library's name; the binary is called mmc.
add_executable(mmc_tool main.cpp)
target_link_libraries(mmc_tool PRIVATE mmc_tool_commands)
set_target_properties(mmc_tool PROPERTIES
  OUTPUT_NAME mmc
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(mmc_tool_commands PRIVATE -Wall -Wextra -Wpedantic)
  target_compile_options(mmc_tool PRIVATE -Wall -Wextra -Wpedantic)
endif()

if(MMC_INSTALL)
  install(TARGETS mmc_tool RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
