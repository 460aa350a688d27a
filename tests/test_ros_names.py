"""ur5_block_sorter.ros.names without a master: every name relative but the global ones ROS
fixes, in the root namespace exactly docs/interface.md's names, and no node that hard-codes a
topic or service name instead of taking it from there."""
from __future__ import annotations

import ast
import re

import pytest
import rosgraph.names

from ur5_block_sorter.testing.ros_harness import REPO_ROOT

from ur5_block_sorter.ros import names

CONSTANTS = {k: v for k, v in vars(names).items() if k.isupper() and isinstance(v, str)}
DOCUMENTED_GLOBAL = {"/clock", "/tf", "/tf_static", "/rosout", "/rosout_agg"}


def test_every_name_is_relative_but_the_documented_global_ones():
    assert set(names.GLOBAL_NAMES) == DOCUMENTED_GLOBAL
    for key, name in CONSTANTS.items():
        assert name.startswith("/") == (name in DOCUMENTED_GLOBAL), (key, name)
        assert not name.startswith("~"), (key, name)        # never private: another node must find it
        assert rosgraph.names.is_legal_name(name), (key, name)


def test_topics_services_and_parameters_cover_every_name_once():
    groups = (names.TOPICS, names.SERVICES, names.PARAMETERS)
    assert all(len(set(g)) == len(g) for g in groups)
    assert set(names.TOPICS) | set(names.SERVICES) | set(names.PARAMETERS) == set(CONSTANTS.values())
    assert sum(len(g) for g in groups) == len(set(CONSTANTS.values()))


@pytest.mark.parametrize("name, root", [("ur5/joint_states", "/ur5/joint_states"), ("vision", "/vision"),
                                        ("/clock", "/clock"), ("sim/reset", "/sim/reset")])
def test_in_root_is_how_the_root_namespace_resolves(name, root):
    assert names.in_root(name) == root
    assert rosgraph.names.ns_join("/", name) == root


def _documented(section: str) -> set[str]:
    """The backticked names in the first column of a table of docs/interface.md's `section`."""
    text = (REPO_ROOT / "docs" / "interface.md").read_text()
    body = text.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    found = set()
    for line in body.splitlines():
        if line.startswith("| `"):
            found |= set(re.findall(r"`(/[^`]+)`", line.split("|")[1]))
    return found


def test_the_root_namespace_resolves_to_the_documented_interface():
    """The contract of a default run does not change: docs/interface.md lists, as absolute
    names, exactly what the names resolve to in the root namespace (the log aggregator's
    /rosout and /rosout_agg are ROS's own, not in the tables)."""
    services = {names.in_root(n) for n in names.SERVICES}
    topics = {names.in_root(n) for n in names.TOPICS} - {names.ROSOUT, names.ROSOUT_AGG}
    assert _documented("Services") == services
    assert _documented("Topics") == topics


ROS_CALLS = {"Publisher", "Subscriber", "Service", "ServiceProxy", "wait_for_service", "wait_for_message"}


def _python_sources():
    yield from sorted((REPO_ROOT / "src" / "ur5_block_sorter" / "ros").glob("*.py"))
    yield from sorted((REPO_ROOT / "src" / "ur5_block_sorter" / "system").glob("*.py"))
    for path in sorted((REPO_ROOT / "scripts").iterdir()):
        if path.is_file() and path.read_text(errors="replace").startswith("#!/usr/bin/env python3"):
            yield path


def test_no_node_hard_codes_a_topic_or_service_name():
    """Every rospy Publisher, Subscriber, Service, ServiceProxy, wait_for_service and
    wait_for_message of the nodes, their servers and the launcher takes its name from
    ros.names (a string literal there would not follow a change of names.py)."""
    literal = []
    for path in _python_sources():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if not (isinstance(node, ast.Call) and node.args):
                continue
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            first = node.args[0]
            if called in ROS_CALLS and isinstance(first, (ast.Constant, ast.JoinedStr)):
                literal.append(f"{path.relative_to(REPO_ROOT)}:{node.lineno}: {called}({ast.unparse(first)})")
    assert not literal, "\n".join(literal)


def test_no_module_that_uses_names_binds_names_locally():
    """A local `names` (a list of class or joint names) in a module that imports ros.names makes
    every names.X of that function an UnboundLocalError, found only when the code runs."""
    shadowed = []
    for path in _python_sources():
        tree = ast.parse(path.read_text(), str(path))
        imports_names = any(isinstance(n, ast.ImportFrom) and n.module == "ur5_block_sorter.ros"
                            and any(a.name == "names" and a.asname is None for a in n.names)
                            for n in ast.walk(tree))
        if not imports_names:
            continue
        for node in ast.walk(tree):
            if (isinstance(node, ast.Name) and node.id == "names" and isinstance(node.ctx, ast.Store)) or \
                    (isinstance(node, ast.arg) and node.arg == "names"):
                shadowed.append(f"{path.relative_to(REPO_ROOT)}:{node.lineno}")
    assert not shadowed, shadowed
