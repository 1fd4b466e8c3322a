#pragma once
// The node registry, and what node files share.

#include "graph/node.h"

namespace inkpass::nodes {

// Every node type: one file each in nodes/, listed in nodes/CMakeLists.txt, which generates
// this function (nodes/registry.cpp.in). Built once.
const graph::Registry& registry();

}  // namespace inkpass::nodes
