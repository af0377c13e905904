"""The paper's experiments: the runs of each figure, the measures taken on them, the
judges that hold them against the paper's claims, and the claims themselves.
"""
# tongue_ti.paper was one module: its public names (its __all__) stay importable from here
from .experiments import *  # noqa: F401,F403
from .experiments import __all__  # noqa: F401
