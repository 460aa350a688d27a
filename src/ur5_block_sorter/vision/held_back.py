"""Why vision did not return an object it saw on the table (GetBlocks' object_notes).

A cluster of points that yields no returned block is said in words a user can act on: which of
the report's tests (section 1.3: one detector box, confidence over the threshold, measured
sides that match the class) it failed, or that its top stands at no class's height (a block on
its side, tilted, or resting on another). The client names such objects by position with this
reason when it ends an episode with them on the table. No ROS here.
"""
from __future__ import annotations

from ur5_block_sorter import block_classes


def reason(info, returned: bool, confidence_threshold: float) -> str:
    """Why the cluster `info` (pipeline.ClusterInfo, with its fusion.Candidate) was not
    returned; "" when it was."""
    if returned:
        return ""
    if not any(info.stands_at_height_of(cls) for cls in block_classes.BLOCK_CLASSES):
        return "its top stands at no class's height (a block on its side, tilted or on another)"
    cand = info.candidate
    if cand is None:
        return "it was not measured"
    if cand.link.status == "ambiguous":
        return "its centre lies in detector boxes of different classes"
    if cand.link.status == "no_box" or cand.class_name is None:
        return "no detector box holds it, and its points fit no single class"
    if cand.confidence <= confidence_threshold:
        return (f"the detector reads {cand.class_name} at confidence {cand.confidence:.2f} "
                f"(returned above {confidence_threshold:.2f}) and its points fit no single class")
    if not cand.sides_ok:
        return f"its measured sides do not match {cand.class_name}, the detector's class"
    return "well detected: it waits for a later round (another block was returned alone)"
