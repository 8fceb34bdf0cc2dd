// Running an mmc subcommand in process for the tool tests: exit code and both output streams.
#pragma once

#include "commands.hpp"

#include <sstream>
#include <string>
#include <vector>

namespace mmc::tools::tool_test {

struct Result {
  int code = -1;
  std::string out, err;
};

inline Result run(CommandFunction command, const std::vector<std::string>& args) {
  std::ostringstream out, err;
  Result r;
  r.code = runWithArgs(command, args, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

}  // namespace mmc::tools::tool_test
