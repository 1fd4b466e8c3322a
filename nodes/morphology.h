#pragma once
// Dilate and Erode share one node class: a grey-level max (or min) over a disk of
// `radius_px` (dx^2 + dy^2 <= r^2 + r, one element shared by the scalar reference and the
// OpenCV call, so they agree on the disk's pixels exactly).

#include "graph/node.h"

namespace inkpass::nodes {

enum class Morphology { dilate, erode };

std::unique_ptr<graph::Node> make_morphology_node(Morphology op, int radius_px);
graph::NodeSpec morphology_spec(Morphology op);

}  // namespace inkpass::nodes
