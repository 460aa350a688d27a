// Fixed-size Eigen types shared by the motion library (doubles, 6-DoF arm).
#pragma once

#include <Eigen/Dense>

namespace ur5 {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

}  // namespace ur5
