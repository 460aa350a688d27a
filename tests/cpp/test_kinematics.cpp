// Unit tests of the motion core's kinematics (gtest): the Jacobian against finite differences
// of the direct kinematics, the world <-> base frames, the quaternion helpers, and the damped
// pseudo-inverse with its variable damping. Units: metres, radians.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "ur5_block_sorter/differential_kinematics.hpp"
#include "ur5_block_sorter/kinematics.hpp"
#include "ur5_block_sorter/quaternion.hpp"
#include "ur5_block_sorter/world_frames.hpp"

namespace {

ur5::Vector6d someQ() {
  ur5::Vector6d q;
  q << -0.32, -0.78, -2.56, -1.63, -1.57, 3.49;  // a pose over the table, away from singularities
  return q;
}

TEST(Kinematics, JacobianMatchesFiniteDifferencesOfThePosition) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const ur5::Vector6d q = someQ();
  const ur5::Matrix6d jac = ur5::geometricJacobian(model, q);
  const double h = 1e-7;
  for (int i = 0; i < 6; ++i) {
    ur5::Vector6d qp = q, qm = q;
    qp(i) += h;
    qm(i) -= h;
    const Eigen::Vector3d dp = (ur5::directKinematics(model, qp).block<3, 1>(0, 3) -
                                ur5::directKinematics(model, qm).block<3, 1>(0, 3)) / (2 * h);
    EXPECT_LT((dp - jac.block<3, 1>(0, i)).norm(), 1e-6) << "joint " << i;
  }
}

TEST(Kinematics, FlangeKinematicsAgreesWithItsParts) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const ur5::FlangeKinematics fk = ur5::flangeKinematics(model, someQ());
  EXPECT_LT((fk.flange - ur5::directKinematics(model, someQ())).norm(), 1e-12);
  EXPECT_LT((fk.jacobian - ur5::geometricJacobian(model, someQ())).norm(), 1e-12);
}

TEST(WorldFrames, BaseHangsAboveTheTableAndTheTransformsInvertEachOther) {
  const Eigen::Vector3d origin_world = ur5::baseToWorld(Eigen::Vector3d::Zero());
  EXPECT_NEAR(origin_world.x(), 0.5, 1e-12);
  EXPECT_NEAR(origin_world.y(), 0.35, 1e-12);
  EXPECT_NEAR(origin_world.z(), 1.75, 1e-12);
  const Eigen::Vector3d p(0.3, 0.6, 0.9);
  EXPECT_LT((ur5::baseToWorld(ur5::worldToBase(p)) - p).norm(), 1e-12);
  EXPECT_LT((ur5::worldTBase() * ur5::baseTWorld() - Eigen::Matrix4d::Identity()).norm(), 1e-12);
}

TEST(Quaternion, ErrorIsZeroAtTheGoalAndSlerpEndsThere) {
  const Eigen::Quaterniond a = ur5::toolDownOrientation(0.3), b = ur5::toolDownOrientation(-1.2);
  EXPECT_LT(ur5::orientationError(a, a).norm(), 1e-12);
  EXPECT_NEAR(ur5::angleBetween(ur5::slerp(a, b, 1.0), b), 0.0, 1e-9);
  EXPECT_NEAR(ur5::angleBetween(ur5::slerp(a, b, 0.0), a), 0.0, 1e-9);
  EXPECT_NEAR(ur5::angleBetween(a, b), 1.5, 1e-9);  // two tool-down poses differ by their yaws
}

TEST(DampedPseudoInverse, IsTheInverseWithoutDampingAndDampsOnlyBelowTheThreshold) {
  const ur5::Matrix6d jac = ur5::geometricJacobian(ur5::Ur5Model::course(), someQ());
  EXPECT_LT((ur5::dampedPseudoInverse(jac, 0.0) * jac - ur5::Matrix6d::Identity()).norm(), 1e-8);
  ur5::DampingParams params;
  EXPECT_EQ(ur5::nakamuraDamping(params.w_threshold, params), 0.0);
  EXPECT_NEAR(ur5::nakamuraDamping(0.0, params), params.lambda0, 1e-15);
  EXPECT_LT(ur5::nullSpaceProjector(jac).norm(), 1e-8);  // a regular J leaves no null space
}

}  // namespace

namespace {

TEST(WorldFrames, AWorldHeightHasOneBaseZWhereverXAndYAre) {
  for (double z : {0.889, 1.0, 1.75}) {
    EXPECT_NEAR(ur5::worldZToBaseZ(z), ur5::worldToBase(Eigen::Vector3d(0.1, 0.7, z)).z(), 1e-12);
    EXPECT_NEAR(ur5::worldZToBaseZ(z), 1.75 - z, 1e-12);
  }
}

}  // namespace
