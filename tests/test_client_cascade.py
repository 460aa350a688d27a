"""The client's cascade as a plain loop, driven by a small table model in the test."""
from __future__ import annotations

import numpy as np
import pytest

from ur5_block_sorter.client import (Cascade, CascadeConfig, DetectedBlock, Execution, ExecutionFailed,
                                     PlanFailed, VisionAnswer, VisionFailed)
from ur5_block_sorter.client.cascade import summary_lines
from ur5_block_sorter.client.joint_moves import grasp_lift_row, holds_block, joint_move
from ur5_block_sorter.path_events import (arrived, hold_rows, lifts_after_close, lifts_after_open, opens_fingers,
                                          starts_finger_move)


class TableModel:
    """Blocks on a table; vision returns those not held back; execute removes a block."""

    def __init__(self, names, held_back=(), unplannable=(), vision_failures=0, drop_once=(),
                 seen_as=None):
        self.on_table = list(names)
        self.seen_as = dict(seen_as or {})   # true name -> the class vision gives it
        self.held_back = set(held_back)
        self.unplannable = set(unplannable)
        self.vision_failures = vision_failures
        self.drop_once = set(drop_once)
        self.calls: list[str] = []

    def vision(self) -> VisionAnswer:
        self.calls.append("vision")
        if self.vision_failures:
            self.vision_failures -= 1
            raise VisionFailed("no camera frame within 5 s")
        blocks = tuple(DetectedBlock(self.seen_as.get(n, n), (0.3 + 0.05 * i, 0.5, 0.889), 0.1)
                       for i, n in enumerate(self.on_table) if n not in self.held_back)
        return VisionAnswer(blocks, finished=not self.on_table)

    def plan(self, block):
        self.calls.append(f"plan {block.class_name}")
        if block.class_name in self.unplannable:
            raise PlanFailed("pose out of reach")
        true = [n for n in self.on_table if self.seen_as.get(n, n) == block.class_name]
        return true[0]

    def clear_view(self):
        self.calls.append("clear")

    def execute(self, path):
        self.calls.append(f"execute {path}")
        if path in self.drop_once:  # the block falls out of the gripper on the way, once
            self.drop_once.discard(path)
            return Execution(4.0, held_at_release=False)
        self.on_table.remove(path)
        return Execution(5.0, held_at_release=True)


def run(model, **config):
    lines: list[str] = []
    cascade = Cascade(model.vision, model.plan, model, CascadeConfig(vision_retry_wait_s=0, **config),
                      log=lines.append, sleep=lambda s: None)
    return cascade.run(), lines


def test_clears_the_table_one_block_at_a_time_then_stops_when_vision_says_finished():
    model = TableModel(["X1-Y1-Z2", "X2-Y2-Z2"])
    result, lines = run(model)
    assert result.finished and result.rounds == 2
    assert [r.block.class_name for r in result.placed] == ["X1-Y1-Z2", "X2-Y2-Z2"]
    assert model.calls == ["clear", "vision", "plan X1-Y1-Z2", "execute X1-Y1-Z2",
                           "plan X2-Y2-Z2", "execute X2-Y2-Z2", "clear", "vision"]
    assert any("X1-Y1-Z2" in line and "slot (0.045, 0.075)" in line for line in lines)


def test_failed_vision_calls_are_retried():
    model = TableModel(["X1-Y2-Z1"], vision_failures=2)
    result, lines = run(model)
    assert result.finished
    assert sum("vision failed" in line for line in lines) == 2


def test_a_block_whose_plan_fails_is_skipped_and_reported_and_the_rest_go_on():
    model = TableModel(["X1-Y2-Z1", "X1-Y4-Z2"], unplannable={"X1-Y2-Z1"})
    result, lines = run(model, max_rounds_without_progress=2)
    assert not result.finished
    assert [r.block.class_name for r in result.placed] == ["X1-Y4-Z2"]
    skipped = [r for r in result.records if not r.placed]
    assert skipped and all("pose out of reach" in r.message for r in skipped)
    assert result.blocks_left == ["X1-Y2-Z1"]
    assert "blocks left: X1-Y2-Z1" in "\n".join(summary_lines(result))


def test_rounds_without_progress_end_the_episode_naming_what_is_left():
    model = TableModel(["X1-Y3-Z2"], held_back={"X1-Y3-Z2"})
    result, _ = run(model, max_rounds_without_progress=3)
    assert not result.finished and result.rounds == 3
    assert "3 rounds in a row without progress" in result.reason
    assert result.blocks_left == ["blocks on the table that vision did not return"]


def test_a_block_that_falls_back_is_found_again_in_a_later_round():
    model = TableModel(["X1-Y2-Z2"], drop_once={"X1-Y2-Z2"})
    result, _ = run(model)
    assert result.finished and result.rounds == 3
    assert [r.round_index for r in result.records] == [1, 2]


def test_a_block_given_the_class_of_a_filled_slot_is_left_on_the_table_and_reported():
    # The far X1-Y3-Z2-FILLET looks like an X1-Y2-Z2, which already stands in its slot.
    model = TableModel(["X1-Y2-Z2", "X1-Y3-Z2-FILLET"], seen_as={"X1-Y3-Z2-FILLET": "X1-Y2-Z2"})
    result, lines = run(model, max_rounds_without_progress=2)
    assert not result.finished
    assert [r.block.class_name for r in result.placed] == ["X1-Y2-Z2"]
    assert model.on_table == ["X1-Y3-Z2-FILLET"]           # never moved onto the filled slot
    refused = [r for r in result.records if not r.placed]
    # refused in round 1 right after the first placement, then in the two idle rounds
    assert [r.round_index for r in refused] == [1, 2, 3]
    assert all("its slot is filled (a block placed in round 1)" in r.message for r in refused)
    assert result.blocks_left == ["X1-Y2-Z2"]
    assert sum("SKIPPED" in line for line in lines) == 3


def test_a_robot_that_cannot_tell_what_it_held_leaves_slots_open():
    class Unaware(TableModel):
        def execute(self, path):
            done = super().execute(path)
            return Execution(done.motion_s, held_at_release=None)

    model = Unaware(["X1-Y2-Z2"], drop_once={"X1-Y2-Z2"})
    result, _ = run(model)
    assert result.finished and len(result.placed) == 2


def test_fingers_stopped_short_of_their_closed_target_hold_a_block():
    closed = np.array([0.0125, 0.0125])           # sent to: a 31 mm block, squeezed by 3 mm
    assert holds_block(closed + 0.0029, closed)   # the pads stopped at the block's faces
    assert not holds_block(closed + 0.0002, closed)   # closed on nothing
    assert not holds_block(closed, closed)


def test_a_release_is_a_finger_move_outwards():
    path = np.zeros((4, 8))
    path[:, 6:] = [[0.03, 0.03], [0.0125, 0.0125], [0.0125, 0.0125], [0.03, 0.03]]
    assert not opens_fingers(path, 1)     # closing
    assert not opens_fingers(path, 2)     # still
    assert opens_fingers(path, 3)


def test_the_grasp_is_checked_where_the_arm_lifts_after_the_close():
    path = np.zeros((8, 8))
    path[:, 6:] = np.array([0.03, 0.03, 0.0125, 0.0125, 0.0125, 0.0125, 0.0125, 0.03])[:, None]
    path[:2, 0] = [0.5, 0.4]                      # down to the block, then the close at row 2
    path[4:, 0] = [0.1, 0.2, 0.3, 0.3]            # rows 2-3 hold (the settle), row 4 lifts
    assert [i for i in range(len(path)) if lifts_after_close(path, i)] == [4]


def test_the_grasp_lift_is_the_last_lift_after_a_close_before_the_release():
    # fingers: wide open, narrowed to the descent width (then the arm goes down), closed on the
    # block (then the lift), opened at the slot (the release)
    fingers = [0.06, 0.046, 0.046, 0.046, 0.0125, 0.0125, 0.0125, 0.0125, 0.046, 0.046]
    arm = [0.0, 0.0, 0.1, 0.2, 0.2, 0.2, 0.3, 0.4, 0.4, 0.5]
    path = np.zeros((len(fingers), 8))
    path[:, 0], path[:, 6:] = arm, np.array(fingers)[:, None]
    assert [i for i in range(len(path)) if lifts_after_close(path, i)] == [2, 6]
    assert grasp_lift_row(path) == 6              # the narrowing's lift (row 2) is no grasp
    assert grasp_lift_row(path[:8]) is None       # no release: the path carries nothing


def test_the_client_cuts_a_path_at_its_grasp_lift_and_its_release_the_follower_waits_elsewhere():
    # the path of the test above, with a rise after the release: wide open, narrowed (row 1),
    # its lift (2), the grasp's close (4), its lift (6), the release (8), the rise (10)
    fingers = [0.06, 0.046, 0.046, 0.046, 0.0125, 0.0125, 0.0125, 0.0125, 0.046, 0.046, 0.046]
    arm = [0.0, 0.0, 0.1, 0.2, 0.2, 0.2, 0.3, 0.4, 0.4, 0.4, 0.5]
    path = np.zeros((len(fingers), 8))
    path[:, 0], path[:, 6:] = arm, np.array(fingers)[:, None]
    from ur5_block_sorter.client.joint_moves import check_rows, segment_starts
    assert hold_rows(path) == [1, 2, 4, 6, 8, 10]
    assert check_rows(path) == [6, 8]
    assert segment_starts(path) == [0, 6, 8, len(path)]
    assert check_rows(path[:8]) == []             # no release: nothing carried, nothing checked


def test_a_path_that_first_opens_the_fingers_still_has_its_grasp_and_release_checked():
    # a pick from the strip after a park move: the fingers stand closed (12.5 mm) and open to
    # the descent width first (row 1), then the arm goes down (2), closes (3), lifts (5),
    # releases (7) and rises (9)
    fingers = [0.0125, 0.046, 0.046, 0.0125, 0.0125, 0.0125, 0.0125, 0.046, 0.046, 0.046]
    arm = [0.0, 0.0, 0.1, 0.1, 0.1, 0.2, 0.3, 0.3, 0.3, 0.4]
    path = np.zeros((len(fingers), 8))
    path[:, 0], path[:, 6:] = arm, np.array(fingers)[:, None]
    from ur5_block_sorter.client.joint_moves import check_rows, release_rows
    assert release_rows(path) == [7]          # the first opening is no release
    assert grasp_lift_row(path) == 5
    assert check_rows(path) == [5, 7]


def test_no_check_where_the_arm_moves_after_an_opening_or_moved_since_the_close():
    opening = np.zeros((4, 8))
    opening[:, 6:] = np.array([0.0125, 0.03, 0.03, 0.03])[:, None]
    opening[3, 0] = 0.1
    assert not any(lifts_after_close(opening, i) for i in range(4))
    moved = np.zeros((6, 8))
    moved[:, 6:] = np.array([0.03, 0.0125, 0.0125, 0.0125, 0.0125, 0.0125])[:, None]
    moved[:, 0] = [0.0, 0.0, 0.0, 0.1, 0.2, 0.3]
    assert [i for i in range(6) if lifts_after_close(moved, i)] == [3]   # only the first move after it


def test_execution_failure_is_reported_and_not_counted_as_placed():
    class Stuck(TableModel):
        def execute(self, path):
            raise ExecutionFailed("arm did not arrive within 5 s")

    result, _ = run(Stuck(["X1-Y1-Z2"]), max_rounds_without_progress=1)
    assert not result.finished and not result.placed
    assert "arm did not arrive" in result.records[0].message


def test_a_failed_move_out_of_view_does_not_stop_the_episode():
    class Blocked(TableModel):
        def clear_view(self):
            raise ExecutionFailed("arm did not arrive")

    result, lines = run(Blocked(["X1-Y1-Z2"]))
    assert result.finished and len(result.placed) == 1
    assert any("could not clear the camera's view" in line for line in lines)


def test_joint_move_respects_speed_limits_and_ends_at_the_goal():
    start = np.r_[np.zeros(6), 0.01, 0.01]
    goal = np.r_[[1.0, -0.5, 2.0, 0, 0, -1.0], 0.05, 0.05]
    pos, times = joint_move(start, goal, speed_fraction=0.5, dt_s=0.01)
    assert np.all(np.diff(times) > 0) and times[0] > 0
    assert pos[-1] == pytest.approx(goal)
    speeds = np.abs(np.diff(np.vstack([start, pos]), axis=0)) / np.diff(np.r_[0.0, times])[:, None]
    assert speeds[:, :6].max() <= 0.5 * 3.14 * 1.01
    with pytest.raises(ValueError, match="8-vectors"):
        joint_move(np.zeros(6), goal)


def test_arrived_checks_arm_and_fingers():
    target = np.r_[np.zeros(6), 0.02, 0.02]
    assert arrived(target + 0.003, target)
    assert not arrived(np.r_[0.05, np.zeros(5), 0.02, 0.02], target)
    assert not arrived(np.r_[np.zeros(6), 0.03, 0.02], target)


def test_arrived_with_velocity_needs_the_arm_to_be_slow():
    target = np.r_[np.zeros(6), 0.02, 0.02]
    assert arrived(target, target, velocity=np.zeros(8))
    moving = np.zeros(8)
    moving[2] = 0.2       # rad/s: passing through the target, not stopped there
    assert not arrived(target, target, velocity=moving)


def test_camera_view_home_and_a_path_end_above_the_strip_are_clear_a_grasp_is_not():
    from ur5_block_sorter import world
    from ur5_block_sorter.client import camera_view
    from ur5_block_sorter.motion import planning
    assert camera_view.arm_clear_of_view(world.HOME_Q_RAD)
    path = planning.plan_for_world_pose(np.array(world.HOME_Q_RAD), np.array([0.03, 0.03]),
                                        (0.3, 0.5, 0.889), (0, 0, 0, 1), "X1-Y2-Z2")
    positions = np.asarray(path.positions)
    assert camera_view.arm_clear_of_view(positions[-1, :6])          # above the strip
    lowest = int(np.argmin([camera_view.chain_points_world(q[:6])[1][2] for q in positions]))
    assert not camera_view.arm_clear_of_view(positions[lowest, :6])  # at the block
    with pytest.raises(ValueError):
        camera_view.arm_clear_of_view([0.0, float("nan"), 0, 0, 0, 0])


def test_the_rise_after_a_release_is_the_first_arm_move_after_the_fingers_open():
    rows = np.zeros((7, 8))
    rows[:, 6:] = 0.012                      # closed on a block
    rows[3:, 6:] = 0.03                      # row 3 opens (the release)
    rows[5:, 2] = 0.1                        # row 5: the arm rises
    assert [i for i in range(len(rows)) if lifts_after_open(rows, i)] == [5]
    closing = rows.copy()
    closing[3:, 6:] = 0.005                  # a close instead: not a release's rise
    assert not any(lifts_after_open(closing, i) for i in range(len(rows)))


def test_camera_view_hidden_slots_home_hides_none_a_path_end_above_the_first_slot_hides_far_ones():
    from ur5_block_sorter import world
    from ur5_block_sorter.client import camera_view
    from ur5_block_sorter.motion import planning
    assert camera_view.hidden_slots(world.HOME_Q_RAD) == set()
    assert camera_view.arm_clear_of_strip(world.HOME_Q_RAD)
    path = planning.plan_for_world_pose(np.array(world.HOME_Q_RAD), np.array([0.03, 0.03]),
                                        (0.3, 0.5, 0.889), (0, 0, 0, 1), "X1-Y1-Z2")
    end = np.asarray(path.positions)[-1, :6]                        # above slot 0, travel height
    hidden = camera_view.hidden_slots(end)
    assert hidden and 0 not in hidden and max(hidden) == 10          # the arm hides the far end
    assert not camera_view.arm_clear_of_strip(end)


def test_a_finger_move_starts_where_the_fingers_first_change():
    rows = np.zeros((6, 8))
    rows[:, 6:] = [[0.03, 0.03], [0.03, 0.03], [0.02, 0.02], [0.01, 0.01], [0.01, 0.01], [0.03, 0.03]]
    assert [i for i in range(1, 6) if starts_finger_move(rows, i)] == [2, 5]


class AheadModel(TableModel):
    """A TableModel whose planner also plans a block from where a given path ends."""

    def __init__(self, names, fail_execution=(), fail_ahead=(), **kw):
        super().__init__(names, **kw)
        self.fail_execution = set(fail_execution)
        self.fail_ahead = set(fail_ahead)

    def plan_after(self, block, path):
        self.calls.append(f"plan {block.class_name} after {path}")
        if block.class_name in self.fail_ahead:
            raise PlanFailed("no such service")
        return self.plan(block)

    def execute(self, path):
        if path in self.fail_execution:
            self.calls.append(f"execute {path}")
            raise ExecutionFailed("arm did not arrive")
        return super().execute(path)


def run_ahead(model):
    lines: list[str] = []
    cascade = Cascade(model.vision, model.plan, model, CascadeConfig(vision_retry_wait_s=0),
                      log=lines.append, sleep=lambda s: None, plan_after=model.plan_after)
    return cascade.run(), lines


def test_the_next_block_is_planned_from_where_the_current_path_ends():
    model = AheadModel(["A", "B", "C"])
    result, _ = run_ahead(model)
    assert result.finished and len(result.placed) == 3
    round_1 = model.calls[model.calls.index("vision") + 1: model.calls.index("vision", 2)]
    # B is planned after A's path (in the background, before A's execution ends), C after B's
    assert "plan B after A" in round_1 and "plan C after B" in round_1
    assert round_1.index("plan B after A") < round_1.index("execute B")
    assert [r.planned_ahead for r in result.records] == [False, True, True]
    # each block planned once: A when the round starts, B and C only ahead (plan_after plans)
    assert [round_1.count(f"plan {n}") for n in "ABC"] == [1, 1, 1]


def test_after_a_failed_execution_the_next_block_is_planned_anew():
    model = AheadModel(["A", "B"], fail_execution={"A"})
    result, _ = run_ahead(model)
    b = [r for r in result.records if r.block.class_name == "B"][0]
    assert b.placed and not b.planned_ahead   # the arm is not where A's path ends


def test_a_plan_ahead_that_fails_falls_back_to_planning_when_the_arm_stops():
    model = AheadModel(["A", "B"], fail_ahead={"B"})
    result, _ = run_ahead(model)
    assert result.finished and len(result.placed) == 2
    assert not any(r.message for r in result.records)
    assert "plan B after A" in model.calls and "plan B" in model.calls


def test_no_plan_ahead_for_a_block_whose_slot_the_current_one_fills():
    # vision gives the same class twice: the second is skipped, whatever was planned ahead
    model = AheadModel(["A", "A2"], seen_as={"A2": "A"})
    result, _ = run_ahead(model)
    assert [r.placed for r in result.records][:2] == [True, False]
    assert "execute A2" not in model.calls


class LookingModel(TableModel):
    """A robot that calls on_view_clear once the block is off the table (its path's release)."""

    def __init__(self, names, fail_execution=(), **kw):
        super().__init__(names, **kw)
        self.fail_execution = set(fail_execution)

    def execute(self, path, on_view_clear=None):
        if path in self.fail_execution:
            self.calls.append(f"execute {path}")
            raise ExecutionFailed("arm did not arrive")
        done = super().execute(path)
        if on_view_clear is not None:
            self.calls.append("view clear")
            on_view_clear()
        return done


def run_looking(model):
    lines: list[str] = []
    cascade = Cascade(model.vision, model.plan, model,
                      CascadeConfig(vision_retry_wait_s=0, vision_ahead=True),
                      log=lines.append, sleep=lambda s: None)
    return cascade.run(), lines


def test_vision_is_asked_while_the_rounds_last_path_leaves_the_view():
    model = LookingModel(["A", "B"])
    result, lines = run_looking(model)
    # round 1 places A, then B, whose path asks vision as it leaves the view; round 2 takes
    # that answer (the table is empty) without stopping to clear the view and ask
    assert model.calls == ["clear", "vision", "plan A", "execute A", "plan B", "execute B",
                           "view clear", "vision"]
    assert result.finished and result.rounds == 2
    assert any("asked as the last path left" in line for line in lines)


def test_an_answer_asked_during_a_failed_execution_is_not_used():
    model = LookingModel(["A"], fail_execution={"A"})
    result, _ = run_looking(model)
    # every round stops, clears the view and asks again: no answer was taken from a failed path
    rounds = [i for i, c in enumerate(model.calls) if c == "vision"]
    assert all(model.calls[i - 1] == "clear" for i in rounds)
    assert not result.finished


def test_the_row_from_which_the_arm_leaves_the_view_follows_the_release():
    from ur5_block_sorter.client.joint_moves import view_clear_from
    rows = np.zeros((8, 8))
    rows[:, 6:] = 0.02
    rows[3:5, 6:] = 0.012          # closed on a block
    rows[5:, 6:] = 0.03            # the release opens them at row 5
    rows[:, 0] = np.arange(8)      # joint 1 tells the poses apart
    clear_from_6 = lambda q: q[0] >= 6      # noqa: E731
    assert view_clear_from(rows, clear_from_6) == 6
    assert view_clear_from(rows, lambda q: True) == 5          # not before the release
    assert view_clear_from(rows, lambda q: q[0] != 7) is None  # the path ends in the view
    no_release = rows.copy()
    no_release[5:, 6:] = 0.012
    assert view_clear_from(no_release, lambda q: True) is None


def test_an_object_vision_holds_back_round_after_round_is_named_by_where_it_is_and_why():
    from ur5_block_sorter.client.places import Obstacle

    class HeldBack(TableModel):
        def vision(self):
            self.calls.append("vision")
            return VisionAnswer((), finished=False, objects=(
                Obstacle((0.4, 0.5), 0.03, "its top stands at no class's height"), Obstacle((0.6, 0.5), 0.03)))
    result, _ = run(HeldBack([]), max_rounds_without_progress=3)
    assert not result.finished and result.rounds == 3
    assert result.blocks_left == ["an object at (0.400, 0.500) vision did not return: its top stands at no "
                                  "class's height", "an object at (0.600, 0.500) vision did not return"]
    assert result.reason.startswith("left on the table, 3 rounds in a row, what vision does not return: "
                                    "an object at (0.400, 0.500)")


def test_camera_view_slots_clear_from_finds_where_a_path_leaves_slots_in_view_long_enough():
    from ur5_block_sorter import world
    from ur5_block_sorter.client import camera_view
    from ur5_block_sorter.motion import planning
    path = planning.plan_for_world_pose(np.array(world.HOME_Q_RAD), np.array([0.03, 0.03]),
                                        (0.3, 0.5, 0.889), (0, 0, 0, 1), "X1-Y1-Z2")
    end = np.asarray(path.positions)[-1, :6]                        # above slot 0: hides slot 10
    home = np.array(world.HOME_Q_RAD)
    rows = np.array([end] * 20 + [home] * 30)                       # 1 s above the strip, then home
    times = 0.05 * np.arange(len(rows))
    row, hidden = camera_view.slots_clear_from(rows, times, {10}, hold_s=0.5)
    assert row == 20 and hidden == set()
    assert camera_view.slots_clear_from(rows, times, {10}, hold_s=2.0) is None      # home for 1.45 s only
    # slots the pose above slot 0 does not hide are in view from the start, the others it hides noted
    row, hidden = camera_view.slots_clear_from(rows, times, {0}, hold_s=0.5)
    assert row == 0 and 10 in hidden and 0 not in hidden


def test_the_row_the_measured_arm_stands_at_lags_with_it_and_takes_the_earlier_of_a_revisit():
    from ur5_block_sorter.client.joint_moves import reached_row
    rows = np.zeros((10, 8))
    rows[:, 0] = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.4, 0.3, 0.2, 0.1]   # out and back
    assert reached_row(rows, np.r_[0.21, np.zeros(7)], 0, 10) == 2
    assert reached_row(rows, np.r_[0.0, np.zeros(7)], 0, 10) == 0      # not started yet: row 0
    assert reached_row(rows, np.r_[0.3, np.zeros(7)], 0, 10) == 3      # the way out, not back
    assert reached_row(rows, np.r_[0.3, np.zeros(7)], 5, 10) == 7      # past the turn: the way back
    assert reached_row(rows, np.r_[0.5, np.zeros(7)], 2, 4) == 3       # within [first, stop) only
    with pytest.raises(ValueError, match="no rows"):
        reached_row(rows, np.zeros(8), 4, 4)
