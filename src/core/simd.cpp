#include "core/simd.h"

#include <atomic>
#include <cstdlib>
#include <string_view>

namespace inkpass {
namespace {

bool simd_from_environment() {
  const char* value = std::getenv("INKPASS_SIMD");
  if (value == nullptr) return true;
  std::string_view v(value);
  return !(v == "off" || v == "0" || v == "false" || v == "OFF");
}

std::atomic<bool>& simd_flag() {
  static std::atomic<bool> flag{simd_from_environment()};
  return flag;
}

}  // namespace

bool simd_enabled() {
  return simd_flag().load(std::memory_order_relaxed);
}
void set_simd_enabled(bool enabled) {
  simd_flag().store(enabled, std::memory_order_relaxed);
}

}  // namespace inkpass
