# The Google Benchmark binaries. DART and KDL are benchmark-only dependencies, used when installed, to compare
# against; each benchmark checks that the libraries compute the same thing before it times anything.
find_package(benchmark REQUIRED)

# Benchmarks measure what a user's build gets: the default flags (baseline x86-64), unless MMC_BENCH_NATIVE asks for
# the build machine's instruction set (AVX2 / AVX-512 and FMA), to show what vectorised code gains.
option(MMC_BENCH_NATIVE "Build the benchmarks with -march=native" OFF)
function(mmc_benchmark_flags target)
  if(MMC_BENCH_NATIVE AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -march=native)
  endif()
endfunction()

# --- comparison libraries (optional) ----------------------------------------------------------------------------
find_package(DART 6.12 COMPONENTS utils-urdf CONFIG QUIET)
if(DART_FOUND)
  message(STATUS "mmc benchmarks: comparing with DART ${DART_VERSION}")
else()
  message(STATUS "mmc benchmarks: DART 6.12 (utils-urdf) not found, skipping the DART comparison")
endif()

# kdl_parser's installed (catkin) config pulls in ROS's urdf and pluginlib and fails hard outside a ROS
# environment, even with QUIET, so the library and header are looked up directly.
find_package(orocos_kdl CONFIG QUIET)
find_library(MMC_KDL_PARSER_LIBRARY kdl_parser)
find_path(MMC_KDL_PARSER_INCLUDE_DIR kdl_parser/kdl_parser.hpp)
find_path(MMC_TINYXML_INCLUDE_DIR tinyxml.h)  # kdl_parser.hpp includes it
if(orocos_kdl_FOUND AND MMC_KDL_PARSER_LIBRARY AND MMC_KDL_PARSER_INCLUDE_DIR AND MMC_TINYXML_INCLUDE_DIR)
  set(MMC_BENCH_KDL ON)
  message(STATUS "mmc benchmarks: comparing with Orocos KDL ${orocos_kdl_VERSION}")
else()
  set(MMC_BENCH_KDL OFF)
  message(STATUS "mmc benchmarks: orocos_kdl or kdl_parser not found, skipping the KDL comparison")
endif()

# --- mmc_bench_kinematics: marker FK and Jacobians, mmc vs DART vs KDL ------------------------------------------
if(TARGET mmc::urdf AND TARGET mmc::toml)
  add_executable(mmc_bench_kinematics bench_kinematics.cpp)
  target_link_libraries(mmc_bench_kinematics PRIVATE mmc::mmc mmc::urdf mmc::toml benchmark::benchmark)
  target_compile_definitions(mmc_bench_kinematics PRIVATE MMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  mmc_benchmark_flags(mmc_bench_kinematics)
  if(DART_FOUND)
    # Eigen objects cross into Debian's libdart, built for baseline x86-64 (16-byte alignment, plain malloc). No
    # -march=native is added here; the definitions below (Eigen's defaults on baseline x86-64) keep the layouts and
    # the allocator compatible even when the user's flags enable AVX or AVX-512, which otherwise crash (an
    # Eigen::VectorXd that libdart allocated freed by Eigen's hand-made aligned free).
    target_link_libraries(mmc_bench_kinematics PRIVATE ${DART_LIBRARIES})
    target_compile_definitions(mmc_bench_kinematics PRIVATE MMC_BENCH_HAVE_DART
      EIGEN_MAX_ALIGN_BYTES=16 EIGEN_MAX_STATIC_ALIGN_BYTES=16 EIGEN_MALLOC_ALREADY_ALIGNED=1)
  endif()
  if(MMC_BENCH_KDL)
    target_include_directories(mmc_bench_kinematics SYSTEM PRIVATE
      ${orocos_kdl_INCLUDE_DIRS} ${MMC_KDL_PARSER_INCLUDE_DIR} ${MMC_TINYXML_INCLUDE_DIR})
    target_link_libraries(mmc_bench_kinematics PRIVATE ${MMC_KDL_PARSER_LIBRARY} ${orocos_kdl_LIBRARIES})
    target_compile_definitions(mmc_bench_kinematics PRIVATE MMC_BENCH_HAVE_KDL)
  endif()
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(mmc_bench_kinematics PRIVATE -Wall -Wextra -Wpedantic)
  endif()
  if(MMC_BUILD_TESTS)
    # The agreement check alone (no timing), so that a library update that changes results is caught by ctest.
    add_test(NAME bench_kinematics_check COMMAND mmc_bench_kinematics --check-only)
    set_tests_properties(bench_kinematics_check PROPERTIES TIMEOUT 60)
  endif()
else()
  message(STATUS "mmc benchmarks: mmc::urdf or mmc::toml missing (urdfdom, toml++), skipping mmc_bench_kinematics")
endif()

# --- mmc_bench_triangulation: per-frame DLT, robust and subset-exclusion triangulation at 10, 16, 32 cameras -------
add_executable(mmc_bench_triangulation bench_triangulation.cpp)
target_link_libraries(mmc_bench_triangulation PRIVATE mmc::mmc benchmark::benchmark)
mmc_benchmark_flags(mmc_bench_triangulation)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(mmc_bench_triangulation PRIVATE -Wall -Wextra -Wpedantic)
endif()
if(MMC_BUILD_TESTS)
  # The accuracy table alone (robust triangulation at the noise level), no timing.
  add_test(NAME bench_triangulation_check COMMAND mmc_bench_triangulation --check-only)
  set_tests_properties(bench_triangulation_check PROPERTIES TIMEOUT 120)
endif()

# --- mmc_bench_io: reading outside files (C3D: OpenSim's walking2.c3d) and writing OpenSim's force files ----------
# Its own small executable (Eigen only): the other benchmarks time solvers and pull in urdfdom, TOML, Ceres.
add_executable(mmc_bench_io bench_io.cpp)
target_link_libraries(mmc_bench_io PRIVATE mmc::mmc benchmark::benchmark)
target_compile_definitions(mmc_bench_io PRIVATE MMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
mmc_benchmark_flags(mmc_bench_io)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(mmc_bench_io PRIVATE -Wall -Wextra -Wpedantic)
endif()

# --- mmc_bench_synth: generating a 10 s, 10-camera, MOVI-87 synthetic session (in memory and written) -------------
if(TARGET mmc::urdf AND TARGET mmc::toml AND TARGET mmc::json)
  add_executable(mmc_bench_synth bench_synth.cpp)
  target_link_libraries(mmc_bench_synth PRIVATE mmc::mmc mmc::urdf mmc::toml mmc::json benchmark::benchmark)
  target_compile_definitions(mmc_bench_synth PRIVATE MMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  mmc_benchmark_flags(mmc_bench_synth)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(mmc_bench_synth PRIVATE -Wall -Wextra -Wpedantic)
  endif()
endif()

# --- mmc_bench_eval: accuracy of robust triangulation across the synthetic world's scenarios (a table), then timings
if(TARGET mmc::urdf AND TARGET mmc::toml)
  add_executable(mmc_bench_eval bench_eval.cpp)
  target_link_libraries(mmc_bench_eval PRIVATE mmc::mmc mmc::urdf mmc::toml benchmark::benchmark)
  target_compile_definitions(mmc_bench_eval PRIVATE MMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  mmc_benchmark_flags(mmc_bench_eval)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(mmc_bench_eval PRIVATE -Wall -Wextra -Wpedantic)
  endif()
endif()

# --- mmc_bench_reconstruct: trajectory reconstruction methods in the synthetic world (a table), then timings ------
if(TARGET mmc::urdf AND TARGET mmc::toml AND TARGET mmc::ceres)
  add_executable(mmc_bench_reconstruct bench_reconstruct.cpp)
  target_link_libraries(mmc_bench_reconstruct PRIVATE mmc::mmc mmc::urdf mmc::toml mmc::ceres benchmark::benchmark)
  target_compile_definitions(mmc_bench_reconstruct PRIVATE MMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  mmc_benchmark_flags(mmc_bench_reconstruct)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(mmc_bench_reconstruct PRIVATE -Wall -Wextra -Wpedantic)
  endif()
endif()

# --- mmc_bench_fit: biomechanical fitting in the synthetic world (tables with --table), then timings --------------
if(TARGET mmc::urdf AND TARGET mmc::toml AND TARGET mmc::ceres)
  add_executable(mmc_bench_fit bench_fit.cpp)
  target_link_libraries(mmc_bench_fit PRIVATE mmc::mmc mmc::urdf mmc::toml mmc::ceres benchmark::benchmark)
  target_compile_definitions(mmc_bench_fit PRIVATE MMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  mmc_benchmark_flags(mmc_bench_fit)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(mmc_bench_fit PRIVATE -Wall -Wextra -Wpedantic)
  endif()
  add_test(NAME bench_fit_check COMMAND mmc_bench_fit --check-only)
endif()

# --- mmc_bench_mlp: one implicit-MLP training step at the published size against the sgemm peak; accuracy vs steps ---
add_executable(mmc_bench_mlp bench_mlp.cpp)
target_link_libraries(mmc_bench_mlp PRIVATE mmc::mmc benchmark::benchmark)
mmc_benchmark_flags(mmc_bench_mlp)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(mmc_bench_mlp PRIVATE -Wall -Wextra -Wpedantic)
endif()

# --- mmc_bench_capture: sustained frame rate and CPU per camera, 2 and 4 GigE Vision fake cameras (Aravis only) ---
if(TARGET mmc::aravis AND TARGET mmc::opencv)
  add_executable(mmc_bench_capture bench_capture.cpp)
  target_link_libraries(mmc_bench_capture PRIVATE mmc::mmc mmc::aravis mmc::opencv benchmark::benchmark)
  target_compile_definitions(mmc_bench_capture PRIVATE MMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  mmc_benchmark_flags(mmc_bench_capture)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(mmc_bench_capture PRIVATE -Wall -Wextra -Wpedantic)
  endif()
endif()

# --- mmc_bench_gait: the synthetic gait's figures over a sweep of subjects, speeds and impairments, then timings ---
if(TARGET mmc::urdf AND TARGET mmc::toml)
  add_executable(mmc_bench_gait bench_gait.cpp)
  target_link_libraries(mmc_bench_gait PRIVATE mmc::mmc mmc::urdf mmc::toml benchmark::benchmark)
  target_include_directories(mmc_bench_gait PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # synth/gait_figures.hpp
  target_compile_definitions(mmc_bench_gait PRIVATE MMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  mmc_benchmark_flags(mmc_bench_gait)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(mmc_bench_gait PRIVATE -Wall -Wextra -Wpedantic)
  endif()
endif()
