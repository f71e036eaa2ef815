"""Buffered steps as Rerun columns, for one `rr.send_columns` call per entity and batch.

Only Rerun's public API: archetypes' `.columns(...)`, `rr.TimeColumn`, and component batches
built from Arrow arrays that Rerun itself converted. Rerun converts a batch of line strips or
vectors one row at a time in Python (10-160 us a row), so the rows of a batch are converted
as ONE long row and then cut at the rows' lengths with pyarrow (about 1 us a row).
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import rerun as rr

from explore_kit.show.recording.entities import EXPLORED_VALUE, SCAN_Z_M, TRAJECTORY_KEEP, TRAJECTORY_STRIDE, TRAJECTORY_Z_M


def time_columns(episode: int, steps: np.ndarray, total_steps: np.ndarray) -> list:
    """The three timelines for a batch of rows of one episode."""
    return [
        rr.TimeColumn("episode", sequence=np.full(len(steps), episode, dtype=np.int64)),
        rr.TimeColumn("step", sequence=steps),
        rr.TimeColumn("total_step", sequence=total_steps),
    ]


def robot_columns(poses: np.ndarray):
    """Transform3D per row from (n, 3) poses (x [m], y [m], heading [rad]): a turn about z."""
    n = len(poses)
    translations = np.zeros((n, 3), dtype=np.float32)
    translations[:, :2] = poses[:, :2]
    quaternions = np.zeros((n, 4), dtype=np.float32)  # (x, y, z, w)
    quaternions[:, 2] = np.sin(poses[:, 2] / 2)
    quaternions[:, 3] = np.cos(poses[:, 2] / 2)
    return rr.Transform3D.columns(translation=translations, quaternion=quaternions)


def scan_hits_robot_frame(scans: list, poses: list, ranges: list, lidar) -> tuple[np.ndarray, np.ndarray]:
    """All hits of a batch in the robot frame as one (N, 2) array [m], and the hits per row.

    A row given as None is computed from its ranges and `lidar` (cos and sin of the beam angles,
    max range [m]): a beam hits when its range is below 1 (the maximum), at range * max_range_m
    along its beam angle. A row given as world-frame hits (env.scan_points()) is moved into
    the robot frame with its pose.
    """
    if all(scan is None for scan in scans):  # the usual case (set_lidar): one vectorised pass
        cos_beam, sin_beam, max_range_m = lidar
        dist = np.stack(ranges)
        hit = dist < 1.0
        dist *= np.float32(max_range_m)
        flat = np.flatnonzero(hit)  # 1-D takes: ~5x faster than 2-D fancy indexing
        xy = np.empty((len(flat), 2), dtype=np.float32)
        xy[:, 0] = np.take(dist * cos_beam, flat)
        xy[:, 1] = np.take(dist * sin_beam, flat)
        return xy, hit.sum(axis=1)
    rows = []
    for scan, pose, rng in zip(scans, poses, ranges):
        if scan is None:
            rows.append(scan_hits_robot_frame([None], [pose], [rng], lidar)[0])
        else:  # world -> robot: turn (p - position) by -heading
            x, y, heading = pose
            c, s = np.cos(heading), np.sin(heading)
            dx, dy = scan[:, 0] - x, scan[:, 1] - y
            rows.append(np.stack([c * dx + s * dy, c * dy - s * dx], axis=1))
    counts = np.fromiter((len(r) for r in rows), dtype=np.int64, count=len(rows))
    return np.concatenate(rows), counts


def scan_columns(hits: np.ndarray, counts: np.ndarray):
    """Points3D per row: `counts[i]` points of `hits` (N, 2) [m] each, drawn at SCAN_Z_M."""
    return rr.Points3D.columns(positions=with_z(hits, SCAN_Z_M)).partition(counts)


def trajectory_columns(trajectory: list, n: int):
    """LineStrips3D for the last n steps: row i holds the episode's path up to its step.

    Points older than TRAJECTORY_KEEP steps are thinned to every TRAJECTORY_STRIDE-th (a
    forward step is ~5 cm, so the path looks the same), which keeps the rows, and with them
    the file and the logging time, 3-4 times smaller.
    """
    path = with_z(np.asarray(trajectory, dtype=np.float32), TRAJECTORY_Z_M)
    first = len(trajectory) - n + 1
    index, sizes = thinned_prefixes(np.arange(first, first + n), TRAJECTORY_KEEP, TRAJECTORY_STRIDE)
    return rr.LineStrips3D.columns(strips=rows_of(rr.components.LineStrip3DBatch, path[index], sizes))


def ranges_columns(ranges: list):
    """BarChart per row: the ranges in [0, 1], stored as float16 (3 digits; half the bytes)."""
    return rr.BarChart.columns(values=vector_rows(np.stack(ranges).astype(np.float16)))


def explored_columns(grids: list):
    """GridMap image data per row from grids as bytes (1 seen, 0 not): EXPLORED_VALUE or 0."""
    cells = np.frombuffer(b"".join(grids), dtype=np.uint8) * np.uint8(EXPLORED_VALUE)
    sizes = np.full(len(grids), len(grids[0]))
    return rr.GridMap.columns(data=rows_of(rr.components.ImageBufferBatch, cells, sizes))


def rows_of(batch_type, items: np.ndarray, lengths: np.ndarray) -> pa.ListArray:
    """A batch of rows of `lengths` items each (strips of points, buffers of bytes).

    `batch_type` (e.g. rr.components.LineStrip3DBatch) converts all `items` as one row, which
    is then cut; the result is an Arrow array of that batch's type, which Rerun takes as is.
    """
    return cut_rows(batch_type(items).as_arrow_array(), lengths)


def cut_rows(one_row: pa.ListArray, lengths: np.ndarray) -> pa.ListArray:
    """A one-row Arrow list array (one strip, one vector) cut into rows of `lengths` items."""
    offsets = np.zeros(len(lengths) + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    return pa.ListArray.from_arrays(pa.array(offsets), one_row.flatten(), type=one_row.type)


def vector_rows(rows: np.ndarray) -> pa.Array:
    """Rerun TensorData per row of a (n, k) array (a vector each), for BarChart values.

    Rerun converts one tensor at a time (~160 us each). Here all rows go through Rerun's
    conversion as one vector of n * k values, whose parts are then re-cut into n vectors of
    k: shape [k] each, no names, the same buffer member. The first call checks one row
    against Rerun's own conversion, and a Rerun whose layout differs gets Rerun's per-row
    conversion instead.
    """
    n, k = rows.shape
    whole = rr.components.TensorDataBatch(np.ascontiguousarray(rows).reshape(-1)).as_arrow_array()
    shape, names, buffer = (whole.field(i) for i in range(3))
    member = buffer.type.type_codes.index(buffer.type_codes[0].as_py())
    children = [buffer.field(i) for i in range(buffer.type.num_fields)]
    children[member] = cut_rows(children[member], np.full(n, k))
    type_ids = pa.py_buffer(np.full(n, buffer.type_codes[0].as_py(), dtype=np.int8))
    value_offsets = pa.py_buffer(np.arange(n, dtype=np.int32))  # row i: item i of the member
    buffers = pa.Array.from_buffers(buffer.type, n, [None, type_ids, value_offsets], children=children)
    shapes = cut_rows(pa.array([[k] * n], type=shape.type), np.ones(n, dtype=np.int64))  # [k] each
    built = pa.StructArray.from_arrays([shapes, pa.nulls(n, type=names.type), buffers],
                                       fields=list(whole.type))
    if not _vector_rows_checked:
        _check_vector_rows(built, rows)
    if _vector_rows_checked[0]:
        return built
    return pa.concat_arrays([rr.components.TensorDataBatch(r).as_arrow_array() for r in rows])


_vector_rows_checked: list = []  # [True] when vector_rows matches Rerun's conversion


def _check_vector_rows(built: pa.Array, rows: np.ndarray) -> None:
    """Compare the first row of `built` with Rerun's conversion of it (once per process)."""
    own = rr.components.TensorDataBatch(rows[0]).as_arrow_array()
    same = own.type == built.type and own.to_pylist() == built.slice(0, 1).to_pylist()
    _vector_rows_checked.append(same)


def local_index(lengths: np.ndarray) -> np.ndarray:
    """0, 1, ..., lengths[0]-1, 0, 1, ..., lengths[1]-1, ... (runs of the given lengths)."""
    return np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths)


def thinned_prefixes(lengths: np.ndarray, keep: int, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Point indices of paths [0:L] for each L in `lengths`, concatenated, and their sizes.

    Each path keeps its last `keep` points and every `stride`-th point before them, so a row
    grows by about 1/stride point per step instead of one (rows hold whole paths).
    """
    full = np.minimum(lengths, keep)                  # recent points, all kept
    thin = -(-(lengths - full) // stride)             # older points 0, stride, 2 stride, ...
    sizes = thin + full
    starts = np.cumsum(sizes) - sizes
    index = np.empty(sizes.sum(), dtype=np.int64)
    index[np.repeat(starts, thin) + local_index(thin)] = stride * local_index(thin)
    index[np.repeat(starts + thin, full) + local_index(full)] = (
        np.repeat(lengths - full, full) + local_index(full))
    return index, sizes


def with_z(xy: np.ndarray, z_m: float) -> np.ndarray:
    """(n, 2) points [m] -> (n, 3) float32 points at height z_m."""
    xyz = np.empty((len(xy), 3), dtype=np.float32)
    xyz[:, :2] = xy
    xyz[:, 2] = z_m
    return xyz
