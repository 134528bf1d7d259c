"""One option set: the engine's Options, IdentifyOptions on top of it, and the CLI's flags checked against both."""

from __future__ import annotations

import dataclasses

import click
import pytest

from frfid.checkfile import OPTION_KEYS
from frfid.cli import identify_options
from frfid.engine.joints import MATRICES
from frfid.engine.options import COVARIANCES, MODEL_NAMES, NOISE_MODELS, Options
from frfid.pipeline import IdentifyOptions

NOT_FLAGS = {
    "seed": "the bootstrap's seed: reports stay reproducible with the default (library option)",
    "extra_dofs": "over-determination by every complete DOF raised the scatter 1.5-3x in Monte Carlo (library "
                  "option, for studies)",
    "master_curves": "master-curve checks come from check files ([dataset.master_curve])",
}
"""Fields with no identify flag, and why."""
FLAG_FIELD = {"no_robust": "robust"}
"""Flags whose field has another name."""


def _flags() -> dict[str, click.Option]:
    cmd = identify_options(click.Command("x"))
    return {p.name: p for p in cmd.params if isinstance(p, click.Option)}


def test_every_field_has_a_flag_and_every_flag_a_field() -> None:
    fields = {f.name for f in dataclasses.fields(IdentifyOptions)}
    flags = {FLAG_FIELD.get(name, name) for name in _flags()}
    assert fields - flags == set(NOT_FLAGS), "a field without a flag (or NOT_FLAGS out of date)"
    assert flags - fields == set(), "a flag without a field"
    assert {f.name for f in dataclasses.fields(Options)} <= fields  # the engine's options are all there


def test_flag_defaults_and_choices_are_the_fields() -> None:
    defaults = {f.name: f.default for f in dataclasses.fields(IdentifyOptions)
                if f.default is not dataclasses.MISSING}
    flags = _flags()
    ctx = click.Context(click.Command("x"))
    checked = 0
    for name, opt in flags.items():
        field = FLAG_FIELD.get(name, name)
        if opt.multiple or field not in defaults or name in ("band", "side_a", "side_b"):
            continue  # tuples, and flags spelled as text (FMIN:FMAX, node lists)
        default = opt.get_default(ctx)
        default = None if default is getattr(click.core, "UNSET", object()) else default  # click 8.3+: no default
        assert (not default if name == "no_robust" else default) == defaults[field], name
        checked += 1
    assert checked >= 15
    assert tuple(flags["model"].type.choices) == MODEL_NAMES
    assert tuple(flags["noise"].type.choices) == NOISE_MODELS
    assert tuple(flags["covariance"].type.choices) == COVARIANCES
    assert tuple(flags["joint_matrix"].type.choices) == MATRICES


def test_check_file_keys_are_fields() -> None:
    fields = {f.name for f in dataclasses.fields(IdentifyOptions)}
    assert OPTION_KEYS <= fields


def test_options_by_object_or_keyword() -> None:
    base = Options(model="kdm", band=(5.0, 500.0))
    assert Options.build(base, confidence=0.9) == dataclasses.replace(base, confidence=0.9)
    assert Options.build(None, uncertainty={"calibration": 0.01}).uncertainty == {"calibration": 0.01}
    with pytest.raises(TypeError, match="unknown engine option"):
        Options.build(base, modle="kd")
    assert IdentifyOptions(model="hysteretic", units="file").engine() == Options(model="hysteretic")
