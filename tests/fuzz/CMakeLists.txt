# libFuzzer targets, one per reader of outside files (MMC_BUILD_FUZZERS, clang only). Each builds with
# -fsanitize=fuzzer,address,undefined and accepts only success or mmc::Error (fuzz_util.hpp). ctest runs each for
# MMC_FUZZ_SECONDS on a corpus seeded from seeds/<target>/ and real files of ../shared/data (run_fuzzer.sh).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "MMC_BUILD_FUZZERS needs clang with libFuzzer (Debian: clang-14 libclang-rt-14-dev); "
                      "configure with CXX=clang++-14")
endif()

set(MMC_FUZZ_SECONDS 5 CACHE STRING "Seconds each fuzzer runs under ctest")
set(MMC_FUZZ_SANITIZE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
# Optimised but with asserts (Eigen's bounds checks are findings too) and symbols for the reports.
set(MMC_FUZZ_COMPILE ${MMC_FUZZ_SANITIZE} -O1 -g -UNDEBUG -fno-omit-frame-pointer)
set(MMC_DATA ${PROJECT_SOURCE_DIR}/../shared/data)
set(MMC_P2S ${MMC_DATA}/pose2sim-demo/demo_dde50b4/Pose2Sim/Demo/S00_Demo_Session)

# mmc_add_fuzzer(NAME [LIBS lib...] [DICT file] [SEEDS file-or-folder...]): mmc_fuzz_<NAME> from fuzz_<NAME>.cpp and
# the ctest entry fuzz.<NAME>.
function(mmc_add_fuzzer name)
  cmake_parse_arguments(ARG "" "DICT" "LIBS;SEEDS" ${ARGN})
  add_executable(mmc_fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(mmc_fuzz_${name} PRIVATE mmc::mmc ${ARG_LIBS})
  target_compile_options(mmc_fuzz_${name} PRIVATE ${MMC_FUZZ_COMPILE})
  target_link_options(mmc_fuzz_${name} PRIVATE ${MMC_FUZZ_SANITIZE})
  target_compile_definitions(mmc_fuzz_${name} PRIVATE MMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set(dict -)
  if(ARG_DICT)
    set(dict ${CMAKE_CURRENT_SOURCE_DIR}/dicts/${ARG_DICT})
  endif()
  add_test(NAME fuzz.${name}
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh $<TARGET_FILE:mmc_fuzz_${name}> ${MMC_FUZZ_SECONDS}
                   ${CMAKE_CURRENT_BINARY_DIR}/corpus/${name} ${dict} ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${name}
                   ${ARG_SEEDS}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  math(EXPR timeout "${MMC_FUZZ_SECONDS} * 3 + 60")
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT ${timeout})
endfunction()

mmc_add_fuzzer(calibration_toml LIBS mmc::toml DICT toml.dict
  SEEDS ${MMC_P2S}/S00_Calibration/Calib_qualisys.toml
        ${MMC_DATA}/pose2sim-demo/batch_8de51c7/Pose2Sim/S00_Demo_BatchSession/S00_Calibration/Calib.toml
        ${MMC_DATA}/caliscope-charuco/tests/sessions/post_optimization/camera_array.toml)
mmc_add_fuzzer(openpose_json LIBS mmc::json DICT json.dict
  SEEDS ${MMC_P2S}/S00_P00_Participant/S00_P00_T01_BalancingTrial/pose/cam1_json/cam01.0001.json
        ${MMC_P2S}/S00_P00_Participant/S00_P00_T01_BalancingTrial/pose/cam1_json/cam01.0039.json)
mmc_add_fuzzer(npy DICT npy.dict)
mmc_add_fuzzer(npz DICT npy.dict)
mmc_add_fuzzer(trc DICT trc.dict
  SEEDS ${MMC_P2S}/S00_P00_Participant/S00_P00_T00_StaticTrial/pose-3d/S00_P00_T00_StaticTrial_0-12.trc)
mmc_add_fuzzer(confidence_csv DICT csv.dict)
mmc_add_fuzzer(mot DICT mot.dict
  SEEDS ${MMC_DATA}/pose2sim-demo/demo_dde50b4/Pose2Sim/Demo/Opensim/_ik_marker_errors.sto
        ${MMC_DATA}/c3d-walking/OpenSim/Common/Test/std_walking2_analog.sto)
mmc_add_fuzzer(urdf LIBS mmc::urdf DICT urdf.dict)
mmc_add_fuzzer(model_files LIBS mmc::toml mmc::urdf DICT toml.dict
  SEEDS ${PROJECT_SOURCE_DIR}/models/keypoints/body25b.toml
        ${PROJECT_SOURCE_DIR}/models/rajagopal_neck/markers_coco17.toml
        ${PROJECT_SOURCE_DIR}/models/rajagopal_neck/rajagopal_neck.toml)
mmc_add_fuzzer(subject_toml LIBS mmc::toml mmc::json DICT toml.dict)
mmc_add_fuzzer(session_toml LIBS mmc::toml DICT toml.dict)
mmc_add_fuzzer(walkway_csv DICT csv.dict)
mmc_add_fuzzer(timestamps_csv DICT csv.dict)
mmc_add_fuzzer(board_views_csv DICT csv.dict)
mmc_add_fuzzer(c3d DICT c3d.dict
  SEEDS ${MMC_DATA}/c3d-walking/OpenSim/Tests/shared/walking2.c3d)
set(MMC_P2S_BATCH ${MMC_DATA}/pose2sim-demo/batch_8de51c7/Pose2Sim)
mmc_add_fuzzer(osim LIBS mmc::urdf mmc::toml DICT opensim.dict
  SEEDS ${MMC_DATA}/opensim-models/Models/Gait2354_Simbody/gait2354_simbody.osim
        ${MMC_DATA}/opensim-models/Models/Rajagopal/Rajagopal2016.osim
        ${MMC_DATA}/seed-models/Rajagopal_Neck_mbl_movi_87_rev15.osim
        ${MMC_DATA}/opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/subject_walk_scaled.osim
        ${MMC_P2S_BATCH}/OpenSim_Setup/Model_Pose2Sim_Body25b.osim)
mmc_add_fuzzer(ik_setup LIBS mmc::urdf DICT opensim.dict
  SEEDS ${MMC_P2S_BATCH}/OpenSim_Setup/IK_Setup_Pose2Sim_LSTM.xml
        ${MMC_P2S_BATCH}/OpenSim_Setup/IK_Setup_Pose2Sim_Body25b.xml
        ${MMC_DATA}/pose2sim-demo/demo_dde50b4/Pose2Sim/Demo/Opensim/IK_Setup_Pose2Sim_Halpe26.xml
        ${MMC_DATA}/opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/ik_tasks_walk.xml)
