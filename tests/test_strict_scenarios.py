"""Strict reading of a scenario file (issue 9, findings 1-4): every bad file is refused with a
one-line message of bounded length naming the field, quickly, before Drake parses it."""

import time

import pytest

from diagrams.errors import ScenarioError
from diagrams.scenario import parse_scenario, scenarios_dir

GOOD = (scenarios_dir() / "puma_pd_gravity.yaml").read_text()


def _refused(text):
    start = time.perf_counter()
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "bad")
    elapsed = time.perf_counter() - start
    message = str(info.value)
    assert "\n" not in message and len(message) <= 400, message[:500]
    return info.value, elapsed


def test_the_shipped_file_is_accepted():
    assert parse_scenario(GOOD, "good").name == "puma_pd_gravity"


def test_a_huge_integer_names_the_field():
    error, _ = _refused(GOOD.replace("duration: 4.0", "duration: " + "9" * 400))
    assert error.field == "duration" and "sensible size" in str(error)


def test_an_alias_bomb_is_refused_quickly_with_a_short_message():
    bomb = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        bomb.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    error, elapsed = _refused("\n".join(bomb) + "\n" + GOOD)
    assert "expands to more than" in str(error)
    assert elapsed < 5.0


@pytest.mark.parametrize("edit,field", [
    (("duration: 4.0", "duration: 4.0\n_secret: 1"), "_secret"),
    (("duration: 4.0", "duration: -1\nduration: 4.0"), "duration"),
    (("duration: 4.0", "duration: 4.0\nbase_dir: /elsewhere"), "base_dir"),
])
def test_underscore_duplicate_and_internal_keys_are_refused(edit, field):
    error, _ = _refused(GOOD.replace(*edit))
    assert error.field == field


def test_a_second_controller_is_a_duplicate_key():
    error, _ = _refused(GOOD + "controller: !JointPd {}\n")
    assert error.field == "controller" and "duplicate" in str(error)


def test_messages_name_the_field():
    assert "robot:\n  name: puma560" in GOOD
    error, _ = _refused(GOOD.replace("robot:\n  name: puma560", "robot: !Foo\n  name: puma560"))
    assert error.field == "robot" and "takes no tag" in str(error)
    error, _ = _refused(GOOD.replace("robot:\n  name: puma560",
                                     "robot:\n  packages: {a: 1}\n  name: puma560"))
    assert error.field == "robot.packages['a']"
    deep = "x: " + "[" * 1000 + "]" * 1000 + "\n"
    error, _ = _refused(deep + GOOD)
    assert "nested deeper" in str(error)
    error, _ = _refused("")
    assert error.field == "scenario" and "empty" in str(error)
    error, _ = _refused("1: 2\n" + GOOD)
    assert error.field == "scenario" and "keys must be field names" in str(error)


def test_a_long_value_is_quoted_as_an_excerpt():
    error, _ = _refused(GOOD.replace("duration: 4.0", "duration: " + "x" * 10_000))
    assert error.field == "duration" and len(str(error)) < 200
