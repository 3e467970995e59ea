"""When a drone agent computes, and with which inputs, in both timing modes (pure; no ROS).

Inputs: the onboard samples (``relative``: relative position / acceleration, ``imu``:
attitude and body rates; both from the simulator, stamped with the sample time) and the
radio (:class:`drone_agent.radio_fallback.RadioSample`, with its sequence number).

``lockstep``
    Step ``k`` is computed once ``relative``, ``imu`` and ``radio`` stamped ``k`` are all
    there (:class:`payload_common.lockstep.StepCollector`); the radio is then always fresh
    (age 0), so the computation is the one of the in-process run.
``realtime``
    Every onboard sample (``relative`` and ``imu`` of one stamp) triggers a step with the
    newest radio sample held, used according to its age
    (:func:`drone_agent.radio_fallback.radio_fields`); without any radio sample yet only
    the link filter steps and no command is computed.

An agent whose first onboard sample is stamped after ``t = 0`` joins a flight under way (a
respawn, docs/realtime.md): its state is then the law's ``initial_state(cfg, joining=True)``
(drone_agent.agent_control, step 8: the first command's own-weight estimate from the
drone's attitude). A graph starts every agent at step 0, so lockstep never joins.

The runner counts each fallback case and the radio samples lost (gaps in the sequence
numbers); the node adds the wall-time latency and publishes.
"""
from __future__ import annotations

from dataclasses import dataclass

from drone_agent import agent_control as core
from drone_agent import agent_io
from drone_agent import config as agent_config
from drone_agent import radio_fallback as rf
from payload_common import lockstep
from payload_common.timing import lost_from_sequence

LOCKSTEP, REALTIME = 'lockstep', 'realtime'
ONBOARD_SLOTS = ('relative', 'imu')


@dataclass(frozen=True)
class Computed:
    """One computed step.

    Attributes
    ----------
    stamp_ns : int
        Sim time of the onboard sample [ns] (the command's stamp).
    outputs : AgentOutputs or None
        None in case ``none`` (filter only, nothing to publish).
    case : str
        The radio case of :mod:`drone_agent.radio_fallback`.
    age_s : float or None
        Radio age [s].
    """

    stamp_ns: int
    outputs: core.AgentOutputs | None
    case: str
    age_s: float | None


class AgentRunner:
    """Trigger logic and state of one agent (module doc).

    Parameters
    ----------
    cfg : AgentConfig or BaselineAgentConfig
        Its law (``agent_control`` or ``baseline_agent``) is
        :func:`drone_agent.config.law`.
    dt : float
        Control period [s].
    fallback : radio_fallback.FallbackConfig
    timing : str
        ``'lockstep'`` or ``'realtime'``.
    """

    def __init__(self, cfg, dt: float, fallback: rf.FallbackConfig, timing: str) -> None:
        if timing not in (LOCKSTEP, REALTIME):
            raise ValueError(f'timing must be {LOCKSTEP!r} or {REALTIME!r}, got {timing!r}')
        self.cfg, self.dt, self.fallback, self.timing = cfg, dt, fallback, timing
        self.law = agent_config.law(cfg)
        self.state = self.law.initial_state(cfg)
        slots = ONBOARD_SLOTS + (('radio',) if timing == LOCKSTEP else ())
        self._sync = lockstep.StepCollector(slots)
        self.radio: rf.RadioSample | None = None
        self._radio_seq: int | None = None
        self.counts = {case: 0 for case in rf.CASES}
        self.joined = None          # set at the first onboard sample: joined mid-flight?
        self.radio_lost = 0
        self.radio_received = 0
        # The lockstep fast path (module doc): the compiled law's FlatStep, else None.
        self.flat = None
        if timing == LOCKSTEP and getattr(self.law, 'FlatStep', None) is not None:
            self.flat = self.law.FlatStep(cfg, dt)

    def _count_radio(self, seq: int) -> None:
        self.radio_received += 1
        if self._radio_seq is None or seq > self._radio_seq:
            self.radio_lost += lost_from_sequence(self._radio_seq, seq)
            self._radio_seq = int(seq)

    def on_radio(self, seq: int, sample: rf.RadioSample) -> tuple:
        """A radio sample arrived. Returns ``(status, computed or None)`` (status of the
        lockstep collector, ``NEW`` in real time)."""
        self._count_radio(seq)
        if self.radio is None or sample.stamp_ns > self.radio.stamp_ns:
            self.radio = sample
        if self.timing == REALTIME:
            return lockstep.NEW, None
        return self._add('radio', sample.stamp_ns, sample)

    def on_onboard(self, slot: str, stamp_ns: int, fields: dict) -> tuple:
        """An onboard sample (``slot`` in ``relative``, ``imu``) arrived, its share of the
        :class:`AgentInputs` fields. Returns ``(status, computed or None)``."""
        return self._add(slot, stamp_ns, fields)

    def on_flat(self, slot: str, stamp_ns: int, values: tuple, seq: int | None = None) -> tuple:
        """The lockstep fast path (:attr:`flat` set): one checked input as its flat floats
        (``relative``: :func:`drone_agent.agent_io.relative_flat`, ``imu``: ``imu_flat``,
        ``radio``: ``radio_flat``'s values with its ``seq``). Returns what
        :meth:`on_onboard` / :meth:`on_radio` return for the same message; :attr:`radio`
        is not kept (lockstep computes with the radio of the step)."""
        if slot == 'radio':
            self._count_radio(seq)
        status, parts = self._sync.add(slot, stamp_ns, values)
        if parts is None:
            return status, None
        self._join(stamp_ns)
        done = self.flat(self.state, parts['relative'], parts['imu'], parts['radio'])
        if done is None:   # refused: the reference's inputs raise the reference's error
            onboard = {'relative': agent_io.relative_from_flat(parts['relative']),
                       'imu': agent_io.imu_from_flat(parts['imu'])}
            return status, self._compute(stamp_ns, onboard,
                                         agent_io.sample_from_flat(stamp_ns, parts['radio']))
        self.state, out = done
        self.counts[rf.FRESH] += 1
        return status, Computed(stamp_ns, out, rf.FRESH, 0.0)

    def _join(self, stamp_ns: int) -> None:
        """At the first computed sample: joined mid-flight (module doc) if after t = 0."""
        if self.joined is None:
            self.joined = stamp_ns > 0
            if self.joined:
                self.state = self.law.initial_state(self.cfg, joining=True)

    def _add(self, slot: str, stamp_ns: int, part) -> tuple:
        status, parts = self._sync.add(slot, int(stamp_ns), part)
        if parts is None:
            return status, None
        radio = parts.pop('radio', None) if self.timing == LOCKSTEP else self.radio
        return status, self._compute(int(stamp_ns), parts, radio)

    def _compute(self, stamp_ns: int, onboard: dict, radio) -> Computed:
        """Raises ValueError (the core's checks) without changing the state."""
        self._join(stamp_ns)
        case, age_s, fields = rf.radio_fields(self.fallback, radio, stamp_ns)
        rel, imu = onboard['relative'], onboard['imu']
        if case == rf.NONE:
            self.state = rf.filter_only_step(self.cfg, self.state, rel['rel_pos_world'],
                                             rel['rel_acc_world'], self.dt)
            self.counts[case] += 1
            return Computed(stamp_ns, None, case, None)
        inputs = core.AgentInputs(**rel, **imu, **fields)
        self.state, out = self.law.step(self.cfg, self.state, inputs, self.dt)
        self.counts[case] += 1
        return Computed(stamp_ns, out, case, age_s)
