"""Parameters (payload_common.params, role ``controller``) -> the controller core's config.

Pure: the node and the in-process runner both call :func:`build`.
"""
import numpy as np
from payload_common import amfc
from payload_common import params as schema
from payload_common.levant import LevantConfig
from payload_common.lockstep import dt_ns_from_rate
from payload_common.reference import ReferenceConfig

from payload_controller import baseline_control
from payload_controller import payload_control as core
from payload_controller.pinv import PinvConfig


def _amfc(gains: dict, name: str) -> amfc.AmfcConfig:
    bound = gains.get(f'{name}.a_hat_max')
    a_hat_max = None
    if bound is not None and any(b > 0.0 for b in bound):   # 0 = no bound on that channel
        a_hat_max = [b if b > 0.0 else float('inf') for b in bound]
    return amfc.AmfcConfig(n=3, q=gains[f'{name}.q'], r=gains[f'{name}.r'],
                           gamma1=gains[f'{name}.gamma1'], gamma2=gains[f'{name}.gamma2'],
                           beta1=gains[f'{name}.beta1'], beta2=gains[f'{name}.beta2'],
                           a_hat_max=a_hat_max)


def reference_config(flat: dict, gains: dict) -> ReferenceConfig:
    """Per-axis sinusoid lists (any lengths) -> the (3, K) tables, zero-padded."""
    axes = ('x', 'y', 'z')
    k = max(1, *(len(flat[f'reference.{a}.amplitude']) for a in axes))
    tables = {}
    for field in ('amplitude', 'omega', 'phase'):
        table = np.zeros((3, k))
        for j, a in enumerate(axes):
            values = flat[f'reference.{a}.{field}']
            n_amp = len(flat[f'reference.{a}.amplitude'])
            if len(values) != n_amp:
                raise ValueError(f'reference.{a}.{field} must have as many elements as '
                                 f'reference.{a}.amplitude ({n_amp}), got {len(values)}')
            table[j, :len(values)] = values
        tables[field] = table
    return ReferenceConfig(amplitude=tables['amplitude'], omega=tables['omega'],
                           phase=tables['phase'],
                           offset=[flat[f'reference.{a}.offset'] for a in axes],
                           hold_time=gains['reference_hold_s'],
                           blend_time=gains['reference_blend_s'],
                           euler_des=(0.0, 0.0, flat['reference.yaw']),
                           blend_order=gains['reference_blend_order'],
                           attitude_blend_time=gains['attitude_blend_s'])


def law(cfg):
    """The core module of a configuration: ``payload_control`` (``paper``, ``tracking``;
    ``control_compiled``, its numba kernel, with ``backend='compiled'``) or
    ``baseline_control`` (``baseline``, one form); all have ``initial_state(cfg)`` and
    ``step(cfg, state, measurement, t, dt)`` with the same outputs."""
    if isinstance(cfg, baseline_control.BaselineControlConfig):
        return baseline_control
    if isinstance(cfg, core.PayloadControlConfig):
        if cfg.backend == 'compiled':
            # imported here: the reference backend never loads the kernels' module
            from payload_controller import control_compiled
            return control_compiled
        return core
    raise ValueError(f'not a payload controller configuration: {cfg!r}')


def build(flat: dict) -> tuple:
    """Return ``(config, dt [s])`` from resolved parameters: a ``PayloadControlConfig``, or
    a ``BaselineControlConfig`` for ``controller: baseline`` (run it with :func:`law`)."""
    flat = schema.resolve(flat, schema.CTRL, strict=False)
    gains = schema.gains_view(flat)
    pinv = PinvConfig(mass=flat['payload.mass'], inertia=flat['payload.inertia_diag'],
                      d1=flat['payload.joint_offset_x'], d2=flat['payload.joint_offset_y'],
                      link_length=flat['link.length'], r_x_des=flat['formation.r_x'],
                      r_y_des=flat['formation.r_y'], gravity=flat['gravity'],
                      formation_mode=gains.get('formation_mode', 'paper'))  # baseline: unused
    dt = dt_ns_from_rate(flat['rate_hz']) * 1e-9
    if flat['controller'] == 'baseline':
        cfg = baseline_control.BaselineControlConfig(
            pinv=pinv, reference=reference_config(flat, gains), kp_pos=gains['kp_pos'],
            kd_pos=gains['kd_pos'], kp_att=gains['kp_att'], kd_att=gains['kd_att'],
            link_rate_tau=gains['link_rate_tau'])
        return cfg, dt
    cfg = core.PayloadControlConfig(
        pinv=pinv, reference=reference_config(flat, gains), k_p=gains['k_p'],
        k_a=gains['k_a'], k_a_yaw=gains.get('k_a_yaw') or None,   # 0 = k_a
        amfc1=_amfc(gains, 'amfc1'), amfc2=_amfc(gains, 'amfc2'),
        vel_ff_gain=gains['vel_ff_gain'], acc_ff_gain=gains['acc_ff_gain'],
        dxd_source=gains['dxd_source'],
        levant=LevantConfig(k1=gains['levant.k1'], k2=gains['levant.k2'],
                            eps=gains['levant.smoothing']),
        link_rate_ff=gains['link_rate_ff'], link_rate_tau=gains['link_rate_tau'],
        backend=flat['control.backend'])
    return cfg, dt
