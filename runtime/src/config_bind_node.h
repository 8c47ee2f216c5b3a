#pragma once
// Binders of the mapping node's sections (mapper:, node:, slam.camera_height), with the
// mechanism and defaults policy of config_bind.h: every key optional (struct default),
// unknown keys rejected with file and line, check() in the binder.
#include "config_bind.h"
#include "node.h"
#include "odgs/splat/mapper.h"

namespace odgs::runtime {

splat::MapperOptions bind_mapper(const ConfigSection& root);  // mapper:
NodeOptions bind_node(const ConfigSection& root);              // node: (+ slam.camera_height)
Json mapper_values(const splat::MapperOptions& options);
Json node_values(const NodeOptions& options);

}  // namespace odgs::runtime
