"""Shared fixtures: small hand-made maps written to a temporary folder."""

import numpy as np
import pytest
import torch

from explore_kit.world.maps import OccupancyMap


def square_room(inner_cells: int = 16, resolution_m: float = 0.25, start=None) -> OccupancyMap:
    """An empty square room: `inner_cells` free cells a side inside a one-cell wall."""
    n = inner_cells + 2
    occ = np.zeros((n, n), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return OccupancyMap(occ, resolution_m, start=start, name="square room")


@pytest.fixture
def write_map(tmp_path):
    """write_map(text, name="m.yaml") -> path of a YAML file holding `text`."""

    def write(text: str, name: str = "m.yaml"):
        path = tmp_path / name
        path.write_text(text)
        return path

    return write


@pytest.fixture(autouse=True)
def one_torch_thread():
    """One torch thread, as in training: small matrices gain nothing from more, and on a busy
    machine an extra thread waiting for a core makes every op slow."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
