"""The reading of the simulation's ground truth at an episode's end (system.report.sim_verdict,
which scripts/start_system writes into the report): blocks off the table are listed by class
(not placed, not an error); a broken physics state is the error that fails the episode."""
from __future__ import annotations

import types

from ur5_block_sorter.system.report import sim_verdict


def _answer(states, broken=""):
    names = ["X1-Y1-Z2", "X2-Y2-Z2-FILLET", "X1-Y4-Z1"][:len(states)]
    return types.SimpleNamespace(class_names=names, states=list(states), broken_reason=broken)


def test_blocks_off_the_table_are_listed_by_class_and_are_no_error():
    verdict = sim_verdict(_answer(["in_play", "off_table", "lost"]))
    assert verdict == {"blocks_off_table": [{"index": 1, "class": "X2-Y2-Z2-FILLET", "state": "off_table"},
                                            {"index": 2, "class": "X1-Y4-Z1", "state": "lost"}],
                       "knocks": []}


def test_a_broken_simulation_is_the_episodes_error():
    verdict = sim_verdict(_answer(["in_play", "in_play"], "block 1 (X2-Y2-Z2-FILLET) has a "
                                                                          "non-finite pose"))
    assert verdict["blocks_off_table"] == []
    assert verdict["error"] == "the simulation broke: block 1 (X2-Y2-Z2-FILLET) has a non-finite pose"
