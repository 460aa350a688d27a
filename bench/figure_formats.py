"""How docs/benchmarks.md shows each benchmark's figures: per benchmark, the figures in the order
shown, each with its words, unit, number format and default target; the keys left off the page
(paths, per-class tables, long lists: bench/results.jsonl keeps them).

A key is a figure of the JSON object a benchmark prints, or a dotted path into it
("circle_route.failures"); a figure neither listed nor hidden is still shown, under its key, so a
new figure appears on the page before it has words here. A target is text: "<= 5", or a format
over the row's figures ("<= {joint_speed_limit}"), left out where those figures are missing.
A row's own "targets" in the results file win over these.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Union

#: A number format: a format spec ("{:.2f}") or a function of the value.
Spec = Union[str, Callable[[float], str]]


def share(value: float) -> str:
    """A share in 0..1, up to 5 significant digits, with its decimal point: 1.0, 0.99875."""
    text = f"{value:.5g}"
    return text if "." in text or "e" in text else text + ".0"


def percent(value: float) -> str:
    """A share in 0..1 as a percentage with one decimal: 0.052 -> "5.2 %"."""
    return f"{100 * value:.1f} %"


def plain(value: float) -> str:
    """A number without trailing noise: integers as integers, floats to 6 significant digits."""
    return str(value) if isinstance(value, int) else f"{value:.6g}"


@dataclass(frozen=True)
class Figure:
    """One figure on the page: its key in the figures, words, unit and format, default target."""
    key: str
    words: str
    unit: str = ""
    spec: Spec = plain
    target: str = ""


FIGURES: dict[str, list[Figure]] = {
    "motion_bench": [
        Figure("plan_ms_median", "plan, median", "ms", "{:.1f}", "<= 5"),
        Figure("step_us", "CLIK step", "us", "{:.2f}"),
        Figure("max_pos_err_mm", "tracking error, position", "mm", "{:.3f}", "<= 2"),
        Figure("max_rot_err_deg", "orientation", "deg", "{:.3f}", "<= 1"),
        Figure("max_joint_speed", "joint speed at most, over all plans", "rad/s", "{:.2f}", "<= {joint_speed_limit}"),
        Figure("max_joint_accel", "joint accelerations at most, per joint", "rad/s^2", "{:.1f}",
               "<= {joint_accel_limit}"),
        Figure("plan_duration_s_median", "plan duration, median", "s", "{:.2f}", "<= 4.0"),
        Figure("plan_duration_s_p95", "p95", "s", "{:.2f}"),
        Figure("plan_duration_s_max", "max", "s", "{:.2f}"),
        Figure("travel_wrist_radius_min_m", "smallest wrist radius while travelling", "m", "{:.3f}"),
        Figure("circle_route.plan_duration_s_median", "the circle route alone (circle_route): plan duration, median",
               "s", "{:.2f}"),
        Figure("circle_route.travel_wrist_radius_min_m", "its smallest wrist radius", "m", "{:.3f}"),
        Figure("circle_route.failures", "its failures"),
        Figure("n_poses", "block poses"),
        Figure("failures", "failures"),
        Figure("failure_reasons", "by cause"),
        Figure("failures_without_collision_checks", "failures without the wall and strip checks"),
    ],
    "sim_bench": [
        Figure("real_time_factor", "real-time factor of sim_node at its defaults", "", "{:.1f}", ">= 3"),
        Figure("camera_ms_median", "camera frame at 1280x720 while the arm moves, median", "ms", "{:.0f}", "<= 250"),
        Figure("camera_static_scene_ms_median", "for a still scene", "ms", "{:.0f}"),
        Figure("step_us", "physics step", "us", "{:.0f}"),
        Figure("node_camera_hz_sim", "camera rate", "Hz of simulated time", "{:.2f}"),
        Figure("renderer", "renderer"),
    ],
    "detector_eval": [
        Figure("map50", "mAP50", "", "{:.3f}", ">= 0.98"),
        Figure("map50_95", "mAP50-95 by YOLOv8's validation protocol", "", "{:.3f}", ">= 0.90"),
        Figure("class_accuracy", "class accuracy with the box classifier", "", "{:.3f}", ">= 0.99"),
        Figure("class_accuracy_first_stage", "with the network alone", "", "{:.3f}"),
        Figure("recall_at_065", "recall at confidence 0.65", "", "{:.2f}"),
        Figure("infer_ms_median", "one frame, median", "ms", "{:.1f}", "<= 40"),
        Figure("threads", "torch threads"),
        Figure("map50_one_class_per_place", "mAP50 of predict(), one class per place", "", "{:.3f}"),
        Figure("map50_95_one_class_per_place", "its mAP50-95", "", "{:.3f}"),
        Figure("images", "images"),
        Figure("boxes", "true boxes"),
    ],
    "vision_bench": [
        Figure("center_err_mm_median", "footprint fit: centre error, median", "mm", "{:.2f}", "<= 1"),
        Figure("center_err_mm_p95", "p95", "mm", "{:.2f}", "<= 3"),
        Figure("yaw_err_deg_median", "yaw error, median", "deg", "{:.2f}", "<= 1"),
        Figure("yaw_err_deg_p95", "p95", "deg", "{:.2f}", "<= 3"),
        Figure("class_accuracy", "class accuracy", "", share, ">= 0.99"),
        Figure("first_round_recall", "first-round recall", "", share, ">= 0.9"),
        Figure("false_positives", "false positives"),
        Figure("unsure_share", "returned blocks not sure", "", percent),
        Figure("possible_covers_true", "true class among the possible ones", "", share),
        Figure("wrong_and_sure", "wrong_and_sure"),
        Figure("latency_ms_median", "latency, median", "ms", "{:.0f}", "<= 200"),
        Figure("methods.fit.pipeline_ms_median", "pipeline", "ms", "{:.0f}"),
        Figure("methods.fit.cloud_cpu_ms_median", "of it the cloud's CPU time", "ms", "{:.0f}"),
        Figure("noise_m", "depth noise", "m", "{:.3f}"),
        Figure("scenes", "scenes"),
        Figure("blocks", "blocks a scene"),
    ],
    "e2e_bench": [
        Figure("success_rate", "success", "", share, ">= 0.99"),
        Figure("blocks", "blocks"),
        Figure("wrong_slot", "wrong_slot"),
        Figure("unreachable", "unreachable"),
        Figure("rejected", "rejected"),
        Figure("knocks_per_block", "knocks per block", "", "{:.4g}"),
        Figure("set_again_per_block", "settings again per block", "", "{:.4g}"),
        Figure("camera_agrees", "camera_agrees", "", share),
        Figure("looks_again_per_block", "looks again per block", "", "{:.3f}"),
        Figure("sim_s_per_block", "simulation per block", "s", "{:.2f}"),
        Figure("sim_s_per_block_no_look", "over the scenes without a look again", "s", "{:.2f}"),
        Figure("scenes_without_look", "scenes without a look again"),
        Figure("vision_rounds_per_block", "vision rounds per block", "", "{:.2f}"),
        Figure("wall_s_per_block", "wall time per block", "s", "{:.2f}"),
        Figure("real_time_factor", "real-time factor", "", "{:.1f}"),
        Figure("peak_rss_mb", "peak RSS of all nodes", "MB", "{:.0f}"),
        Figure("client_startup_sim_s_mean", "client start-up, mean", "s", "{:.1f}"),
        Figure("load", "busy processes beside the episodes"),
        Figure("scenes", "scenes"),
        Figure("failures", "episodes without a report"),
        Figure("poses", "scene poses"),
        Figure("start_faces", "blocks at the start by the face they rest on"),
        Figure("success_by_start_face", "success by that face"),
        # --design: a structure built in each scene
        Figure("design", "design"),
        Figure("built_rate", "structures built as designed", "", share, ">= 0.9"),
        Figure("built", "built"),
        Figure("blocks_as_designed", "blocks within 3 mm and 3 deg", "", share),
        Figure("off_mm_median", "median distance from the design pose", "mm", "{:.2f}"),
        Figure("off_mm_max_built", "worst block of the built structures", "mm", "{:.2f}"),
        Figure("yaw_off_deg_max_built", "their worst yaw", "deg", "{:.2f}"),
        Figure("sim_s_per_scene", "simulation per structure", "s", "{:.1f}"),
        Figure("wall_s_per_scene", "wall time per structure", "s", "{:.1f}"),
        Figure("vision_rounds_per_scene", "vision rounds per structure", "", "{:.1f}"),
        Figure("client_finished", "builds the client finished"),
        Figure("knocks", "knocks"),
        Figure("distractors", "distractors"),
    ],
    "kpi_bench": [
        Figure("scenes_one_block", "scenes of one block"),
        Figure("scenes_each_class", "scenes of one block of each class"),
    ],
    "fuzz_bench": [
        Figure("requests", "requests"),
        Figure("bad_commands", "bad joint commands"),
        Figure("burst", "concurrent plans in the burst"),
        Figure("hung", "hung"),
        Figure("bad_accepted", "bad accepted"),
        Figure("valid_refused", "valid refused"),
        Figure("node_deaths", "node deaths"),
        Figure("burst_lost", "burst lost"),
        Figure("messages_without_reason", "messages without a reason"),
        Figure("messages_too_long", "messages too long"),
        Figure("unhealthy_phases", "unhealthy phases"),
        Figure("p99_answer_s", "p99 answer", "s", "{:.2f}", "< 5"),
        Figure("arm_moved_by_bad_commands_rad", "arm moved by bad commands", "rad", "{:.4g}"),
        Figure("rss_growth_mb", "memory growth from a baseline after one healthy round", "MB", "{:+.1f}",
               "<= +200 each"),
        Figure("answered", "answered"),
        Figure("refused", "refused"),
        Figure("served", "served"),
    ],
    "viz_bench": [
        Figure("markers_after_answer_ms_median", "vision/markers after its /vision answer, median", "ms",
               "{:+.1f}"),
        Figure("markers_after_answer_ms_max", "at most", "ms", "{:+.1f}", "<= 50"),
        Figure("markers_per_answer", "markers an answer"),
        Figure("tool_path_after_answer_ms_median", "movement/tool_path after its plan's answer, median", "ms",
               "{:+.1f}"),
        Figure("tool_path_after_answer_ms_max", "at most", "ms", "{:+.1f}"),
        Figure("vision_latency_ms_median_markers", "vision latency, median, markers on", "ms", "{:.0f}"),
        Figure("vision_latency_ms_median_quiet", "markers off", "ms", "{:.0f}"),
        Figure("latency_change_ms", "change, median of the per-scene differences", "ms", "{:+.1f}"),
        Figure("latency_change_iqr_ms", "their interquartile range", "ms", "{:.0f}"),
        Figure("missing", "messages that did not come"),
    ],
}

#: Keys (and the subtrees under them) left off the page: settings the command already shows,
#: paths of this machine, per-class tables and long lists.
HIDDEN: dict[str, tuple[str, ...]] = {
    "motion_bench": ("seed", "joint_speed_limit", "joint_accel_limit"),
    "sim_bench": ("seed", "block_meshes", "node_cost_report", "node_sim_s", "node_wall_s",
                  "node_clouds_received", "node_commands_sent"),
    "detector_eval": ("seed", "block_meshes", "weights", "classifier", "ap50_per_class", "ap50_95_per_class"),
    "vision_bench": ("seed", "block_meshes", "method", "source", "detector", "methods"),
    "e2e_bench": ("block_meshes", "knocks_first", "client_stops"),
    # the KPIs have a table of their own
    "kpi_bench": ("seed", "kpi_1_1_detect_one_block", "kpi_1_2_move_one_block", "kpi_2_1_move_one_of_each_class"),
    "fuzz_bench": ("seed", "examples", "max_rss_mb"),
    "viz_bench": ("seed", "scenes", "blocks"),
}
