"""Regenerate the README's figures: `python docs/make_figures.py` (from the repository root)."""
from pathlib import Path

import tongue_ti
from tongue_ti.reports.figures import figure1_mesh, figure_vcv_trajectories

out = Path(__file__).resolve().parent
figure1_mesh().savefig(out / "fig01_mesh.png", dpi=80)
aka = tongue_ti.simulate("aka")
figure_vcv_trajectories(aka).savefig(out / "aka_trajectories.png", dpi=80)
print("wrote", out / "fig01_mesh.png", out / "aka_trajectories.png")
