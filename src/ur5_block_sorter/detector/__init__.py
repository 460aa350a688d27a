"""A compact YOLOv8-style block detector in torch alone (see models/detector/MODEL_CARD.md).

    from ur5_block_sorter.detector import Detector, Detection
    dets = Detector().predict(image_rgb)   # full camera image -> list[Detection], best first
"""
from ur5_block_sorter.detector.inference import DEFAULT_WEIGHTS, Detection, Detector

__all__ = ["DEFAULT_WEIGHTS", "Detection", "Detector"]
