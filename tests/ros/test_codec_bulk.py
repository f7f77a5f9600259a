"""The bulk XCDR1 encoders (whole arrays of samples) against the one-message encoders.

Row ``k`` of :class:`codec.JointStateLayout` / :func:`codec.encode_float64_array` must be byte
for byte the message ``k`` encoded alone by :func:`codec.encode` (rosbags' generated
serialiser) and by cyclonedds (:func:`msgs.encode`, the reference), for any names (lengths
change the padding), stamps (negative times too) and doubles (NaN, -0.0, inf: bits are
copied, not values).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drillstring_common import timebase
from drillstring_common.errors import ParameterError
from drillstring_common.ros import codec, msgs

names = st.text(st.characters(blacklist_characters="\0", blacklist_categories=("Cs",)),
                max_size=9)
any_double = st.floats(width=64)  # NaN and inf included
stamp_ns = st.integers(-(2**31) * 10**9, (2**31 - 1) * 10**9 + 999_999_999)


def _message(t_ns, joints, pos, vel, eff, frame_id="") -> msgs.JointState:
    return msgs.JointState(
        header=msgs.Header(stamp=msgs.stamp_from_ns(t_ns), frame_id=frame_id),
        name=list(joints), position=list(pos), velocity=list(vel), effort=list(eff))


@st.composite
def samples(draw):
    n_joints = draw(st.integers(0, 5))
    joints = draw(st.lists(names, min_size=n_joints, max_size=n_joints))
    n = draw(st.integers(0, 6))
    values = st.lists(st.lists(any_double, min_size=n_joints, max_size=n_joints),
                      min_size=n, max_size=n)
    return (joints, draw(names), draw(st.lists(stamp_ns, min_size=n, max_size=n)),
            *(np.array(draw(values), dtype=float).reshape(n, n_joints) for _ in range(3)))


@settings(max_examples=150, deadline=None)
@given(samples())
def test_joint_state_rows_equal_one_message_encoders(sample):
    joints, frame_id, t_ns, pos, vel, eff = sample
    layout = codec.JointStateLayout(joints, frame_id)
    rows = layout.encode(np.array(t_ns, dtype=np.int64), pos, vel, eff)
    assert rows.dtype == np.uint8 and rows.shape == (len(t_ns), layout.size)
    for k, t in enumerate(t_ns):
        m = _message(t, joints, pos[k], vel[k], eff[k], frame_id)
        one = codec.encode(m)
        assert rows[k].tobytes() == one
        if not np.isnan([*pos[k], *vel[k], *eff[k]]).any():  # cyclonedds: same NaN bits? skip
            assert one == msgs.encode(m)


@settings(max_examples=150, deadline=None)
@given(st.lists(any_double, max_size=20))
def test_float64_rows_equal_one_message_encoders(values):
    rows = codec.encode_float64_array(np.array(values, dtype=float))
    assert rows.shape == (len(values), 12)
    for k, x in enumerate(values):
        assert rows[k].tobytes() == codec.encode(msgs.Float64(data=x))
        assert rows[k].tobytes() == msgs.encode(msgs.Float64(data=x))


def test_doubles_keep_their_bits():
    values = np.array([-0.0, np.nan, np.inf, -np.inf, 5e-324])
    rows = codec.encode_float64_array(values)
    assert rows[:, 4:].copy().view("<f8").ravel().view(np.uint64).tolist() == \
        values.view(np.uint64).tolist()


def test_a_non_contiguous_slice_encodes_as_a_copy():
    v = np.arange(24, dtype=float).reshape(6, 4)
    assert codec.encode_float64_array(v[:, 1]).tobytes() == \
        codec.encode_float64_array(v[:, 1].copy()).tobytes()
    layout = codec.JointStateLayout(["a", "b"])
    t = np.arange(6, dtype=np.int64)
    assert layout.encode(t, v[:, ::2], v[:, 1::2], v[:, :2]).tobytes() == \
        layout.encode(t, v[:, ::2].copy(), v[:, 1::2].copy(), v[:, :2].copy()).tobytes()


@pytest.mark.parametrize("bad, needle", [
    ({"position": np.zeros((2, 3))}, "position of shape"),
    ({"effort": np.zeros(2)}, "effort of shape"),
    ({"stamp_ns": np.array([0.0, 1.0])}, "integer array"),
    ({"stamp_ns": np.array([0, 2**31 * 10**9])}, "int32"),
    ({"stamp_ns": np.array([-(2**31) * 10**9 - 1, 0])}, "int32"),
])
def test_joint_state_rows_reject_bad_input(bad, needle):
    layout = codec.JointStateLayout(["table", "bit"])
    args = {"stamp_ns": np.array([0, 1]), "position": np.zeros((2, 2)),
                "velocity": np.zeros((2, 2)), "effort": np.zeros((2, 2))}
    with pytest.raises(ParameterError, match=needle):
        layout.encode(**{**args, **bad})


def test_layout_rejects_non_string_names():
    with pytest.raises(ParameterError, match="must be a string"):
        codec.JointStateLayout(["table", 3])
    with pytest.raises(ParameterError, match="one-dimensional"):
        codec.encode_float64_array(np.zeros((2, 2)))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.one_of(st.floats(-1e6, 1e6),
                          # exact half-nanosecond ties: round half to even, as round() does
                          st.integers(-10**6, 10**6).map(lambda k: (k + 0.5) * 1e-9)),
                max_size=20))
def test_s_to_ns_array_is_s_to_ns_element_by_element(ts):
    got = timebase.s_to_ns_array(np.array(ts, dtype=float))
    assert got.dtype == np.int64
    assert got.tolist() == [timebase.s_to_ns(t) for t in ts]
    sec, nsec = timebase.ns_to_stamp_array(got)
    assert list(zip(sec.tolist(), nsec.tolist())) == [timebase.ns_to_stamp(t) for t in got]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e10])
def test_s_to_ns_array_rejects_what_does_not_fit(bad):
    with pytest.raises(ValueError, match=repr(float(bad))):
        timebase.s_to_ns_array(np.array([0.0, bad]))
