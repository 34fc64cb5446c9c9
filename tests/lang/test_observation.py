"""The observation model's lines (`observe`, `motor`): parse, print, check."""

from __future__ import annotations

import pytest

from ldips.lang.checker import check
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.dims import Dim
from ldips.lang import nodes as n
from ldips.lang.parser import parse_text
from ldips.lang.pretty import asp_file

HEADER = """\
actions Accelerate, Cruise, Brake
input vel : num m/s
input decMax : num m/s^2
input motor : num m
observe acc : num m/s^2
observe gear : num 1
motor Accelerate: acc ~ normal(2.5, 1 m/s^2)
motor Cruise: acc ~ normal(0, 1)
motor Brake: acc ~ normal(-decMax * (1 + motor * decMax / sq(vel)), 0.5 m/s^2)
motor Accelerate: gear ~ normal(1, 0.1)
motor Cruise: gear ~ normal(1, 0.1)
motor Brake: gear ~ normal(-1, 0.1 1)
"""


def _errors(text: str) -> list[str]:
    diags = Diagnostics()
    from ldips.lang.source import SourceFile
    from ldips.lang.parser import parse

    f = parse(SourceFile("x.asp", text), diags)
    if f is not None:
        check(f, "x.asp", diags)
    return [d.code for d in diags.errors]


def test_rules_parse_to_nodes_and_print_back() -> None:
    f = parse_text(HEADER + "\nif motor > 3 m: Brake\nelse: Cruise\n".replace(" m:", ":"))
    rules = f.motors
    assert [r.action for r in rules] == ["Accelerate", "Cruise", "Brake", "Accelerate", "Cruise", "Brake"]
    assert rules[0].mean == n.Number(2.5) and rules[0].sd == 1.0 and rules[0].sd_dim == Dim(1, -2)
    assert rules[1].sd_unit is None
    assert f.observed[0] == n.ObserveDecl("acc", "num", "m/s^2")
    again = parse_text(asp_file(f))
    assert again == f
    assert asp_file(again) == asp_file(f)


def test_a_header_with_a_model_checks_and_an_input_may_be_called_motor() -> None:
    assert _errors(HEADER) == []


@pytest.mark.parametrize(("line", "code"), [
    ("motor Brake: acc ~ normal(vel, 1)", "E222"),         # expected value of the wrong dimension
    ("motor Brake: acc ~ normal(-decMax, 1 m/s)", "E222"),  # sd of the wrong dimension
    ("motor Brake: acc ~ normal(-decMax, 0)", "E222"),      # sd not positive
    ("motor Brake: acc ~ normal(start, 1)", "E222"),        # the running action
    ("motor Brake: jerk ~ normal(0, 1)", "E221"),           # unknown command
    ("motor Stop: acc ~ normal(0, 1)", "E208"),             # unknown action
    ("motor Cruise: acc ~ normal(0, 1)", "E209"),           # a second rule for the pair
    ("motor Brake: acc ~ normal(undeclared, 1)", "E200"),
])
def test_each_bad_rule_is_one_located_error(line: str, code: str) -> None:
    text = HEADER.replace("motor Brake: acc ~ normal(-decMax * (1 + motor * decMax / sq(vel)), 0.5 m/s^2)\n", "")
    if not line.startswith("motor Brake: acc "):  # the pair keeps a good rule
        text += "motor Brake: acc ~ normal(-decMax, 0.5)\n"
    got = _errors(text + line + "\n")
    assert got == [code]


def test_an_action_without_a_rule_is_an_error_per_command() -> None:
    text = HEADER.replace("motor Cruise: gear ~ normal(1, 0.1)\n", "")
    assert _errors(text) == ["E223"]


def test_a_command_is_declared_once_and_apart_from_the_inputs() -> None:
    assert "E209" in _errors(HEADER + "observe vel : num m/s\n")
    assert "E221" in _errors("actions A, B\nmotor A: c ~ normal(0, 1)\n")
