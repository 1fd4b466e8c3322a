#pragma once
// Candidate positions on the unit torus for one generation step. Multi-jittered sampling
// (Chiu, Shirley & Wang 1994, "Multi-jittered sampling", Graphics Gems IV): the points of an
// m x k grid, one per cell, whose x values also fall one per each of the m*k column strata
// and whose y values one per each of the m*k row strata; the paper's proposed stratified pool
// (method.md §3).

#include <array>
#include <vector>

#include "tam/random.h"

namespace inkpass::tam {

// `count` multi-jittered points: the m*k >= count points of an m x k multi-jittered pattern
// (m = floor(sqrt(count))), in random order, the first `count` of them.
std::vector<std::array<double, 2>> multi_jittered(int count, Pcg32& rng);

// `count` independent uniform points.
std::vector<std::array<double, 2>> uniform_points(int count, Pcg32& rng);

}  // namespace inkpass::tam
