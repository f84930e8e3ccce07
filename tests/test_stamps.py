"""A report's per-frame stamps (bridge/stamps.py): packed and unpacked to the same mapping,
and the plain objects of earlier run folders still read."""

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge import stamps


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.integers(0, 10**7), st.integers(0, 2**62), max_size=300))
def test_stamps_come_back_as_they_went_through_json(d):
    packed = json.loads(json.dumps(stamps.pack(d)))
    back = stamps.unpack(packed)
    assert back == d and list(back) == list(d)  # the frames' order too


def test_a_plain_object_of_stamps_is_read_as_frames_and_times():
    assert stamps.unpack({"0": 17, "12": 1797929455503244}) == {0: 17, 12: 1797929455503244}
    assert stamps.unpack({}) == {}


def test_stamps_that_are_neither_say_so():
    with pytest.raises(ValueError, match="must be an object"):
        stamps.unpack([1, 2])
    one = stamps.pack({1: 2})
    with pytest.raises(ValueError, match="stamps of 1 frames but 2 times"):
        stamps.unpack({"frames": one["frames"], "us": stamps.pack({1: 2, 3: 4})["us"]})
