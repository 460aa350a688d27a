"""A compact YOLOv8-style block detector in torch alone (see models/detector/MODEL_CARD.md).

    from ur5_block_sorter.detector import Detector, Detection
    dets = Detector().predict(image_rgb)   # full camera image -> list[Detection], best first

Importing this package before torch sets OMP_WAIT_POLICY=PASSIVE (unless set): on the shared
2-core machine, OpenMP threads spinning while they wait made one inference take 1.1 s instead
of 0.09 s (measured under load); sleeping threads cost nothing when the cores are free.
"""
import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from ur5_block_sorter.detector.inference import DEFAULT_WEIGHTS, Detection, Detector  # noqa: E402

__all__ = ["DEFAULT_WEIGHTS", "Detection", "Detector"]
