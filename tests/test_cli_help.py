"""The help texts name the built-in cases, one line each, from diffprop/cases/*.toml."""

import re

import pytest

from diffprop.cases import builtin_cases, case_description
from diffprop.cli import _command_modules, build_parser, main
from diffprop.io.case import builtin_case_names, load_case


def _case_lines(text: str) -> dict[str, str]:
    """``{name: description}`` from the help's 'built-in cases' block."""
    block = text.split("built-in cases (--case NAME):\n", 1)[1]
    out = {}
    for line in block.splitlines():
        m = re.match(r"^  (\S+)\s{2,}(.+)$", line)
        if m:
            out[m.group(1)] = m.group(2)
    return out


def test_registry_lists_every_case_file_with_a_one_line_description():
    """Every diffprop/cases/*.toml is a case (the registry is the folder), each loads, and
    each has a non-empty description of one line that is not the whole comment."""
    cases = builtin_cases()
    assert list(cases) == builtin_case_names() == sorted(cases)
    assert {"dtmb4119", "hsp5", "uv120"} <= set(cases)
    for name, text in cases.items():
        assert text and "\n" not in text and len(text) <= 100, name
        assert not text.startswith(f"{name}:")
        load_case(name)
    assert cases["dtmb4119"].startswith("DTMB 4119 model propeller")


@pytest.mark.parametrize("toml, expected", [
    ("# Foo propeller (a. b). More here.\n[propeller]\n", "Foo propeller (a. b)"),
    ("\n# foo: the bar case.\n", "the bar case"),
    ("# v1.2 of x\n", "v1.2 of x"),
    ("[propeller]\n# late comment\n", ""),
    ("# " + "x" * 150 + "\n", "x" * 97 + "..."),
])
def test_description_is_the_first_sentence_of_the_first_comment(toml, expected):
    assert case_description("foo", toml) == expected


def test_main_help_lists_the_builtin_cases(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--help"])
    assert done.value.code == 0
    assert _case_lines(capsys.readouterr().out) == builtin_cases()


@pytest.mark.parametrize("module", _command_modules(), ids=lambda m: m.COMMAND)
def test_every_command_help_names_the_cases_in_case_help(module):
    """Each command's --case help names the built-in cases, and its help ends with them and
    their one-line descriptions."""
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices[module.COMMAND]
    case_action = next(a for a in sub._actions if "--case" in a.option_strings)
    for name in builtin_cases():
        assert name in case_action.help
    assert _case_lines(sub.format_help()) == builtin_cases()


def test_unknown_case_error_names_the_builtin_cases(capsys):
    assert main(["geometry", "--case", "nosuchcase", "--out", "/nonexistent/x"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nosuchcase" in err
    assert all(name in err for name in builtin_cases())
