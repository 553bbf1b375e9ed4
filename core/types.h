// Small math types shared by every module.
//
// Vec3 is used for points and vectors in 2D and 3D alike (z = 0 in 2D), so that the
// mesh, the grains and the coupling exchange one type.
#pragma once

#include <Eigen/Dense>
#include <cstdint>

namespace sortflow {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// Index type for nodes, cells, grains and contacts (32-bit keeps arrays small).
using Index = std::int32_t;

}  // namespace sortflow
