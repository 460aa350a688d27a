"""docs/benchmarks.md is written from bench/results.jsonl (bench/write_benchmarks.py), every
benchmark has a row there, and a benchmark's --record appends the row it says."""
from __future__ import annotations

import copy
import datetime
import json
import re
import subprocess
import sys

import pytest

from ur5_block_sorter import paths

ROOT = paths.repo_root()
BENCH = ROOT / "bench"
sys.path.insert(0, str(BENCH))

import record  # noqa: E402
import write_benchmarks  # noqa: E402


def _benchmark_scripts() -> list[str]:
    """The benchmarks of bench/: the scripts that take --seed (the helpers take none)."""
    return sorted(p.stem for p in BENCH.glob("*.py") if '"--seed"' in p.read_text())


def _page(rows: list[dict]) -> str:
    return write_benchmarks.render(rows, write_benchmarks.TEMPLATE.read_text(encoding="utf-8"))


def test_the_page_is_what_the_results_file_renders():
    page = _page(record.read_rows(record.RESULTS))
    assert write_benchmarks.DOC.read_text(encoding="utf-8") == page, (
        "docs/benchmarks.md is not what bench/results.jsonl renders: edit bench/results.jsonl or "
        f"bench/benchmarks_template.md, not the page, and run `{write_benchmarks.REGENERATE}`")


def test_a_changed_figure_changes_the_page():
    rows = record.read_rows(record.RESULTS)
    changed = copy.deepcopy(rows)
    motion = [r for r in changed if r["benchmark"] == "motion_bench"][-1]     # the newest, the one shown
    motion["figures"]["plan_ms_median"] = 123.4
    page = _page(changed)
    assert page != _page(rows) and "plan, median 123.4 ms (<= 5)" in page


def test_every_benchmark_has_a_row_and_the_record_option():
    scripts = _benchmark_scripts()
    assert len(scripts) >= 7
    recorded = {row["benchmark"] for row in record.read_rows(record.RESULTS)}
    assert [s for s in scripts if s not in recorded] == []
    assert [s for s in scripts if "record.add_option(" not in (BENCH / f"{s}.py").read_text()] == []
    assert [s for s in scripts if s not in write_benchmarks.TITLES] == []


def test_every_row_has_its_provenance():
    for number, row in enumerate(record.read_rows(record.RESULTS), 1):
        assert row["command"].startswith(f"python bench/{row['benchmark']}.py"), number
        assert re.fullmatch(r"\d{4}-\d{2}-\d{2}", row["date"]), number
        assert re.fullmatch(r"[0-9a-f]{7,40}", row["commit"]), number
        assert row["machine"] and isinstance(row["figures"], dict) and row["figures"], number
        assert "--record" not in row["command"], number


def test_the_kpi_table_has_median_and_worst_simulated_and_wall_time():
    page = write_benchmarks.DOC.read_text(encoding="utf-8")
    assert "| KPI | what is timed | simulated, median | simulated, worst | wall, median | wall, worst |" in page
    for kpi in ("| 1-1 |", "| 1-2 |", "| 2-1 |", "| 3-1 |"):
        assert kpi in page


def test_a_figure_without_words_is_still_shown_under_its_key():
    items = write_benchmarks.figure_items("motion_bench", {"plan_ms_median": 2.0, "new_figure": 1.5,
                                                            "nested": {"inner_s": 0.25}, "seed": 4})
    assert items == ["plan, median 2.0 ms (<= 5)", "new_figure 1.5", "nested.inner_s 0.25"]


def test_a_row_target_wins_and_a_new_run_keeps_its_command_label_and_targets():
    old = {"benchmark": "e2e_bench", "command": "python bench/e2e_bench.py --scenes 100", "label": "100 scenes",
           "targets": {"success_rate": ">= 0.998"}, "figures": {"success_rate": 0.99}}
    new = {"benchmark": "e2e_bench", "command": old["command"], "figures": {"success_rate": 1.0}}
    (row,) = write_benchmarks.current_rows([old, new])
    assert row["label"] == "100 scenes" and row["figures"] == {"success_rate": 1.0}
    assert write_benchmarks.figures_cell(row) == "success 1.0 (>= 0.998)"


def test_check_fails_on_a_page_edited_by_hand(tmp_path):
    page = tmp_path / "benchmarks.md"
    shown = write_benchmarks.DOC.read_text(encoding="utf-8")
    edited = shown.replace("| motion |", "| motion, edited |", 1)
    assert edited != shown
    page.write_text(edited)
    assert write_benchmarks.main(["--out", str(page), "--check"]) == 1
    assert write_benchmarks.main(["--out", str(page)]) == 0
    assert write_benchmarks.main(["--out", str(page), "--check"]) == 0


def test_the_record_helper_writes_a_row_that_reads_back(tmp_path):
    results = tmp_path / "results.jsonl"
    argv = ["--seed", "3", "--record", str(results), "--n", "5", f"--record={results}"]
    recording = record.begin(BENCH / "motion_bench.py", results, argv)
    figures = {"plan_ms_median": 2.5, "nested": {"a": [1, 2]}}
    recording.write(figures)
    recording.write({"plan_ms_median": 2.6})
    first, second = record.read_rows(results)
    assert first["benchmark"] == "motion_bench"
    assert first["command"] == "python bench/motion_bench.py --seed 3 --n 5"
    assert first["date"] == datetime.datetime.now(datetime.timezone.utc).date().isoformat()
    assert re.fullmatch(r"[0-9a-f]{7,40}", first["commit"])
    assert first.get("dirty", True) is True            # present only when the tree had changes
    assert "cores" in first["machine"]
    assert first["figures"] == figures and second["figures"] == {"plan_ms_median": 2.6}
    assert list(first)[:3] == ["benchmark", "command", "date"] and list(first)[-1] == "figures"


def test_the_record_helper_refuses_a_missing_folder_before_the_run(tmp_path):
    with pytest.raises(SystemExit, match="does not exist"):
        record.begin("motion_bench.py", tmp_path / "no" / "results.jsonl", [])
    assert record.begin("motion_bench.py", None, []) is None


def test_a_bad_line_is_named(tmp_path):
    results = tmp_path / "results.jsonl"
    results.write_text('{"benchmark": "x", "command": "c", "figures": {}}\n\n{"benchmark": "x"}\n')
    with pytest.raises(ValueError, match=r"results.jsonl:3: a row without command, figures"):
        record.read_rows(results)


def test_a_benchmark_prints_its_last_line_and_records_the_same_figures(tmp_path):
    """motion_bench on three poses (a second): the printed last line is the recorded row's figures."""
    results = tmp_path / "results.jsonl"
    done = subprocess.run([sys.executable, str(BENCH / "motion_bench.py"), "--seed", "0", "--n", "3",
                           "--record", str(results)], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    (row,) = record.read_rows(results)
    assert json.loads(done.stdout.splitlines()[-1]) == row["figures"]
    assert done.stdout.splitlines()[-1] == json.dumps(row["figures"])
    assert row["command"] == "python bench/motion_bench.py --seed 0 --n 3"
