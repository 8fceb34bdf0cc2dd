# The test executables. Few of them, to keep a full build short: one for the math core and io (mmc_tests),
# one for code that needs OpenCV (mmc_opencv_tests), plus the packaging tests.
find_package(GTest REQUIRED)
include(GoogleTest)

set(MMC_CORE_TEST_SOURCES
  core/test_error.cpp
  core/test_sincos.cpp
  kinematics/test_forward_kinematics.cpp
  io/test_urdf.cpp
  kinematics/test_full_body_model.cpp
  triangulation/test_triangulation.cpp
  metrics/test_metrics.cpp
  metrics/test_evaluation.cpp
  io/test_openpose_json.cpp
  io/test_npy.cpp
  io/test_trc.cpp
  synth/test_synth.cpp
  synth/test_synth_config.cpp
  synth/test_detector.cpp
)
if(MMC_BUILD_TOOLS)
  list(APPEND MMC_CORE_TEST_SOURCES tools/test_tools.cpp)
  set(MMC_TOOL_TEST_LIBS mmc_tool_commands)  # defined in tools/, added after tests/
endif()
mmc_add_test(mmc_tests SOURCES ${MMC_CORE_TEST_SOURCES} LIBS mmc::toml mmc::json mmc::urdf mmc::ceres ${MMC_TOOL_TEST_LIBS})

find_package(OpenCV QUIET COMPONENTS core calib3d)
if(OpenCV_FOUND)
  set(MMC_OPENCV_TEST_SOURCES
    camera/test_camera_models.cpp
    io/test_calibration_toml.cpp
    calibration/test_calibration.cpp
    io/test_calibration_yaml.cpp
  )
  if(MMC_OPENCV_TEST_SOURCES)
    mmc_add_test(mmc_opencv_tests SOURCES ${MMC_OPENCV_TEST_SOURCES} LIBS mmc::toml mmc::ceres mmc::opencv ${OpenCV_LIBS}
                 ${MMC_TOOL_TEST_LIBS})
  endif()
endif()

add_subdirectory(package)
