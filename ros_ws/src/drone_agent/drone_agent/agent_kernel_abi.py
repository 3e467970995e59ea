"""The interface of the drone agent's kernel (no numba import): buffer layouts, the
ahead-of-time signature and the source stamp.

:mod:`drone_agent.agent_kernels` holds the numba kernel of one agent step;
:mod:`drone_agent.build_agent_kernels` compiles it ahead of time into the extension module
``drone_agent_kernels`` (set-up, ``tools/setup.sh``), which :mod:`drone_agent.agent_compiled`
imports without importing numba. The extension carries :func:`source_stamp` of the
``agent_kernels.py`` it was built from; :mod:`drone_agent.agent_compiled` uses it only when
the stamp equals that of the ``agent_kernels.py`` beside it (otherwise numba's cached
just-in-time kernel).

Layouts (float64 buffers, offsets below; flags are 0.0 / 1.0):

config (:data:`N_CFG`), packed once per :class:`drone_agent.agent_control.AgentConfig`
    link KF, ``k_q``, the three diagonal AMFCs (AMFC-3, AMFC-4 angle and rate halves:
    ``q, r, gamma1, gamma2, a_max`` per channel, ``beta1, beta2``; ``a_max = inf`` where
    there is no projection), the three differentiators, ``u_par`` mode, rotors, weight.
state (:data:`N_STATE`)
    :class:`drone_agent.agent_control.AgentState` flattened (``S_*`` offsets).
outputs (:data:`N_OUT`)
    :class:`drone_agent.agent_control.AgentOutputs` flattened (``O_*`` offsets).
"""
import hashlib
import pathlib

# --- config -------------------------------------------------------------------------------
C_LINK_LENGTH, C_RHO, C_SKEW_RHO = 0, 1, 4          # rho (3), skew(rho) (9, row-major)
C_MEAS_VAR, C_INPUT_VAR, C_P_DD0, C_K_Q = 13, 14, 15, 16
C_AMFC3, C_AMFC4A, C_AMFC4R = 17, 34, 51             # each AMFC_LEN long
AMFC_LEN = 17                                        # q3 r3 g1_3 g2_3 amax3 b1 b2
C_FF3, C_FF4A, C_FF4R = 68, 73, 78                   # each: mode k1 k2 eps tau
C_UPAR = 83
C_ROT_ON, C_ROT_FMAX, C_ROT_INV = 84, 85, 86         # inverse columns c0..c3 (4 x 4)
C_W_ON, C_W_TAU, C_W_TM, C_W_G, C_W_INERTIA, C_W_NORM, C_W_TURN = 102, 103, 104, 105, 106, \
    107, 108
N_CFG = 109

FF_CODES = {'none': 0.0, 'analytic': 1.0, 'levant': 2.0, 'filtered': 3.0}
UPAR_CODES = {'projected': 0.0, 'along_link': 1.0, 'desired': 2.0}

# --- state --------------------------------------------------------------------------------
S_KF = 0           # q 3, dq 3, p_qq, p_qd, p_dd, u_prev 3, initialized   (13)
S_AMFC3, S_AMFC4A, S_AMFC4R = 13, 25, 37             # p 3, a_hat 3, g_hat 3, zeta 3 (12)
S_FF3, S_FF4A, S_FF4R = 49, 56, 63                   # z0 3, z1 3, initialized (7)
S_W = 70   # s_pp s_pg s_gg s_py s_gy mass thrust0 thrust_est thrust_end coef coef_end joining
N_STATE = 82

# --- outputs ------------------------------------------------------------------------------
O_THRUST, O_TORQUE, O_Q, O_DQ, O_U, O_PHI_D, O_SAT, O_MASS = 0, 1, 4, 7, 10, 13, 16, 20
N_OUT = 21

# --- the lockstep fast path's inputs (agent_kernels.agent_step_flat) ------------------------
# The onboard relative measurement (rel_pos 3, rel_acc 3), the IMU (quaternion 4, body rates
# 3) and the radio (drone_agent.agent_io.RADIO_FLAT: 23) back to back in one float64 vector.
FLAT_REL, FLAT_IMU, FLAT_RADIO, FLAT_N = 0, 6, 13, 36

THRUST_EPS = 1e-9   # agent_control.THRUST_EPS (a test holds the two equal)

AOT_MODULE = 'drone_agent_kernels'
_A1, _A2, _A3 = 'f8[::1]', 'f8[:, ::1]', 'f8[:, :, ::1]'
# The exported kernels and their signatures (numba.pycc); drone_agent.agent_compiled passes
# exactly these types (C-contiguous float64, a bool flag).
AOT_SIGNATURES = {
    'agent_step': f'void({_A1}, {_A1}, {_A1}, {_A1}, {_A2}, {_A1}, {_A1}, {_A2}, {_A1}, '
                  f'{_A1}, {_A1}, f8, {_A1}, b1, f8, {_A1}, {_A1})',
    # every drone in one call (rows of the stacked arguments; the in-process flight)
    'agents_step': f'i8({_A2}, {_A2}, {_A2}, {_A2}, {_A2}, {_A2}, {_A2}, {_A1}, {_A1}, '
                   f'{_A2}, {_A2}, {_A1}, {_A1}, b1, f8, {_A3}, {_A2}, {_A2})',
    # one drone from its flat inputs (the lockstep node's fast path)
    'agent_step_flat': f'i8({_A1}, {_A1}, {_A1}, b1, f8, {_A2}, {_A2}, {_A1}, {_A1})',
}


def source_stamp() -> int:
    """A 60-bit stamp of the ``agent_kernels.py`` beside this module, of these layouts and of
    the signatures (an extension built with other offsets does not match)."""
    text = pathlib.Path(__file__).with_name('agent_kernels.py').read_bytes()
    text += pathlib.Path(__file__).read_bytes()     # the layouts the kernels were built with
    text += repr(sorted(AOT_SIGNATURES.items())).encode()
    return int(hashlib.sha256(text).hexdigest()[:15], 16)
