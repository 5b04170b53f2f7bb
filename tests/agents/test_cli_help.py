"""`fufgym train --help`: every option is explained in complete sentences (the field descriptions of
agents.config, not cut), and an unknown option prints the train usage."""

import re

import pytest

from agents.cli import build_parser, main
from agents.config import flat_fields


def _help_texts(command: str) -> dict:
    """{option: its help text as printed} of a subcommand's parser."""
    parser = build_parser(command).subcommand_parsers[command]
    out = {}
    for action in parser._actions:
        text = (action.help or "") % {"default": action.default, "prog": parser.prog}
        out[action.option_strings[-1]] = " ".join(text.split())
    return out


def test_every_train_option_is_explained_in_complete_sentences():
    texts = _help_texts("train")
    assert len(texts) == len(flat_fields()) + 6  # the leaves, -h, --config, --run-dir, --resume, --overwrite, --env.KEY
    for option, text in texts.items():
        # A sentence starts with a capital letter and ends with a full stop; parentheses close.
        assert re.match(r"^[A-Z]", text) and text.endswith("."), (option, text)
        assert text.count("(") == text.count(")") and text.count("[") == text.count("]"), (option, text)


def test_train_help_prints_each_field_description_in_full(capsys):
    assert main(["train", "--help"]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    for leaf in flat_fields():
        assert f"{leaf.help} Allowed values: {leaf.allowed}." in printed, leaf.name
    # The four options whose help used to stop mid-sentence, in full:
    for text in (
        "Set the policy's last action layer to zero at the start, so that the initial mean action is exactly 0 (the nominal travelling wave in the residual action mode).",
        "Hidden layers: null is SB3's default (pi = vf = [64, 64]), a list of widths is shared by actor and critic, {pi: [...], vf: [...]} gives each its own.",
        "Initial log standard deviation of the Gaussian policy, in action units; in the residual action mode, 1 is the full residual scale.",
        "Clipping range of the policy ratio: a constant or a schedule over training.",
    ):
        assert text in printed


@pytest.mark.parametrize("argv, suggestion", [(["--ppo.learnin_rate", "1e-3"], "--ppo.learning_rate"), (["--total_timestepz=10"], "--total_timesteps"), (["--no-such-option"], None)])
def test_an_unknown_train_option_prints_the_train_usage(argv, suggestion, capsys):
    assert main(["train", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: fufgym train ") and "fufgym train: error: unrecognized argument" in err
    if suggestion:
        assert f"(did you mean {suggestion}?)" in err
    else:
        assert "did you mean" not in err


def test_other_subcommands_print_their_own_usage_for_an_unknown_option(capsys):
    assert main(["validate", "--no-such-option"]) == 2
    assert capsys.readouterr().err.startswith("usage: fufgym validate ")
