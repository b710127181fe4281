"""The named records the compiled loop passes between its pieces.

Each is a :class:`typing.NamedTuple`, which numba compiles as a tuple whose fields are
read by name (``horizon.T``, ``ctx.ma``): no cost over separate arguments, and a kernel's
signature says what it takes — ``closed_loop(run, horizon, out)``,
``lockstep_batch(batch, out, lanes)`` — where it used to take 17 to 27 positional
arrays and numbers. The fields are the arrays and numbers the kernels used before, in SI
units; the vectors among them keep their slot layouts (the plant vector's ``P_*`` slots,
:mod:`flexarm.plant.layout`; the sensor vector's ``SP_*`` and the loop state's ``LS_*``,
:mod:`flexarm.sim._kernel`; the metrics' ``M_*`` and ``A_*``,
:mod:`flexarm.sim._online_metrics`), which the lockstep kernel copies into its lanes as
they are.

Python builds them (:func:`flexarm.simulate`, :func:`flexarm.sim.batch.prepare_batch`)
and compiled code builds them too (a batch's variant, a block's scratch arrays); a record
made in Python must give its fields the types compiled code gives them (float64, int64,
C-contiguous arrays), or numba compiles the kernel a second time for the other types.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np


class Horizon(NamedTuple):
    """A run's sampling and its limits (shared by every variant of a batch)."""

    T: float  # sample time [s]
    n_ticks: int  # samples after the first (t_f = n_ticks·T)
    div_angle: float  # divergence bound on |angle| [rad] (on |rate|·T for rates)
    max_ev: int  # located mode switches allowed in one sample (sim.max_events_per_tick)


class RunInputs(NamedTuple):
    """What one closed-loop run reads: the plant, its start, the controller's vectors,
    the sensors and the metrics' configuration."""

    p: np.ndarray  # plant vector (P_* slots, then the link model's tail)
    x0: np.ndarray  # initial state (the link model's slots)
    cp: np.ndarray  # controller parameter vector
    cs: np.ndarray  # controller state (advanced in place)
    nsub: int  # RK4 sub-steps per sample
    sp: np.ndarray  # sensor vector (SP_* slots)
    gl_noise: np.ndarray  # Γ_l noise, one value per sample (or empty) [N m]
    mc: np.ndarray  # metrics configuration (M_* slots)


class RunOutputs(NamedTuple):
    """What one closed-loop run writes: its logs, events, metric accumulators and end."""

    sig: np.ndarray  # signal log (NSIG, n_logged); no columns: nothing logged
    internals: np.ndarray  # the controller's internals log (n_internals, n_logged)
    log_every: int  # sample k is logged when log_every divides k
    ev_t: np.ndarray  # event times [s]
    ev_code: np.ndarray  # event codes (EV_*)
    ev_x: np.ndarray  # the states at the events, flat (or empty: not kept)
    keep_events: bool  # False: the event buffer is emptied every sample (a batch)
    ma: np.ndarray  # metric accumulators (A_* slots)
    info: np.ndarray  # status, last valid sample, event counts, mode (I_* slots)
    x_end: np.ndarray  # the final (or offending) state


class SampleContext(NamedTuple):
    """What every sample of one run reads and writes besides the plant's state: its
    vectors and buffers (:func:`flexarm.sim._sample.sample_hold`)."""

    p: np.ndarray  # plant vector
    nsub: int  # RK4 sub-steps per sample
    sp: np.ndarray  # sensor vector
    gl_noise: np.ndarray  # Γ_l noise sequence (or empty)
    y: np.ndarray  # true signals of the sample (Y_* slots)
    ym: np.ndarray  # measured signals (what the controller sees)
    ls: np.ndarray  # loop state (LS_* slots)
    sig: np.ndarray  # signal log (no columns: none)
    row: np.ndarray  # the controller's internals of the sample
    mc: np.ndarray  # metrics configuration
    ma: np.ndarray  # metric accumulators
    ev_t: np.ndarray  # event times of the run (or of the sample)
    ev_code: np.ndarray  # event codes
    ev_x: np.ndarray  # states at the events (or empty)
    n_ev: np.ndarray  # (events stored, events lost), int64


class PlantState(NamedTuple):
    """The plant between two samples: its state, mode, and the interval constants and
    link outputs it was reached with."""

    x: Any  # state (a tuple of floats, or the model's arrays)
    contact: int  # 1 in contact, 0 free
    slip: int  # motor slipping forwards (1), backwards (−1) or stuck (0)
    C: Any  # the interval constants (the model's ``consts`` at the held input)
    aux: Any  # the link outputs (the model's ``link``)


class RunEnd(NamedTuple):
    """How a run ended (:func:`flexarm.sim._kernel.finish`)."""

    status: int  # STATUS_* code
    last: int  # the last valid sample
    contact: int  # the mode at the end
    slip: int


class BatchArrays(NamedTuple):
    """A batch's inputs as the batch kernels take them (one row per variant), and the
    batch's :class:`Horizon` flat at its end (numba's ``prange`` takes no nested record of
    numbers: the kernels make the Horizon, :func:`flexarm.sim._kernel.batch_horizon`)."""

    P: np.ndarray  # plant vectors (n, NP + model tail)
    X0: np.ndarray  # initial states (n, nx)
    CP: np.ndarray  # controller parameter vectors (n, ·)
    CS0: np.ndarray  # controller initial states (n, ·)
    NSUB: np.ndarray  # RK4 sub-steps per sample, per variant (n,)
    SP: np.ndarray  # sensor vectors (n, NSP)
    NOISE: np.ndarray  # Γ_l noise sequences (n, ·)
    MC: np.ndarray  # metrics configurations (n, NMC)
    n_int: int  # internals the controller logs (≥ 1)
    T: float  # sample time [s]
    n_ticks: int  # samples after the first
    div_angle: float  # divergence bound [rad]
    max_ev: int  # located mode switches allowed in one sample


class BatchOutputs(NamedTuple):
    """What a batch kernel writes, one row per variant."""

    MA: np.ndarray  # metric accumulators (n, NMA)
    INFO: np.ndarray  # ends (n, NINFO), int64
    XEND: np.ndarray  # final (or offending) states (n, nx)


class BlockScratch(NamedTuple):
    """A lockstep block's working arrays (:func:`flexarm.sim._lockstep.run_block` makes
    them; w lanes)."""

    BUF: np.ndarray  # the block's lane buffer: the plant's, the loop's and the inner rows
    CNT: np.ndarray  # events located in the current interval, per lane (w,)
    CNTF: np.ndarray  # events of the controller's inner model in the sample (w,)
    N0: np.ndarray  # each lane's event count at the sample's start (w,)
    EVT: np.ndarray  # event times of the sample (w, max_ev + 2)
    EVC: np.ndarray  # event codes (w, max_ev + 2)
    NEVA: np.ndarray  # (events stored, events lost) per lane (w, 2)
    evx: np.ndarray  # empty: the states at events are not kept
    no_p: np.ndarray  # no rows: the inner model's constants are its lanes' columns
    nev: np.ndarray  # an inner lane's event counts, as floats (2,)


class LanePrototypes(NamedTuple):
    """Values of the types a lockstep block's lanes hold (``lane_get``'s prototypes)."""

    xp: Any  # the plant's state
    C0: Any  # the plant's interval constants
    fx: Any  # the controller's inner model's state (0.0: none)
    fC: Any  # its interval constants (0.0: none)


class MetricSample(NamedTuple):
    """One sample as the metrics of eq. (54) read it."""

    t: float  # time [s]
    thd: float  # desired tip angle θd [rad]
    tht: float  # true tip angle θt [rad]
    fe: float  # true contact force F_e [N]
    u: float  # command voltage [V]
    ua: float  # applied voltage [V]
    lam: float  # λ̂ (NaN: the controller has none)


class MetricTrace(NamedTuple):
    """A logged run as the metrics read it: the arrays of :class:`MetricSample`'s fields."""

    t: np.ndarray
    thd: np.ndarray
    tht: np.ndarray
    fe: np.ndarray
    u: np.ndarray
    ua: np.ndarray
    lam: np.ndarray
