"""ros.node_params: every node's parameters declared once; docs/nodes.md carries them; each
default passes its own check and a bad value of each is refused by name."""
from __future__ import annotations

import re

import pytest

from ur5_block_sorter import paths
from ur5_block_sorter.params import Param, read_all
from ur5_block_sorter.ros import node_params

ROOT = paths.repo_root()
ALL = [(node, p) for node, table in node_params.NODE_PARAMS.items() for p in table]


def test_docs_nodes_md_holds_the_declared_tables():
    doc = (ROOT / "docs" / "nodes.md").read_text()
    assert node_params.with_tables(doc) == doc, "run: python -m ur5_block_sorter.ros.node_params --write docs/nodes.md"
    for node, p in ALL:
        assert f"| `{p.name}` |" in doc, f"{node} {p.name} missing from docs/nodes.md"


def test_the_copied_facts_of_the_simulation_agree():
    from ur5_block_sorter.sim.config import SimConfig
    from ur5_block_sorter.sim.spawner import MAX_BLOCKS
    assert node_params.PHYSICS_HZ == SimConfig().physics_hz and node_params.MAX_BLOCKS == MAX_BLOCKS


def test_every_parameter_a_node_reads_is_declared():
    """No node reads a private parameter of its own outside the tables (scripts/rosout_node, a
    stand-in for roscore's rosout, keeps its ~log_path)."""
    declared = {p.name for _, p in ALL}
    files = list((ROOT / "src" / "ur5_block_sorter").rglob("*.py")) + [
        f for f in (ROOT / "scripts").iterdir() if f.name.endswith("_node") and f.name != "rosout_node"]
    read = {m for f in files for m in re.findall(r"""get_param\(\s*["'](~\w+)""", f.read_text())}
    assert read <= declared, read - declared
    for node, table in node_params.NODE_PARAMS.items():
        assert len({p.name for p in table}) == len(table), f"{node} declares a name twice"


@pytest.mark.parametrize("node, param", ALL, ids=[f"{n}{p.name}" for n, p in ALL])
def test_each_default_passes_its_check(node, param):
    values = read_all(node_params.NODE_PARAMS[node], lambda name, default: default)
    assert values[param.name.lstrip("~")] == param.default


BAD = {"int": 10 ** 12, "number": float("nan"), "seconds": 0.0, "rate": -1.0, "bool": "false", "text": 3,
       "choice": "nonsense"}


@pytest.mark.parametrize("node, param", [(n, p) for n, p in ALL if p.kind != "custom"],
                         ids=[f"{n}{p.name}" for n, p in ALL if p.kind != "custom"])
def test_a_bad_value_is_refused_naming_the_parameter_and_what_is_allowed(node, param):
    with pytest.raises(ValueError) as err:
        param.read(lambda name, default: BAD[param.kind] if name == param.name else default)
    assert str(err.value).startswith(f"{param.name} = ") and "allowed" in str(err.value)


def test_a_declared_parameter_reads_each_kind():
    get = {"~r": 5, "~b": True, "~c": "b"}.get
    assert Param("~r", 1.0, "rate", "x", hi=10).read(lambda n, d: get(n, d)) == 5.0
    assert Param("~b", False, "bool", "x").read(lambda n, d: get(n, d)) is True
    assert Param("~c", "a", "choice", "x", choices=("a", "b")).read(lambda n, d: get(n, d)) == "b"
