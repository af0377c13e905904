"""The modules that moved into sub-packages in 0.2: their old import paths keep working for one
release, with a DeprecationWarning that names the new path.

``import tongue_ti.geometry`` gives the very module ``tongue_ti.model.geometry`` (one module
object under two names, so its classes and state are shared)."""
import importlib
import importlib.abc
import importlib.util
import sys
import warnings

MOVED = {
    "geometry": "model.geometry", "geometry_params": "model.geometry_params",
    "curves": "model.curves", "mesh": "model.mesh", "vocal_tract": "model.vocal_tract",
    "muscles": "model.muscles", "control": "model.control", "postures": "model.postures",
    "fem": "model.fem", "speechart": "model.speechart",
    "simulate": "engine.simulate", "results": "engine.results", "export": "engine.export",
    "config": "engine.config", "equilibrium_cache": "engine.equilibrium_cache",
    "robustness": "engine.robustness", "modes": "engine.modes",
    "measures": "paper.measures", "judges": "paper.judges", "claims": "paper.claims",
    "sweep": "studies.sweep", "stability": "studies.stability",
    "sensitivity": "studies.sensitivity", "speakers": "studies.speakers",
    "calibration": "studies.calibration",
    "figures": "reports.figures", "report": "reports.report",
}


class _Alias(importlib.abc.Loader):
    def __init__(self, target):
        self.target = target

    def create_module(self, spec):
        return importlib.import_module(self.target)

    def exec_module(self, module):  # the target module ran already
        pass


class MovedFinder(importlib.abc.MetaPathFinder):
    """Finds ``tongue_ti.<old>`` for the names in :data:`MOVED`."""

    def find_spec(self, fullname, path=None, target=None):
        package, _, name = fullname.partition(".")
        if package != "tongue_ti" or name not in MOVED:
            return None
        new = f"tongue_ti.{MOVED[name]}"
        warnings.warn(f"{fullname} moved to {new}; the old path goes in the next release",
                      DeprecationWarning, stacklevel=2)
        return importlib.util.spec_from_loader(fullname, _Alias(new))


def install():
    if not any(isinstance(f, MovedFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, MovedFinder())  # before the path finders: the old files are gone
