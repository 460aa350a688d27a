"""python -m ur5_block_sorter.design FILE: the design's blocks in build order with their world
poses, or why the design is refused (exit status 1). FILE may name a shipped design ('castle')."""
from __future__ import annotations

import argparse
import math
import sys

from ur5_block_sorter.design import DesignError, bill_of_materials, build_order, design_path, load_design


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ur5_block_sorter.design", description=__doc__.splitlines()[0])
    ap.add_argument("design", help="a design file, or the name of a shipped design (castle, wall, staircase)")
    args = ap.parse_args(argv)
    try:
        design = load_design(design_path(args.design))
        order = build_order(design)
    except DesignError as e:
        print(f"refused: {e}", file=sys.stderr)
        return 1
    bill = ", ".join(f"{n} x {c}" for c, n in sorted(bill_of_materials(design).items()))
    print(f"design {design.name!r}: {len(order)} blocks, {max(b.top_level for b in order)} height units; {bill}")
    print(f"{'step':>4}  {'id':<16} {'class':<20} {'x (m)':>7} {'y (m)':>7} {'z (m)':>7} {'yaw':>5} "
          f"{'grasp':>5}  {'level':>5}  rests on")
    for k, b in enumerate(order, 1):
        x, y, z = b.centre_m
        print(f"{k:>4}  {b.id:<16} {b.class_name:<20} {x:7.4f} {y:7.4f} {z:7.4f} {math.degrees(b.yaw_rad):5.0f} "
              f"{math.degrees(b.grasp_yaw_rad):5.0f}  {b.level:>5}  {', '.join(b.supports) or 'table'}")
    print("world frame, body centres; yaw and grasp yaw in degrees about world z")
    return 0


if __name__ == "__main__":
    sys.exit(main())
