"""The environments' compiled step: N arms over one control period in one call.

A thin driver over the engine's own per-sample code (:mod:`flexarm.sim._sample`, the code
:func:`flexarm.sim._loop.closed_loop` runs around its controller): per arm, the action as
the controller's voltage through :func:`~flexarm.sim._sample.sample_hold` (delay,
saturation, the metrics of eq. (54), the break-away test, the located-event advance of the
scenario's link model), then :func:`~flexarm.sim._sample.sample_measure` (the true signals
and the sensor model: encoder, differenced rate, Γ_l offset and the seeded noise), so that
a controller driven through an environment gives the run :func:`flexarm.simulate` gives,
bit for bit. Then the task: the reward (:mod:`flexarm.envs.task`) and the termination
tests, written to flat arrays.

Written once for every link model: this module, as it stands, is the instance for the
lumped model; :func:`flexarm.sim._codegen.sampled_module` writes the instance for any
other by replacing the block of hook imports below
(:func:`flexarm.envs.arms.step_kernel`).
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit
from ..control.trajectory import trajectory
from ..plant.layout import NY, Y_CONTACT, Y_FE, Y_THT
from ..sim._kernel import NSIG, TICK_CONTINUE, TICK_DIVERGED, is_diverged
from ..sim._online_metrics import A_TCONTACT, M_FD, M_TRAJ
from ..sim.records import Horizon, PlantState, SampleContext

# --- hooks: flexarm.kernel.codegen replaces the lines from here to the end marker ---
from ..sim import _sample as sample
# --- end of hooks ---

plant = sample.plant
model = sample.model

#: the termination and truncation reasons, bits of an arm's flag (task order)
END_DIVERGED = 1  # non-finite, or an observation outside its physical range
END_FAILED = 2  # more mode switches within one period than max_events_per_tick
END_WORKSPACE = 4  # the tip angle left the workspace
END_CONTACT_LOST = 8  # out of contact (after the first) longer than the stated time
END_TRUNCATED = 16  # the episode length reached
#: the names of the reasons, by bit (info["termination"])
END_NAMES = ((END_DIVERGED, "diverged"), (END_FAILED, "failed"), (END_WORKSPACE, "workspace"),
             (END_CONTACT_LOST, "contact_lost"), (END_TRUNCATED, "truncated"))

# the task vector ``cfg`` (built by flexarm.envs.arms.Arms)
(C_T, C_NTICKS, C_ACTION_BOUND, C_ACTION_SCALE, C_ACTION_TOL, C_W_TRACK, C_W_FORCE,
 C_TERM_COST, C_WS_LO, C_WS_HI, C_MAX_LOSS, C_DIVERGENCE, C_DIV_ANGLE) = range(13)
NCFG = 13
_RAD2DEG = 180.0 / math.pi


@njit(cache=True, inline="always")
def _measuring(p, sp, noise, y, ym, ls):
    """The :class:`~flexarm.sim.records.SampleContext` of an arm's first measurement (its
    first sample's half before the controller: nothing logged, no events)."""
    return SampleContext(p, np.int64(1), sp, noise, y, ym, ls, np.zeros((NSIG, 0)), np.zeros(0),
                         np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64),
                         np.zeros(0), np.zeros(2, dtype=np.int64))


@njit(cache=True)
def reset_arms(ROWS, P, X, MODE, UA, LS, Y, YM, SP, NOISE, T):
    """The arms at indices ``ROWS`` at sample 0, as the closed loop starts a run: X[i] the
    initial state (in; the initial mode's adjustment out), MODE[i] its mode, the held
    voltage UA[i] and the loop state LS[i] zero, Y[i] / YM[i] the true / measured signals."""
    for r in range(ROWS.shape[0]):
        i = ROWS[r]
        plant.initial_mode(X[i], P[i], MODE[i])
        x = plant.load(X[i])
        contact = MODE[i, 0]
        slip = MODE[i, 1]
        UA[i] = 0.0
        for j in range(LS.shape[1]):
            LS[i, j] = 0.0
        C = model.consts(P[i], 0.0)
        state = PlantState(x, contact, slip, C, model.link(x, contact, C))
        sample.sample_measure(np.int64(0), state, _measuring(P[i], SP[i], NOISE[i], Y[i], YM[i],
                                                             LS[i]), T)


@njit(cache=True)
def step_arms(P, X, MODE, UA, LS, Y, YM, K, LASTC, NSUB, SP, NOISE, MA, MC, ACTIVE, U, cfg,
              LOW, HIGH, OBS, REWARD, FLAGS, max_ev):
    """Advance every active arm i over one control period with action U[i].

    ``U`` is the action as given, b = cfg[C_ACTION_BOUND] its bound (1, or u_sat for
    volts): |U[i]| ≤ b·(1 + cfg[C_ACTION_TOL]) is clipped to [−b, b] and scaled by
    cfg[C_ACTION_SCALE] (u_sat, or 1 for volts) into the controller's voltage u_k; anything
    else (NaN included) makes the call return i before any arm moves. Returns −1 when
    every arm stepped.

    Arm i's state: X[i], MODE[i] (contact, slip), UA[i] the applied voltage held over the
    last interval (its constants), LS[i] the loop state (previous measured θm, the delayed
    command), K[i] its sample; Y[i] / YM[i] hold the true / measured signals at K[i] (in,
    then out: the next sample's). OBS[i] the observation — the measured signals, t and θd,
    float32, clipped into [LOW, HIGH]; REWARD[i] the reward (of the true signals);
    FLAGS[i] the END_* bits.
    """
    bound = cfg[C_ACTION_BOUND]
    limit = bound * (1.0 + cfg[C_ACTION_TOL])
    for i in range(P.shape[0]):
        if ACTIVE[i] and not (abs(U[i]) <= limit):
            return i
    T = cfg[C_T]
    n_ticks = int(cfg[C_NTICKS])
    div_angle = cfg[C_DIV_ANGLE]
    horizon = Horizon(T, n_ticks, div_angle, max_ev)
    ev_t = np.zeros(max_ev + 2)
    ev_code = np.zeros(max_ev + 2, dtype=np.int64)
    ev_x = np.zeros(0)
    n_ev = np.zeros(2, dtype=np.int64)
    no_log = np.zeros((NSIG, 0))
    no_internals = np.zeros(0)
    for i in range(P.shape[0]):
        if not ACTIVE[i]:
            continue
        p = P[i]
        k = K[i]
        y = Y[i]
        ym = YM[i]
        sp = SP[i]
        ls = LS[i]
        mc = MC[i]
        ma = MA[i]
        u_new = min(max(U[i], -bound), bound) * cfg[C_ACTION_SCALE]
        x = plant.load(X[i])
        contact = MODE[i, 0]
        slip = MODE[i, 1]
        C = model.consts(p, UA[i])  # the constants the state was reached with
        state = PlantState(x, contact, slip, C, model.link(x, contact, C))
        ctx = SampleContext(p, NSUB[i], sp, NOISE[i], y, ym, ls, no_log, no_internals, mc, ma,
                            ev_t, ev_code, ev_x, n_ev)
        flags = 0
        rc = 0
        last = False  # the episode's last sample: its tick alone (the engine's t_f)
        while True:  # one sample, and the last one's tick (the same inlined code, once)
            n_ev[0] = 0
            n_ev[1] = 0
            code, rc_k, u, ua, state = sample.sample_hold(k, u_new, state, horizon, ctx)
            x = state.x
            if code == TICK_DIVERGED:
                flags |= END_DIVERGED  # the sample is past the bounds (tick_apply)
            if last or code != TICK_CONTINUE:
                break
            rc = rc_k
            for j in range(len(x)):
                X[i, j] = x[j]
            MODE[i, 0] = state.contact
            MODE[i, 1] = state.slip
            UA[i] = ua
            k += 1
            K[i] = k
            sample.sample_measure(k, state, ctx, T)
            if is_diverged(x, y, u_new, div_angle, T):
                flags |= END_DIVERGED
            if flags or rc or k < n_ticks:
                break
            last = True
        t = k * T
        thd = trajectory(mc[M_TRAJ:], t)[0]
        finite = True  # (the measured signals are finite when the true ones are)
        for j in range(NY):
            finite = finite and math.isfinite(y[j])
        obs = OBS[i]
        out = False
        for j in range(NY + 2):
            v = ym[j] if j < NY else (t if j == NY else thd)
            if not (v >= LOW[j]):
                out = True
                v = LOW[j] if v < LOW[j] else 0.0  # NaN → 0
            elif v > HIGH[j]:
                out = True
                v = HIGH[j]
            obs[j] = v
        if rc:
            flags |= END_FAILED
        if not finite or (out and cfg[C_DIVERGENCE] != 0.0):
            flags |= END_DIVERGED
        if finite and not (cfg[C_WS_LO] <= y[Y_THT] <= cfg[C_WS_HI]):
            flags |= END_WORKSPACE
        if y[Y_CONTACT] != 0.0:
            LASTC[i] = t
        elif not math.isnan(LASTC[i]) and t - LASTC[i] > cfg[C_MAX_LOSS]:
            flags |= END_CONTACT_LOST
        # reward, per second of the period (flexarm.envs.task), of the true signals:
        # tracking in degrees before the first contact, force in units of F_d after it
        if math.isnan(ma[A_TCONTACT]):
            e = (thd - y[Y_THT]) * _RAD2DEG
            rate = cfg[C_W_TRACK] * e * e
        else:
            f_d = mc[M_FD]
            e = (f_d - y[Y_FE]) / f_d
            rate = cfg[C_W_FORCE] * e * e
        if not math.isfinite(rate):
            rate = 0.0  # a diverged arm: the termination cost below stands for it
        r = -T * rate
        if flags:
            r -= cfg[C_TERM_COST] * (n_ticks - k) * T
        elif k >= n_ticks:
            flags = END_TRUNCATED  # (the last sample's tick, its voltage the held one, is in
            # the metrics: the loop above)
        REWARD[i] = r
        FLAGS[i] = flags
    return -1

