"""The Taichi kernels (internal: the public API is :mod:`tongue_ti`): the bottom layer, which
sees only its arguments (arrays and argpacks) and imports nothing from the model.  Importing
this package imports nothing; its modules with Taichi functions and kernels import taichi, and
none of them starts it (:func:`tongue_ti.init` does, or the first simulation).

- ``layout``: the arrays' column constants, status codes and argpack members (no Taichi)
- ``packs``: the Taichi argument types
- ``problem``: the mesh, fibre and contact arrays prepared with NumPy
- ``fe``: the plane-strain Q4 element (internal force, tangent action)
- ``motion``: the command schedule and the jaw and hyoid motion (prescribed supports)
- ``muscles``, ``contact``: the two other physics terms (force, potential, operator)
- ``system``: the state update, total force and records of one simulation
- ``band``, ``solver``: the banded Cholesky + Woodbury preconditioner, the operator and PCG
- ``step``: the integrator, ``run_steps``
- ``static``, ``diagnostics``: the static solve, and the kernels the tests inspect
- ``state``: the batched arrays (``BatchState``) and the launches
"""
