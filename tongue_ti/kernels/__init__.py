"""The Taichi kernels and their NumPy set-up (internal: the public API is :mod:`tongue_ti`).

Importing this package imports nothing.  ``problem`` (a mesh's arrays for the kernels) is NumPy
only; the modules with Taichi functions and kernels import taichi when they are imported, and
none of them starts it (:func:`tongue_ti.init` does, or the first simulation).
"""
