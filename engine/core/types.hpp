// Basic value types shared by every engine module. SI units throughout
// (m, kg, s, N, rad); every array documents its shape and unit where declared.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace tube {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

}  // namespace tube
