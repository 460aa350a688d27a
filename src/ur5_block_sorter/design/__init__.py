"""Structures to build from a design file (docs/designs.md): the format (format), loading and
checking it (loader), the blocks on the structure's grid (structure), the gripper's clearance
(clearance), the build order (order), the bill of materials (bill) and the table area the
structure covers (site). No ROS, no simulation."""
from ur5_block_sorter.design.bill import bill_of_materials
from ur5_block_sorter.design.format import Design, DesignBlock, DesignError, PlacedBlock, StandsAt
from ur5_block_sorter.design.loader import check_materials, load_design
from ur5_block_sorter.design.order import MAX_PAD_TILT_ON_BLOCKS_RAD, RELEASE_ABOVE_BLOCKS_M, build_order
from ur5_block_sorter.design.paths import design_path, shipped_designs
from ur5_block_sorter.design.site import site_rectangle_m

__all__ = ["MAX_PAD_TILT_ON_BLOCKS_RAD", "RELEASE_ABOVE_BLOCKS_M", "Design", "DesignBlock", "DesignError", "PlacedBlock", "StandsAt", "bill_of_materials",
           "build_order", "check_materials", "design_path", "load_design", "shipped_designs",
           "site_rectangle_m"]
