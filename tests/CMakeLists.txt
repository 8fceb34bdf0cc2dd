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
  costs/test_costs.cpp
  trajectory/test_reconstruct.cpp
  metrics/test_metrics.cpp
  metrics/test_evaluation.cpp
  io/test_openpose_json.cpp
  io/test_npy.cpp
  io/test_trc.cpp
  io/test_osim.cpp
  io/test_c3d.cpp
  io/test_urdf_writer.cpp
  io/test_ik_setup.cpp
  io/test_bad_input.cpp
  io/test_degenerate_input.cpp
  io/test_model_search.cpp
  synth/test_synth.cpp
  synth/test_synth_config.cpp
  trajectory/test_implicit_mlp.cpp
  capture/test_capture.cpp
  synth/test_gait.cpp
  synth/test_detector.cpp
  fit/test_fit.cpp
  fit/test_opensim_ik.cpp
)
if(MMC_BUILD_TOOLS)
  list(APPEND MMC_CORE_TEST_SOURCES tools/test_tools.cpp tools/test_reconstruct_tool.cpp tools/test_fit_tool.cpp tools/test_convert_tool.cpp
       tools/test_degenerate_tools.cpp)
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
    capture/test_capture_video.cpp
  )
  if(MMC_OPENCV_TEST_SOURCES)
    mmc_add_test(mmc_opencv_tests SOURCES ${MMC_OPENCV_TEST_SOURCES} LIBS mmc::toml mmc::ceres mmc::opencv ${OpenCV_LIBS}
                 ${MMC_TOOL_TEST_LIBS})
  endif()
endif()

# Capture with Aravis, only where it was found: mmc_capture_tests against Aravis's fake cameras. The in-process
# fake device needs no network; the GigE Vision fakes, and two arv-fake-gv-camera-0.8 processes recorded by
# `mmc capture`, run inside a private network namespace (capture/netns.sh: loopback only), and are skipped with
# ctest's code 77 where namespaces are not allowed.
if(TARGET mmc::aravis AND TARGET mmc::opencv)
  add_executable(mmc_capture_tests capture/test_aravis.cpp)
  target_link_libraries(mmc_capture_tests PRIVATE mmc::mmc mmc::aravis mmc::opencv GTest::gtest GTest::gtest_main)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(mmc_capture_tests PRIVATE -Wall -Wextra -Wpedantic)
  endif()
  if(MMC_BUILD_TOOLS)
    target_link_libraries(mmc_capture_tests PRIVATE mmc_tool_commands)
    target_compile_definitions(mmc_capture_tests PRIVATE MMC_CAPTURE_TEST_TOOL=1)
  endif()
  set(MMC_NETNS ${CMAKE_CURRENT_SOURCE_DIR}/capture/netns.sh)
  add_test(NAME capture.aravis_fake_device
           COMMAND mmc_capture_tests --gtest_filter=AravisFakeDevice.*:AravisSource.*:CaptureTool.*)
  add_test(NAME capture.aravis_gv_fake COMMAND sh ${MMC_NETNS} $<TARGET_FILE:mmc_capture_tests> --gtest_filter=AravisGvFake.*)
  set_tests_properties(capture.aravis_fake_device capture.aravis_gv_fake PROPERTIES TIMEOUT 60 LABELS capture)
  set_tests_properties(capture.aravis_gv_fake PROPERTIES SKIP_RETURN_CODE 77)
  find_program(MMC_ARV_FAKE_GV_CAMERA arv-fake-gv-camera-0.8)
  if(MMC_BUILD_TOOLS AND MMC_ARV_FAKE_GV_CAMERA)
    add_test(NAME capture.fake_gv_processes
             COMMAND sh ${MMC_NETNS} sh ${CMAKE_CURRENT_SOURCE_DIR}/capture/fake_gv_integration.sh
                     $<TARGET_FILE:mmc_tool> ${MMC_ARV_FAKE_GV_CAMERA} record)
    add_test(NAME capture.fake_gv_camera_loss
             COMMAND sh ${MMC_NETNS} sh ${CMAKE_CURRENT_SOURCE_DIR}/capture/fake_gv_integration.sh
                     $<TARGET_FILE:mmc_tool> ${MMC_ARV_FAKE_GV_CAMERA} loss)
    set_tests_properties(capture.fake_gv_processes capture.fake_gv_camera_loss PROPERTIES
                         SKIP_RETURN_CODE 77 TIMEOUT 60 LABELS capture)
  else()
    message(STATUS "mmc tests: arv-fake-gv-camera-0.8 (aravis-tools) or the tool missing: no capture integration test")
  endif()
endif()

add_subdirectory(package)
