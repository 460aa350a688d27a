#!/usr/bin/env python3
"""Writes docs/benchmarks.md from the benchmarks' results file (bench/results.jsonl) and the page's
fixed prose (bench/benchmarks_template.md).

    python bench/write_benchmarks.py            # rewrite docs/benchmarks.md
    python bench/write_benchmarks.py --check    # exit status 1 if the page differs from the file

One table row per command: its newest row in the file (rows are appended, so the last one),
with the label and targets of its earlier rows where it has none of its own; the course's KPI
table from kpi_bench's newest row. Figures are shown as bench/figure_formats.py says.
"""
from __future__ import annotations

import argparse
import string
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import figure_formats  # noqa: E402
import record  # noqa: E402
from figure_formats import Figure, plain  # noqa: E402
from kpi_bench import EACH_CLASS_BLOCKS  # noqa: E402

ROOT = record.ROOT
DOC = ROOT / "docs" / "benchmarks.md"
TEMPLATE = ROOT / "bench" / "benchmarks_template.md"
REGENERATE = "python bench/write_benchmarks.py"

#: The page's order of the benchmarks, and the name of a row that has no label of its own.
TITLES = {"motion_bench": "motion", "sim_bench": "simulation", "detector_eval": "detector",
          "vision_bench": "vision", "e2e_bench": "end to end", "kpi_bench": "the course's KPIs",
          "viz_bench": "what a viewer costs", "fuzz_bench": "hostile input"}


# --- choosing the rows -------------------------------------------------------------------------

def current_rows(rows: list[dict]) -> list[dict]:
    """The newest row of each command, in the page's order (benchmark, then the command's first
    row in the file), each with "label" and "targets" from its command's earlier rows where it
    has none (a new run keeps its row's name and its stricter target)."""
    newest: dict[str, dict] = {}
    first_seen: dict[str, int] = {}
    for index, row in enumerate(rows):
        command = row["command"]
        first_seen.setdefault(command, index)
        earlier = newest.get(command, {})
        merged = dict(row)
        for key in ("label", "targets"):
            if key not in merged and key in earlier:
                merged[key] = earlier[key]
        newest[command] = merged
    order = list(TITLES)

    def place(row: dict) -> tuple[int, int]:
        bench = row["benchmark"]
        return (order.index(bench) if bench in order else len(order), first_seen[row["command"]])
    return sorted(newest.values(), key=place)


def newest_of(rows: list[dict], benchmark: str) -> dict | None:
    """The last row of a benchmark in the file, or None."""
    return next((row for row in reversed(rows) if row["benchmark"] == benchmark), None)


# --- one figure --------------------------------------------------------------------------------

def format_value(value, spec=plain, unit: str = "") -> str:
    """A figure's value as text: numbers by spec, lists joined by " / ", dicts as "key value"
    pairs, None as "n/a"; the unit after the numbers (after each value of a dict)."""
    tail = f" {unit}" if unit else ""
    if isinstance(value, dict):
        return ", ".join(f"{k} {format_value(v, spec, unit)}" for k, v in value.items()) or "none"
    if isinstance(value, list):
        return " / ".join(format_value(v, spec) for v in value) + tail if value else "none"
    if value is None:
        return "n/a"
    if isinstance(value, bool) or isinstance(value, str):
        return str(value)
    text = spec(value) if callable(spec) else spec.format(value)
    return text + tail


class _FigureLookup(string.Formatter):
    """Fills a target's "{key}" fields with the row's figures, formatted as figures are."""

    def get_field(self, field_name, args, kwargs):
        return format_value(kwargs[field_name]), field_name


def target_text(target: str, figures: dict) -> str:
    """The target with its "{key}" fields filled from the figures; "" where one is missing."""
    try:
        return _FigureLookup().format(target, **figures)
    except KeyError:
        return ""


def lookup(figures: dict, key: str):
    """The value at a dotted key ("circle_route.failures"); KeyError where it is missing."""
    value = figures
    for part in key.split("."):
        if not isinstance(value, dict) or part not in value:
            raise KeyError(key)
        value = value[part]
    return value


def leaves(figures: dict, prefix: str = "") -> list[str]:
    """Every dotted key of the figures down to values that are not dicts (or empty dicts)."""
    out = []
    for key, value in figures.items():
        path = prefix + key
        out += leaves(value, path + ".") if isinstance(value, dict) and value else [path]
    return out


def _under(leaf: str, key: str) -> bool:
    return leaf == key or leaf.startswith(key + ".")


def figure_text(fig: Figure, value, target: str) -> str:
    """"words value unit (target)"."""
    return f"{fig.words} {format_value(value, fig.spec, fig.unit)}" + (f" ({target})" if target else "")


def figure_items(benchmark: str, figures: dict, targets: dict | None = None) -> list[str]:
    """The figures of one row as text, in the order of figure_formats, then every figure it does
    not know (under its key) so that none is lost; hidden keys left out."""
    targets = targets or {}
    known = figure_formats.FIGURES.get(benchmark, [])
    covered = set(figure_formats.HIDDEN.get(benchmark, ()))
    items = []
    for fig in known:
        try:
            value = lookup(figures, fig.key)
        except KeyError:
            continue
        covered.add(fig.key)
        items.append(figure_text(fig, value, target_text(targets.get(fig.key, fig.target), figures)))
    for leaf in leaves(figures):
        if not any(_under(leaf, key) for key in covered):
            fig = Figure(leaf, leaf)
            items.append(figure_text(fig, lookup(figures, leaf), targets.get(leaf, "")))
    return items


# --- the page ----------------------------------------------------------------------------------

def _cell(text: str) -> str:
    """Text safe in a Markdown table cell."""
    return text.replace("|", "\\|").replace("\n", " ")


def figures_cell(row: dict) -> str:
    """The row's figures with targets, then its remarks."""
    text = ", ".join(figure_items(row["benchmark"], row["figures"], row.get("targets")))
    if row["benchmark"] == "kpi_bench":
        text += ("; " if text else "") + "the KPIs in the table below"
    remarks = row.get("remarks")
    return text + (f". {remarks}" if remarks else "")


def measured_cell(row: dict) -> str:
    """Date, commit (where it came from, whether the tree had changes) and machine."""
    commit = row.get("commit") or "unknown commit"
    notes = []
    if row.get("commit_source") == "docs":
        notes.append("from the hand-written page" + (f": {row['commit_note']}" if row.get("commit_note") else ""))
    if row.get("dirty"):
        notes.append("with uncommitted changes")
    commit += f" ({'; '.join(notes)})" if notes else ""
    return ", ".join(str(part) for part in (row.get("date", "undated"), commit, row.get("machine")) if part)


def figures_table(rows: list[dict]) -> str:
    """The table of every command's newest row."""
    lines = ["| benchmark | command | figures (target) | measured |", "|---|---|---|---|"]
    for row in current_rows(rows):
        label = row.get("label") or TITLES.get(row["benchmark"], row["benchmark"])
        lines.append(f"| {_cell(label)} | `{_cell(row['command'])}` | {_cell(figures_cell(row))} "
                     f"| {_cell(measured_cell(row))} |")
    return "\n".join(lines)


#: The course's KPIs: (number, what is timed, kpi_bench's key, blocks its scenes hold per scene).
KPIS = (("1-1", "time to detect one block: the client's first /vision call on a scene of one block",
         "kpi_1_1_detect_one_block", None),
        ("1-2", "time to move it from the moment it is identified: to the end of its path in its slot",
         "kpi_1_2_move_one_block", ("scenes_one_block", 1)),
        ("2-1", "time to move one block of each class: the client's episode, the strip checked",
         "kpi_2_1_move_one_of_each_class", ("scenes_each_class", EACH_CLASS_BLOCKS)))
NOT_BUILT = (("3-1", "the third assignment's KPI"),)
#: The fourth assignment's line: a structure built, from the newest `e2e_bench --design` row.
BUILD_KPI = ("-", "the fourth assignment: the time to build a structure (the client's build, means)")


def _seconds(times: dict, which: str) -> str:
    value = times.get(which)
    return "n/a" if value is None else f"{value:.3g} s"


def _placed(kpi: dict, figures: dict, count) -> str:
    """"n of N" blocks in their slots, from the KPI's success share and its scenes' blocks."""
    if count is None or kpi.get("success") is None:
        return "-"
    scenes_key, per_scene = count
    total = figures.get(scenes_key, 0) * per_scene
    return f"{round(kpi['success'] * total)} of {total}"


def build_kpi_line(row: dict | None) -> str:
    """The fourth assignment's line of the KPI table, from an e2e_bench --design row (None: not
    measured yet)."""
    number, words = BUILD_KPI
    if row is None:
        return f"| {number} | {words} | not measured yet | | | | |"
    f = row["figures"]
    return (f"| {number} | {words}: {f['design']} | {f['sim_s_per_scene']:.3g} s (mean) | | "
            f"{f['wall_s_per_scene']:.3g} s (mean) | | {f['built']} of {f['scenes']} built as designed |")


def kpi_table(row: dict | None, build_row: dict | None = None) -> str:
    """The course's KPIs, simulated and wall seconds apart, median and worst, from kpi_bench's
    row, and the fourth assignment's from the newest build row; the KPIs of the assignments not
    built yet say so."""
    if row is None:
        return "kpi_bench has no row in the results file yet."
    figures = row["figures"]
    lines = ["| KPI | what is timed | simulated, median | simulated, worst | wall, median | wall, worst "
             "| blocks in their slots |", "|---|---|---|---|---|---|---|"]
    for number, words, key, count in KPIS:
        kpi = figures.get(key, {})
        sim, wall = kpi.get("sim_s", {}), kpi.get("wall_s", {})
        lines.append(f"| {number} | {words} | {_seconds(sim, 'median')} | {_seconds(sim, 'worst')} "
                     f"| {_seconds(wall, 'median')} | {_seconds(wall, 'worst')} | {_placed(kpi, figures, count)} |")
    for number, words in NOT_BUILT:
        lines.append(f"| {number} | {words} | not built yet | | | | |")
    lines.append(build_kpi_line(build_row))
    lines.append("")
    lines.append(f"From `{_cell(row['command'])}`, measured {measured_cell(row)}.")
    return "\n".join(lines)


def render(rows: list[dict], template: str) -> str:
    """The page: the template with its {{figures}} and {{kpis}} filled."""
    return (template.replace("{{figures}}", figures_table(rows))
            .replace("{{kpis}}", kpi_table(newest_of(rows, "kpi_bench"), newest_build(rows))))


def newest_build(rows: list[dict]) -> dict | None:
    """The newest e2e_bench row that built the castle (the assignment's example), else the newest
    that built any structure (--design); None if there is none."""
    builds = [r for r in rows if r["benchmark"] == "e2e_bench" and "design" in r["figures"]]
    castles = [r for r in builds if r["figures"]["design"] == "castle"]
    return (castles or builds or [None])[-1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--results", type=Path, default=record.RESULTS, help="the results file (JSON lines)")
    p.add_argument("--out", type=Path, default=DOC, help="the page to write")
    p.add_argument("--check", action="store_true", help="write nothing; exit status 1 if the page differs")
    args = p.parse_args(argv)
    try:
        page = render(record.read_rows(args.results), TEMPLATE.read_text(encoding="utf-8"))
    except ValueError as exc:
        p.error(str(exc))
    if args.check:
        same = args.out.exists() and args.out.read_text(encoding="utf-8") == page
        print(f"{args.out}: as {args.results} renders it" if same
              else f"{args.out}: not what {args.results} renders; run {REGENERATE}")
        return 0 if same else 1
    args.out.write_text(page, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
