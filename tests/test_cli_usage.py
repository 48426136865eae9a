"""Usage errors: exit 2, one line naming the subcommand, a did-you-mean for a mistyped option or choice, and no
abbreviated options (``--tol`` is not ``--tolerance``)."""

import pytest

from fab.cli import build_parser, main
from fab.config_keys import closest


def usage_error(capsys, argv) -> str:
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    return err.strip()


@pytest.mark.parametrize("argv, line", [
    (["design", "m.obj", "-o", "d", "--tolerence", "2%"],
     "fab design: error: unrecognized option --tolerence; did you mean --tolerance?"),
    (["design", "m.obj", "-o", "d", "--max-cut-lenght=2"],
     "fab design: error: unrecognized option --max-cut-lenght; did you mean --max-cut-length?"),
    # a mistyped required option is the cause: it is named, not the option that then seems missing
    (["plan", "b", "--printr", "p.yaml", "-o", "j"],
     "fab plan: error: unrecognized option --printr; did you mean --printer?"),
    (["print", "j", "--sim", "--yes", "--jsno"], "fab print: error: unrecognized option --jsno; did you mean --json?"),
    (["calibrate", "width", "--angle-degs", "40"],
     "fab calibrate width: error: unrecognized option --angle-degs; did you mean --angle-deg?"),
    (["design", "m.obj", "-o", "d", "--zzzz"], "fab design: error: unrecognized option --zzzz (see fab design --help)"),
    (["plan", "b", "--printer", "p.yaml", "-o", "j", "stray"], "fab plan: error: unrecognized argument(s): stray"),
])
def test_mistyped_options_get_the_closest_option_of_their_subcommand(capsys, argv, line):
    assert usage_error(capsys, argv) == line


def test_mistyped_choices_and_commands_get_a_suggestion(capsys):
    err = usage_error(capsys, ["desing", "m.obj"])
    assert err.startswith("fab: error: argument COMMAND: invalid choice: 'desing'") and \
        err.endswith("; did you mean 'design'?")
    err = usage_error(capsys, ["plan", "b", "--printer", "p", "-o", "j", "--policy", "rigd"])
    assert err.startswith("fab plan: error: argument --policy: invalid choice") and err.endswith("'rigid'?")
    err = usage_error(capsys, ["calibrate", "fti"])
    assert err.startswith("fab calibrate: error:") and err.endswith("did you mean 'fit'?")


@pytest.mark.parametrize("argv", [
    ["design", "m.obj", "-o", "d", "--tol", "2%"],      # --tolerance
    ["design", "m.obj", "--ou", "d"],                    # --out
    ["plan", "b", "--print", "p.yaml", "-o", "j"],       # --printer
    ["--verb", "design", "m.obj", "-o", "d"],            # --verbose
])
def test_abbreviations_are_not_accepted(capsys, argv):
    err = usage_error(capsys, argv)
    assert "unrecognized option" in err and "did you mean" in err


def test_every_parser_refuses_abbreviations():
    parser = build_parser()
    stack = [parser]
    seen = 0
    while stack:
        p = stack.pop()
        assert p.allow_abbrev is False, p.prog
        seen += 1
        for a in p._actions:
            if hasattr(a, "choices") and isinstance(a.choices, dict):
                stack.extend(a.choices.values())
    assert seen >= 14  # fab, its seven commands and calibrate's six


def test_grouped_short_flags_and_numbers_still_parse():
    ns = build_parser().parse_args(["design", "m.obj", "-o", "d", "-vv", "--xi-deg", "-5"])
    assert ns.verbose == 2 and ns.xi_deg == -5.0


def test_closest():
    assert closest("--tol", ["--tolerance", "--force"]) == "--tolerance"        # the only one it begins
    assert closest("--forse", ["--tolerance", "--force"]) == "--force"
    assert closest("--zzzz", ["--tolerance", "--force"]) is None
