"""docs/interfaces.md stays true to the code: executables, tool options, parameters."""

import re
from pathlib import Path

from umlm_ros.model.parameters import flatten, load_parameters
from umlm_ros.tools import kinematics_report

ROOT = Path(__file__).resolve().parents[1]
INTERFACES = (ROOT / "docs" / "interfaces.md").read_text()


def _console_scripts():
    text = (ROOT / "setup.py").read_text()
    block = re.search(r"CONSOLE_SCRIPTS = \[(.*?)\]", text, re.S).group(1)
    return re.findall(r"'(\w+) = ", block)


def test_every_executable_is_documented():
    scripts = _console_scripts()
    assert scripts
    for name in scripts:
        assert f"| `{name}` |" in INTERFACES, name


def test_every_kinematics_report_option_is_documented():
    parser = kinematics_report._parser()
    options = [
        option for action in parser._actions for option in action.option_strings
        if option.startswith("--")
    ]
    for option in options:
        if option == "--help":
            continue
        assert f"`{option}" in INTERFACES, option


def test_every_parameter_is_documented():
    for name in flatten(load_parameters()):
        section, _, rest = name.partition(".")
        leaf = rest.rsplit(".", 1)[-1] if rest else section
        assert f"`{section}" in INTERFACES, section
        assert re.search(rf"(?<![\w.]){re.escape(leaf)}(?![\w])", INTERFACES), name
