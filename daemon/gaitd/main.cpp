// gaitd — the acquisition daemon (DESIGN.md §4). Everything lives in app.cpp so tests can run it.
#include "daemon/gaitd/app.hpp"

int main(int argc, char** argv) {
  return gaitd::daemon::gaitd_main(argc, argv);
}
