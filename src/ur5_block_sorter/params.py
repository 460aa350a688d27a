"""A node's private parameters read and checked before any work (no ROS here: `get` is any
get_param(name, default) function, rospy's in a node, a dict's in a test). Each refusal is a
ValueError naming the parameter, its value and what is allowed. A node declares its parameters
once, as data (Param; the tables are ros.node_params), and reads them all through read_all."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

Get = Callable[[str, Any], Any]


def _finite(value: Any) -> bool:
    """A real number (int or float, not bool) that is finite."""
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def _refused(name: str, value: Any, allowed: str) -> ValueError:
    return ValueError(f"{name} = {value!r:.40} is not allowed; allowed: {allowed}")


def int_in(get: Get, name: str, default: int, lo: int, hi: int) -> int:
    """An integer parameter in lo .. hi."""
    value = get(name, default)
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise _refused(name, value, f"an integer {lo} .. {hi}")
    return value


def seconds_in(get: Get, name: str, default: float, hi: float) -> float:
    """A duration parameter (s), 0 < value <= hi: no value waits forever."""
    value = get(name, default)
    if not (_finite(value) and 0 < value <= hi):
        raise _refused(name, value, f"0 < seconds <= {hi:g}")
    return float(value)


def number_in(get: Get, name: str, default: float, lo: float, hi: float) -> float:
    """A finite number parameter in [lo, hi]."""
    value = get(name, default)
    if not (_finite(value) and lo <= value <= hi):
        raise _refused(name, value, f"a number {lo:g} .. {hi:g}")
    return float(value)


def text(get: Get, name: str, default: str) -> str:
    """A string parameter (a path, a topic name, a method)."""
    value = get(name, default)
    if not isinstance(value, str):
        raise _refused(name, value, "a string")
    return value


def rate_in(get: Get, name: str, default: float, hi: float) -> float:
    """A rate parameter (Hz), 0 < value <= hi."""
    value = get(name, default)
    if not (_finite(value) and 0 < value <= hi):
        raise _refused(name, value, f"0 < Hz <= {hi:g}")
    return float(value)


def boolean(get: Get, name: str, default: bool) -> bool:
    """A true/false parameter (a string "false" is not taken for true)."""
    value = get(name, default)
    if not isinstance(value, bool):
        raise _refused(name, value, "true or false")
    return value


def choice(get: Get, name: str, default: str, choices: tuple[str, ...]) -> str:
    """A string parameter among `choices`."""
    value = get(name, default)
    if value not in choices:
        raise _refused(name, value, " | ".join(choices))
    return value


@dataclass(frozen=True)
class Param:
    """One private parameter of a node, declared once: its name (with the ~), default, kind
    ("int", "number", "seconds", "rate", "bool", "text", "choice", or "custom": read as given
    and checked by the code that uses it, which says `allowed`), range (lo, hi or choices),
    unit and what it does. read() checks it; docs/nodes.md is written from these."""

    name: str
    default: Any
    kind: str
    doc: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    allowed_text: str = ""

    def read(self, get: Get) -> Any:
        if self.kind == "int":
            return int_in(get, self.name, self.default, int(self.lo), int(self.hi))
        if self.kind == "number":
            return number_in(get, self.name, self.default, self.lo, self.hi)
        if self.kind == "seconds":
            return seconds_in(get, self.name, self.default, self.hi)
        if self.kind == "rate":
            return rate_in(get, self.name, self.default, self.hi)
        if self.kind == "bool":
            return boolean(get, self.name, self.default)
        if self.kind == "text":
            return text(get, self.name, self.default)
        if self.kind == "choice":
            return choice(get, self.name, self.default, self.choices)
        if self.kind == "custom":
            return get(self.name, self.default)
        raise ValueError(f"{self.name}: unknown parameter kind {self.kind!r}")

    def allowed(self) -> str:
        """What values are allowed, in words (docs/nodes.md)."""
        if self.allowed_text:
            return self.allowed_text
        return {"int": lambda: f"integer {int(self.lo)} .. {int(self.hi)}",
                "number": lambda: f"{self.lo:g} .. {self.hi:g}",
                "seconds": lambda: f"0 < s <= {self.hi:g}",
                "rate": lambda: f"0 < Hz <= {self.hi:g}",
                "bool": lambda: "true, false",
                "text": lambda: "a string",
                "choice": lambda: " \\| ".join(self.choices),
                "custom": lambda: "see the meaning"}[self.kind]()


def read_all(declared: Sequence[Param], get: Get) -> dict[str, Any]:
    """Every declared parameter read and checked, by name without the ~; the first refusal
    raises ValueError naming the parameter, its value and what is allowed."""
    return {p.name.lstrip("~"): p.read(get) for p in declared}


def _default_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None or value == "":
        return '""'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in value) + "]"
    return repr(value) if isinstance(value, float) else str(value)


def markdown_table(declared: Sequence[Param]) -> str:
    """The parameters as a Markdown table: name, default, allowed values, unit, meaning."""
    rows = ["| parameter | default | allowed | unit | meaning |", "|---|---|---|---|---|"]
    for p in declared:
        rows.append(f"| `{p.name}` | `{_default_text(p.default)}` | {p.allowed()} | {p.unit or '-'} | {p.doc} |")
    return "\n".join(rows)
