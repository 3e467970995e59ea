"""Ahead-of-time kernel modules: build one with numba.pycc, load one by its stamp (pure).

The simulator (``payload_sim``), the drone agent (``drone_agent``) and the payload
controller (``payload_controller``) each have numba kernels, an ABI module with the
exported signatures and a ``source_stamp()`` of the sources, a build module that the set-up
runs (``tools/setup.sh``) and a wrapper that loads the result. The two steps they share are
here: :func:`build` compiles the exported kernels into an extension module that carries the
stamp; :func:`load` imports that extension where its stamp matches the sources beside the
caller, and otherwise the numba module itself (just in time, cached in ``NUMBA_CACHE_DIR``).
Importing this module imports neither numba nor the kernels.
"""
import importlib
import warnings


def load(aot_module: str, stamp: int, jit_module: str) -> tuple:
    """``(module, 'aot' | 'jit')``: the extension ``aot_module`` if it is importable and its
    ``source_stamp()`` equals ``stamp``, else ``jit_module`` (the numba kernels' module)."""
    try:
        aot = importlib.import_module(aot_module)
    except ImportError:
        aot = None
    if aot is not None and aot.source_stamp() == stamp:
        return aot, 'aot'
    return importlib.import_module(jit_module), 'jit'


def build(output_dir: str, aot_module: str, kernels, signatures: dict, stamp: int) -> None:
    """Compile ``kernels``' functions named in ``signatures`` (name -> numba signature) into
    the extension ``aot_module`` in ``output_dir``, with ``source_stamp()`` returning
    ``stamp``. Needs numba and a C compiler."""
    from numba import njit
    from numba.core.errors import NumbaPendingDeprecationWarning
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', NumbaPendingDeprecationWarning)
        from numba.pycc import CC

    @njit
    def source_stamp():
        return stamp

    cc = CC(aot_module)
    cc.output_dir = output_dir
    cc.verbose = False
    for name, signature in signatures.items():
        cc.export(name, signature)(getattr(kernels, name))
    cc.export('source_stamp', 'i8()')(source_stamp)
    cc.compile()
