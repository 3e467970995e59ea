"""The interface of the simulator's kernels (no numba import): layouts, status codes, the
ahead-of-time signatures and the source stamp.

:mod:`payload_sim.kernels` holds the numba kernels; :mod:`payload_sim.build_kernels`
compiles them ahead of time into the extension module ``payload_sim_kernels`` (set-up,
``tools/setup.sh``), which :mod:`payload_sim.compiled` imports without importing numba.
The extension carries :func:`source_stamp` of the ``kernels.py`` it was built from;
:mod:`payload_sim.compiled` uses it only when the stamp equals that of the ``kernels.py``
beside it (otherwise it takes numba's cached just-in-time kernels).
"""
import hashlib
import pathlib

# Status codes of kernels.rk4_step.
OK, NONFINITE, ORTHO_FALLBACK, NOT_SPD = 0, 1, 2, 3

# kernels.deriv(full=True) writes, after the (90,) derivative of the packed state, the
# derived quantities: ddq 0:12, pos_drone 12:24, vel_drone 24:36, acc_drone 36:48, u 48:60,
# tension 60:64 (each (4, 3) row-major, tension (4,)).
N_EXTRA = 64
N_ACC = 90 + N_EXTRA

# kernels.sensor_maths' output: pos_rel 0:12, acc_rel 12:24, payload pos 24:27, vel 27:30,
# quat 30:34, R 34:43, acc 43:46, omega 46:49, domega 49:52, drone quat 52:68, drone R 68:104,
# drone omega 104:116.
N_SENSOR_OUT = 116

AOT_MODULE = 'payload_sim_kernels'
_A1, _A2, _A3 = 'f8[::1]', 'f8[:, ::1]', 'f8[:, :, ::1]'
# The exported kernels and their one signature each (numba.pycc); the callers in
# payload_sim.compiled pass exactly these types (C-contiguous float64, bool flags).
AOT_SIGNATURES = {
    'rk4_step': f'i8({_A1}, {_A1}, {_A2}, f8, i8, {_A2}, {_A3}, {_A3}, {_A1}, {_A2}, f8, f8, '
                f'{_A1}, {_A1})',
    'actuator_step': f'void({_A3}, {_A3}, {_A1}, {_A2}, {_A1}, {_A2}, f8, f8, {_A2}, {_A1}, '
                     f'{_A2}, b1[:, ::1])',
    'sensor_maths': f'void({_A1}, {_A1}, {_A1}, {_A1}, {_A1})',
    'advance': f'i8({_A1}, {_A1}, {_A2}, f8, i8, {_A2}, {_A3}, {_A3}, {_A1}, {_A2}, f8, f8, b1, '
               f'{_A3}, {_A3}, {_A1}, {_A2}, f8, f8, {_A1}, {_A1}, {_A2}, {_A1}, {_A2}, '
               'b1[:, ::1])',
}


def source_stamp() -> int:
    """A 60-bit stamp of the ``kernels.py`` beside this module, of these layouts and of the
    signatures (an extension built with other offsets or status codes does not match)."""
    text = pathlib.Path(__file__).with_name('kernels.py').read_bytes()
    text += pathlib.Path(__file__).read_bytes()     # the layouts the kernels were built with
    text += repr(sorted(AOT_SIGNATURES.items())).encode()
    return int(hashlib.sha256(text).hexdigest()[:15], 16)
