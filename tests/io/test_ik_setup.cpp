// Bad input of the OpenSim IK set-up reader (io::readIkSetup): each case edits a small valid set-up and checks the
// one mmc::Error it gets: it starts with the file's path, is one line and says what is wrong (docs/bad-input.md).
// Also the inputs its fuzzer (tests/fuzz/fuzz_ik_setup.cpp) is seeded with read as they should.
#include <gtest/gtest.h>

#include <mmc/io/ik_setup.hpp>

#include "../test_util.hpp"

#include <string>
#include <vector>

namespace {

const char* kSetup = R"(<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
  <InverseKinematicsTool name="ik">
    <model_file>model.osim</model_file>
    <marker_file>trial.trc</marker_file>
    <time_range>0.5 1.5</time_range>
    <accuracy>1e-5</accuracy>
    <constraint_weight>Inf</constraint_weight>
    <IKTaskSet>
      <objects>
        <IKMarkerTask name="RHeel"><apply>true</apply><weight>10</weight></IKMarkerTask>
        <IKMarkerTask name="LHeel"><apply>false</apply><weight>1</weight></IKMarkerTask>
        <IKCoordinateTask name="knee_angle_r"><apply>true</apply><weight>0.5</weight>
          <value_type>manual_value</value_type><value>0.2</value></IKCoordinateTask>
      </objects>
    </IKTaskSet>
  </InverseKinematicsTool>
</OpenSimDocument>
)";

}  // namespace

TEST(IkSetup, ReadsTheSmallSetUpAndTheRealOnes) {
  mmc::test::TemporaryFolder dir("mmc_ik_setup_");
  const mmc::io::IkSetup s = mmc::io::readIkSetup(dir.write("setup.xml", kSetup).string());
  ASSERT_EQ(s.marker_tasks.size(), 2u);
  EXPECT_EQ(s.marker_tasks[0].weight, 10.0);
  EXPECT_FALSE(s.marker_tasks[1].apply);
  ASSERT_EQ(s.coordinate_tasks.size(), 1u);
  EXPECT_EQ(s.coordinate_tasks[0].value, 0.2);
  EXPECT_EQ(s.time_start, 0.5);
  EXPECT_EQ(s.time_end, 1.5);
  EXPECT_TRUE(std::isinf(s.constraint_weight));
  const std::string data = std::string(MMC_SOURCE_DIR) + "/../shared/data/";
  const mmc::io::IkSetup walk =
      mmc::io::readIkSetup(data + "opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/ik_tasks_walk.xml");
  EXPECT_GT(walk.marker_tasks.size(), 30u);
  const mmc::io::IkSetup p2s =
      mmc::io::readIkSetup(data + "pose2sim-demo/batch_8de51c7/Pose2Sim/OpenSim_Setup/IK_Setup_Pose2Sim_LSTM.xml");
  EXPECT_FALSE(p2s.model_file.empty());
  EXPECT_GT(p2s.marker_tasks.size(), 20u);
}

TEST(IkSetupBadInput, OneErrorNamingTheFileAndLine) {
  struct Case {
    std::string name, from, to;
    std::vector<std::string> expected;
  };
  const std::vector<Case> cases = {
      {"truncated", "</OpenSimDocument>", "", {"malformed XML at line"}},
      {"empty", "", "", {"malformed XML"}},
      {"not_opensim", "OpenSimDocument", "Document", {"expected an <OpenSimDocument> element at the top"}},
      {"no_tool", "InverseKinematicsTool", "ScaleTool", {"expected an <InverseKinematicsTool> or an <IKTaskSet>"}},
      {"unknown_task", "<IKMarkerTask name=\"LHeel\"><apply>false</apply><weight>1</weight></IKMarkerTask>",
       "<IKJointTask name=\"LHeel\"/>", {"line 12: <IKJointTask> in the IKTaskSet (expected IKMarkerTask or "
                                         "IKCoordinateTask)"}},
      {"no_name", "<IKMarkerTask name=\"RHeel\">", "<IKMarkerTask>", {"line 11: <IKMarkerTask> without a name"}},
      {"twice", "name=\"LHeel\"", "name=\"RHeel\"", {"line 12: IKMarkerTask 'RHeel' is given twice (also line 11)"}},
      {"apply_not_boolean", "<apply>false</apply>", "<apply>no</apply>",
       {"line 12: IKMarkerTask 'LHeel': <apply> is 'no', expected true or false"}},
      {"weight_not_a_number", "<weight>10</weight>", "<weight>heavy</weight>",
       {"line 11", "<weight> is 'heavy', expected a finite number"}},
      {"weight_nan", "<weight>10</weight>", "<weight>nan</weight>", {"<weight> is 'nan', expected a finite number"}},
      {"weight_negative", "<weight>10</weight>", "<weight>-1</weight>", {"line 11: IKMarkerTask 'RHeel': a negative weight"}},
      {"value_type", "manual_value", "from_trc",
       {"line 13: IKCoordinateTask 'knee_angle_r': <value_type> is 'from_trc', expected default_value, manual_value "
        "or from_file"}},
      {"value_infinite", "<value>0.2</value>", "<value>inf</value>", {"<value> is 'inf', expected a finite number"}},
      {"time_range", "<time_range>0.5 1.5</time_range>", "<time_range>0.5</time_range>",
       {"<time_range> is '0.5', expected two numbers"}},
      {"accuracy", "<accuracy>1e-5</accuracy>", "<accuracy>fine</accuracy>",
       {"line 7", "<accuracy> is 'fine', expected a finite number"}},
  };
  mmc::test::TemporaryFolder dir("mmc_ik_setup_bad_");
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    std::string text = kSetup;
    if (c.name == "empty") {
      text.clear();
    } else {
      ASSERT_NE(text.find(c.from), std::string::npos);
      for (auto at = text.find(c.from); at != std::string::npos; at = text.find(c.from, at + c.to.size()))
        text.replace(at, c.from.size(), c.to);
    }
    const std::string path = dir.write(c.name + ".xml", text).string();
    try {
      mmc::io::readIkSetup(path);
      ADD_FAILURE() << "accepted:\n" << text;
    } catch (const mmc::Error& e) {
      const std::string message = e.what();
      EXPECT_EQ(message.rfind(path, 0), 0u) << message;
      for (const std::string& words : c.expected) EXPECT_NE(message.find(words), std::string::npos) << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    }
  }
  const std::string missing = (dir.path() / "none.xml").string();
  try {
    mmc::io::readIkSetup(missing);
    ADD_FAILURE() << "accepted a missing file";
  } catch (const mmc::Error& e) {
    EXPECT_EQ(std::string(e.what()), missing + ": no such file");
  }
}
