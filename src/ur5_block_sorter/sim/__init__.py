"""The PyBullet simulation that replaces Gazebo: table, UR5 + gripper, 11 block classes, ZED.

    from ur5_block_sorter.sim import SimWorld, SimConfig, BlockState, CameraFrame
    world = SimWorld(SimConfig(image_width=1280, image_height=720, depth_noise_sigma_m=0.002))
    states = world.reset(seed=3, n_blocks=8)       # list[BlockState], world frame
    frame = world.capture()                          # CameraFrame: rgb, points_cam (optical), seg
    world.set_arm_command(q_arm6, fingers2)          # position targets (rad, m)
    world.step(240)                                  # 1 s of simulation time at 240 Hz
    q_arm, fingers = world.arm_state()
    world.close()

Also on SimWorld: time_s, arm_moving(), arm_velocities(), reset_arm(q, f) (teleport),
grasped_block(), flange_pose_world(), tcp_pose_world(), camera_pose(rng), push_block(i, v),
place_block(i, x, y, yaw, z_m=None), n_blocks, renderer_name; `with SimWorld(...) as w:`.
A block knocked off the table stays in ground_truth() with its state (BlockState.state:
in_play, off_table, lost); take_block_news() tells each change; broken_reason() says when the
physics itself broke (non-finite or absurd), which only reset() mends.

Modules: config (SimConfig, BlockState, BlockNews, CameraFrame), world (SimWorld), arm (servo,
grasp constraint, CommandError), camera (pinhole <-> PyBullet matrices, renderer choice), spawner
(seeded scenes), block_models / ur5_urdf / table_model (generators of models/). The ground-truth
pick-and-place of the tests is ur5_block_sorter.testing.oracle; the cloud's byte layout on the
wire is ros.cloud_layout. No rospy here; scripts/sim_node wraps it.
"""
from ur5_block_sorter.sim.arm import CommandError
from ur5_block_sorter.sim.config import BlockState, CameraFrame, SimConfig
from ur5_block_sorter.sim.world import SimWorld

__all__ = ["SimWorld", "SimConfig", "BlockState", "CameraFrame", "CommandError"]
