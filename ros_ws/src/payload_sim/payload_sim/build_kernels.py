"""Compile :mod:`payload_sim.kernels` ahead of time (numba.pycc) into ``payload_sim_kernels``.

Run by the set-up after each build (``tools/setup.sh``)::

    python -m payload_sim.build_kernels SITE_PACKAGES_DIR

writes the extension module ``payload_sim_kernels.*.so`` there (about 20-30 s on the
project's machine). The module exports the kernels of
:data:`payload_sim.kernel_abi.AOT_SIGNATURES` and ``source_stamp()``, the
:func:`payload_sim.kernel_abi.source_stamp` of the sources it was built from. Running it
needs numba and a C compiler; importing the result needs neither (numpy only).
The build itself is :func:`payload_common.aot.build`.
"""
import sys

from payload_common import aot

from payload_sim import kernel_abi, kernels


def build(output_dir: str) -> None:
    """Compile the exported kernels into ``output_dir``."""
    abi = kernel_abi
    aot.build(output_dir, abi.AOT_MODULE, kernels, abi.AOT_SIGNATURES, abi.source_stamp())


if __name__ == '__main__':
    if len(sys.argv) != 2:
        sys.exit('usage: python -m payload_sim.build_kernels OUTPUT_DIR')
    build(sys.argv[1])
