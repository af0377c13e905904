"""One Jupyter kernel for several report notebooks (``build_reports(..., shared_kernel=True)``).

A fresh kernel per notebook pays a Python start, the imports and, in every notebook that
simulates, the build of the Taichi kernels (their front end and the load of the machine code
from the offline cache: seconds each).  The quick pass of the tests runs all the notebooks in
one kernel instead: before each notebook after the first, the kernel's namespace is reset
(IPython's ``%reset -f``: the notebook's names are gone, the imported modules and their
compiled kernels stay), its figures are closed, its working folder is set back and its cell
counter restarts at 1.  A kernel that died is replaced by a fresh one.  ``make report``
keeps a fresh kernel per notebook: a page must not depend on what ran before it.
"""
from __future__ import annotations

RESET_CODE = """\
get_ipython().run_line_magic("reset", "-f")
import matplotlib.pyplot
matplotlib.pyplot.close("all")
import os
os.chdir({cwd!r})
get_ipython().run_line_magic("reset", "-f")
get_ipython().execution_count = 1
"""


class SharedKernel:
    """A kernel manager that ``papermill.execute_notebook(..., km=...)`` reuses.

    Parameters
    ----------
    manager_class : type
        The jupyter_client kernel manager class (an ``AsyncKernelManager``).
    kernel_name : str
        The kernel spec, e.g. "python3".
    cwd : str or pathlib.Path
        The notebooks' working folder, restored before each notebook.
    """

    def __init__(self, manager_class, kernel_name, cwd):
        self.manager_class, self.kernel_name, self.cwd = manager_class, kernel_name, str(cwd)
        self.km = None
        self.clients = []

    def _new_manager(self):
        clients = self.clients

        class Tracked(self.manager_class):
            def client(self, **kwargs):  # the notebook client's channels, closed after it
                kc = super().client(**kwargs)
                clients.append(kc)
                return kc

        return Tracked(kernel_name=self.kernel_name)

    def manager(self):
        """The kernel manager for the next notebook: the running kernel with its namespace
        reset, or a new (not yet started) manager that the notebook's client starts."""
        from jupyter_core.utils import run_sync

        if self.km is not None and self.km.has_kernel:
            try:
                if run_sync(self.km.is_alive)():
                    self._reset()
                    return self.km
            except Exception:  # noqa: BLE001 - a kernel that does not answer: start a new one
                pass
            self.shutdown()
        self.km = self._new_manager()
        return self.km

    def _reset(self):
        from jupyter_core.utils import run_sync

        kc = self.km.client()
        kc.start_channels()
        try:
            run_sync(kc.wait_for_ready)(timeout=60)
            reply = run_sync(kc.execute_interactive)(
                RESET_CODE.format(cwd=self.cwd), silent=True, store_history=False, timeout=60,
                output_hook=lambda msg: None)
            if reply["content"]["status"] != "ok":
                raise RuntimeError(f"resetting the shared kernel failed: {reply['content']}")
        finally:
            self.close_clients()

    def close_clients(self):
        """Stop the channels of the clients made so far (each notebook's own)."""
        while self.clients:
            kc = self.clients.pop()
            try:
                kc.stop_channels()
            except Exception:  # noqa: BLE001 - already closed
                pass

    def shutdown(self):
        """Stop the kernel (if it runs) and close every client."""
        from jupyter_core.utils import run_sync

        self.close_clients()
        km, self.km = self.km, None
        if km is not None and km.has_kernel:
            try:
                run_sync(km.shutdown_kernel)(now=False)
            except Exception:  # noqa: BLE001 - it died meanwhile
                run_sync(km.shutdown_kernel)(now=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.shutdown()
