// The `mmc` command: dispatches to the subcommands of commands.hpp (the command table lives there so that tests
// can run the dispatcher, its help and its errors in-process).
#include "commands.hpp"

#include <iostream>

int main(int argc, char** argv) { return mmc::tools::runMmc(argc, argv, std::cout, std::cerr); }
