"""The engine: batched simulations (Simulator), the user-facing simulate / equilibrium,
results, their exports, run configurations and the equilibrium cache.
"""
# tongue_ti.engine was one module: its public names stay importable from here
from .simulator import (N_MUSCLES, SETTLED, SETTLE_ALPHA_PER_S, SettleSettings, SimulationDiverged,
                        SimulationInterrupted, Simulator, mesh_key,
                        prepared_mesh, solver_stats)  # noqa: F401
