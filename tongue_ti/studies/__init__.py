"""Studies over many runs: sweeps (Dask), stability maps, sensitivity, speakers and the
calibration of the targets.
"""
