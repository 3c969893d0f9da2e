"""The nodes' own parameters, as dataclasses: the docstrings are the parameter descriptions.

Each node declares its settings with :func:`jaw_tasks.ros.parameters.declare_config` (prefix
``''``), as it declares ``model.*`` and ``controller.*`` from :class:`~jaw_sim.model.ModelConfig` and
:class:`~jaw_inverse.settings.ControllerConfig`: one source for a parameter's default, range and
description (the numpydoc ``Parameters`` entry, :func:`jaw_sim.config.field_descriptions`).
"""
from __future__ import annotations

from dataclasses import dataclass

from jaw_sim.errors import ConfigError
from jaw_tasks.core.plausibility import PlausibilityLimits
from jaw_tasks.core.postures import POSTURES
from jaw_tasks.core.tasks import TASKS
from jaw_tasks.io.recording import POSE_POINTS
from jaw_tasks.ros.parameters import setting
from jaw_tasks.wire.validation import MAX_CONSECUTIVE_BAD_FRAMES

#: What the plausibility monitor of a sampled stream does on an implausible target.
MONITOR_ACTIONS = ('stop', 'hold', 'off')

__all__ = ['PACES', 'ControllerSettings', 'RecorderSettings', 'SimulatorSettings', 'StreamerSettings',
           'TaskOptions']

#: How the streamer paces its targets (parameter ``pace``).
PACES = ('clock', 'wall')
#: Range of the time step, s.
H_RANGE_S = (1e-6, 0.01)


@dataclass(frozen=True)
class SimulatorSettings:
    """Parameters of the ``simulator`` node.

    Parameters
    ----------
    h_s : float
        Time step, s.
    initial_posture : str
        Start posture (at rest).
    duration_s : float
        Sim time to run, s (0: until stopped).
    lock_step : bool
        Step on activations (true) or on the wall clock.
    activation_timeout_s : float
        Lock-step: wall time to wait for the activations of a step; real time: for the first answer, s.
    realtime_wait_s : float
        Real time: how long a due step waits for the answer to its state (from the due time, or from
        when the state went out if later), s; then it holds the previous activations (a late step).
    start_timeout_s : float
        Wall time to wait for the controller and subscribers before the first step, s.
    min_subscribers : int
        Matched /jaw/state subscribers required before the first step.
    clock_period_s : float
        Sim time between /clock messages, s (0: every step); a lock-step task streamer must look at
        least this far ahead.
    marker_rate_hz : float
        /jaw/markers rate in sim time, Hz (0: off).
    marker_fragment_triangles : int
        Triangles of the fragment marker mesh.
    diagnostics_period_s : float
        Sim time between the periodic /jaw/simulator/diagnostics (steps, late steps so far, achieved
        step rate), s (0: only the final one).
    actuation_delay_steps : int
        Lock-step: apply the answer to the state at t_i at the step from t_(i+d) (a known actuation
        delay of d steps, deterministic; 0: none); the zero activations before.
    """

    h_s: float = setting(1e-3, float_range=H_RANGE_S)
    initial_posture: str = setting('REST', choices=POSTURES)
    duration_s: float = setting(0.0, float_range=(0.0, 1e6))
    lock_step: bool = setting(True)
    activation_timeout_s: float = setting(10.0, float_range=(1e-3, 3600.0), live=True)
    realtime_wait_s: float = setting(1e-3, float_range=(0.0, 1.0))
    start_timeout_s: float = setting(60.0, float_range=(0.0, 3600.0))
    min_subscribers: int = setting(1, int_range=(0, 100))
    clock_period_s: float = setting(0.0, float_range=(0.0, 1.0))
    marker_rate_hz: float = setting(30.0, float_range=(0.0, 1000.0))
    marker_fragment_triangles: int = setting(1500, int_range=(4, 100000))
    diagnostics_period_s: float = setting(1.0, float_range=(0.0, 1e6))
    actuation_delay_steps: int = setting(0, int_range=(0, 1000))

    def __post_init__(self) -> None:
        if self.actuation_delay_steps and not self.lock_step:
            raise ConfigError(f'actuation_delay_steps: {self.actuation_delay_steps} needs lock_step: true '
                              f'(real time has delays of its own)')


@dataclass(frozen=True)
class ControllerSettings:
    """Parameters of the ``inverse_controller`` node (besides ``model.*`` and ``controller.*``).

    Parameters
    ----------
    h_s : float
        Time step of the simulation it drives, s.
    lock_step : bool
        Wait for complete targets (true) or track the latest.
    max_bad_target_frames : int
        Bad /jaw/target_pose frames in a row a run survives (each is rejected with a warning and
        counted, the previous target held); one more ends the run.
    target_stream : bool
        /jaw/target_pose is a sampled stream at its own rate (motion capture): interpolated per step
        on SE(3), as ``stream.*`` says (:class:`StreamSettings`).
    """

    h_s: float = setting(1e-3, float_range=H_RANGE_S)
    lock_step: bool = setting(True)
    max_bad_target_frames: int = setting(MAX_CONSECUTIVE_BAD_FRAMES, int_range=(0, 1_000_000))
    target_stream: bool = setting(False)


#: ``stream.delay_s`` that means one sample interval, measured from the stream (real time).
MEASURED_DELAY = -1.0


@dataclass(frozen=True)
class StreamSettings:
    """How the controller reads a sampled target stream (``stream.*``, with ``target_stream: true``).

    Parameters
    ----------
    horizon_s : float
        Longest extrapolation past the newest sample, s; past it the target is held.
    delay_s : float
        Read the stream this much in the past, s; -1 (default): in real time one sample interval,
        measured from the stream (jaw_tasks.core.target_stream), in lock-step 0.
    blend_s : float
        Real time: a new sample's correction of an extrapolated target is blended in over this
        time, s (0: applied at once).
    point : str
        Body point interpolated between samples, at which the frame target's translation is measured.
    rotation_weight_m : float
        Rotation against translation, m/rad (0: the preset's ratio).
    monitor : str
        Plausibility monitor (jaw_tasks.core.plausibility): 'stop' (ERROR, the controller stops),
        'hold' (keep the last plausible target) or 'off'.
    monitor_max_rotation_rad : float
        Monitor: largest rotation of the jaw from IP (target or state), rad.
    monitor_max_condyle_shift_m : float
        Monitor: largest displacement of either condyle from IP (target or state), m.
    monitor_max_incisor_speed_m_s : float
        Monitor: largest incisor speed (target or state), m/s.
    monitor_max_angular_speed_rad_s : float
        Monitor: largest angular speed (target or state), rad/s.
    monitor_max_tracking_error_m : float
        Monitor: largest distance of the incisor from its target, m.
    compensate_latency : bool
        Answer for the step at which the activations will be applied (jaw_tasks.core.latency): the
        state there predicted with the controller's model, that step's target; the steps ahead are
        actuation_delay_steps plus, with measure_latency, the lag the previous answer measured.
    actuation_delay_steps : int
        Known delay between an answer and its application, steps (the simulator's actuation_delay_steps).
    measure_latency : bool
        Real time: also compensate the lag measured on the wall clock (off by default: on this
        machine it made real-time tracking worse, docs/motion_capture.md).
    step_wait_s : float
        Real time: how long the simulator waits for a due step's answer (its realtime_wait_s), s.
    """

    horizon_s: float = setting(0.03, float_range=(0.0, 1.0))
    delay_s: float = setting(MEASURED_DELAY, float_range=(MEASURED_DELAY, 1.0))
    blend_s: float = setting(0.02, float_range=(0.0, 1.0))
    point: str = setting('lower_incisor', choices=POSE_POINTS)
    rotation_weight_m: float = setting(0.0, float_range=(0.0, 10.0))
    monitor: str = setting('stop', choices=MONITOR_ACTIONS)
    monitor_max_rotation_rad: float = setting(PlausibilityLimits.max_rotation_rad, float_range=(0.0, 3.2))
    monitor_max_condyle_shift_m: float = setting(PlausibilityLimits.max_condyle_shift_m, float_range=(0.0, 0.1))
    monitor_max_incisor_speed_m_s: float = setting(PlausibilityLimits.max_incisor_speed_m_s, float_range=(0.0, 10.0))
    monitor_max_angular_speed_rad_s: float = setting(PlausibilityLimits.max_angular_speed_rad_s,
                                                     float_range=(0.0, 100.0))
    monitor_max_tracking_error_m: float = setting(PlausibilityLimits.max_tracking_error_m, float_range=(0.0, 0.1))
    compensate_latency: bool = setting(True)
    actuation_delay_steps: int = setting(0, int_range=(0, 1000))
    measure_latency: bool = setting(False)
    step_wait_s: float = setting(1e-3, float_range=(0.0, 1.0))


@dataclass(frozen=True)
class StreamerSettings:
    """Parameters of the ``task_streamer`` node (besides ``model.*`` and ``task_options.*``).

    Parameters
    ----------
    task : str
        Task to stream.
    h_s : float
        Time step of the simulation, s.
    lookahead_steps : int
        At tick t_i publish the targets up to t_(i+L); L > 1 takes the streamer off the lock-step
        critical path; L must be at least the clock period in steps.
    pace : str
        'clock': release targets on /clock ticks (lock-step); 'wall': every h_s of wall time, like a
        motion-capture stream, at the sim time extrapolated from the latest tick (real time).
    min_subscribers : int
        Matched /jaw/target_pose subscribers before the first target goes out.
    """

    task: str = setting('rest_to_open', choices=sorted(TASKS))
    h_s: float = setting(1e-3, float_range=H_RANGE_S)
    lookahead_steps: int = setting(1, int_range=(1, 1000))
    pace: str = setting('clock', choices=PACES)
    min_subscribers: int = setting(1, int_range=(0, 100))


@dataclass(frozen=True)
class TaskOptions:
    """``task_options.*`` of the ``task_streamer``: each at its default means "the task's default".

    Parameters
    ----------
    duration_s : float
        Length of the run, s (0: the task default).
    bite_force_N : float
        Clench: target bite force, N (0: the paper value).
    force_ramp_s : float
        Clench: force ramp time, s (-1: the task default).
    """

    duration_s: float = setting(0.0, float_range=(0.0, 1e6))
    bite_force_N: float = setting(0.0, float_range=(0.0, 1e6))
    force_ramp_s: float = setting(-1.0, float_range=(-1.0, 1e6))

    def given(self) -> dict[str, float]:
        """The options that differ from their defaults (the others take the task's default)."""
        default = TaskOptions()
        return {k: v for k, v in vars(self).items() if v != getattr(default, k)}


@dataclass(frozen=True)
class RecorderSettings:
    """Parameters of the ``recorder`` node.

    Parameters
    ----------
    bag_path : str
        Bag folder to create (must not exist).
    lock_step : bool
        Transient-local readers (lock-step graph).
    discovery_period_s : float
        Wall-clock period of the search for new topics, s (0: graph topics only).
    compression : str
        Chunk compression.
    flush_every_messages : int
        Close a chunk after this many messages.
    flush_interval_s : float
        Close a chunk after this much receive time, s.
    batch_messages : int
        Send the queued messages to the writer process when this many are queued.
    batch_interval_s : float
        ... or when the oldest was queued this long ago (wall clock), s.
    poll_period_s : float
        Take the received messages every ... s of wall time.
    """

    bag_path: str = setting('')
    lock_step: bool = setting(True)
    discovery_period_s: float = setting(1.0, float_range=(0.0, 60.0))
    compression: str = setting('zstd', choices=('zstd', 'lz4', 'none'))
    flush_every_messages: int = setting(1000, int_range=(1, 1_000_000))
    flush_interval_s: float = setting(0.5, float_range=(0.001, 60.0))
    batch_messages: int = setting(64, int_range=(1, 10_000))
    batch_interval_s: float = setting(0.02, float_range=(0.001, 10.0))
    poll_period_s: float = setting(0.005, float_range=(0.0001, 0.1))
