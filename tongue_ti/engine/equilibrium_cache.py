"""Settled postures cached on disk.

A settle takes seconds; the first simulate() of every process needs one.  Settled postures
are kept in $XDG_CACHE_HOME/tongue_ti/equilibria, keyed by a hash of everything they depend
on: λ, palate switch, parameters, mesh, muscle layout, vocal tract, the settle's time step and
tolerance (``settle``) and the solver's source.  TONGUE_TI_EQUILIBRIUM_CACHE=0 switches it off.

:func:`tongue_ti.engine.simulate.equilibria` reads and writes it (and keeps the postures of this
process in memory); an entry holds the fields of a
:class:`tongue_ti.engine.simulate.Equilibrium` but its target name.
"""
from __future__ import annotations

import numpy as np

from ..model.params import params_dict
from ..model.muscles import to_kernel_arrays

ENV_SWITCH = "TONGUE_TI_EQUILIBRIUM_CACHE"


def folder():
    """The cache folder, or None when TONGUE_TI_EQUILIBRIUM_CACHE=0."""
    import os

    from ..runtime import cache_dir

    if os.environ.get(ENV_SWITCH, "1") == "0":
        return None
    return cache_dir().parent / "equilibria"


_SOURCE_HASH = None


def source_hash():
    """A hash of the source files a settled posture depends on (kernels, engine, API, muscles,
    jaw and hyoid)."""
    global _SOURCE_HASH
    if _SOURCE_HASH is None:
        import hashlib
        from pathlib import Path

        from ..runtime import PACKAGE_DIR

        here = PACKAGE_DIR
        h = hashlib.sha256()
        for f in sorted([*here.glob("kernels/*.py"), here / "engine" / "simulator.py",
                         here / "engine" / "simulate.py", here / "model" / "muscles.py",
                         here / "engine" / "motion.py", here / "model" / "jaw.py"]):
            h.update(f.read_bytes())
        _SOURCE_HASH = h.hexdigest()
    return _SOURCE_HASH


def key(lam, model, palate, settle, motion=None):
    """The entry's name: a hash of λ, the model, the palate switch, ``settle`` (the settle's
    time step s and speed tolerance mm/s) and the jaw and hyoid it settled with (``motion``,
    :func:`tongue_ti.engine.motion.motion_key`; None at rest)."""
    import hashlib
    import json

    h = hashlib.sha256()
    h.update(source_hash().encode())
    doc = [np.round(np.asarray(lam, float), 9).tolist(), params_dict(model.params), bool(palate),
           *settle]
    if motion is not None:
        doc.append(["motion", *motion])
    h.update(json.dumps(doc).encode())
    mesh, tract = model.mesh, model.vocal_tract
    arrays = [mesh.nodes, mesh.quads, mesh.fixed_nodes, mesh.floor_nodes, tract.palate]
    arrays += [np.asarray(a) for a in vars(to_kernel_arrays(model.muscles, mesh.n_elements)).values()]
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str((a.dtype, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:32]


FIELDS = ("lambda_mm", "nodes_mm", "muscle_force_n", "youngs_modulus_pa", "penetration_mm",
          "settle_time_s", "residual_speed_mm_s", "palate")


def load(lam, model, palate, settle, motion=None):
    """The cached entry as {Equilibrium field: value} (all but ``target``), or None when there is
    none.  A damaged entry (truncated, empty, wrong shapes) is deleted, with one CacheWarning,
    and None returned: the posture is settled again and the entry rewritten."""
    where = folder()
    if where is None:
        return None
    path = where / f"{key(lam, model, palate, settle, motion)}.npz"
    if not path.exists():
        return None
    try:
        # our own file handle: np.load leaves its own open when the file is not a zip
        with open(path, "rb") as fh, np.load(fh) as z:
            entry = {f: z[f] for f in FIELDS}
        n_muscles, nodes = len(np.asarray(lam)), np.asarray(model.mesh.nodes).shape
        shapes = {"lambda_mm": (n_muscles,), "nodes_mm": nodes, "muscle_force_n": (n_muscles,),
                  "penetration_mm": (nodes[0],)}
        for f, shape in shapes.items():
            if entry[f].shape != shape:
                raise ValueError(f"{f} has shape {entry[f].shape}, not {shape}")
        if not all(np.isfinite(entry[f]).all() for f in FIELDS if f != "palate"):
            raise ValueError("it holds a non-finite value")
        out = dict(entry, settle_time_s=float(entry["settle_time_s"]),
                   residual_speed_mm_s=float(entry["residual_speed_mm_s"]),
                   palate=bool(entry["palate"]))
    except Exception as exc:  # BadZipFile, EOFError, zlib.error, KeyError, ValueError, OSError…
        import warnings

        from ..errors import CacheWarning

        try:
            path.unlink()
            fate = "deleted it; settling again"
        except OSError:
            fate = "could not delete it; settling again"
        reason = " ".join(f"{type(exc).__name__}: {exc}".split())
        warnings.warn(f"the equilibrium cache entry {str(path)!r} is damaged ({reason}); {fate}",
                      CacheWarning, stacklevel=2)
        return None
    return out


def save(eq, model, palate, settle, motion=None):
    """Write the Equilibrium ``eq`` (atomically; a read-only or full folder is skipped, leaving
    no temporary file)."""
    import os
    import tempfile

    where = folder()
    if where is None:
        return
    tmp = None
    try:
        where.mkdir(parents=True, exist_ok=True)
        path = where / f"{key(eq.lambda_mm, model, palate, settle, motion)}.npz"
        fd, tmp = tempfile.mkstemp(dir=where, prefix=".tmp", suffix=".npz")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, lambda_mm=eq.lambda_mm, nodes_mm=eq.nodes_mm,
                     muscle_force_n=eq.muscle_force_n, youngs_modulus_pa=eq.youngs_modulus_pa,
                     penetration_mm=eq.penetration_mm, settle_time_s=eq.settle_time_s,
                     residual_speed_mm_s=eq.residual_speed_mm_s, palate=eq.palate)
        os.replace(tmp, path)
        tmp = None
    except OSError:
        pass  # a read-only or full cache folder only costs the next process a settle
    finally:  # also on Ctrl-C: no half-written temporary file stays behind
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
