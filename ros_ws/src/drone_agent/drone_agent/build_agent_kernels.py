"""Compile :mod:`drone_agent.agent_kernels` ahead of time (numba.pycc) into
``drone_agent_kernels``.

Run by the set-up after each build (``tools/setup.sh``)::

    python -m drone_agent.build_agent_kernels SITE_PACKAGES_DIR

writes the extension module ``drone_agent_kernels.*.so`` there. The module exports the
kernel of :data:`drone_agent.agent_kernel_abi.AOT_SIGNATURES` and ``source_stamp()``, the
:func:`drone_agent.agent_kernel_abi.source_stamp` of the sources it was built from. Running
it needs numba and a C compiler; importing the result needs neither (numpy only).
The build itself is :func:`payload_common.aot.build`.
"""
import sys

from payload_common import aot

from drone_agent import agent_kernel_abi, agent_kernels


def build(output_dir: str) -> None:
    """Compile the exported kernels into ``output_dir``."""
    abi = agent_kernel_abi
    aot.build(output_dir, abi.AOT_MODULE, agent_kernels, abi.AOT_SIGNATURES, abi.source_stamp())


if __name__ == '__main__':
    if len(sys.argv) != 2:
        sys.exit('usage: python -m drone_agent.build_agent_kernels OUTPUT_DIR')
    build(sys.argv[1])
