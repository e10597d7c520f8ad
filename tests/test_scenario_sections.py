"""The scenario's sections are written out as plain dataclasses (cosim/scenario/sections.py);
their fields must stay the names of the lists they stand for, in the same order, with the
same ranges."""

import dataclasses

import pytest

from cosim.robot.design import ROBOT_PARAMETERS
from cosim.scenario import sections as ss
from lc_core import coordination as lc_coordination
from lc_core.interface import LEGS, PARAMETERS


def names(cls):
    return tuple(f.name for f in dataclasses.fields(cls))


def test_start_fields_are_the_legs():
    assert names(ss.Start) == LEGS


def test_coordination_fields_are_the_cores_parameters_but_beta():
    assert names(ss.Coordination) == tuple(p.name for p in lc_coordination.PARAMETERS if p.name != "beta")
    assert names(ss.Coordination) == ss.COORDINATION_KEYS


def test_robot_fields_are_the_robot_parameters():
    assert names(ss.Robot) == tuple(p.name for p in ROBOT_PARAMETERS)


def test_controller_fields_are_the_controllers_scenario_parameters():
    keys = []
    for p in PARAMETERS:
        key = p.name.split("[")[0]
        if p.name not in ss.NOT_SCENARIO and key not in keys:
            keys.append(key)
    assert names(ss.Controller) == tuple(keys) == tuple(ss.CONTROLLER_KEYS)
    assert {f.name: f.type for f in dataclasses.fields(ss.Controller)} == \
        {k: tuple if k in ss.ARRAY_PARAMS else float for k in keys}


@pytest.mark.parametrize("cls, source", [
    (ss.Coordination, {p.name: p for p in lc_coordination.PARAMETERS}),
    (ss.Robot, {p.name: p for p in ROBOT_PARAMETERS}),
])
def test_field_types_and_ranges_are_the_sources(cls, source):
    for f in dataclasses.fields(cls):
        p = source[f.name]
        if getattr(p, "kind", "Real") == "Boolean":
            assert f.type is bool and f.metadata == {}
        else:
            assert f.type is float
            assert (f.metadata["lo"], f.metadata["hi"]) == (p.lo, p.hi), f.name
            if cls is ss.Coordination:
                assert f.metadata["lo_open"] == p.lo_open, f.name


def test_start_fields_are_fractions_of_the_cycle():
    for f in dataclasses.fields(ss.Start):
        assert f.type is float and (f.metadata["lo"], f.metadata["hi"]) == (0.0, 1.0)
