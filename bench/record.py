"""The benchmarks' results file: one JSON object a line, one line a run (`--record FILE`).

A row holds what is needed to read a figure later and to measure it again:

    {"benchmark": "motion_bench", "command": "python bench/motion_bench.py --seed 0",
     "date": "2026-12-18", "commit": "95894a1", "machine": "2 cores, <CPU model>",
     "figures": {...the JSON object the benchmark prints on its last line...}}

plus "dirty": true when tracked files differed from that commit while the run started. Rows
converted from the hand-written figures that came before this file carry "commit_source": "docs"
(and "commit_note" where the commit was read from the history of docs/benchmarks.md); rows may
carry "label" (the row's name on the page), "targets" (figure key -> target text, over the
defaults of bench/figure_formats.py) and "remarks" (prose that explains a figure, a miss).

bench/write_benchmarks.py renders docs/benchmarks.md from the file. Only the standard library:
every benchmark imports this module before its own heavy imports run.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import shlex
import subprocess
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The project's results file, committed; docs/benchmarks.md is written from it.
RESULTS = ROOT / "bench" / "results.jsonl"
OPTION = "--record"


def add_option(parser: argparse.ArgumentParser) -> None:
    """The benchmark's `--record FILE` option."""
    parser.add_argument(OPTION, type=Path, default=None, metavar="FILE",
                        help="append this run's row (command, date, commit, machine, figures) to FILE, "
                             f"one JSON object a line (the project's: {RESULTS.relative_to(ROOT)}); "
                             "python bench/write_benchmarks.py then renders docs/benchmarks.md")


def command_line(script: str | Path, argv: list[str]) -> str:
    """The command as a user types it from the repository root, without `--record FILE`:
    "python bench/<script>.py <argv...>"; argv as given (sys.argv[1:])."""
    kept, skip = [], False
    for arg in argv:
        if skip:
            skip = False
        elif arg == OPTION:
            skip = True                # its value is the next argument
        elif not arg.startswith(OPTION + "="):
            kept.append(arg)
    return shlex.join(["python", f"bench/{Path(script).name}", *kept])


def _git(*args: str) -> str | None:
    """git's output in ROOT, stripped; None where git or the repository is missing."""
    try:
        done = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def tree_state(ignore: Path | None = None) -> dict:
    """{"commit": short hash of HEAD or None} and "dirty": True where tracked files differ from it.
    ignore: a file left out of the comparison (the results file itself, which a run in the same
    tree appends to: it says nothing about the code measured)."""
    commit = _git("rev-parse", "--short", "HEAD")
    state: dict = {"commit": commit}
    if commit is None:
        return state
    pathspec = ["--", "."]
    if ignore is not None and ROOT in ignore.resolve().parents:
        pathspec.append(f":(exclude){ignore.resolve().relative_to(ROOT)}")
    changes = _git("status", "--porcelain", "--untracked-files=no", *pathspec)
    if changes:
        state["dirty"] = True
    return state


def _cpu_model() -> str:
    """The CPU's model name (Linux's /proc/cpuinfo), else what platform says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def machine() -> str:
    """"<n> cores, <CPU model>": the cores this process may run on (as nproc counts them)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"{cores} cores, {_cpu_model()}"


def utc_date() -> str:
    """Today's date in UTC, ISO 8601 (YYYY-MM-DD)."""
    return datetime.datetime.now(datetime.timezone.utc).date().isoformat()


@dataclass
class Recording:
    """A run being recorded: its row without figures, taken when the run starts (so a commit made
    during an hour-long run does not claim its figures), and the file it goes to."""
    path: Path
    row: dict

    def write(self, figures: dict) -> dict:
        """Appends the row with these figures and today's UTC date; returns the row."""
        row = {"benchmark": self.row["benchmark"], "command": self.row["command"], "date": utc_date(),
               **{k: v for k, v in self.row.items() if k not in ("benchmark", "command")},
               "figures": figures}
        append_row(self.path, row)
        return row


def begin(script: str | Path, path: Path | None, argv: list[str]) -> Recording | None:
    """The recording of this run of `script` (a benchmark's __file__) when `--record` gave a path,
    else None. Refuses a file whose folder does not exist before the run, not after it."""
    if path is None:
        return None
    if not path.resolve().parent.is_dir():
        raise SystemExit(f"{OPTION}: the folder of {path} does not exist")
    row = {"benchmark": Path(script).stem, "command": command_line(script, argv),
           **tree_state(ignore=path), "machine": machine()}
    return Recording(path, row)


def append_row(path: Path, row: dict) -> None:
    """One line of JSON at the end of the file (created if missing)."""
    with open(path, "a", encoding="utf-8") as f:
        f.write(json.dumps(row, ensure_ascii=False) + "\n")


def read_rows(path: Path = RESULTS) -> list[dict]:
    """The file's rows in order; blank lines skipped; a line that is not a JSON object with
    "benchmark", "command" and "figures" raises ValueError naming its line."""
    rows = []
    for number, line in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}:{number}: not JSON: {exc}") from None
        missing = [k for k in ("benchmark", "command", "figures") if not isinstance(row, dict) or k not in row]
        if missing:
            raise ValueError(f"{path}:{number}: a row without {', '.join(missing)}")
        rows.append(row)
    return rows
