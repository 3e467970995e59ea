"""The interface of the payload controller's kernels (no numba import): layouts, status
codes, the ahead-of-time signature and the source stamp.

:mod:`payload_controller.control_kernels` holds the numba kernel of one
``payload_control.step``; :mod:`payload_controller.build_control_kernels` compiles it ahead
of time into the extension module ``payload_controller_kernels`` (set-up,
``tools/setup.sh``), which :mod:`payload_controller.control_compiled` imports without
importing numba. The extension carries :func:`source_stamp` of the ``control_kernels.py``
it was built from; :mod:`payload_controller.control_compiled` uses it only when the stamp
equals that of the ``control_kernels.py`` beside it (otherwise it takes numba's cached
just-in-time kernel). As :mod:`payload_sim.kernel_abi` for the simulator.

Layouts (float64 vectors; flags are 0.0 / 1.0; ``(4, 3)`` blocks row-major):

``cf``, the configuration (``control_compiled`` packs it once per frozen config):
gains at ``C_*`` below, the two AMFCs at ``C_AMFC1``, ``C_AMFC2`` (``AMFC_*`` offsets
inside each), the PINV constants, then ``C_NTERMS`` and the reference's sinusoid terms
``(axis, amplitude, omega, phase)`` (``ReferenceConfig._terms``, in its order) from
``C_TERMS``.

``state`` (``N_STATE``), a ``PayloadControlState``: AMFC-1 ``p, a_hat, g_hat, zeta`` 0:12,
AMFC-2 12:24, Levant ``z0`` 24:30, ``z1`` 30:36, a Levant state present 36, ``q_des_prev``
37:49, it is present 49, ``dq_des`` 50:62.

``out`` (``N_BUF``): the next state (``0:N_STATE``) then the outputs at the ``O_*``
offsets: the reference sample (``pos, vel, acc, euler_des, euler_rate_des,
euler_acc_des``, ``O_SHAPED`` 1.0 where the attitude is blended), the measured Euler
angles, ``v^d``, ``omega^d``, ``X^d``, the PINV's ``mu`` (4, 3), ``f`` (4,), ``q^d``
(4, 3), then ``dq^d`` (4, 3) and the PINV's ``k`` (2,).

``inp`` (``N_INP``): the measurement ``pos, vel, quat [x, y, z, w], omega``.
"""
import hashlib
import pathlib

# Status codes of control_kernels.step.
OK = 0
# The PINV gave non-finite link set-points: the reference raises its ValueError.
NONFINITE = 1
# A case the reference decides (its Python float arithmetic raises where the kernel's would
# go on: a zero quaternion, a division by zero, an overflowing square, sin of an infinite
# argument): the caller runs the reference step, which raises or answers.
REFERENCE = 2

# --- cf: gains
C_KP, C_KA, C_KZ, C_HAS_KZ, C_CV, C_CA = 0, 1, 2, 3, 4, 5
C_LEVANT, C_LK1, C_LK2, C_LEPS, C_LINK_FF, C_LINK_TAU = 6, 7, 8, 9, 10, 11
# reference
C_OFFSET, C_HOLD, C_BLEND, C_ORDER, C_ATT_T, C_EULER = 12, 15, 16, 17, 18, 19
# AMFC blocks (AMFC_SIZE values each) and the offsets inside one
C_AMFC1, C_AMFC2, AMFC_SIZE = 22, 40, 18
AMFC_Q, AMFC_R, AMFC_G1, AMFC_G2, AMFC_B1, AMFC_B2, AMFC_HAS_MAX, AMFC_MAX = \
    0, 3, 6, 9, 12, 13, 14, 15
# PINV: mass, gravity, J_o (9, row-major), (h1, h2), exact formation, q_nominal_body (12),
# the (12, 10) pseudo-inverse a_body_pinv (row-major)
C_MASS, C_GRAVITY, C_J, C_H, C_EXACT, C_QNOM, C_APINV = 58, 59, 60, 69, 71, 72, 84
C_NTERMS = 204
C_TERMS = 205

# --- state
S_AMFC1, S_AMFC2 = 0, 12
S_LZ0, S_LZ1, S_HAS_LEVANT = 24, 30, 36
S_QPREV, S_HAS_QPREV, S_DQ = 37, 49, 50
N_STATE = 62

# --- out (after the next state)
O_POS, O_VEL, O_ACC = 62, 65, 68
O_EULER_DES, O_EULER_RATE, O_EULER_ACC, O_SHAPED = 71, 74, 77, 80
O_EULER, O_VEL_DES, O_OMEGA_DES, O_ACCEL_DES = 81, 84, 87, 90
O_MU, O_FORCE, O_Q, O_DQ, O_K = 96, 108, 112, 124, 136   # dq^d right after q^d
N_BUF = 138

N_INP = 13

AOT_MODULE = 'payload_controller_kernels'
_A1 = 'f8[::1]'
# The exported kernel and its one signature (numba.pycc); payload_controller.control_compiled
# passes exactly these types (C-contiguous float64, Python floats).
AOT_SIGNATURES = {
    'step': f'i8({_A1}, {_A1}, f8, f8, {_A1}, {_A1})',
}


def layout_stamp() -> int:
    """A 48-bit stamp of the layout constants above (every upper-case int of this module).

    ``control_kernels.py`` carries the stamp of the layout it was written for
    (``LAYOUT_STAMP``) and refuses to import with another: numba's cache of just-in-time
    kernels keys on that file alone, not on the constants it imports from here, so a new
    layout must change that file too.
    """
    items = sorted((k, v) for k, v in globals().items() if k.isupper() and type(v) is int)
    return int(hashlib.sha256(repr(items).encode()).hexdigest()[:12], 16)


def source_stamp() -> int:
    """A 60-bit stamp of the ``control_kernels.py`` beside this module, of these layouts and
    of the signatures."""
    text = pathlib.Path(__file__).with_name('control_kernels.py').read_bytes()
    text += pathlib.Path(__file__).read_bytes()
    text += repr(sorted(AOT_SIGNATURES.items())).encode()
    return int(hashlib.sha256(text).hexdigest()[:15], 16)
