"""Bounds between keys of an experiment: values each valid alone that the run cannot use together.

The schema checks each key alone (types, signs, finite and in-range numbers). These checks relate
a key to the run's length and sampling period ``T``, which fix what is meaningful:

- a sensor delay must be shorter than the run (else the controller never sees the arm move);
- a record step must not be longer than the run (else one row is kept);
- the controller samples the desired path and the disturbances every ``T``: a circle lap or a
  pulse train shorter than ``2 T``, a sine faster than ``1 / (2 T)`` (Nyquist), a move or a
  waypoint interval shorter than ``T`` cannot be followed (and a period of 1e-300 s overflowed
  its angular rate);
- a list with one value per move or per waypoint must have that many values.

:func:`check_bounds` raises on the first violation, naming the key, the value and what would be
valid.
"""

from __future__ import annotations

from voltarm.config.schema import (
    CircleSection,
    ExperimentConfig,
    LineSection,
    PointToPointSection,
    PulseTrainSection,
    SineSection,
    WaypointsSection,
)
from voltarm.errors import ConfigError


def check_bounds(config: ExperimentConfig) -> None:
    """Refuse values that are valid alone but meaningless for this run's length and ``T``.

    Raises:
        ConfigError: Naming the key, its value and the valid range.
    """
    T = config.sampling_period
    ticks = config.duration / T
    _check_record(config, ticks)
    _check_trajectory(config, T)
    _check_disturbances(config, T)


def _check_record(config: ExperimentConfig, ticks: float) -> None:
    delay = config.uncertainty.sensor.delay_ticks
    if delay > 0 and delay >= ticks:
        raise ConfigError(
            f"uncertainty.sensor.delay_ticks: {delay} ticks is not shorter than the run "
            f"({ticks:.6g} ticks of {config.sampling_period:g} s): the controller would never "
            "see the arm move; give fewer ticks"
        )
    every = config.outputs.record_every
    if every != "auto" and every > max(ticks, 1.0):
        raise ConfigError(
            f"outputs.record_every: {every} is more than the run's {ticks:.6g} ticks: the "
            "record would keep its first tick only; give at most the number of ticks, or auto"
        )


def _check_trajectory(config: ExperimentConfig, T: float) -> None:
    sec = config.trajectory
    if isinstance(sec, CircleSection) and sec.period < 2 * T:
        raise ConfigError(
            f"trajectory.period: {sec.period:g} s is shorter than two sampling periods "
            f"(2 T = {2 * T:g} s): the controller, which samples the path every T, cannot see "
            "a lap; give a period of at least 2 T"
        )
    if isinstance(sec, LineSection) and sec.duration < T:
        raise ConfigError(
            f"trajectory.duration: {sec.duration:g} s is shorter than one sampling period "
            f"(T = {T:g} s): the move would be a jump between two ticks; give at least T"
        )
    if isinstance(sec, PointToPointSection):
        moves = len(sec.points) - 1
        durations = sec.segment_duration
        if isinstance(durations, list):
            if len(durations) != moves:
                raise ConfigError(
                    f"trajectory.segment_duration: {len(durations)} durations for {moves} "
                    f"moves ({len(sec.points)} points): give one duration, or one per move"
                )
        else:
            durations = [durations]
        short = next((d for d in durations if d < T), None)
        if short is not None:
            raise ConfigError(
                f"trajectory.segment_duration: {short:g} s is shorter than one sampling "
                f"period (T = {T:g} s): the move would be a jump between two ticks; give at "
                "least T"
            )
    if isinstance(sec, WaypointsSection):
        if len(sec.times) != len(sec.points):
            raise ConfigError(
                f"trajectory.times: {len(sec.times)} times for {len(sec.points)} points: give "
                "one time per point"
            )
        gaps = [b - a for a, b in zip(sec.times, sec.times[1:], strict=False)]
        short = next((i for i, g in enumerate(gaps) if g < T), None)
        if short is not None:
            raise ConfigError(
                f"trajectory.times: waypoints {short} and {short + 1} are {gaps[short]:g} s "
                f"apart, less than one sampling period (T = {T:g} s); times must increase by "
                "at least T"
            )


def _check_disturbances(config: ExperimentConfig, T: float) -> None:
    for i, sec in enumerate(config.disturbance):
        if isinstance(sec, PulseTrainSection) and sec.period < 2 * T:
            raise ConfigError(
                f"disturbance[{i}].period: {sec.period:g} s is shorter than two sampling "
                f"periods (2 T = {2 * T:g} s): the disturbance is held over each period T; "
                "give at least 2 T"
            )
        if isinstance(sec, SineSection) and sec.frequency > 1 / (2 * T):
            raise ConfigError(
                f"disturbance[{i}].frequency: {sec.frequency:g} Hz is above the Nyquist "
                f"frequency 1 / (2 T) = {1 / (2 * T):g} Hz of the sampled disturbance: it "
                "would be applied as a slower one; give at most 1 / (2 T)"
            )
