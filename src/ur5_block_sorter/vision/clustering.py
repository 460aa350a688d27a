"""DBSCAN (scikit-learn) of world points into one cluster per block, in the table plane.

Points are clustered on their world (x, y) only: every point of a block (side faces in the slice,
top face, studs) projects into its footprint, and blocks are spawned with gaps >= 1 cm.
`eps_m` must exceed the spacing of neighbouring points on a face seen at a grazing angle
(SPEC.md: a 31 mm edge along world x spans only 4 px at the far table edge at 1280 x 720, i.e.
about 8 mm per pixel), and stay below the gap between blocks: 9 mm by default.
Clusters with fewer than `min_points` points (stray points, slivers of a hidden face) are dropped.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sklearn.cluster import DBSCAN


@dataclass(frozen=True)
class ClusterConfig:
    """DBSCAN radius (metres, world xy), its core-point count, and the smallest cluster kept."""

    eps_m: float = 0.009
    min_samples: int = 4
    min_points: int = 15
    cell_m: float = 0.003  # points are binned in cells this size before DBSCAN (speed); 0 = off
    min_cells: int = 3     # DBSCAN's core count on the cells (a face seen edge-on is a line of cells)


def _grid_dbscan(xy: np.ndarray, config: ClusterConfig) -> np.ndarray:
    """DBSCAN labels of the points, computed on the occupied cells of a `cell_m` grid (each cell
    at its points' mean; a cell is a core with `min_cells` occupied cells within eps), then
    handed back to the points. With cells 3x smaller than eps this changes the neighbourhoods by
    at most a cell's diagonal and makes the clustering 5-10x faster on the 5-10 thousand points
    of a scene (sklearn's per-sample weights run a Python loop, so cells are not weighted)."""
    if config.cell_m <= 0:
        return DBSCAN(eps=config.eps_m, min_samples=config.min_samples).fit_predict(xy)
    cells = np.floor(xy / config.cell_m).astype(np.int64)
    # one int64 key per cell, ordered as the (x, y) pairs are (x first): np.unique of 1-D keys
    # is ~50x faster than of rows (axis=0), and the cells come in the same order
    cy = cells[:, 1] - cells[:, 1].min()
    keys = cells[:, 0] * (int(cy.max()) + 1) + cy
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    centres = np.stack([np.bincount(inverse, xy[:, 0], counts.size),
                        np.bincount(inverse, xy[:, 1], counts.size)], axis=1) / counts[:, None]
    cell_labels = DBSCAN(eps=config.eps_m, min_samples=config.min_cells,
                         algorithm="kd_tree").fit_predict(centres)
    return cell_labels[inverse]


def cluster_xy(points: np.ndarray, config: ClusterConfig = ClusterConfig()) -> list[np.ndarray]:
    """Index arrays into `points` (N, >=2; world x, y first), one per cluster, largest first."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] < 2:
        raise ValueError(f"points must be (N, 2) or (N, 3), got shape {pts.shape}")
    if len(pts) < config.min_points:
        return []
    labels = _grid_dbscan(pts[:, :2], config)
    clusters = [np.flatnonzero(labels == k) for k in range(labels.max() + 1)]
    clusters = [c for c in clusters if c.size >= config.min_points]
    clusters.sort(key=lambda c: -c.size)
    return clusters
