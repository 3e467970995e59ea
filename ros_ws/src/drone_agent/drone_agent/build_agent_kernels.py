"""Compile :mod:`drone_agent.agent_kernels` ahead of time (numba.pycc) into
``drone_agent_kernels``.

Run by the set-up after each build (``tools/setup.sh``)::

    python -m drone_agent.build_agent_kernels SITE_PACKAGES_DIR

writes the extension module ``drone_agent_kernels.*.so`` there. The module exports the
kernel of :data:`drone_agent.agent_kernel_abi.AOT_SIGNATURES` and ``source_stamp()``, the
:func:`drone_agent.agent_kernel_abi.source_stamp` of the sources it was built from. Running
it needs numba and a C compiler; importing the result needs neither (numpy only).
"""
import sys
import warnings

from drone_agent import agent_kernel_abi, agent_kernels
from numba import njit
from numba.core.errors import NumbaPendingDeprecationWarning


def build(output_dir: str) -> None:
    """Compile the exported kernel into ``output_dir``."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', NumbaPendingDeprecationWarning)
        from numba.pycc import CC
    stamp = agent_kernel_abi.source_stamp()

    @njit
    def source_stamp():
        return stamp

    cc = CC(agent_kernel_abi.AOT_MODULE)
    cc.output_dir = output_dir
    cc.verbose = False
    for name, signature in agent_kernel_abi.AOT_SIGNATURES.items():
        cc.export(name, signature)(getattr(agent_kernels, name))
    cc.export('source_stamp', 'i8()')(source_stamp)
    cc.compile()


if __name__ == '__main__':
    if len(sys.argv) != 2:
        sys.exit('usage: python -m drone_agent.build_agent_kernels OUTPUT_DIR')
    build(sys.argv[1])
