"""``simulate``: one entry point for the compiled, Python-loop and checking paths.

``method="compiled"`` (default)
    the whole loop — plant, events and a compiled controller — in one numba kernel.
``method="python"``
    a Python loop over samples calling the compiled plant between them; any
    object with ``step(k, t, y) -> u`` can be the controller.
``method="checking"``
    the Python loop with the plant integrated by SciPy ``solve_ivp`` and exact
    event location — the independent check of the compiled path.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.base import CompiledController, PythonStepper
from .._jit import call_compiled, compiled_or_cached
from ..errors import ParameterError
from ..params import InitialState, PlantParams, SensorParams, SimSettings
from ..plant.layout import read_common_slots
from ..plant.layout import EV_BREAKAWAY, EVENT_NAMES, MODE_CONTACT, MODE_SLIP, NY, P_USAT, Y_THM
from ..plant.model import compiled as compiled_plant
from ..plant.model import fastest_rate, fastest_rates, initial_state, model_of, with_derived
from ..plant.model import plant_vector as plant_vector_of
from ..control.trajectory import ConstantTrajectory
from . import compile_ahead
from ._codegen import loop_module
from .cost import MAX_AUTO_SUBSTEPS, check_substeps  # capped, naming the parameter (issue 14)
from . import _kernel as K
from ._online_metrics import (
    FORCE_WINDOW_S,
    M_FD,
    M_LAM,
    M_LAM_INDEX,
    M_TC,
    M_TF,
    M_TLAST,
    M_TP,
    M_TRAJ,
    M_USAT,
    NMA,
    NMC,
    metrics_events,
    metrics_reset,
    t_c_slot,
)
from .records import Horizon, RunEnd, RunInputs, RunOutputs, SampleContext
from .result import Event, SimulationResult
from .status import Status

METHODS = ("compiled", "python", "checking")
#: capacity of the event log (events beyond it are counted, not stored)
MAX_EVENTS = 100_000


def choose_substeps(p: np.ndarray, settings: SimSettings) -> int:
    """RK4 sub-steps per sample: given, or enough that h·|λ_fastest| ≤ step_stiffness."""
    if settings.substeps is not None:
        return settings.substeps
    return check_substeps(p, settings, _auto_substeps(fastest_rate(p), settings))


def _auto_substeps(rate: float, settings: SimSettings) -> int:
    return max(1, math.ceil(settings.sample_time * rate / settings.step_stiffness - 1e-9))


def substep_counts(P: np.ndarray, settings: SimSettings) -> tuple[np.ndarray, list[str]]:
    """:func:`choose_substeps` of every row of a stack of plant vectors (the rates in one
    batched call, :func:`flexarm.plant.model.fastest_rates`): the counts, and for each row
    "" or the message of the ParameterError :func:`choose_substeps` raises for it (its
    count 0)."""
    n = P.shape[0]
    if settings.substeps is not None:
        return np.full(n, settings.substeps, dtype=np.int64), [""] * n
    counts = np.zeros(n, dtype=np.int64)
    errors = [""] * n
    rates = fastest_rates(P)
    finite = np.isfinite(rates)
    # _auto_substeps of every finite rate at once: the same operations in the same order
    # on float64 (np.ceil of a float is math.ceil's integer)
    with np.errstate(over="ignore", invalid="ignore"):
        auto = np.ceil(settings.sample_time * np.where(finite, rates, 0.0)
                       / settings.step_stiffness - 1e-9)
    fits = finite & (auto <= MAX_AUTO_SUBSTEPS)
    counts[fits] = np.maximum(1, auto[fits]).astype(np.int64)
    for i in np.flatnonzero(~fits):
        try:  # the one-run path says why (and raises what it raises)
            counts[i] = choose_substeps(P[i], settings)
        except ParameterError as exc:
            errors[i] = str(exc)
    return counts, errors


def _check_types(plant, settings, initial):
    for name, value, cls in (("plant", plant, PlantParams), ("settings", settings, SimSettings),
                             ("initial", initial, InitialState)):
        if not isinstance(value, cls):
            raise ParameterError(f"{name} must be a flexarm.params.{cls.__name__}, "
                                 f"got {type(value).__name__}")


def simulate(plant: PlantParams, controller, settings: SimSettings | None = None, *,
             initial: InitialState | None = None, method: str = "compiled",
             sensors: SensorParams | None = None, metric_windows: tuple = (3.0, 4.5),
             plant_vector: np.ndarray | None = None, checking_rtol: float = 1e-11,
             raise_on_failure: bool = False) -> SimulationResult:
    """Simulate the sampled closed loop plant + controller.

    Parameters
    ----------
    plant : PlantParams
        Block I parameters (SI).
    controller : CompiledController or object with ``step(k, t, y)``
        The discrete controller, sampled every ``settings.sample_time``.
    settings : SimSettings, optional
        Sample time, duration, sub-steps, divergence bounds.
    initial : InitialState, optional
        Initial plant state (default: at rest at zero).
    sensors : SensorParams, optional
        Encoder quantisation, velocity by differencing, coupling-torque noise/offset,
        one-sample computation delay (default: ideal, as in the paper).
    metric_windows : (t_c, t_p)
        Windows of eq. (54) for the metrics accumulated inside the kernel [s]; t_c may be
        ``"contact"`` (the windows follow the first contact, :mod:`._online_metrics`).
    method : {"compiled", "python", "checking"}
        Which path integrates the loop (see module docstring).
    plant_vector : ndarray, optional
        Advanced: a prepared kernel parameter vector (e.g. a test plant) used instead of
        ``plant``'s own; its derived slots are recomputed from the primary ones.
    checking_rtol : float
        Relative tolerance of ``solve_ivp`` on the checking path.
    raise_on_failure : bool
        Raise :class:`flexarm.errors.SimulationError` instead of returning a failed result.
    """
    settings = settings if settings is not None else SimSettings()
    initial = initial if initial is not None else InitialState()
    sensors = sensors if sensors is not None else SensorParams()
    _check_types(plant, settings, initial)
    if not isinstance(sensors, SensorParams):
        raise ParameterError(f"sensors must be a flexarm.params.SensorParams, got "
                             f"{type(sensors).__name__}")
    if method not in METHODS:
        raise ParameterError(f"method = {method!r}: valid methods are {list(METHODS)}")
    compiled = isinstance(controller, CompiledController)
    if method == "compiled" and not compiled:
        raise ParameterError(
            f"method = 'compiled' needs a compiled controller (flexarm.control.base."
            f"CompiledController); got {type(controller).__name__}: use method='python'"
        )
    stepper = None if compiled else PythonStepper(controller)

    if plant_vector is None:
        p = plant_vector_of(plant)
    else:
        p = with_derived(plant_vector)
        if model_of(p).NAME == plant.link_model:  # record the plant that runs, not `plant`
            plant = read_common_slots(p, plant)
    x0 = initial_state(p, initial)
    ahead = compile_ahead.Helper()
    if method == "compiled":
        kernel = loop_module(model_of(p), x0.shape[0], type(controller).step_function)
        if not compiled_or_cached(kernel.closed_loop):  # a first run: the plant's part
            ahead = compile_ahead.start(model_of(p), x0.shape[0])  # on the other core
    nsub = choose_substeps(p, settings)
    n = settings.n_ticks
    names = tuple(controller.internal_names) if compiled else stepper.internal_names
    # every entry read back is written first (rows up to the last logged sample, events up
    # to the count), so the logs need no zeroing: np.empty costs nothing for unused pages
    every = settings.log_every  # the trace keeps samples 0, every, 2·every, …
    sig = np.empty((K.NSIG, settings.n_logged))  # signal-major: each signal a contiguous row
    internals = np.empty((max(1, len(names)), settings.n_logged))
    ev_t = np.empty(MAX_EVENTS)
    ev_code = np.empty(MAX_EVENTS, dtype=np.int64)
    ev_x = np.empty(MAX_EVENTS * x0.shape[0])
    info = np.zeros(K.NINFO, dtype=np.int64)
    x_end = np.zeros(x0.shape[0])
    sp, gl_noise = sensor_vectors(sensors, n)
    mc = metric_config(plant, p, controller, names, settings, metric_windows)
    ma = np.zeros(NMA)

    if method == "compiled":
        cp = np.ascontiguousarray(controller.parameter_vector(plant, settings), dtype=float)
        cs = np.ascontiguousarray(controller.initial_state(plant, settings), dtype=float).copy()
        call_compiled(kernel.closed_loop, RunInputs(p, x0, cp, cs, nsub, sp, gl_noise, mc),
                      horizon_of(settings),
                      RunOutputs(sig, internals, every, ev_t, ev_code, ev_x, True, ma, info,
                                 x_end), before=lambda: ahead.finish(kernel))
        ahead.stop()  # (compiled by another process meanwhile: not waited for)
    else:
        if compiled:
            stepper = controller.stepper(plant, settings)
        stepper.reset()
        if method == "checking":
            from .checking import CheckingIntegrator  # deferred: scipy

            advance_fn = CheckingIntegrator(p, rtol=checking_rtol).advance
        else:
            advance_fn = compiled_plant(p).advance
        _python_loop(p, x0, stepper, names, nsub, settings, advance_fn, sp, gl_noise, mc, ma,
                     sig, internals, ev_t, ev_code, ev_x, info, x_end)

    return _make_result(sig, internals, names, ev_t, ev_code, ev_x, info, x_end, plant,
                        settings, controller, method, nsub, raise_on_failure, sensors, ma, p, mc)


def sensor_vectors(sensors: SensorParams, n_ticks: int) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's sensor vector and the Γ_l noise sequence (numpy Generator, seeded)."""
    sp = np.zeros(K.NSP)
    sp[K.SP_ENCODER] = sensors.encoder_resolution
    sp[K.SP_DIFF_VELOCITY] = 1.0 if sensors.velocity == "difference" else 0.0
    sp[K.SP_GL_OFFSET] = sensors.torque_offset
    sp[K.SP_DELAY] = 1.0 if sensors.computation_delay else 0.0
    if sensors.torque_noise_std > 0.0:
        rng = np.random.default_rng(np.random.SeedSequence(sensors.seed))
        noise = rng.normal(0.0, sensors.torque_noise_std, n_ticks + 1)
    else:
        noise = np.zeros(0)
    return sp, noise


#: the slots of :func:`metric_config` that follow the plant (the rest follow the
#: controller, the settings and the windows): :func:`metric_configs` writes them per row
PLANT_METRIC_SLOTS = (M_LAM, M_USAT)


def metric_configs(plants, P, controllers, names, settings, windows) -> np.ndarray:
    """:func:`metric_config` of every row of a batch (plants, their vectors ``P`` and
    their controllers): the controller's part once per controller object, the plant's
    (:data:`PLANT_METRIC_SLOTS`) per row."""
    n = len(plants)
    MC = np.empty((n, NMC))
    done: dict[int, np.ndarray] = {}
    for i, (plant, c) in enumerate(zip(plants, controllers, strict=True)):
        row = done.get(id(c))
        if row is None:
            row = done[id(c)] = metric_config(plant, P[i], c, names, settings, windows)
        MC[i] = row
    MC[:, M_LAM] = [plant.environment.contact_ratio for plant in plants]
    MC[:, M_USAT] = P[:, P_USAT]
    return MC


def metric_config(plant, p, controller, names, settings, windows) -> np.ndarray:
    """Config of the in-kernel metrics: windows, F_d, true λ, λ̂ column, θd trajectory
    (the plant's slots: :data:`PLANT_METRIC_SLOTS`)."""
    t_c, t_p = windows
    mc = np.zeros(NMC)
    mc[M_TC], mc[M_TP], mc[M_TF] = t_c_slot(t_c), t_p, settings.duration
    mc[M_TLAST] = settings.duration - FORCE_WINDOW_S
    mc[M_FD] = float(getattr(controller, "desired_force", 0.0) or 0.0)
    mc[M_LAM] = plant.environment.contact_ratio
    mc[M_LAM_INDEX] = names.index("lambda_hat") if "lambda_hat" in names else -1
    mc[M_USAT] = p[P_USAT]
    traj = getattr(controller, "trajectory", None) or ConstantTrajectory()
    mc[M_TRAJ:] = traj.vector()
    return mc


def horizon_of(settings: SimSettings) -> Horizon:
    """The kernels' :class:`~flexarm.sim.records.Horizon` of a run's settings."""
    return Horizon(float(settings.sample_time), int(settings.n_ticks),
                   float(settings.divergence_angle), int(settings.max_events_per_tick))


def _python_loop(p, x0, stepper, names, nsub, settings, advance_fn, sp, gl_noise, mc, ma,
                 sig, internals, ev_t, ev_code, ev_x, info, x_end):
    """The kernel's loop in Python: the same per-sample pieces, any controller, any integrator
    (the compiled one of p's link model, or the checking path's)."""
    plant = compiled_plant(p)
    horizon = horizon_of(settings)
    T, n = horizon.T, horizon.n_ticks
    x = x0.copy()
    mode = np.zeros(2, dtype=np.int64)
    plant.initial_mode(x, p, mode)
    y = np.zeros(NY)
    ym = np.zeros(NY)
    n_ev = np.zeros(2, dtype=np.int64)
    ls = np.zeros(K.NLS)
    status, last = K.STATUS_COMPLETED, n
    row = np.zeros(internals.shape[0])
    ctx = SampleContext(p, int(nsub), sp, gl_noise, y, ym, ls, sig, row, mc, ma, ev_t, ev_code,
                        ev_x, n_ev)
    every = settings.log_every
    ls[K.LS_LOG_EVERY] = every
    metrics_reset(ma)
    for k in range(n + 1):
        plant.outputs(x, mode, p, y)
        K.sense(y, ym, sp, gl_noise, k, ls[K.LS_THM_PREV], T)
        ls[K.LS_THM_PREV] = ym[Y_THM]
        u_new = float(stepper.step(k, k * T, ym.copy()))
        if names:
            row[: len(names)] = np.asarray(stepper.internals)[: len(names)]
            if k % every == 0:
                internals[:, k // every] = row
        code, u, ua = K.tick_apply(k, u_new, x, y, horizon, ctx)
        if code == K.TICK_DIVERGED:
            status, last = K.STATUS_DIVERGED, k - 1
            break
        if code == K.TICK_LAST:
            break
        n0 = n_ev[0]
        if plant.update_mode_for_input(x, mode, ua, p):
            plant.record_event_array(k * T, EV_BREAKAWAY, x, ev_t, ev_code, ev_x, n_ev)
        rc = advance_fn(x, mode, ua, p, k * T, T, nsub, ev_t, ev_code, ev_x, n_ev,
                        settings.max_events_per_tick)
        metrics_events(ma, ev_t, ev_code, n0, n_ev[0])
        if rc:
            status, last = K.STATUS_FAILED, k
            break
    K.finish(info, x_end, RunEnd(status, last, int(mode[MODE_CONTACT]), int(mode[MODE_SLIP])), n,
             n_ev, x)


def _plant_state_sound(x_end: np.ndarray, settings: SimSettings) -> bool:
    """Every state finite and well inside the divergence bound (an angle's and a rate's)."""
    return bool(np.all(np.isfinite(x_end))
                and np.max(np.abs(x_end), initial=0.0) <= settings.divergence_angle)


def _make_result(sig, internals, names, ev_t, ev_code, ev_x, info, x_end, plant, settings,
                 controller, method, nsub, raise_on_failure, sensors, ma, p, mc):
    status = Status.from_code(info[K.I_STATUS]).value
    last = int(info[K.I_LAST])
    rows = slice(0, last // settings.log_every + 1)  # the logged samples up to the last good
    # the logs are signal-major: every signal is a contiguous row of the kernel's array
    sig_t = sig[:, rows]
    int_t = internals[:, rows]
    signals = {name: sig_t[j] for j, (name, _, _) in enumerate(K.SIGNALS)}
    internal = {name: int_t[j] for j, name in enumerate(names)}
    n_ev = int(info[K.I_NEV])
    nx = x_end.size
    events = tuple(Event(float(ev_t[i]), EVENT_NAMES[int(ev_code[i])],
                         ev_x[i * nx:(i + 1) * nx].copy()) for i in range(n_ev))
    if status == Status.COMPLETED:
        message = (f"completed {settings.duration:g} s ({settings.n_ticks} samples, "
                   f"{nsub} RK4 sub-steps each), {n_ev} events")
    else:
        t_fail = int(info[K.I_TICK]) * settings.sample_time
        mode = ("contact" if info[K.I_CONTACT] else "free") + ", " + {
            0: "motor stuck", 1: "motor slipping +", -1: "motor slipping −"}[int(info[K.I_SLIP])]
        values = ", ".join(f"{n}={v:.6g}" for n, v in zip(
            model_of(p).state_names(p), x_end, strict=False))
        t_good = max(last, 0) * settings.sample_time
        stops = f"the log stops at the last good sample t = {t_good:.6g} s"
        if status == Status.DIVERGED and _plant_state_sound(x_end, settings):
            # (the state is in bounds, so what failed is_diverged was the controller's u)
            message = (f"diverged at t = {t_fail:.6g} s in mode ({mode}): the controller's "
                       f"command voltage was non-finite while the plant's state was sound "
                       f"({values}); {stops}")
        elif status == Status.DIVERGED:
            message = (f"diverged at t = {t_fail:.6g} s in mode ({mode}): state {values} "
                       f"(non-finite, or |angle| > {settings.divergence_angle:g} rad); {stops}")
        else:
            message = (f"failed at t = {t_fail:.6g} s in mode ({mode}): more than "
                       f"{settings.max_events_per_tick} mode switches within one sample "
                       f"(chattering); state {values}; raise max_events_per_tick or add damping")
    result = SimulationResult(signals=signals, internals=internal, events=events, status=status,
                              message=message, plant=plant, settings=settings,
                              controller=controller, method=method, substeps=nsub,
                              final_state=x_end.copy(), events_lost=int(info[K.I_EV_LOST]),
                              sensors=sensors, kernel_metrics=ma.copy(),
                              kernel_metric_config=mc.copy(),
                              internal_units=_internal_units(controller, names))
    if raise_on_failure:
        result.raise_for_status()
    return result


def _internal_units(controller, names) -> dict[str, tuple[str, str]]:
    """Units and long names of the controller's internals, as it declares them."""
    declared = {i.name: (i.unit, i.long_name or i.name)
                for i in getattr(type(controller), "internals", ()) if hasattr(i, "unit")}
    return {n: declared.get(n, ("1", n)) for n in names}


def event_arrays(events) -> tuple[np.ndarray, np.ndarray]:
    """(times, codes) of a result's events, as the kernel logs them."""
    codes = {name: i for i, name in enumerate(EVENT_NAMES)}
    return (np.array([e.time for e in events], dtype=float),
            np.array([codes[e.kind] for e in events], dtype=np.int64))
