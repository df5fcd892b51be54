// The prose of the manual pages; the options come from the programs' CLI11 definitions
// (man_page.hpp). Keep this to what --help cannot say: what the program is for, exit status,
// environment, files.
#include "daemon/man/man_page.hpp"

namespace gaitd::man {
namespace {

const char* const kExitStatus =
    ".TP\n.B 0\nsuccess\n"
    ".TP\n.B 1\nruntime failure (no daemon, a refused request, a device or I/O failure)\n"
    ".TP\n.B 2\nusage or configuration error; the message names the flag or the key (file, line, column)\n"
    ".TP\n.B 3\nan input file is unreadable or corrupt; the message says where\n";

const char* const kSocketResolution =
    "The socket is the one given with \\fB\\-\\-socket\\fR, else \\fB$GAITD_SOCKET\\fR, else "
    "\\fI$XDG_RUNTIME_DIR/gaitd/gaitd.sock\\fR or else \\fI/tmp/gaitd\\-UID/gaitd.sock\\fR when a socket is there "
    "(a gaitd started by hand), else \\fI/run/gaitd/gaitd.sock\\fR (the system service; group \\fBgaitd\\fR).\n";

}  // namespace

Page gaitd_page() {
  // Constructed, not assigned: g++ 12 at -O3 warns falsely on assigning a literal (-Wrestrict).
  Page p{std::string("gaitd"), std::string("8"), {}, {}, {}, {}};
  p.summary = "real-time accelerometry distance estimation daemon for gait and motion labs";
  p.synopsis =
      ".B gaitd\n[\\fB\\-\\-config\\fR \\fIFILE\\fR] [\\fB\\-\\-simulate\\fR[=\\fISCENARIO\\fR]] "
      "[\\fB\\-\\-replay\\fR \\fICAPTURE\\fR [\\fB\\-\\-speed\\fR \\fIX\\fR|\\fBmax\\fR]] [\\fB\\-\\-socket\\fR "
      "\\fIPATH\\fR] [\\fB\\-\\-record\\fR \\fIDIR\\fR] [\\fB\\-\\-log\\-level\\fR \\fIL\\fR] "
      "[\\fB\\-\\-foreground\\fR]";
  p.description =
      "gaitd reads accelerometers in real time \\(em the Xsens MTi family (legacy MTData and MTData2, serial and "
      "USB) and the Shimmer3 (Bluetooth serial) \\(em calibrates the samples, cuts the motion into segments and "
      "estimates each segment's displacement with the methods CMS, LRI, LRA, MSI, OFI and DDI. Clients on the same "
      "machine subscribe over a Unix socket and receive every segment's distances as newline-delimited JSON, with "
      "quality flags and a predicted noise error.\n.PP\n"
      "Devices are configured in \\fBgaitd.toml\\fR(5). Without a configured device, \\fB\\-\\-simulate\\fR runs "
      "built-in emulated devices through the real drivers. Every session can be recorded as a raw capture and "
      "replayed with \\fB\\-\\-replay\\fR, giving the same results.\n.PP\n"
      "gaitd never forks. Under systemd it logs to the journal, notifies readiness and accepts socket activation "
      "(\\fIgaitd.socket\\fR).";
  p.after = {
      {"EXIT STATUS", kExitStatus},
      {"ENVIRONMENT",
       ".TP\n.B GAITD_SOCKET\nthe socket path when neither \\fB\\-\\-socket\\fR nor server.socket is set\n"
       ".TP\n.B XDG_RUNTIME_DIR\na gaitd started by hand listens on \\fI$XDG_RUNTIME_DIR/gaitd/gaitd.sock\\fR\n"
       ".TP\n.BR LISTEN_FDS \", \" NOTIFY_SOCKET \", \" WATCHDOG_USEC\nset by systemd: socket activation, "
       "readiness, watchdog\n"},
      {"FILES",
       ".TP\n.I /etc/gaitd/gaitd.toml\nthe configuration (\\fBgaitd.toml\\fR(5)), read when it exists\n"
       ".TP\n.I /run/gaitd/gaitd.sock\nthe system service's socket\n"},
      {"SEE ALSO",
       ".BR gaitctl (1),\n.BR gaitd.toml (5),\n.BR systemd.service (5).\n"
       "The protocol: \\fIproto/PROTOCOL.md\\fR; the service: \\fIdocs/SERVICE.md\\fR in the documentation."},
  };
  return p;
}

Page gaitctl_page() {
  // Constructed, not assigned: g++ 12 at -O3 warns falsely on assigning a literal (-Wrestrict).
  Page p{std::string("gaitctl"), std::string("1"), {}, {}, {}, {}};
  p.summary = "client and offline tool for gaitd";
  p.synopsis =
      ".B gaitctl\n[\\fB\\-\\-socket\\fR \\fIPATH\\fR] [\\fB\\-\\-format\\fR \\fBtable\\fR|\\fBjson\\fR] "
      "\\fICOMMAND\\fR [\\fIoptions\\fR]";
  p.description =
      "gaitctl talks to a running \\fBgaitd\\fR(8) \\(em \\fBwatch\\fR, \\fBdevices\\fR, \\fBmark\\fR, "
      "\\fBcalibrate\\fR, \\fBrecord\\fR, \\fBstats\\fR \\(em and runs the daemon's decoding and pipeline "
      "offline on captures and raw device streams \\(em \\fBdecode\\fR, \\fBanalyze\\fR, \\fBsimulate\\fR, "
      "\\fBcapture\\fR, \\fBreproduce\\fR.\n.PP\n"
      "The global options may stand before or after the command. The client commands print a table on a "
      "terminal and the server's NDJSON lines otherwise (\\fB\\-\\-format\\fR chooses).\n.PP\n";
  p.description += kSocketResolution;
  p.after = {
      {"EXIT STATUS", kExitStatus},
      {"ENVIRONMENT",
       ".TP\n.B GAITD_SOCKET\nthe socket when \\fB\\-\\-socket\\fR is not given\n"
       ".TP\n.B COLUMNS\nthe width of the live table when standard output is not a terminal\n"},
      {"EXAMPLES",
       ".nf\ngaitctl \\-\\-socket /tmp/gaitd.sock watch\n"
       "gaitctl watch \\-\\-class DISTANCE \\-\\-stream 'shimmer3\\-*' \\-\\-format json | jq .distance\n"
       "gaitctl analyze subject01.gaitcap \\-\\-format csv \\-\\-report subject01.html\n.fi\n"},
      {"SEE ALSO", ".BR gaitd (8),\n.BR gaitd.toml (5)."},
  };
  return p;
}

}  // namespace gaitd::man
