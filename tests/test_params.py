"""Parameter validation, JSON round-trip and CLI overrides."""

import math

import pytest
from usr_rs.params import TableI


def test_epsilon_table_i():
    # eq. (44): ε = -2(N-1)cp/(N m λ2) = -0.343 m for Table I
    assert TableI().epsilon == pytest.approx(-0.3433, abs=5e-4)


def test_json_round_trip():
    p = TableI(k=0.1, vd_max=0.2, derivatives="lpf")
    assert TableI.from_json(p.to_json()) == p


def test_overrides_are_typed():
    p = TableI().with_overrides(["k=0.2", "n_links=8", "vd_max=none", "derivatives=lpf"])
    assert p.k == 0.2 and p.n_links == 8 and p.vd_max is None and p.derivatives == "lpf"


@pytest.mark.parametrize(
    "bad, name",
    [
        (dict(m=-1.0), "m"),
        (dict(n_links=0), "n_links"),
        (dict(n_links=1), "n_links"),
        (dict(cp=math.nan), "cp"),
        (dict(ct=math.inf), "ct"),
        (dict(derivatives="magic"), "derivatives"),
    ],
)
def test_bad_values_name_the_parameter(bad, name):
    with pytest.raises((ValueError, TypeError), match=rf"^{name} must be"):
        TableI(**bad)


def test_unknown_override_lists_valid_keys():
    with pytest.raises(ValueError, match="unknown parameter 'kk'.*valid:.*k_R"):
        TableI().with_overrides(["kk=1"])
