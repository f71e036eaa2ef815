"""Explored area: which free cells of the map the LiDAR has seen during an episode.

A cell counts as seen when a beam passes through it on its way from the sensor to its hit
(or to its maximum range). The paper uses episode steps as a stand-in for explored area; the
kit measures the area itself.
"""

from __future__ import annotations

import numpy as np

from explore_kit.world.maps import OccupancyMap, grid_to_cell


class CoverageGrid:
    """The seen free cells of one map, updated from one scan at a time.

    `angles_rad` are the beam directions relative to the heading, `max_range_m` the LiDAR
    range. Each beam is sampled every half cell [cells] from a quarter cell out, and at its
    hit: every cell it runs through for half a cell or more is marked, and its hit's cell; a
    cell whose corner it only clips may be missed.
    """

    def __init__(self, occ_map: OccupancyMap, angles_rad: np.ndarray, max_range_m: float):
        self.map = occ_map
        rows, cols = occ_map.shape
        self.free = ~occ_map.occupied
        self.n_free = int(self.free.sum())
        self.max_range_m = float(max_range_m)
        self._cos = np.cos(angles_rad)
        self._sin = np.sin(angles_rad)
        # Sample distances along a beam, in cells: every half cell up to the maximum range.
        half_cell = 0.5
        range_cells = max_range_m / occ_map.resolution_m
        self._samples = np.arange(half_cell / 2, range_cells, half_cell, dtype=np.float32)
        self._seen_flat = np.zeros(rows * cols, dtype=bool)
        self._free_flat = self.free.ravel()
        self.n_seen = 0
        """Free cells seen so far."""

    def reset(self) -> None:
        """Forget everything seen (a new episode)."""
        self._seen_flat[:] = False
        self.n_seen = 0

    def update(self, pose: tuple[float, float, float], ranges: np.ndarray) -> float:
        """Mark the cells the scan `ranges` (fractions of max range) saw from `pose`.

        Returns the explored fraction of the map's free cells, in [0, 1].
        """
        row, col = self._sample_cells(pose, ranges)
        rows, cols = self.map.shape
        # A beam leaves the grid only onto the wall frame around it (`sim.build_walls`): its
        # hit lies on the grid's edge, a rounding error outside at most, in the edge cell.
        index = np.clip(row, 0, rows - 1) * cols + np.clip(col, 0, cols - 1)
        self._seen_flat[index.ravel()] = True
        self.n_seen = int(np.count_nonzero(self._seen_flat & self._free_flat))
        return self.fraction

    def _sample_cells(self, pose, ranges: np.ndarray):
        """(row, col) int (n_beams, samples), unclipped: the cell of every sample of the scan.

        The beam fan is rotated by the heading in float32 grid units [cells], not built with
        `sim.beam_endpoints`: a hit on a cell's edge falls in one cell or the next by a
        rounding error, and the reference results were measured with this arithmetic.
        """
        x, y, heading = pose
        res = self.map.resolution_m
        # Beam directions in the world frame: rotate the fixed beam fan by the heading.
        c, s = np.cos(heading), np.sin(heading)
        dir_x = (self._cos * c - self._sin * s).astype(np.float32)[:, None]
        dir_y = (self._sin * c + self._cos * s).astype(np.float32)[:, None]
        # Samples past a beam's hit are pulled back onto the hit point.
        reach = np.minimum(self._samples[None, :], ranges[:, None] * (self.max_range_m / res))
        u = (x - self.map.origin_m[0]) / res + dir_x * reach
        v = (y - self.map.origin_m[1]) / res + dir_y * reach
        return grid_to_cell(u, v, self.map.shape[0])

    @property
    def fraction(self) -> float:
        """Explored fraction of the map's free cells, in [0, 1]."""
        return self.n_seen / self.n_free

    @property
    def area_m2(self) -> float:
        """Explored free area [m²]."""
        return self.n_seen * self.map.resolution_m**2

    @property
    def explored(self) -> np.ndarray:
        """bool (rows, cols): free cells seen so far."""
        return (self._seen_flat & self._free_flat).reshape(self.map.shape)
