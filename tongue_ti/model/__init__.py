"""The model: geometry and mesh, muscles, targets and postures, parameters, the NumPy/Taichi
reference finite elements, SPEECHart speaker files.  Imports the kernels, never the engine.
"""
# tongue_ti.model was one module: its public names stay importable from here
from .params import (DT_RANGE_S, ModelParams, PARAM_RANGES, ParamRange, TRACKED_COLUMNS,
                     TongueModel, check_param_range, params_dict)  # noqa: F401
