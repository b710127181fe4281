"""The environments' compiled step: N arms over one control period in one call.

Per arm, the very per-sample pieces of the engine's loop (:mod:`flexarm.sim._loop`): the
held voltage saturated at ±u_sat, the stuck motor's break-away test at the sample, the
lumped model's located-event advance (:func:`flexarm.plant._advance.advance_c`) and the
in-kernel metrics of eq. (54) (:mod:`flexarm.sim._online_metrics`), so that a controller
driven through an environment gives the run :func:`flexarm.simulate` gives. Then the task:
the reward (:mod:`flexarm.envs.task`) and the termination tests, written to flat arrays.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit
from ..control.trajectory import trajectory
from ..plant.layout import NY, P_USAT, Y_CONTACT, Y_FE, Y_THT
from ..plant import _advance as adv
from ..sim._online_metrics import (
    A_TCONTACT,
    M_FD,
    M_TRAJ,
    metrics_events,
    metrics_tick,
)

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
 C_TERM_COST, C_WS_LO, C_WS_HI, C_MAX_LOSS, C_DIVERGENCE) = range(12)
NCFG = 12
_RAD2DEG = 180.0 / math.pi


@njit(cache=True)
def step_arms(P, X, MODE, Y, K, LASTC, NSUB, MA, MC, ACTIVE, U, cfg, LOW, HIGH, OBS, REWARD,
              FLAGS, max_ev):
    """Advance every active arm i over one control period with action U[i].

    ``U`` is the action as given, b = cfg[C_ACTION_BOUND] its bound (1, or u_sat for
    volts): |U[i]| ≤ b·(1 + cfg[C_ACTION_TOL]) is clipped to [−b, b] and scaled by
    cfg[C_ACTION_SCALE] (u_sat, or 1 for volts); anything else (NaN included) makes the
    call return i before any arm moves. Returns −1 when every arm stepped.

    Y[i] holds the true signals at the arm's current sample K[i] (in, then out: the next
    sample's); OBS[i] the observation, float32, clipped into [LOW, HIGH]; REWARD[i] the
    reward; FLAGS[i] the END_* bits.
    """
    bound = cfg[C_ACTION_BOUND]
    limit = bound * (1.0 + cfg[C_ACTION_TOL])
    for i in range(P.shape[0]):
        if ACTIVE[i] and not (abs(U[i]) <= limit):
            return i
    T = cfg[C_T]
    n_ticks = int(cfg[C_NTICKS])
    ev_t = np.zeros(max_ev + 2)
    ev_code = np.zeros(max_ev + 2, dtype=np.int64)
    ev_x = np.zeros(0)
    n_ev = np.zeros(2, dtype=np.int64)
    no_internals = np.zeros(0)
    y = np.zeros(NY)
    for i in range(P.shape[0]):
        if not ACTIVE[i]:
            continue
        p = P[i]
        k = K[i]
        t0 = k * T
        u = min(max(U[i], -bound), bound) * cfg[C_ACTION_SCALE]
        usat = p[P_USAT]  # the kernel's saturation (tick_saturate)
        ua = min(max(u, -usat), usat)
        for j in range(NY):
            y[j] = Y[i, j]
        metrics_tick(MA[i], MC[i], k, t0, T, y, u, ua, no_internals)
        x = adv.load(X[i])
        contact = MODE[i, 0]
        slip = MODE[i, 1]
        C = adv.model.consts(p, ua)
        slip = adv.model.input_jump(x, contact, slip, C, adv.model.link(x, contact, C))
        n_ev[0] = 0
        n_ev[1] = 0
        x, contact, slip, aux, rc = adv.advance_c(x, contact, slip, C, t0, T, NSUB[i], ev_t,
                                                  ev_code, ev_x, n_ev, max_ev)
        metrics_events(MA[i], ev_t, ev_code, 0, n_ev[0])
        for j in range(len(x)):
            X[i, j] = x[j]
        MODE[i, 0] = contact
        MODE[i, 1] = slip
        adv.model.measure(x, contact, slip, C, aux, y)
        k += 1
        K[i] = k
        t = k * T
        thd = trajectory(MC[i, M_TRAJ:], t)[0]
        flags = 0
        finite = True
        for j in range(NY):
            Y[i, j] = y[j]
            finite = finite and math.isfinite(y[j])
        obs = OBS[i]
        out = False
        for j in range(NY + 2):
            v = y[j] if j < NY else (t if j == NY else thd)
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
        # reward, per second of the period (flexarm.envs.task): tracking in degrees before
        # the first contact, force in units of F_d after it
        if math.isnan(MA[i, A_TCONTACT]):
            e = (thd - y[Y_THT]) * _RAD2DEG
            rate = cfg[C_W_TRACK] * e * e
        else:
            f_d = MC[i, M_FD]
            e = (f_d - y[Y_FE]) / f_d
            rate = cfg[C_W_FORCE] * e * e
        if not math.isfinite(rate):
            rate = 0.0  # a diverged arm: the termination cost below stands for it
        r = -T * rate
        if flags:
            r -= cfg[C_TERM_COST] * (n_ticks - k) * T
        elif k >= n_ticks:
            flags = END_TRUNCATED
            # the engine's last sample (t_f), its voltage the held one
            metrics_tick(MA[i], MC[i], k, t, T, y, u, ua, no_internals)
        REWARD[i] = r
        FLAGS[i] = flags
    return -1
