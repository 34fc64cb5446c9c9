"""Each synthesis option is declared once (ldips.synth.options): its default and flag are
what ``ldips synth`` takes, and what the stages use when nobody passes it."""

from __future__ import annotations

import inspect

import click

from ldips.cli import main
from ldips.synth import options as opts
from ldips.synth.l2.bank import FeatureBank, enumerate_features


def _synth_params() -> dict[str, click.Parameter]:
    return {p.name: p for p in main.commands["synth"].params if p.name is not None}


def _given(*args: str) -> dict[str, object]:
    """The values ``ldips synth SKETCH DEMOS ARGS`` gives its parameters."""
    return dict(main.commands["synth"].make_context("synth", ["s.asp", "d.csv", *args]).params)


def test_every_option_with_a_flag_is_a_synth_option_with_its_default() -> None:
    params, given = _synth_params(), _given()
    for name, flag, default in opts.flags():
        p = params[name]
        assert isinstance(p, click.Option) and flag.name in p.opts and p.help == flag.help
        assert given[name] == (False if flag.kind == "switch" else default), name


def test_the_command_lines_defaults_are_the_defaults() -> None:
    assert opts.Options.from_flags(_given()) == opts.Options()
    assert opts.Options.from_flags(_given("--depth", "2", "--timeout", "5")) == opts.Options(depth=2, timeout_s=5.0)


def test_a_negated_switch_turns_its_option_off() -> None:
    given = _given()
    assert opts.Options.from_flags({**given, "dim_pruning": True}).dim_pruning is False
    assert opts.Options.from_flags({**given, "balanced": True}).balanced is True


def test_the_feature_bound_has_one_default() -> None:
    bound = opts.Options().max_features
    for fn in (FeatureBank.__init__, enumerate_features):
        assert inspect.signature(fn).parameters["max_features"].default == bound
