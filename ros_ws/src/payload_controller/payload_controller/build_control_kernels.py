"""Compile :mod:`payload_controller.control_kernels` ahead of time (numba.pycc) into
``payload_controller_kernels``.

Run by the set-up after each build (``tools/setup.sh``)::

    python -m payload_controller.build_control_kernels SITE_PACKAGES_DIR

writes the extension module ``payload_controller_kernels.*.so`` there (about 20-40 s on
the project's machine). The module exports the kernel of
:data:`payload_controller.control_kernel_abi.AOT_SIGNATURES` and ``source_stamp()``, the
:func:`payload_controller.control_kernel_abi.source_stamp` of the sources it was built from.
Running it needs numba and a C compiler; importing the result needs neither (numpy only).
As :mod:`payload_sim.build_kernels` for the simulator.
"""
import sys
import warnings

from numba import njit
from numba.core.errors import NumbaPendingDeprecationWarning

from payload_controller import control_kernel_abi, control_kernels


def build(output_dir: str) -> None:
    """Compile the exported kernel into ``output_dir``."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', NumbaPendingDeprecationWarning)
        from numba.pycc import CC
    stamp = control_kernel_abi.source_stamp()

    @njit
    def source_stamp():
        return stamp

    cc = CC(control_kernel_abi.AOT_MODULE)
    cc.output_dir = output_dir
    cc.verbose = False
    for name, signature in control_kernel_abi.AOT_SIGNATURES.items():
        cc.export(name, signature)(getattr(control_kernels, name))
    cc.export('source_stamp', 'i8()')(source_stamp)
    cc.compile()


if __name__ == '__main__':
    if len(sys.argv) != 2:
        sys.exit('usage: python -m payload_controller.build_control_kernels OUTPUT_DIR')
    build(sys.argv[1])
