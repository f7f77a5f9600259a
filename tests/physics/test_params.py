"""Parameter validation: every invalid value is rejected with a message naming it."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drillstring_common.errors import ParameterError, UnknownNameError
from drillstring_sim.physics import ChainParams, FrictionParams, get_friction_law, paper_chain


@pytest.mark.parametrize(
    "field, value, needle",
    [
        ("inertia", (910.0, -1.0, 750.0, 450.0), "inertia[1]"),
        ("inertia", (910.0, 0.0, 750.0, 450.0), "inertia[1]"),
        ("inertia", (910.0, math.nan, 750.0, 450.0), "inertia[1]"),
        ("stiffness", (700.0, 0.0, 910.0), "stiffness[1]"),
        ("stiffness", (700.0, 1080.0), "stiffness has 2"),
        ("damping", (150.0, -190.0, 180.0), "damping[1]"),
        ("table_damping", -1.0, "table_damping"),
        ("bit_damping", math.inf, "bit_damping"),
        ("bit_radius", 0.0, "bit_radius"),
        ("bit_radius", "0.15", "bit_radius"),
        ("disk_names", ("a", "a", "b", "c"), "disk_names"),
        ("inertia", (1.0,), "at least 2 disks"),
    ],
)
def test_invalid_chain_rejected(field, value, needle):
    with pytest.raises(ParameterError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        replace(paper_chain(), **{field: value})


def test_parameter_error_is_value_error():
    with pytest.raises(ValueError):
        replace(paper_chain(), bit_radius=-1.0)


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"mu_static": 0.0}, "mu_static"),
        ({"mu_dynamic": 0.9}, "mu_dynamic"),
        ({"stribeck_decay": -0.1}, "stribeck_decay"),
        ({"stick_band": 0.0}, "stick_band"),
        ({"mu_static": math.nan}, "mu_static"),
    ],
)
def test_invalid_friction_rejected(kw, needle):
    with pytest.raises(ParameterError, match=needle):
        FrictionParams(**kw)


def test_unknown_friction_law_lists_valid():
    with pytest.raises(UnknownNameError) as e:
        get_friction_law("lugre")
    assert "karnopp_stribeck" in str(e.value) and "karnopp_coulomb" in str(e.value)
    assert isinstance(e.value, KeyError)


bad_numbers = st.one_of(
    st.floats(max_value=0.0, allow_nan=False),
    st.just(math.nan),
    st.just(math.inf),
    st.just(-math.inf),
)


@settings(max_examples=200, deadline=None, database=None)
@given(which=st.integers(0, 3), kind=st.sampled_from(["inertia", "stiffness"]), bad=bad_numbers)
def test_property_nonpositive_or_nonfinite_always_rejected(which, kind, bad):
    base = paper_chain()
    values = list(getattr(base, kind))
    values[which % len(values)] = bad
    with pytest.raises(ParameterError, match=kind):
        ChainParams(**{**base.__dict__, kind: tuple(values)})


@settings(max_examples=100, deadline=None, database=None)
@given(
    n=st.integers(2, 8),
    j=st.floats(1e-3, 1e5),
    k=st.floats(1e-3, 1e5),
)
def test_property_valid_chains_accepted(n, j, k):
    c = ChainParams(
        inertia=(j,) * n,
        stiffness=(k,) * (n - 1),
        damping=(1.0,) * (n - 1),
        table_damping=1.0,
        bit_damping=1.0,
        bit_radius=0.1,
        disk_names=tuple(f"d{i}" for i in range(n)),
    )
    assert c.n_disks == n
    assert c.compliance == pytest.approx((n - 1) / k)
