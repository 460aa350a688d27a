#!/usr/bin/env python3
"""detector_eval: the shipped detector on freshly rendered scenes.

    python bench/detector_eval.py --seed 1 --images 100 [--weights PATH] [--classifier PATH | --no-classifier]

Scene i has seed S * 100000 + i (S in 0..9, i < 100000: never a data set seed, which start at
1,000,000), 1 to 11 random blocks, the default spawner (as an episode starts), randomised light
and camera jitter, rendered at 1280 x 720. Ground truth: the boxes of the visible pixels of the
blocks that are not mostly hidden (the data set's rule). Predictions: Detector.predict on the
full image (boxes in full-image pixels), as the system runs it: the network, then the box
classifier re-reading each box's class (classifier.py), unless --no-classifier.

Figures: COCO-style mAP@0.5 and mAP@0.5:0.95 (101-point interpolation), AP per class, by the
validation protocol of YOLOv8's own tooling, which measured the report's model: every (place,
class) pair above confidence 0.001 is a candidate, class-aware NMS at IoU 0.7, at most 300 boxes
an image (`postprocess_multi_label`); this protocol scores the network's own outputs (the first
stage: the classifier sees only the boxes that survive NMS). Also the mAP of what the system
gets, one class per place
(`Detector.predict`, class-agnostic NMS at IoU 0.6): map50_one_class_per_place and
map50_95_one_class_per_place. Class
accuracy of the detections with confidence >= 0.65 (the report's threshold) matched to a
ground-truth box at IoU >= 0.5 (class-agnostic, best confidence first); recall at that
threshold (class_accuracy; class_accuracy_first_stage: the network's classes alone, same boxes);
median time of one predict() call (crop, network, NMS, classifier) at the default confidence,
timed over the rendered images after the simulation is closed, on one torch thread by default
(as vision_node runs it).
Writes confusion_matrix.png (rows: true class, normalised) and precision_confidence.png to
--out (default bench/out/). Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
import torch  # noqa: E402

import record  # noqa: E402

from ur5_block_sorter.block_classes import CLASS_NAMES  # noqa: E402
from ur5_block_sorter.detector import Detector  # noqa: E402
from ur5_block_sorter.detector.classifier import DEFAULT_CLASSIFIER_WEIGHTS  # noqa: E402
from ur5_block_sorter.detector.inference import image_boxes, postprocess_multi_label  # noqa: E402
from ur5_block_sorter.detector.metrics import REPORT_CONFIDENCE, ClassAccuracy, DetectionEvaluator  # noqa: E402
from ur5_block_sorter.detector.scenes import render_scene  # noqa: E402

CONF_REPORT = REPORT_CONFIDENCE
FIRST_DATASET_SEED = 1_000_000


def bench_seeds(seed: int, images: int) -> list[int]:
    """The scene seeds of a run; ValueError where they could reach the data set's seeds."""
    if seed < 0 or images < 1 or images > 100_000:
        raise ValueError("need --seed >= 0 and 1 <= --images <= 100000")
    seeds = [seed * 100_000 + i for i in range(images)]
    if seeds[-1] >= FIRST_DATASET_SEED:
        raise ValueError(f"--seed {seed} reaches the data set's seeds (>= {FIRST_DATASET_SEED}); use 0..9")
    return seeds


def plot(conf: np.ndarray, pc_thr: np.ndarray, pc_class: np.ndarray, pc_all: np.ndarray, out: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(CLASS_NAMES) + ["background"]
    norm = conf / np.maximum(conf.sum(1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(10, 8.5))
    im = ax.imshow(norm, cmap="Blues", vmin=0, vmax=1)
    for r in range(norm.shape[0]):
        for c in range(norm.shape[1]):
            if norm[r, c] >= 0.005:
                ax.text(c, r, f"{norm[r, c]:.2f}", ha="center", va="center", fontsize=6,
                        color="white" if norm[r, c] > 0.5 else "black")
    ax.set_xticks(range(len(labels)), labels, rotation=90, fontsize=7)
    ax.set_yticks(range(len(labels)), labels, fontsize=7)
    ax.set_xlabel("predicted (background = missed)")
    ax.set_ylabel("true (background = false detection)")
    ax.set_title(f"Confusion matrix at confidence {CONF_REPORT}, IoU 0.5 (rows normalised)")
    fig.colorbar(im)
    fig.tight_layout()
    fig.savefig(out / "confusion_matrix.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 6))
    colours = plt.get_cmap("tab20")
    for c, name in enumerate(CLASS_NAMES):
        ax.plot(pc_thr, pc_class[c], lw=0.8, color=colours(c), label=name)
    ax.plot(pc_thr, pc_all, lw=3, color="blue", label="all classes")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("confidence")
    ax.set_ylabel("precision")
    ax.set_title("Precision-confidence curve (IoU 0.5)")
    ax.legend(fontsize=6, loc="lower right")
    fig.tight_layout()
    fig.savefig(out / "precision_confidence.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--images", type=int, default=100)
    ap.add_argument("--weights", default=None, help="weights file (default: the shipped weights)")
    ap.add_argument("--classifier", default=str(DEFAULT_CLASSIFIER_WEIGHTS),
                    help="box classifier weights (default: the shipped ones)")
    ap.add_argument("--no-classifier", action="store_true", help="the network alone (first stage)")
    # One thread, as vision_node runs the detector (~detector_threads: the cloud is processed on
    # the other core). Two threads with OpenMP's passive waiting (the package's default, against
    # spinning threads fighting other processes) took 36-55 ms here, one thread 21-28 ms.
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads (1: as vision_node runs it)")
    ap.add_argument("--out", default="bench/out")
    ap.add_argument("--block-meshes", default=None, metavar="DIR",
                    help="render the scenes with these STL block meshes (locosim's layout or flat)")
    record.add_option(ap)
    a = ap.parse_args(argv)
    recording = record.begin(__file__, a.record, sys.argv[1:] if argv is None else argv)
    try:
        seeds = bench_seeds(a.seed, a.images)
    except ValueError as exc:
        ap.error(str(exc))
    torch.set_num_threads(a.threads)
    from ur5_block_sorter.sim import SimConfig, SimWorld

    det = Detector(a.weights, classifier_path=None if a.no_classifier else a.classifier)
    from ur5_block_sorter.sim.block_meshes import MeshError
    try:
        world = SimWorld(SimConfig(image_width=1280, image_height=720, block_meshes=a.block_meshes))
    except MeshError as exc:
        ap.error(f"--block-meshes: {exc}")
    ev = DetectionEvaluator(len(CLASS_NAMES))             # the validation protocol (multi-label)
    ev_deployed = DetectionEvaluator(len(CLASS_NAMES))    # predict(): one class per place
    nc = len(CLASS_NAMES)
    conf = np.zeros((nc + 1, nc + 1), np.int64)
    times: list[float] = []
    images: list[np.ndarray] = []
    accuracy = ClassAccuracy(CONF_REPORT)
    accuracy_first = ClassAccuracy(CONF_REPORT)           # the same boxes, the network's classes
    try:
        for k, s in enumerate(seeds):
            scene = render_scene(world, s)
            gt_b, gt_c = scene.labels.boxes, scene.labels.classes
            dets = det.predict(scene.rgb, conf_threshold=0.001)
            pb = np.array([d.box_xyxy for d in dets]).reshape(-1, 4)
            ps = np.array([d.confidence for d in dets])
            pcl = np.array([CLASS_NAMES.index(d.class_name) for d in dets], int)
            ev_deployed.add(pb, ps, pcl, gt_b, gt_c)
            first = det.predict(scene.rgb, conf_threshold=0.001, refine_classes=False)
            accuracy_first.add(np.array([d.box_xyxy for d in first]).reshape(-1, 4),
                               np.array([d.confidence for d in first]),
                               np.array([CLASS_NAMES.index(d.class_name) for d in first], int), gt_b, gt_c)
            raw_boxes, raw_probs, tf = det.raw_outputs(scene.rgb)
            mb, ms, mc = postprocess_multi_label(raw_boxes, raw_probs)
            ev.add(image_boxes(tf, mb, scene.rgb.shape), ms, mc, gt_b, gt_c)
            images.append(scene.rgb)
            hi = ps >= CONF_REPORT
            pairs = accuracy.add(pb, ps, pcl, gt_b, gt_c)
            hi_cls = pcl[hi]
            matched_gt = set()
            for i, j in pairs:
                conf[gt_c[j], hi_cls[i]] += 1
                matched_gt.add(j)
            for j in range(len(gt_b)):
                if j not in matched_gt:
                    conf[gt_c[j], nc] += 1
            matched_pred = {i for i, _ in pairs}
            for i in range(int(hi.sum())):
                if i not in matched_pred:
                    conf[nc, hi_cls[i]] += 1
            if (k + 1) % 25 == 0:
                print(f"{k + 1}/{len(seeds)} scenes", file=sys.stderr, flush=True)
    finally:
        world.close()
    # Timing apart from rendering: the software renderer's threads would otherwise compete.
    for img in images:
        t0 = time.perf_counter()
        det.predict(img)
        times.append(1000 * (time.perf_counter() - t0))
    summary = ev.summary()
    deployed = ev_deployed.summary()
    thr = np.linspace(0, 1, 101)
    pc_class, pc_all = ev_deployed.precision_confidence(thr)   # of what predict() returns
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(conf, thr, pc_class, pc_all, out)
    for name, ap50, ap5095, n in zip(CLASS_NAMES, summary["ap50_per_class"], summary["ap50_95_per_class"],
                                     summary["n_gt_per_class"]):
        print(f"{name:22s} n {n:4d}  AP50 {ap50 if ap50 is None else round(ap50, 3)}  "
              f"AP50-95 {ap5095 if ap5095 is None else round(ap5095, 3)}")
    result = {
        "map50": round(summary["map50"], 4), "map50_95": round(summary["map50_95"], 4),
        "class_accuracy": round(accuracy.accuracy, 4),
        "class_accuracy_first_stage": round(accuracy_first.accuracy, 4),
        "infer_ms_median": round(float(np.median(times)), 1), "images": len(seeds),
        "map50_one_class_per_place": round(deployed["map50"], 4),
        "map50_95_one_class_per_place": round(deployed["map50_95"], 4),
        "recall_at_065": round(accuracy.recall, 4), "boxes": accuracy.ground_truth, "seed": a.seed,
        "block_meshes": a.block_meshes,
        "threads": a.threads, "weights": str(det.weights_path),
        "classifier": None if det.classifier is None else str(det.classifier.weights_path),
        "ap50_per_class": dict(zip(CLASS_NAMES, summary["ap50_per_class"])),
        "ap50_95_per_class": dict(zip(CLASS_NAMES, summary["ap50_95_per_class"])),
    }
    print(json.dumps(result))
    if recording:
        recording.write(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
