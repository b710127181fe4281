"""The excitation signals: within ±u_sat, seeded, the chirp's band as stated."""

from __future__ import annotations

import numpy as np
import pytest

from flexarm.errors import ParameterError
from flexarm.identification.excite import excitation


@pytest.mark.parametrize("kind", ["prbs", "chirp", "steps"])
def test_each_kind_stays_within_offset_plus_minus_amplitude(kind):
    t, u = excitation(kind, duration=2.0, sample_time=1e-3, amplitude=3.0, offset=1.0,
                      period=0.1, band=(0.5, 20.0), seed=4)
    assert t.size == u.size == 2001 and t[1] == pytest.approx(1e-3)
    assert u.min() >= -2.0 - 1e-12 and u.max() <= 4.0 + 1e-12
    again = excitation(kind, duration=2.0, sample_time=1e-3, amplitude=3.0, offset=1.0,
                       period=0.1, band=(0.5, 20.0), seed=4)[1]
    np.testing.assert_array_equal(u, again)  # seeded: the same input again


def test_prbs_holds_each_level_for_its_period_and_the_seed_matters():
    _, u = excitation("prbs", duration=1.0, sample_time=1e-3, amplitude=1.0, period=0.05,
                      seed=0)
    assert set(np.unique(u)) == {-1.0, 1.0}
    switches = np.flatnonzero(np.diff(u)) + 1
    assert np.all(switches % 50 == 0)  # only at multiples of the 50-sample period
    other = excitation("prbs", duration=1.0, sample_time=1e-3, amplitude=1.0, period=0.05,
                       seed=1)[1]
    assert not np.array_equal(u, other)


def test_the_chirp_sweeps_its_band():
    t, u = excitation("chirp", duration=10.0, sample_time=1e-3, amplitude=1.0,
                      band=(1.0, 11.0))
    # instantaneous frequency f0 + (f1 − f0) t / T: zero crossings per second ≈ 2 f
    early = np.count_nonzero(np.diff(np.sign(u[t < 1.0])) != 0)
    late = np.count_nonzero(np.diff(np.sign(u[t > 9.0])) != 0)
    assert early == pytest.approx(2 * 1.5, abs=1) and late == pytest.approx(2 * 10.5, abs=1)


@pytest.mark.parametrize("kwargs, needle", [
    ({"kind": "square"}, "valid kinds are prbs, chirp, steps"),
    ({"amplitude": -1.0}, "--amplitude -1.0: valid range amplitude ≥ 0 V"),
    ({"period": 1e-4}, "--period 0.0001: valid range period ≥ the sample time"),
    ({"kind": "chirp", "band": (1.0, 900.0)}, "Nyquist"),
])
def test_bad_excitation_settings_are_named(kwargs, needle):
    args = {"kind": "prbs", "duration": 1.0, "sample_time": 1e-3, "amplitude": 1.0, **kwargs}
    with pytest.raises(ParameterError, match=needle.replace("(", r"\(")):
        excitation(args.pop("kind"), **args)


def test_a_duration_off_the_sample_grid_is_a_parameter_error():
    from flexarm.identification import excite

    # was: a raw pydantic ValidationError (exit 1 on the command line)
    with pytest.raises(ParameterError, match="not a whole number of samples"):
        excite("paper-08", duration=2.5555)
