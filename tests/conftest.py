import os

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "on")
os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np
import pytest

import tongue_ti


@pytest.fixture(autouse=True)
def taichi_cpu_f64():
    """Each test gets a fresh float64 CPU runtime (kernels come from the offline cache)."""
    tongue_ti.init(arch="cpu")
    yield
    tongue_ti.reset()


def structured_quads(nx, ny, corners=None, jitter=0.0, seed=0):
    """(nodes, quads, node_id) of an nx×ny quad mesh of a quadrilateral with the given corners
    (counter-clockwise: bottom-left, bottom-right, top-right, top-left; default unit square),
    interior nodes jittered by ``jitter`` of the cell size."""
    if corners is None:
        corners = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    corners = np.asarray(corners, float)
    s, t = np.meshgrid(np.linspace(0, 1, nx + 1), np.linspace(0, 1, ny + 1), indexing="ij")
    s, t = s.ravel(), t.ravel()
    nodes = ((1 - s) * (1 - t))[:, None] * corners[0] + (s * (1 - t))[:, None] * corners[1] \
        + (s * t)[:, None] * corners[2] + ((1 - s) * t)[:, None] * corners[3]
    if jitter:
        rng = np.random.default_rng(seed)
        interior = (s > 0) & (s < 1) & (t > 0) & (t < 1)
        h = min(np.ptp(corners[:, 0]) / nx, np.ptp(corners[:, 1]) / ny)
        nodes[interior] += rng.uniform(-jitter, jitter, (interior.sum(), 2)) * h

    def node_id(i, j):
        return i * (ny + 1) + j

    quads = np.array([[node_id(i, j), node_id(i + 1, j), node_id(i + 1, j + 1), node_id(i, j + 1)]
                      for i in range(nx) for j in range(ny)])
    return nodes, quads, node_id
