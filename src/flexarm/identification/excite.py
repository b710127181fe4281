"""Experiments to record: an input for a real rig, simulated first on the scenario's plant.

Three kinds of voltage, each ``offset + amplitude · s(t)`` with |s| ≤ 1, sampled at the
rig's sample time and held (zero-order hold):

- ``prbs``: a random binary sequence ±1 held for ``period`` seconds at a time (seeded);
- ``chirp``: a sine sweeping linearly from ``band[0]`` to ``band[1]`` Hz over the duration;
- ``steps``: random levels in [−1, 1] held for ``period`` seconds each (seeded).

:func:`excite` checks the input against the amplifier (|offset| + amplitude ≤ u_sat),
replays it open loop through the scenario's plant and refuses it when the motor or tip
angle leaves the stated range (naming when and how far): what a rig will play stays where
the simulation says. :func:`measured_signals` applies the scenario's ``[sensors]`` model
to the simulated run (encoder quantisation of θm, θ̇m by differencing, noise and offset on
Γ_l, as the engine's controllers see them): the synthetic log of such an experiment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_write
from ..errors import ParameterError

__all__ = ["KINDS", "Excitation", "excitation", "excite", "measured_signals", "write_input"]

KINDS = ("prbs", "chirp", "steps")
#: the default angle range an experiment must stay in [deg]
DEFAULT_ANGLE_RANGE_DEG = (-45.0, 90.0)


def excitation(kind: str, *, duration: float, sample_time: float, amplitude: float,
               offset: float = 0.0, period: float = 0.05, band=(0.1, 5.0),
               seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(t, u): the input of ``kind`` (:data:`KINDS`) on t = 0, T, …, duration."""
    if kind not in KINDS:
        raise ParameterError(f"--kind {kind!r}: valid kinds are {', '.join(KINDS)}")
    for name, value, ok, rng in (
            ("duration", duration, duration > 0 and duration <= 1e5, "0 < duration ≤ 1e5 s"),
            ("sample_time", sample_time, 0 < sample_time <= 1.0, "0 < sample_time ≤ 1 s"),
            ("amplitude", amplitude, amplitude >= 0, "amplitude ≥ 0 V"),
            ("period", period, period >= sample_time, "period ≥ the sample time")):
        if not (math.isfinite(value) and ok):
            raise ParameterError(f"--{name.replace('_', '-')} {value!r}: valid range {rng}")
    n = int(round(duration / sample_time))
    if n < 1 or n > 10_000_000:
        raise ParameterError(f"--duration {duration!r} at --sample-time {sample_time!r}: "
                             f"{n} samples; valid range 1 … 10 000 000")
    t = np.arange(n + 1) * sample_time
    rng_ = np.random.default_rng(np.random.SeedSequence(seed))
    hold = max(1, int(round(period / sample_time)))
    blocks = n // hold + 1
    if kind == "prbs":
        s = np.repeat(rng_.choice((-1.0, 1.0), size=blocks), hold)[: n + 1]
    elif kind == "steps":
        s = np.repeat(rng_.uniform(-1.0, 1.0, size=blocks), hold)[: n + 1]
    else:
        f0, f1 = (float(b) for b in band)
        if not (0 <= f0 < f1 <= 0.5 / sample_time):
            raise ParameterError(f"--band {f0!r}:{f1!r}: valid range 0 ≤ f0 < f1 ≤ "
                                 f"{0.5 / sample_time:g} Hz (Nyquist)")
        s = np.sin(2 * np.pi * (f0 * t + 0.5 * (f1 - f0) * t**2 / duration))
    return t, offset + amplitude * s


@dataclass(frozen=True)
class Excitation:
    """An input checked on the scenario's plant: ``t``, ``voltage``, the open-loop
    ``result`` (a SimulationResult) and the angle range it stayed in [rad]."""

    t: np.ndarray
    voltage: np.ndarray
    kind: str
    result: Any
    scenario: Any
    angle_range: tuple[float, float]

    def measured(self) -> dict[str, np.ndarray]:
        """The run as the scenario's sensors measure it (:func:`measured_signals`)."""
        return measured_signals(self.result, self.scenario.sensors)


def excite(scenario, kind: str = "prbs", *, amplitude: float = 3.0, offset: float = 1.0,
           duration: float | None = None, period: float = 0.2, band=(0.1, 5.0),
           seed: int = 0, angle_range_deg=DEFAULT_ANGLE_RANGE_DEG, overrides=None) -> Excitation:
    """An input of ``kind`` for the scenario's rig (its sample time, its duration unless
    given), replayed open loop on its plant and refused if it leaves the angle range.

    The defaults (±3 V around +1 V, 0.2 s per level) take the paper's arm into its surface
    for about a third of the time and out again; for another arm, check the contact share
    it reports (``result.signals["contact"]``) and the angles."""
    from ..control.replay import VoltageReplay  # deferred: numba
    from ..io.scenario import scenario_of  # deferred: numba
    from ..params import SimSettings  # deferred: pydantic
    from ..sim.engine import simulate  # deferred: numba

    s = scenario_of(scenario, overrides)
    T = s.sim.sample_time
    duration = s.sim.duration if duration is None else float(duration)
    usat = s.plant.motor.saturation_voltage
    if not abs(offset) + amplitude <= usat:
        raise ParameterError(f"--offset {offset!r} --amplitude {amplitude!r}: |offset| + "
                             f"amplitude = {abs(offset) + amplitude:g} V; valid range ≤ u_sat "
                             f"= {usat:g} V (the amplifier's limit)")
    low, high = (math.radians(a) for a in angle_range_deg)
    if not low < high:
        raise ParameterError(f"--angle-range {angle_range_deg!r}: valid range LOW < HIGH [deg]")
    t, u = excitation(kind, duration=duration, sample_time=T, amplitude=amplitude,
                      offset=offset, period=period, band=band, seed=seed)
    settings = SimSettings(**{**s.sim.model_dump(), "duration": duration, "log_every": 1})
    res = simulate(s.plant, VoltageReplay(voltage=u), settings, initial=s.initial,
                   sensors=s.sensors)
    if res.status != "completed":
        raise ParameterError(f"the {kind} input does not simulate on {s.name}'s plant: "
                             f"{res.message}")
    for name in ("motor_angle", "tip_angle"):
        y = res.signals[name]
        out = np.flatnonzero((y < low) | (y > high))
        if out.size:
            k = out[0]
            raise ParameterError(
                f"the {kind} input takes the {name.replace('_', ' ')} to "
                f"{math.degrees(y[k]):.1f}° at t = {t[k]:.3f} s, outside --angle-range "
                f"{angle_range_deg[0]:g}:{angle_range_deg[1]:g}°: lower the amplitude or the "
                "offset, shorten the duration, or widen the range")
    return Excitation(t=t, voltage=u, kind=kind, result=res, scenario=s,
                      angle_range=(low, high))


def measured_signals(result, sensors) -> dict[str, np.ndarray]:
    """The logged signals as a rig measures them under ``sensors`` (SensorParams): θm
    quantised by the encoder, θ̇m true or by backward difference, Γ_l with its offset and
    white noise (the engine's seeded sequence); θt and F_e as simulated."""
    from ..sim.engine import sensor_vectors  # deferred: numba

    sig = result.signals
    T = result.settings.sample_time
    thm = np.asarray(sig["motor_angle"], dtype=float).copy()
    if sensors.encoder_resolution > 0:
        q = sensors.encoder_resolution
        thm = q * np.floor(thm / q + 0.5)
    if sensors.velocity == "difference":
        dthm = np.concatenate([[0.0], np.diff(thm) / T])
    else:
        dthm = np.asarray(sig["motor_rate"], dtype=float).copy()
    gl = np.asarray(sig["coupling_torque"], dtype=float) + sensors.torque_offset
    _, noise = sensor_vectors(sensors, result.settings.n_ticks)  # the engine's own sequence
    if noise.size:
        gl = gl + noise[: gl.size]
    return {"motor_angle": thm, "motor_rate": dthm,
            "tip_angle": np.asarray(sig["tip_angle"], dtype=float).copy(),
            "contact_force": np.asarray(sig["contact_force"], dtype=float).copy(),
            "coupling_torque": gl}


def write_input(path, t, voltage) -> Path:
    """The input as CSV a rig can play: ``time [s]``, ``voltage [V]``, atomically."""
    import pandas as pd

    frame = pd.DataFrame({"time [s]": np.asarray(t, dtype=float),
                          "voltage [V]": np.asarray(voltage, dtype=float)})
    return atomic_write(Path(path), lambda tmp: frame.to_csv(tmp, index=False,
                                                             float_format="%.17g"))
