// What machine a benchmark ran on, and how loaded it was (the machine may be shared: the load
// averages say how noisy a run was).
#pragma once

#include <fstream>
#include <string>

#ifdef __linux__
#include <sys/utsname.h>
#endif

namespace racetick::bench {

/// "Linux 6.1.0 x86_64, <CPU model name>", or "unknown".
inline std::string machine_description() {
  std::string m = "unknown";
#ifdef __linux__
  utsname u{};
  if (uname(&u) == 0) m = std::string(u.sysname) + " " + u.release + " " + u.machine;
  std::ifstream cpu("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpu, line)) {
    if (line.rfind("model name", 0) == 0) {
      m += ", " + line.substr(line.find(':') + 2);
      break;
    }
  }
#endif
  return m;
}

/// The 1, 5 and 15 minute load averages ("0.52 0.61 0.70"), or "unknown".
inline std::string load_average() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  if (!(f >> a >> b >> c)) return "unknown";
  return a + " " + b + " " + c;
}

}  // namespace racetick::bench
