"""Figure 1 and the plotting helpers (headless, no Taichi)."""
import numpy as np
from matplotlib.figure import Figure

from tongue_ti.reports import figures

from tongue_ti.model import geometry


def test_figure1_returns_figure_and_saves(tmp_path):
    fig = figures.figure1_mesh()
    assert isinstance(fig, Figure)
    assert len(fig.axes) >= 1
    ax = fig.axes[0]
    assert "posterior" in ax.get_xlabel() and "mm" in ax.get_xlabel()
    assert any("anterior" in t.get_text() for t in ax.texts)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("fixed" in s for s in labels) and any("floor" in s for s in labels)
    out = tmp_path / "fig01.png"
    fig.savefig(out)
    assert out.stat().st_size > 10_000


def test_helpers_draw_on_axes():
    mesh, vt = geometry.load_default_geometry()
    fig = Figure()
    ax = fig.add_subplot(1, 1, 1)
    h = figures.draw_vocal_tract(ax, vt, palate=False)
    assert "hard_palate" not in h and "pharynx" in h
    coll = figures.draw_mesh(ax, mesh.nodes, mesh.quads)
    assert len(coll.get_paths()) == 192
    line = figures.draw_contour(ax, mesh.nodes, mesh, color="k")
    assert np.allclose(line.get_xydata(), geometry.outline(mesh.nodes, mesh))
    figures.set_sagittal_axes(ax, xlim=(20, 150), ylim=(20, 150))
    assert ax.get_xlim() == (20, 150)
    assert ax.get_aspect() == 1.0
