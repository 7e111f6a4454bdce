"""Map files and chip registers against bad input (issue 18): a table of damaged map files, each
refused with a message saying what is wrong, and property tests (hypothesis) that no file and
no register write ends in anything but the module's own error."""

import copy
import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from controllers.hctl1100 import ChipError, HCTL1100
from navigation.topomap import MapFileError, TopoMap


@pytest.fixture(scope="module")
def good() -> dict:
    m = TopoMap(delta_m=0.4, epsilon=0.2, arena="rectangle")
    x = 0.0
    for _ in range(40):
        x += 0.05
        m.update(x, 0.1 * math.sin(x), [1.0 + 0.1 * k for k in range(8)], [0.5, 0.0])
    return m.to_dict()


def _write(tmp_path, data, raw: bytes | None = None):
    path = tmp_path / "map.json"
    path.write_bytes(raw if raw is not None else json.dumps(data).encode())
    return path


def _with(good: dict, change) -> dict:
    data = copy.deepcopy(good)
    change(data)
    return data


def _set(*keys_value):
    *keys, value = keys_value

    def change(data):
        target = data
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value
    return change


BAD_FILES = [
    ("not UTF-8", None, b"\xff\xfe{\"format\": 1}", "not UTF-8 text"),
    ("version -7", _set("version", -7), None, "map format version -7 is not one this twin reads"),
    ("version true", _set("version", True), None, "version must be a whole number, got True"),
    ("version as a string", _set("version", "2"), None, "version must be a whole number, got '2'"),
    ("NaN position", _set("nodes", 0, "x_m", "NaN"), None, "x_m must be a finite number"),
    ("infinite range", None, None, "Infinity is not a number a map may hold"),
    ("negative range", _set("nodes", 1, "ranges_m", 0, -1.0), None, "node 1 has a negative range"),
    ("duplicate node id", lambda d: d["nodes"].append(copy.deepcopy(d["nodes"][0])), None, "node id 0 appears twice"),
    ("malformed field", _set("nodes", 0, "field", [0.5]), None, "field must be null or"),
    ("refer_to_node a string", _set("refer_to_node", "false"), None, "refer_to_node must be true or false"),
    ("float node id", _set("nodes", 2, "id", 2.0), None, "a node id must be a whole number, got 2.0"),
    ("seven ranges", _set("nodes", 0, "ranges_m", [1.0] * 7), None, "must have 8 ranges"),
    ("link to no node", lambda d: d["links"].append([0, 999]), None, "bad link 0-999"),
    ("negative delta", _set("delta_m", -0.4), None, "delta_m must be positive"),
    # issue 30: deep JSON let RecursionError out; a file of any size was read whole
    ("deeply nested", None, b"[" * 200_000 + b"]" * 200_000, "its JSON is nested too deeply"),
    ("larger than a map", None, b" " * (16 * 2**20 + 1), "not a map file \\(larger than 16 MB\\)"),
]


@pytest.mark.parametrize("label, change, raw, message", BAD_FILES, ids=[row[0] for row in BAD_FILES])
def test_a_damaged_map_file_is_refused_saying_what_is_wrong(tmp_path, good, label, change, raw, message):
    if label == "infinite range":
        raw = json.dumps(good).replace(str(good["nodes"][0]["ranges_m"][0]), "Infinity", 1).encode()
    data = _with(good, change) if change is not None else good
    path = _write(tmp_path, data, raw)
    with pytest.raises(MapFileError, match=message) as error:
        TopoMap.load(path)
    assert str(path) in str(error.value)


def test_a_device_is_not_read_without_bound():
    with pytest.raises(MapFileError, match="/dev/zero: not a map file \\(larger than 16 MB\\)"):
        TopoMap.load("/dev/zero")


def test_a_map_that_holds_a_nan_cannot_be_saved_and_leaves_no_temporary_file(tmp_path, good):
    m = TopoMap._from_dict(good)
    m.nodes[0].x_m = math.nan
    with pytest.raises(ValueError):
        m.save(tmp_path / "map.json")
    assert list(tmp_path.iterdir()) == []


json_values = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=5),
                           lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                                         max_size=4), max_leaves=12)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(path=st.lists(st.sampled_from(["nodes", 0, 1, "x_m", "ranges_m", "field", "id", "links", "triangles",
                                      "version", "delta_m", "epsilon", "refer_to_node", "visits"]), min_size=1,
                     max_size=4), value=json_values)
def test_any_damage_to_a_map_file_is_a_map_file_error_or_a_valid_map(tmp_path, good, path, value):
    data = copy.deepcopy(good)
    target = data
    try:
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
    except (KeyError, IndexError, TypeError):
        return  # the path does not exist in the file: nothing to damage
    file = _write(tmp_path, data)
    try:
        TopoMap.load(file)
    except MapFileError:
        pass


@settings(max_examples=300, deadline=None)
@given(register=st.one_of(st.integers(-5, 300), st.floats(allow_nan=True), st.booleans(), st.text(max_size=3),
                          st.none()),
       value=st.one_of(st.integers(-1000, 1000), st.floats(allow_nan=True), st.booleans(), st.text(max_size=3),
                       st.none()))
def test_a_register_write_is_taken_or_refused_with_the_chips_own_error(register, value):
    chip = HCTL1100("test")
    try:
        chip.write(register, value)
    except ChipError:
        return
    assert isinstance(value, int) and 0 <= value <= 255  # taken only as a byte
    assert all(isinstance(int(v), int) for v in chip.record)
