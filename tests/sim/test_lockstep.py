"""The lockstep batch kernel (sim/_lockstep.py) equals the per-variant reference kernel
(sim/_loop.py closed_loop_batch) bit for bit: every accumulated metric, the status, the
event counts, the mode and the final state of every variant, for block sizes that do not
divide the batch, on nominal, perturbed (m, J, v ± 5 %), no-DO, saturating, diverging
and beam variants (and a PD controller).

Bit for bit because the lockstep kernel evaluates the very same expressions in the same
order for each variant (the hooks inlined alike, no fast-math, so no contraction or
reassociation: vectorising the loop over lanes changes no number); only the order in
which variants and their sub-steps are interleaved differs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm._jit import call_compiled
from flexarm.control.pd import PDController
from flexarm.control.trajectory import RampTrajectory
from flexarm.errors import ParameterError
from flexarm.io.scenario import load_scenario
from flexarm.params import InitialState, SimSettings, plant_preset
from flexarm.sim.batch import prepare_batch, run_prepared, simulate_batch
from flexarm.sim.records import BatchOutputs
from flexarm.sim._kernel import I_EV_LOST, I_NEV, I_STATUS, I_TICK, NINFO
from flexarm.sim._online_metrics import NMA

SIM = SimSettings(duration=5.0)  # contact at ≈ 3 s, the force window [4.5, 5] s


def _perturbed(plant, f_m, f_j, f_v):
    mo, li = plant.motor, plant.link
    return plant.model_copy(update={
        "motor": mo.model_copy(update={"inertia": mo.inertia * f_j,
                                       "viscous_friction": mo.viscous_friction * f_v}),
        "link": li.model_copy(update={"tip_mass": li.tip_mass * f_m})})


@pytest.fixture(scope="module")
def paper08():
    return load_scenario("paper-08")


def _raw(prep, kernel, lanes=None, parallel=True):
    """(MA, INFO, XEND) of a prepared batch, straight from the kernel."""
    out = BatchOutputs(np.zeros((len(prep), NMA)), np.zeros((len(prep), NINFO), dtype=np.int64),
                       np.zeros_like(prep.arrays.X0))
    args = (prep.arrays, out)
    if kernel == "reference":
        k = prep.kernel()
        call_compiled(k.closed_loop_batch if parallel else k.closed_loop_batch_serial, *args)
    else:
        k = prep.lockstep_kernel()
        lanes = k.LANES if lanes is None else lanes
        call_compiled(k.lockstep_batch if parallel else k.lockstep_batch_serial, *args, lanes)
    return out


def _assert_same(prep, lanes_list=(3, 8), parallel=True):
    ref = _raw(prep, "reference")
    for lanes in lanes_list:
        got = _raw(prep, "lockstep", lanes, parallel)
        for name, a, b in zip(("metric accumulators", "info", "final state"), ref, got,
                              strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"{name}, lanes = {lanes}")
    return ref


def test_paper08_variants_equal_reference_bit_for_bit(paper08):
    nominal = paper08.plant
    rng = np.random.default_rng(7)
    plants = [nominal] + [_perturbed(nominal, *(1.0 + rng.uniform(-0.05, 0.05, 3)))
                          for _ in range(8)]
    plants.append(_perturbed(nominal, 1.0, 1.0, 0.8))  # v −20 %: a limit cycle, saturates
    ctrls = [paper08.controller] * len(plants)
    ctrls[3] = paper08.controller.model_copy(update={"observer": False})  # no DO
    prep = prepare_batch(plants, ctrls, SIM)  # N = 10: lanes 3 and 8 leave partial blocks
    MA, INFO, _ = _assert_same(prep)
    res = run_prepared(prep, kernel="lockstep")
    assert set(res.status) == {"completed"}
    assert res.metrics["time_saturated_s"][-1] > 0.0  # the saturating variant saturates
    assert np.all(np.isfinite(res.metrics["t_contact_s"]))  # every variant hit the surface
    assert np.all(INFO[:, I_NEV] == 0) and np.all(INFO[:, I_EV_LOST] == 0)


def test_diverging_variants_equal_reference(paper08):
    nominal = paper08.plant
    plants = [_perturbed(nominal, f, 1.0, 1.0) for f in (0.96, 1.0, 1.03, 1.05, 0.95)]
    # one variant starts beyond the divergence bound (diverged at the first sample), the
    # others cross it later, at different samples: lanes are masked while others run
    initials = [InitialState()] * 5
    initials[2] = InitialState(motor_angle=0.3, tip_angle=0.3)
    prep = prepare_batch(plants, paper08.controller, SIM.model_copy(
        update={"divergence_angle": 0.2}), initials=initials)
    _, INFO, _ = _assert_same(prep, lanes_list=(2, 4))
    assert set(INFO[:, I_STATUS]) == {1}  # diverged
    assert len(set(INFO[:, I_TICK])) > 2  # at different samples


def test_beam_and_pd_variants_equal_reference():
    ramp = PDController(kp=200.0, kd=20.0,
                        trajectory=RampTrajectory(end=math.radians(30.0), t_end=0.6))
    st = SimSettings(duration=1.0)
    beams = [plant_preset("paper", contact_ratio=lam, link_model="beam") for lam in
             (0.7, 0.8, 0.9)]
    prep = prepare_batch(beams, ramp, st)
    _, INFO, _ = _assert_same(prep, lanes_list=(2,))
    assert set(INFO[:, I_STATUS]) == {0}
    lumped = [_perturbed(plant_preset("paper", contact_ratio=0.8), f, 1.0, 1.0)
              for f in (0.95, 1.0, 1.05)]
    _assert_same(prepare_batch(lumped, ramp, st), lanes_list=(1, 2), parallel=False)


def test_simulate_batch_kernels_agree_and_options_are_checked(paper08):
    plants = [_perturbed(paper08.plant, f, 1.0, 1.0) for f in (0.95, 1.05, 1.0)]
    a = simulate_batch(plants, paper08.controller, SIM, kernel="reference")
    b = simulate_batch(plants, paper08.controller, SIM, kernel="lockstep", lanes=2)
    c = simulate_batch(plants, paper08.controller, SIM, kernel="lockstep", parallel=False)
    for other in (b, c):
        assert list(a.status) == list(other.status)
        for k in a.metrics:
            np.testing.assert_array_equal(a.metrics[k], other.metrics[k], err_msg=k)
    with pytest.raises(ParameterError, match="kernel = 'fast'"):
        simulate_batch(plants, paper08.controller, SIM, kernel="fast")
    with pytest.raises(ParameterError, match="lanes = 0"):
        simulate_batch(plants, paper08.controller, SIM, kernel="lockstep", lanes=0)


def test_failed_lanes_are_masked_while_the_others_finish():
    """The `failed` path: with one event allowed per sample, a stiff PD at T = 20 ms makes
    most variants' plants switch twice within one sample (contact then stop) at different
    times — those lanes fail (their sub-step's located path returns rc) and are masked for
    the rest of the block while the others, in the same blocks, run on and complete; every
    number equal to the reference kernel's."""
    pd = PDController(kp=2000.0, kd=200.0,
                      trajectory=RampTrajectory(end=math.radians(30.0), t_end=0.6))
    st = SimSettings(duration=1.08, sample_time=0.02, max_events_per_tick=1)
    base = plant_preset("paper", contact_ratio=0.8)
    plants = [_perturbed(base, f, 1.0, 1.0) for f in np.linspace(0.8, 1.2, 9)]
    prep = prepare_batch(plants, pd, st)
    _, INFO, _ = _assert_same(prep, lanes_list=(3, 8))
    assert set(INFO[:, I_STATUS]) == {0, 2}  # completed and failed, in the same blocks
    failed = INFO[:, I_STATUS] == 2
    assert len(set(INFO[failed, I_TICK])) > 1  # failed at different samples
    res = run_prepared(prep, kernel="lockstep", lanes=3)
    ref = run_prepared(prep, kernel="reference")
    assert list(res.status) == list(ref.status)
    np.testing.assert_array_equal(res.failure_time, ref.failure_time)


@pytest.mark.slow  # compiles its own controller's kernels (~45 s); the failed-plant test stays
def test_chattering_fictitious_arm_fails_its_lane_alone(paper08):
    """The controller's lane form: a fictitious arm past its switch limit (none allowed
    here, so its first contact fails it) in a lane's lockstep sub-step marks that lane's
    inner advance failed; the lane's controller returns NaN and the run diverges at that
    sample, as the reference step's own advance_c says, each lane at its own sample,
    equal to the reference bit for bit."""
    from strict_arm_controller import StrictArmAPIDSMC  # tests/sim, on the path

    from flexarm.control.base import lane_form

    ctrl = StrictArmAPIDSMC(**paper08.controller.model_dump())
    assert lane_form(type(ctrl).step_function) is not None
    nominal = paper08.plant
    plants = [_perturbed(nominal, f, 1.0, 1.0) for f in (0.95, 1.0, 1.05)]
    prep = prepare_batch(plants, [ctrl] * 3, SIM)
    _, INFO, _ = _assert_same(prep, lanes_list=(2, 3))
    assert set(INFO[:, I_STATUS]) == {1}  # diverged: the chattering arm's NaN
    assert np.all((INFO[:, I_TICK] > 2000) & (INFO[:, I_TICK] < SIM.n_ticks))  # at contact
