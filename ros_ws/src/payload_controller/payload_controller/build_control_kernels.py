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
The build itself is :func:`payload_common.aot.build`.
"""
import sys

from payload_common import aot

from payload_controller import control_kernel_abi, control_kernels


def build(output_dir: str) -> None:
    """Compile the exported kernels into ``output_dir``."""
    abi = control_kernel_abi
    aot.build(output_dir, abi.AOT_MODULE, control_kernels, abi.AOT_SIGNATURES, abi.source_stamp())


if __name__ == '__main__':
    if len(sys.argv) != 2:
        sys.exit('usage: python -m payload_controller.build_control_kernels OUTPUT_DIR')
    build(sys.argv[1])
