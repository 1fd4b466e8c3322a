#include "core/byte_size.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>

namespace inkpass {

std::optional<size_t> parse_byte_size(const std::string& text) {
  size_t used = 0;
  double value = -1;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
  }
  std::string unit = text.substr(std::min(used, text.size()));
  std::transform(unit.begin(), unit.end(), unit.begin(),
                 [](unsigned char c) { return char(std::toupper(c)); });
  if (unit.size() == 3 && unit[1] == 'I' && unit[2] == 'B') unit.resize(1);  // GiB -> G
  const std::string units = "KMGT";
  double scale = 1;
  if (!unit.empty() && unit != "B") {
    const size_t at = unit.size() == 1 ? units.find(unit[0]) : std::string::npos;
    scale = at == std::string::npos ? -1 : std::pow(1024.0, double(at + 1));
  }
  const double bytes = value * scale;
  if (!(value >= 0) || scale < 0 || !std::isfinite(bytes) || bytes > 9.0e18) return std::nullopt;
  return size_t(bytes);
}

std::string describe_bytes(size_t bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double value = double(bytes);
  int unit = 0;
  while (value >= 1024 && unit < 4) {
    value /= 1024;
    ++unit;
  }
  char text[32];
  std::snprintf(text, sizeof text, unit >= 3 ? "%.1f %s" : "%.0f %s", value, units[unit]);
  return text;
}

size_t memory_available_to_process() {
  double limit = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGESIZE));
  // cgroup v2: "0::/path" in /proc/self/cgroup; the tightest memory.max from there up.
  std::ifstream cgroups("/proc/self/cgroup");
  std::string line;
  while (std::getline(cgroups, line)) {
    if (line.rfind("0::", 0) != 0) continue;
    std::string dir = line.substr(3);
    for (;;) {
      std::ifstream max("/sys/fs/cgroup" + dir + "/memory.max");
      std::string value;
      if (max >> value && value != "max") {
        try {
          limit = std::min(limit, std::stod(value));
        } catch (const std::exception&) {
        }
      }
      if (dir.empty() || dir == "/") break;
      dir = dir.substr(0, dir.find_last_of('/'));
    }
  }
  return limit > 0 ? size_t(limit) : 0;
}

}  // namespace inkpass
