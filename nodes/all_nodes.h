#pragma once
// Every node type, one file each in nodes/. register_all_nodes() is the one list.

#include "graph/node.h"

namespace inkpass::nodes {

const graph::NodeSpec& add_spec();
const graph::NodeSpec& blur_spec();
const graph::NodeSpec& cel_shade_spec();

const graph::NodeSpec& colorspace_spec();
const graph::NodeSpec& constant_spec();
const graph::NodeSpec& dilate_spec();
const graph::NodeSpec& erode_spec();
const graph::NodeSpec& grade_spec();
const graph::NodeSpec& hatch_spec();
const graph::NodeSpec& mix_spec();
const graph::NodeSpec& multiply_spec();
const graph::NodeSpec& outline_spec();
const graph::NodeSpec& over_spec();
const graph::NodeSpec& read_spec();
const graph::NodeSpec& screen_spec();
const graph::NodeSpec& shuffle_spec();
const graph::NodeSpec& write_spec();

// A registry holding every node type above (built once).
const graph::Registry& registry();

}  // namespace inkpass::nodes
