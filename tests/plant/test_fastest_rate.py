"""plant.model.fastest_rate: computed once per plant vector (a study asks twice per
variant), the same number from the cache as computed afresh."""

from __future__ import annotations

import numpy as np

from flexarm.params import plant_preset
from flexarm.plant import model
from flexarm.plant.model import plant_vector


def test_fastest_rate_is_remembered_per_plant_vector(monkeypatch):
    calls = []
    real = model._fastest_rate

    def counting(p):
        calls.append(1)
        return real(p)

    monkeypatch.setattr(model, "_fastest_rate", counting)
    monkeypatch.setattr(model, "_RATES", {})
    p = plant_vector(plant_preset("paper", contact_ratio=0.8))
    first = model.fastest_rate(p)
    n = len(calls)
    assert n == 1
    assert model.fastest_rate(p.copy()) == first  # an equal vector: from the cache
    assert len(calls) == n
    q = p.copy()
    q[np.flatnonzero(q)[1]] *= 1.01  # another plant: computed
    other = model.fastest_rate(q)
    assert len(calls) == 2 * n
    assert other == real(q)
    monkeypatch.setattr(model, "_RATES_KEPT", 2)
    r = q.copy()
    r[np.flatnonzero(r)[1]] *= 1.01
    model.fastest_rate(r)  # the cache keeps the newest two
    assert list(model._RATES) == [q.tobytes(), r.tobytes()]
