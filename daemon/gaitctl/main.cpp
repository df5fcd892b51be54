// gaitctl — the client and offline tool (DESIGN.md §4). Subcommands live in cmd_<name>.cpp.
#include "daemon/gaitctl/command.hpp"

int main(int argc, char** argv) {
  return gaitd::gaitctl::gaitctl_main(argc, argv);
}
