#pragma once
// The SIMD policy (design.md, nodes): every kernel has a scalar reference and a Highway
// SIMD version chosen by dynamic dispatch. INKPASS_SIMD=off in the environment, or
// set_simd_enabled(false), sends every kernel to its reference at run time.

namespace inkpass {

// False when INKPASS_SIMD is "off", "0" or "false" (read once), or after set_simd_enabled(false).
bool simd_enabled();
void set_simd_enabled(bool enabled);

}  // namespace inkpass
